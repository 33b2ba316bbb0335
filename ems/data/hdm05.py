"""HDM05 motion capture (Acclaim ASF/AMC at 120 Hz): clip index, labels, actor splits, loading.

Real optical capture from the HDM05 database (Hochschule der Medien Stuttgart / Universität
Bonn), CC BY-SA 3.0: cite Müller et al., *Documentation Mocap Database HDM05*, Technical Report
CG-2007-2, Universität Bonn, 2007, and acknowledge "The data used in this project was obtained
from HDM05". Conversions of the clips stay CC BY-SA 3.0. ``ems`` never ships or downloads it.

A folder of HDM05 "cut" clips holds one skeleton per actor (``HDM_<actor>.asf``) and the clips
``HDM_<actor>_<class>_<take>_<rate>.amc``; the class names the action. The classes ``ems`` knows
get the content labels of :data:`CLASSES`, whose texts are in :mod:`ems.data.labels`; others
are skipped (``summary()`` lists them). Each clip is read with its own actor's ASF and moved
onto the floor it stands on (:func:`ems.data.files.floor_height`: some takes stand up to 16 cm
off height 0).

Splits are by actor, so that a test actor's body and manner are never trained on: ``mm`` is
the test actor, ``dg`` the validation actor (the one of the other three with the fewest clips),
every other actor (``bd`` and ``bk`` in the subset) trains.
"""
from __future__ import annotations

import os
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from ..errors import DataNotFound, EmsError
from ..motion import Motion
from .bandai import ClipIndex, ClipInfo, resolve_data_dir
from .files import capture_length, clip_motion

LICENSE_NOTE = ("HDM05 motion capture database: CC BY-SA 3.0 (attribution, share-alike; Müller et al., "
                "Documentation Mocap Database HDM05, Tech. Report CG-2007-2, Universität Bonn, 2007; "
                "\"The data used in this project was obtained from HDM05\").")
#: HDM05 class -> content label (:data:`ems.data.labels.CONTENTS`)
CLASSES = {
    "squat1Reps": "squat",
    "hopBothLegs1hops": "jump",
    "depositFloorR": "put-down-right-hand",
    "grabHighR": "reach-up-right-hand",
    "kickLFront1Reps": "kick-left-leg",
    "elbowToKnee1RepsLelbowStart": "elbow-to-knee",
    "lieDownFloor": "lie-down",
    "jogLeftCircle4StepsRstart": "jog-circle-left",
    "rotateArmsBothBackward1Reps": "circle-arms-backward",
    "sneak2StepsLStart": "sneak",
    "throwBasketball": "throw-ball",
}
TEST_ACTORS = ("mm",)
VAL_ACTORS = ("dg",)
_NAME = re.compile(r"^HDM_(?P<actor>[A-Za-z0-9]+)_(?P<cls>[A-Za-z0-9]+)_(?P<take>\d+)(?:_(?P<rate>\d+))?$")


@dataclass(frozen=True)
class HDM05Clip(ClipInfo):
    """An HDM05 clip: its actor, class and skeleton file besides the common fields."""

    actor: str = ""
    hdm_class: str = ""
    skeleton: Path | None = None

    @property
    def split(self) -> str:
        return "test" if self.actor in TEST_ACTORS else "val" if self.actor in VAL_ACTORS else "train"


def is_hdm05_folder(root: Path) -> bool:
    """Whether a folder holds HDM05 clips (``HDM_<actor>.asf`` and ``HDM_*.amc``)."""
    return any(root.glob("HDM_*.asf")) and any(root.rglob("HDM_*.amc"))


class HDM05(ClipIndex):
    """Index of the HDM05 clips under a folder (the same interface as
    :class:`~ems.data.bandai.BandaiNamco`)."""

    source = "hdm05"
    license = LICENSE_NOTE
    min_clip_seconds = 0.4  # one jump or one arm circle lasts 0.5-1.3 s

    def __init__(self, data_dir: str | os.PathLike | None = None, cache_dir: str | os.PathLike | None = None):
        self.root = resolve_data_dir(data_dir)
        self.cache_dir = cache_dir
        files = sorted(self.root.rglob("*.amc"))
        if not files:
            raise DataNotFound(f"No .amc files under {self.root}: this is not an HDM05 folder.")
        self.clips: dict[str, HDM05Clip] = {}
        self.unknown_classes: Counter = Counter()
        self.unnamed: list[str] = []
        for f in files:
            m = _NAME.match(f.stem)
            if not m:
                self.unnamed.append(f.name)
                continue
            cls = m["cls"]
            if cls not in CLASSES:
                self.unknown_classes[cls] += 1
                continue
            asf = f.parent / f"HDM_{m['actor']}.asf"
            if not asf.is_file():
                raise DataNotFound(f"{f}: its actor's skeleton {asf.name} is not beside it; HDM05 clips are "
                                   f"read with their own actor's ASF")
            self.clips[f.stem] = HDM05Clip(f.stem, "hdm05", CLASSES[cls], "normal", f, m["actor"], cls, asf)
        if not self.clips:
            raise DataNotFound(f"No clips of the HDM05 classes ems knows ({', '.join(CLASSES)}) under {self.root}.")

    def describe(self, name: str, rng=None) -> str:
        """A description of the clip's action (a paraphrase drawn with ``rng``), as a bare verb phrase."""
        from ..text import describe

        return describe(self.clips[name].content, "normal", rng, subject="")

    # -- loading ---------------------------------------------------------------------------
    def prepare_job(self, name: str) -> dict:
        """The clip's :func:`ems.data.files.clip_motion` arguments: its AMC, its actor's ASF, on the floor."""
        c = self.clips[name]
        return {"path": str(c.path), "skeleton": str(c.skeleton), "floor": True}

    def motion(self, name: str, fps: float | None = None) -> Motion:
        """The clip on the SMPL-22 skeleton, on its floor, at 120 fps or resampled to ``fps``."""
        m = clip_motion(**self.prepare_job(self.info(name).name), name=name)
        return m if fps is None else m.resample(fps)

    def prepared(self, fps: float | None = None, workers: int | None = None, progress: bool = False):
        from .prepare import prepare

        return prepare(self, fps=fps, workers=workers, cache_dir=self.cache_dir, progress=progress)

    # -- summary ---------------------------------------------------------------------------
    def skeletons(self) -> dict[str, list[dict]]:
        """Per actor: the skeleton as :mod:`ems.data.humanoid` reads it (from the actor's first clip)."""
        from .files import read_capture
        from .humanoid import smpl_joints

        out = {}
        for actor in sorted({c.actor for c in self.clips.values()}):
            c = next(c for c in self.clips.values() if c.actor == actor)
            try:
                _, r = smpl_joints(read_capture(c.path, c.skeleton), source=str(c.path))
            except EmsError:
                continue
            out[f"HDM_{actor}.asf"] = [{"convention": r.convention, "up": r.up, "units": r.unit, "fps": r.fps,
                                        "files": sum(x.actor == actor for x in self.clips.values())}]
        return out

    def summary(self) -> dict:
        durations, unreadable = {}, []
        for name, c in self.clips.items():
            try:
                frames, frame_time = capture_length(c.path)
            except EmsError as e:
                unreadable.append(str(e))
                continue
            durations[name] = frames * frame_time
        readable = [c for n, c in self.clips.items() if n in durations]
        if not readable:
            raise DataNotFound(f"none of the {len(self.clips)} clips under {self.root} can be read: {unreadable[0]}")
        d = list(durations.values())
        by = lambda key: dict(sorted(Counter(key(c) for c in readable).items()))  # noqa: E731
        seconds = lambda key: {k: round(sum(durations[c.name] for c in readable if key(c) == k), 1)  # noqa: E731
                               for k in by(key)}
        return {
            "data_dir": str(self.root), "clips": len(readable), "skeletons": self.skeletons(),
            "hours": round(sum(d) / 3600, 3),
            "clip_seconds": {"min": round(min(d), 2), "mean": round(sum(d) / len(d), 2), "max": round(max(d), 2)},
            "datasets": by(lambda c: c.dataset), "splits": by(lambda c: c.split),
            "split_seconds": seconds(lambda c: c.split),
            "actors": by(lambda c: f"{c.actor} ({c.split})"),
            "contents": by(lambda c: c.content), "content_seconds": seconds(lambda c: c.content),
            "styles": by(lambda c: c.style), "style_seconds": seconds(lambda c: c.style),
            "skipped_classes": dict(self.unknown_classes), "unnamed_files": self.unnamed,
            "unreadable": unreadable, "license": LICENSE_NOTE,
        }
