"""HumanML3D and KIT-ML in the HumanML3D layout (docs/data.md): a data source like the others.

A dataset folder holds ``new_joints/{id}.npy`` (T, J, 3) joint positions, y up (HumanML3D: the
22 SMPL joints at 20 fps, metres; KIT-ML: 21 MMM joints at 12.5 fps), ``new_joint_vecs/{id}.npy``
(T, 263) HumanML3D features (KIT: 251), ``Mean.npy`` / ``Std.npy``, ``texts/{id}.txt`` with one
caption a line, ``caption#tokens#start#end`` (seconds; 0.0/0.0 = the whole clip; ``tokens`` are
the caption's lemmas with their part of speech, ``walk/VERB``), and split files ``train.txt`` /
``val.txt`` / ``test.txt``, one id a line.

:class:`HumanML3D` is a data source of :mod:`ems.data.sources` (a
:class:`~ems.data.bandai.ClipIndex`: ``clips``, ``describe``, ``prepare_job``, ``motion``,
``prepared``, ``summary``), so its clips train, alone or mixed with other sources. Its rules:

- **Clips and captions.** Every ``new_joints/{id}.npy`` is a clip named ``id``; its texts are the
  captions that cover the whole clip (``0.0#0.0``, NaN, or 0 to the clip's end). A caption with
  a shorter ``start``/``end`` span is a clip of its own, ``{id}#{k}`` (k counts the file's span
  captions in order of start, end, then line), cropped to the span, as HumanML3D's own loader
  and :mod:`ems.data.capture` do; a span shorter than ``min_clip_seconds`` (1 s) is left out
  (``summary()['short_spans']``), since no sequence would take it. :meth:`HumanML3D.describe`
  draws one of a clip's texts with ``rng`` (the first without).
- **No captions.** A clip without a whole-clip caption (no ``texts/{id}.txt``, no readable line
  in it, or only span captions) is still a clip (``ems data info | preview | export | prepare``)
  but in no split (split ``"none"``): it is never trained, validated or tested on, and
  ``summary()['unlabelled_files']`` lists it (``ems data info`` says so). Its content label is
  ``"unlabelled"`` and its text is its id.
- **Content labels.** HumanML3D has captions, not action labels. A clip's content label is the
  main verb of its first caption that has one: the first token its ``tokens`` field tags
  ``VERB`` (HumanML3D's own lemma, lower-cased: "a man kicks ..." -> ``kick``); ``"unlabelled"``
  when no caption tags a verb. The label is what sequences use to avoid repeating an action, what
  the recogniser names, and what a checkpoint records as its trained actions.
- **Splits.** With split files, a clip's split is the file that lists its id (a span clip takes
  its file's); an id listed in none is in no split (``summary()['not_in_split_files']``), and an
  id listed twice takes test over val over train. Without any split file, splits are the hash
  split of :func:`ems.data.bandai.split_of` (test 10 %, val 10 %, train 80 %) of the id, a
  mirrored ``M{id}`` taking its twin's, so that a clip and its mirror never straddle splits.
- **Loading.** ``prepare_job`` gives :func:`ems.data.files.clip_motion` the joints file, its
  ``kind``, the span and ``floor=True``: HumanML3D sets its lowest joint to height 0, about 4 cm
  below where the other sources' foot joints stand (:data:`ems.data.files.FOOT_JOINT_CLEARANCE`),
  so every clip is moved onto the floor its feet stand on, as HDM05's are. Motions are joints-only
  (:mod:`ems.data.joint_files`; KIT's MMM joints mapped onto SMPL-22, millimetres to metres).

``ids(split)``, ``joints(id)``, ``texts(id)``, ``clip_features(id)`` and ``statistics()`` read
the dataset's files as stored, by file id.
"""
from __future__ import annotations

import math
import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataNotFound, EmsError
from ..motion import Motion, Segment
from .bandai import ClipIndex, ClipInfo, split_of
from .files import clip_motion
from .joint_files import (KINDS, MMM_FOR_SMPL, MMM_JOINTS, check_kind, in_millimetres, joints_frames, load_npy,
                          mmm_to_smpl, read_joints)

SPLITS = ("train", "val", "test")
#: the split of a clip that is trained, validated and tested on never (no caption, or in no split file)
NO_SPLIT = "none"
#: the content label of a clip whose captions tag no verb
UNLABELLED = "unlabelled"
LICENSE_NOTES = {
    "humanml3d": ("HumanML3D (Guo et al., CVPR 2022; annotations and processing code MIT, github.com/EricGuo5513/"
                  "HumanML3D): its motions come from AMASS and HumanAct12, whose own terms (AMASS: non-commercial "
                  "research) bind the joints and models trained on them."),
    "kit": ("KIT Motion-Language Dataset (Plappert et al., Big Data 2016) in the HumanML3D layout: its release's "
            "terms bind the joints and models trained on them."),
}

__all__ = ["HumanML3D", "HumanML3DClip", "parse_texts", "parse_captions", "content_label", "is_humanml3d_folder",
           "folder_kind", "mmm_to_smpl", "MMM_JOINTS", "MMM_FOR_SMPL", "KINDS", "NO_SPLIT", "UNLABELLED"]


@dataclass(frozen=True)
class Caption:
    """One line of ``texts/{id}.txt``: the caption, its ``word/POS`` tokens and its span in seconds."""

    text: str
    tokens: str
    start: float
    end: float


def parse_captions(path: Path, duration: float) -> list[Caption]:
    """Captions of one clip from ``texts/{id}.txt`` (``caption#tokens#start#end`` lines).

    Times are seconds; 0.0/0.0 (or NaN, as HumanML3D's loader treats it) means the whole clip,
    and ends past the clip are clipped to it. Blank lines are ignored; malformed lines (too few
    fields, times that are not numbers, an empty caption, start >= end) are skipped, and if no
    line parses the error names the file and the first bad line.
    """
    out, bad = [], None
    for n, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        parts = line.rsplit("#", 3)  # the caption may contain '#', the other fields do not
        try:
            caption, tokens, start, end = parts[0].strip(), parts[1], float(parts[2]), float(parts[3])
        except (IndexError, ValueError):
            bad = bad or (n, line)
            continue
        start = 0.0 if math.isnan(start) else start
        end = 0.0 if math.isnan(end) else end
        if start == 0.0 and end == 0.0:
            end = duration
        end = min(end, duration)
        if not caption or not math.isfinite(start) or not 0.0 <= start < end:
            bad = bad or (n, line)
            continue
        out.append(Caption(caption, tokens, start, end))
    if not out:
        where = f"line {bad[0]} ({bad[1]!r})" if bad else "no caption lines"
        raise EmsError(f"{path}: no caption could be read ({where}); each line should be "
                       "'caption#tokens#start#end' with start/end in seconds.")
    return out


def parse_texts(path: Path, duration: float) -> list[Segment]:
    """:func:`parse_captions` as segments (caption, start, end)."""
    return [Segment(c.text, c.start, c.end) for c in parse_captions(path, duration)]


def content_label(captions) -> str:
    """The content label of a clip with these captions (module docstring): the first ``VERB``
    token of the first caption that has one, lower-cased; else :data:`UNLABELLED`."""
    for c in captions:
        for token in c.tokens.split():
            word, _, pos = token.rpartition("/")
            if pos == "VERB" and word.strip():
                return word.strip().lower()
    return UNLABELLED


def is_humanml3d_folder(root) -> bool:
    """Whether a folder is in the HumanML3D layout: ``new_joints/*.npy`` with ``Mean.npy`` or ``texts/``."""
    root = Path(root)
    joints = root / "new_joints"
    return (joints.is_dir() and any(joints.glob("*.npy"))
            and ((root / "Mean.npy").is_file() or (root / "texts").is_dir()))


def folder_kind(root) -> str:
    """``"humanml3d"`` or ``"kit"``, from the joints of a folder's first clip (22 or 21)."""
    for path in sorted((Path(root) / "new_joints").glob("*.npy")):
        try:
            shape = load_npy(path, "joints file", mmap=True).shape
        except EmsError:
            continue
        for kind, k in KINDS.items():
            if len(shape) == 3 and shape[1:] == (k["joints"], 3):
                return kind
    return "humanml3d"


@dataclass(frozen=True)
class HumanML3DClip(ClipInfo):
    """A clip of a HumanML3D-layout folder: a whole file or a captioned span of it."""

    id: str = ""  # the file id: new_joints/{id}.npy
    texts: tuple[str, ...] = ()
    start: float | None = None  # seconds into the file
    end: float | None = None
    assigned_split: str = NO_SPLIT

    @property
    def split(self) -> str:
        return self.assigned_split


class HumanML3D(ClipIndex):
    """A HumanML3D-layout folder: ``HumanML3D(root)`` or ``HumanML3D(root, kind="kit")``
    (``kind=None``: told by the joints of its first clip). A data source (module docstring)."""

    source = "humanml3d"

    def __init__(self, root: str | os.PathLike, kind: str | None = "humanml3d",
                 cache_dir: str | os.PathLike | None = None):
        self.root = Path(root).expanduser()
        if kind is None:
            kind = folder_kind(self.root)
        self.kind = check_kind(kind)
        self.fps = KINDS[kind]["fps"]
        self.cache_dir = cache_dir
        self.license = LICENSE_NOTES[kind]
        if not self.root.is_dir():
            raise DataNotFound(f"the {kind} folder {self.root} does not exist.")
        if not (self.root / "new_joints").is_dir():
            raise DataNotFound(f"{self.root} is not a HumanML3D-layout folder: it has no new_joints/ "
                               "folder (expected new_joints/{id}.npy, texts/{id}.txt, train.txt, ...).")
        self._frames: dict[str, int | None] = {}
        self.unlabelled: list[str] = []
        self.not_in_split_files: list[str] = []
        self.short_spans: list[str] = []
        self.caption_problems: list[str] = []
        self.clips: dict[str, HumanML3DClip] = {}
        ids = self.ids()
        listed = self._listed_splits()
        present = set(ids)
        for id in ids:
            if listed is not None:
                split = listed.get(id, NO_SPLIT)
                if split == NO_SPLIT:
                    self.not_in_split_files.append(id)
            else:
                twin = id[1:] if id.startswith("M") and id[1:] in present else id
                split = split_of(twin)
            self._index(id, split)

    # -- the index -------------------------------------------------------------------------
    def _listed_splits(self) -> dict[str, str] | None:
        """id -> split from the split files (test over val over train), or None without any."""
        files = [(s, self.root / f"{s}.txt") for s in SPLITS if (self.root / f"{s}.txt").is_file()]
        if not files:
            return None
        out = {}
        for split, f in files:  # in train, val, test order: a later file wins
            for line in f.read_text(encoding="utf-8").splitlines():
                if line.strip():
                    out[line.strip()] = split
        return out

    def _frame_count(self, id: str) -> int | None:
        """The clip's frames from its file's header (None if it cannot be read)."""
        if id not in self._frames:
            try:
                self._frames[id] = joints_frames(self._joints_path(id), self.kind)
            except EmsError:
                self._frames[id] = None
        return self._frames[id]

    def _index(self, id: str, split: str) -> None:
        path = self._joints_path(id)
        captions: list[Caption] = []
        text_file = self.root / "texts" / f"{id}.txt"
        frames = self._frame_count(id) if text_file.is_file() else None
        if frames is not None:
            try:
                captions = parse_captions(text_file, frames / self.fps)
            except (EmsError, OSError, UnicodeDecodeError) as e:
                self.caption_problems.append(str(e))
        duration = frames / self.fps if frames is not None else None
        covers = [c.start == 0.0 and c.end == duration for c in captions]
        whole = [c for c, w in zip(captions, covers) if w]
        spans = sorted((c for c, w in zip(captions, covers) if not w), key=lambda c: (c.start, c.end))
        if not whole:
            self.unlabelled.append(id)
        self.clips[id] = HumanML3DClip(id, self.kind, content_label(whole), "normal", path, id,
                                       tuple(c.text for c in whole), None, None, split if whole else NO_SPLIT)
        for k, c in enumerate(spans):
            name = f"{id}#{k}"
            if c.end - c.start < self.min_clip_seconds:
                self.short_spans.append(f"{name} ({c.start:g}-{c.end:g} s)")
                continue
            self.clips[name] = HumanML3DClip(name, self.kind, content_label([c]), "normal", path, id,
                                             (c.text,), c.start, c.end, split)

    # -- the data-source interface (ems.data.sources) ----------------------------------------------
    def describe(self, name: str, rng=None) -> str:
        """One of the clip's captions (drawn with ``rng`` when it has several); a clip without
        captions (in no split) is described by its id."""
        c = self.info(name)
        if not c.texts:
            return c.id
        return c.texts[int(rng.integers(len(c.texts)))] if rng is not None and len(c.texts) > 1 else c.texts[0]

    def prepare_job(self, name: str) -> dict:
        """The clip's :func:`ems.data.files.clip_motion` arguments: its joints file, kind and span,
        on the floor (module docstring)."""
        c = self.info(name)
        return {"path": str(c.path), "kind": self.kind, "start": c.start, "end": c.end, "floor": True}

    def motion(self, name: str, fps: float | None = None) -> Motion:
        """The clip as a joints-only SMPL-22 motion (metres, on the floor) at the dataset rate, or
        resampled; its one segment is its first caption over the whole clip (none without captions)."""
        c = self.info(name)
        m = clip_motion(**self.prepare_job(name), name=name)
        if c.texts:
            m = m.with_segments([Segment(c.texts[0], 0.0, m.duration)])
        return m if fps is None else m.resample(fps)

    def prepared(self, fps: float | None = None, workers: int | None = None, progress: bool = False):
        """Every clip in the model's representation, through the on-disk cache (:mod:`ems.data.prepare`)."""
        from .prepare import prepare

        return prepare(self, fps=fps, workers=workers, cache_dir=self.cache_dir, progress=progress)

    # -- the files as stored ---------------------------------------------------------------
    def _joints_path(self, id: str) -> Path:
        return self.root / "new_joints" / f"{id}.npy"

    def ids(self, split: str | None = None) -> list[str]:
        """File ids, sorted; with ``split``, those listed in ``{split}.txt`` that are present."""
        have = sorted(p.stem for p in (self.root / "new_joints").glob("*.npy"))
        if split is None:
            return have
        if split not in SPLITS:
            raise EmsError(f"unknown split {split!r}: choose one of {', '.join(SPLITS)}")
        f = self.root / f"{split}.txt"
        if not f.is_file():
            raise DataNotFound(f"{self.root} has no {split}.txt, so its {split} split file is missing; "
                               "copy the split files from the dataset release, or call ids() for "
                               "every clip (names(split=...) follows the hash split then).")
        present = set(have)
        return [i for i in dict.fromkeys(line.strip() for line in f.read_text().splitlines())
                if i and i in present]

    def joints(self, id: str) -> np.ndarray:
        """``new_joints/{id}.npy`` as stored: (T, 22 or 21, 3), float64."""
        path = self._joints_path(id)
        if not path.is_file():
            raise DataNotFound(f"no clip {id!r} in {self.root} ({path} does not exist).")
        return read_joints(path, self.kind)

    def texts(self, id: str) -> list[Segment]:
        """Every caption of the file ``id`` as segments (caption, start, end) in seconds."""
        path = self.root / "texts" / f"{id}.txt"
        if not path.is_file():
            raise DataNotFound(f"no captions for clip {id!r}: {path} does not exist.")
        return parse_texts(path, len(self.joints(id)) / self.fps)

    def clip_features(self, id: str) -> np.ndarray:
        """``new_joint_vecs/{id}.npy``: the dataset's own (T, 263) features (KIT: 251), raw."""
        path = self.root / "new_joint_vecs" / f"{id}.npy"
        f = load_npy(path, "feature file")
        want = KINDS[self.kind]["features"]
        if f.ndim != 2 or f.shape[1] != want:
            raise EmsError(f"{path}: expected (T, {want}) features for {self.kind}, got {f.shape}.")
        return f

    def statistics(self) -> tuple[np.ndarray, np.ndarray]:
        """The published feature ``Mean.npy`` and ``Std.npy``."""
        want = (KINDS[self.kind]["features"],)
        out = []
        for name in ("Mean.npy", "Std.npy"):
            a = load_npy(self.root / name, "statistics file")
            if a.shape != want:
                raise EmsError(f"{self.root / name}: expected shape {want}, got {a.shape}.")
            out.append(a)
        return out[0], out[1]

    # -- summary ---------------------------------------------------------------------------
    def skeletons(self) -> dict[str, list[dict]]:
        """The joints files' skeleton, up axis, units (from the first readable clip) and rate."""
        files = [i for i in self.ids() if self._frame_count(i) is not None]
        if not files:
            return {}
        units = "m"
        if self.kind == "kit":
            units = "mm" if in_millimetres(mmm_to_smpl(self.joints(files[0]))) else "m"
        convention = "SMPL-22 joints" if self.kind == "humanml3d" else "MMM-21 joints"
        return {"new_joints": [{"convention": convention, "up": "y", "units": units, "fps": self.fps,
                                "files": len(files)}]}

    def summary(self) -> dict:
        """Counts per split / content and durations (from the files' headers), as the other sources'."""
        durations, unreadable = {}, []
        for name, c in self.clips.items():
            frames = self._frame_count(c.id)
            if frames is None:  # read again for its error (a span clip exists only of a readable file)
                try:
                    joints_frames(c.path, self.kind)
                except EmsError as e:
                    unreadable.append(str(e))
                continue
            durations[name] = (c.end - c.start) if c.start is not None else frames / self.fps
        if not durations:
            raise DataNotFound(f"none of the {len(self.clips)} clips under {self.root} can be read: "
                               f"{unreadable[0] if unreadable else 'no new_joints/*.npy'}")
        readable = [c for n, c in self.clips.items() if n in durations]
        by = lambda key: dict(sorted(Counter(key(c) for c in readable).items()))  # noqa: E731
        seconds = lambda key: {k: round(sum(durations[c.name] for c in readable if key(c) == k), 1)  # noqa: E731
                               for k in by(key)}
        d = list(durations.values())
        texts = self.root / "texts"
        return {
            "data_dir": str(self.root), "clips": len(readable), "skeletons": self.skeletons(),
            "hours": round(sum(d) / 3600, 3),
            "clip_seconds": {"min": round(min(d), 2), "mean": round(sum(d) / len(d), 2), "max": round(max(d), 2)},
            "labels": f"{texts} (captions; content label: the first caption's verb)" if texts.is_dir()
            else "none: no texts/ folder, so no clip has captions",
            "unlabelled_files": list(self.unlabelled),
            "datasets": by(lambda c: c.dataset), "splits": by(lambda c: c.split),
            "split_seconds": seconds(lambda c: c.split),
            "contents": by(lambda c: c.content), "content_seconds": seconds(lambda c: c.content),
            "styles": by(lambda c: c.style), "style_seconds": seconds(lambda c: c.style),
            "not_in_split_files": list(self.not_in_split_files), "short_spans": list(self.short_spans),
            "caption_problems": list(self.caption_problems),
            "unreadable": unreadable, "license": self.license,
        }
