"""BABEL action labels on AMASS motions (docs/data.md), as multi-action :class:`Sequence` objects.

BABEL's ``train.json`` / ``val.json`` (and ``extra_*``) map a ``babel_sid`` to ``feat_p`` (the
AMASS file, e.g. ``CMU/CMU/02/02_01_poses.npz``), ``dur`` (seconds), ``seq_ann`` (labels for
the whole sequence) and ``frame_ann`` (may be null) whose ``labels`` carry ``proc_label`` /
``raw_label`` and ``start_t`` / ``end_t`` in seconds. Frame labels overlap in time; a sequence's
segments are the paper's atomic segments (Fig. 3, :func:`ems.text.prompts.segment_labels`):
the timeline cut at every label boundary, overlaps written "A, B, and C while D".
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from ..errors import DataNotFound, EmsError
from ..motion import Segment
from ..text.prompts import Label, segment_labels
from .amass import load_amass
from .sequences import Sequence, SequenceSpec


def _text(label: dict) -> str:
    for key in ("proc_label", "raw_label"):
        t = label.get(key)
        if isinstance(t, str) and t.strip():
            return t.strip()
    return ""


def _seconds(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


class Babel:
    """BABEL annotations from one or more JSON files, with the AMASS folder they refer to.

    A ``babel_sid`` found in several files keeps its first annotation (give ``train.json``
    before ``extra_train.json`` to keep the main one).
    """

    def __init__(self, json_paths, amass_root, *, body_model=None):
        paths = [json_paths] if isinstance(json_paths, (str, Path)) else list(json_paths)
        if not paths:
            raise EmsError("no BABEL JSON file given (e.g. babel_v1.0_release/train.json).")
        self.amass_root, self.body_model = Path(amass_root).expanduser(), body_model
        self.entries: dict[str, dict] = {}
        for p in map(Path, paths):
            if not p.is_file():
                raise DataNotFound(f"BABEL file {p} does not exist.")
            try:
                data = json.loads(p.read_text(encoding="utf-8"))
            except (ValueError, UnicodeDecodeError) as e:
                raise EmsError(f"{p}: not a BABEL JSON file ({e}).") from None
            if not isinstance(data, dict) or not all(isinstance(v, dict) and "feat_p" in v
                                                     for v in data.values()):
                raise EmsError(f"{p}: expected a dict keyed by babel_sid whose values have a 'feat_p'.")
            for sid, entry in data.items():
                self.entries.setdefault(str(sid), entry)

    def ids(self) -> list[str]:
        """Every ``babel_sid``, in numeric order."""
        return sorted(self.entries, key=lambda s: (not s.isdigit(), int(s) if s.isdigit() else 0, s))

    def entry(self, sid) -> dict:
        try:
            return self.entries[str(sid)]
        except KeyError:
            raise DataNotFound(f"no BABEL sequence {sid!r} in the files given "
                               f"({len(self.entries)} sequences).") from None

    def labels(self, sid) -> list[Label]:
        """The frame labels (``frame_ann``), else the sequence labels over the whole ``dur``.

        Times are clipped to [0, dur]; labels without text or with end <= start are dropped.
        """
        e = self.entry(sid)
        dur = _seconds(e.get("dur"))
        frame = (e.get("frame_ann") or {}).get("labels") or []
        out = []
        for lab in frame:
            text, start, end = _text(lab), _seconds(lab.get("start_t")), _seconds(lab.get("end_t"))
            if math.isfinite(dur):
                start, end = max(start, 0.0), min(end, dur)
            if text and math.isfinite(start) and math.isfinite(end) and start < end:
                out.append(Label(text, start, end))
        if out:
            return out
        if not (math.isfinite(dur) and dur > 0):
            raise EmsError(f"BABEL sequence {sid}: no usable frame labels and no positive 'dur' "
                           f"to place its sequence labels on (dur = {e.get('dur')!r}).")
        seq = [t for t in map(_text, (e.get("seq_ann") or {}).get("labels") or []) if t]
        if not seq:
            raise EmsError(f"BABEL sequence {sid} has no labels (neither frame_ann nor seq_ann).")
        return [Label(t, 0.0, dur) for t in seq]

    def amass_path(self, sid) -> Path:
        """The AMASS file of ``feat_p``, tolerating one leading folder too many or too few
        (``CMU/CMU/02/02_01_poses.npz`` vs ``CMU/02/02_01_poses.npz``)."""
        feat_p = Path(str(self.entry(sid)["feat_p"]))
        parts = feat_p.parts
        tries = [feat_p, Path(*parts[1:]) if len(parts) > 1 else feat_p, Path(parts[0], *parts)]
        tries = [self.amass_root / t for t in dict.fromkeys(tries)]
        for t in tries:
            if t.is_file():
                return t
        raise DataNotFound(f"BABEL sequence {sid}: its AMASS file {feat_p} is not under {self.amass_root} "
                           f"(tried {', '.join(map(str, tries))}); point amass_root at the folder "
                           "holding the AMASS datasets.")

    def sequence(self, sid, fps: float | None = None, *, min_duration: float = 0.0) -> Sequence:
        """The AMASS motion with one segment per atomic action of the labels (Fig. 3)."""
        motion = load_amass(self.amass_path(sid), fps, body_model=self.body_model)
        end = motion.duration
        segments = [Segment(s.text, s.start, min(s.end, end))
                    for s in segment_labels(self.labels(sid), min_duration=min_duration) if s.start < end]
        motion = motion.with_segments(segments)
        motion.name = f"babel:{sid}"
        spec = SequenceSpec(motion.name, (str(self.entry(sid)["feat_p"]),), tuple(s.text for s in segments))
        return Sequence(spec, motion)
