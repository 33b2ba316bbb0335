"""HumanML3D and KIT-ML in the HumanML3D layout (docs/data.md): joints, captions, splits.

A dataset folder holds ``new_joints/{id}.npy`` (T, J, 3) joint positions, y up (HumanML3D: the
22 SMPL joints at 20 fps, metres; KIT-ML: 21 MMM joints at 12.5 fps), ``new_joint_vecs/{id}.npy``
(T, 263) HumanML3D features (KIT: 251), ``Mean.npy`` / ``Std.npy``, ``texts/{id}.txt`` with one
caption a line, ``caption#tokens#start#end`` (seconds; 0.0/0.0 = the whole clip), and split
files ``train.txt`` / ``val.txt`` / ``test.txt``, one id a line.

Motions come back as joints-only :class:`~ems.motion.Motion` objects on a skeleton fitted to the
clip (:func:`ems.skeleton.skeleton_from_joints`), so rotations recovered by IK reproduce the joints. KIT's MMM joints
are mapped onto SMPL-22 first (:data:`MMM_JOINTS`, :func:`mmm_to_smpl`); KIT-ML's release
stores millimetres (its viewers put the camera ~2000 units away), turned into metres here.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import DataNotFound, EmsError
from ..motion import Motion, Segment
from ..skeleton import JOINT_NAMES, skeleton_from_joints

KINDS = {"humanml3d": dict(fps=20.0, joints=22, features=263),
         "kit": dict(fps=12.5, joints=21, features=251)}
SPLITS = ("train", "val", "test")

#: KIT-ML's 21 joints in file order, as named in the MMM source files (TEMOS issue #23, MDM #96)
MMM_JOINTS = ("root", "BP", "BT", "BLN", "BUN", "LS", "LE", "LW", "RS", "RE", "RW",
              "LH", "LK", "LA", "LMrot", "LF", "RH", "RK", "RA", "RMrot", "RF")
#: SMPL joint -> the MMM joint it is taken from (TEMOS's correspondence, LMrot being the heel);
#: SMPL joints MMM lacks are interpolated in :func:`mmm_to_smpl`
MMM_FOR_SMPL = {"pelvis": "root", "left_hip": "LH", "right_hip": "RH", "spine1": "BP",
                "left_knee": "LK", "right_knee": "RK", "left_ankle": "LA", "right_ankle": "RA",
                "spine3": "BT", "left_foot": "LF", "right_foot": "RF", "neck": "BLN", "head": "BUN",
                "left_shoulder": "LS", "right_shoulder": "RS", "left_elbow": "LE",
                "right_elbow": "RE", "left_wrist": "LW", "right_wrist": "RW"}


def mmm_to_smpl(joints: np.ndarray) -> np.ndarray:
    """KIT's MMM-21 joints (T, 21, 3) -> SMPL-22 joints (T, 22, 3), same units and frame.

    Direct correspondences are :data:`MMM_FOR_SMPL`. MMM has no spine2 and no collars:
    spine2 is the midpoint of BP and BT; each collar is the centroid of BT (spine3), BLN (neck)
    and that side's shoulder (the best such weights on HumanML3D's SMPL joints: within about
    5 cm of the real collar, which also shrugs on its own). Sources disagree on which side is
    which (HumanML3D's code calls joint 11 ``r_hip``, the MMM names call it ``LH``), so the
    sides are checked on the body itself: the left is where ``up x forward`` points, with
    up = neck - root and forward = ankle -> toes.
    """
    j = np.asarray(joints, dtype=np.float64)
    if j.ndim != 3 or j.shape[1:] != (21, 3):
        raise EmsError(f"MMM joints must be (T, 21, 3), got {j.shape}")
    i = {n: k for k, n in enumerate(MMM_JOINTS)}
    up = j[:, i["BLN"]] - j[:, i["root"]]
    fwd = j[:, i["LF"]] - j[:, i["LA"]] + j[:, i["RF"]] - j[:, i["RA"]]
    across = j[:, i["LH"]] - j[:, i["RH"]] + j[:, i["LS"]] - j[:, i["RS"]]
    if (np.cross(up, fwd) * across).sum() < 0:  # the "L" joints are on the body's right
        other = {"L": "R", "R": "L"}
        i = {n: i[other[n[0]] + n[1:]] if n[0] in other else k for n, k in i.items()}
    out = np.empty((len(j), 22, 3))
    for name, mmm in MMM_FOR_SMPL.items():
        out[:, JOINT_NAMES.index(name)] = j[:, i[mmm]]
    out[:, JOINT_NAMES.index("spine2")] = (j[:, i["BP"]] + j[:, i["BT"]]) / 2
    for side, s in (("left", "LS"), ("right", "RS")):
        out[:, JOINT_NAMES.index(f"{side}_collar")] = (j[:, i["BT"]] + j[:, i["BLN"]] + j[:, i[s]]) / 3
    return out


def _load(path: Path, what: str) -> np.ndarray:
    if not path.is_file():
        raise DataNotFound(f"{what} {path} does not exist.")
    try:
        return np.load(path, allow_pickle=False)
    except (ValueError, OSError) as e:
        raise EmsError(f"{path}: cannot read this .npy file ({e}).") from None


def parse_texts(path: Path, duration: float) -> list[Segment]:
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
            caption, start, end = parts[0].strip(), float(parts[2]), float(parts[3])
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
        out.append(Segment(caption, start, end))
    if not out:
        where = f"line {bad[0]} ({bad[1]!r})" if bad else "no caption lines"
        raise EmsError(f"{path}: no caption could be read ({where}); each line should be "
                       "'caption#tokens#start#end' with start/end in seconds.")
    return out


class HumanML3D:
    """A HumanML3D-layout folder: ``HumanML3D(root)`` or ``HumanML3D(root, kind="kit")``."""

    def __init__(self, root, kind: str = "humanml3d"):
        if kind not in KINDS:
            raise EmsError(f"unknown dataset kind {kind!r}: choose one of {', '.join(KINDS)}")
        self.root, self.kind = Path(root).expanduser(), kind
        self.fps = KINDS[kind]["fps"]
        if not self.root.is_dir():
            raise DataNotFound(f"the {kind} folder {self.root} does not exist.")
        if not (self.root / "new_joints").is_dir():
            raise DataNotFound(f"{self.root} is not a HumanML3D-layout folder: it has no new_joints/ "
                               "folder (expected new_joints/{id}.npy, texts/{id}.txt, train.txt, ...).")

    def names(self, split: str | None = None) -> list[str]:
        """Clip ids, sorted; with ``split``, those listed in ``{split}.txt`` that are present."""
        have = sorted(p.stem for p in (self.root / "new_joints").glob("*.npy"))
        if split is None:
            return have
        if split not in SPLITS:
            raise EmsError(f"unknown split {split!r}: choose one of {', '.join(SPLITS)}")
        f = self.root / f"{split}.txt"
        if not f.is_file():
            raise DataNotFound(f"{self.root} has no {split}.txt, so its {split} split is unknown; "
                               "copy the split files from the dataset release, or call names() for "
                               "every clip.")
        present = set(have)
        return [i for i in dict.fromkeys(line.strip() for line in f.read_text().splitlines())
                if i and i in present]

    def joints(self, id: str) -> np.ndarray:
        """``new_joints/{id}.npy`` as stored: (T, 22 or 21, 3), float64."""
        path = self.root / "new_joints" / f"{id}.npy"
        if not path.is_file():
            raise DataNotFound(f"no clip {id!r} in {self.root} ({path} does not exist).")
        j = _load(path, "joints file").astype(np.float64)
        want = KINDS[self.kind]["joints"]
        if j.ndim != 3 or j.shape[1:] != (want, 3) or len(j) < 1:
            raise EmsError(f"{path}: expected (T, {want}, 3) joints for {self.kind}, got {j.shape}.")
        return j

    def texts(self, id: str) -> list[Segment]:
        """The clip's captions as segments (caption, start, end) in seconds."""
        path = self.root / "texts" / f"{id}.txt"
        if not path.is_file():
            raise DataNotFound(f"no captions for clip {id!r}: {path} does not exist.")
        return parse_texts(path, len(self.joints(id)) / self.fps)

    def motion(self, id: str, fps: float | None = None) -> Motion:
        """The clip as a joints-only SMPL-22 motion (metres) at the dataset rate, or resampled.

        Its one segment is the first caption over its span (none if the clip has no captions).
        KIT clips are mapped with :func:`mmm_to_smpl`; their millimetres (a pelvis-to-head
        distance above 5 units) are turned into metres.
        """
        j = self.joints(id)
        if self.kind == "kit":
            j = mmm_to_smpl(j)
            if np.median(np.linalg.norm(j[:, 15] - j[:, 0], axis=-1)) > 5:
                j = j / 1000.0
        try:
            segments = self.texts(id)[:1]
        except DataNotFound:
            segments = []
        m = Motion(joints=j, fps=self.fps, skeleton=skeleton_from_joints(j), segments=segments, name=id)
        return m if fps is None else m.resample(fps)

    def clip_features(self, id: str) -> np.ndarray:
        """``new_joint_vecs/{id}.npy``: the dataset's own (T, 263) features (KIT: 251), raw."""
        path = self.root / "new_joint_vecs" / f"{id}.npy"
        f = _load(path, "feature file")
        want = KINDS[self.kind]["features"]
        if f.ndim != 2 or f.shape[1] != want:
            raise EmsError(f"{path}: expected (T, {want}) features for {self.kind}, got {f.shape}.")
        return f

    def statistics(self) -> tuple[np.ndarray, np.ndarray]:
        """The published feature ``Mean.npy`` and ``Std.npy``."""
        want = (KINDS[self.kind]["features"],)
        out = []
        for name in ("Mean.npy", "Std.npy"):
            a = _load(self.root / name, "statistics file")
            if a.shape != want:
                raise EmsError(f"{self.root / name}: expected shape {want}, got {a.shape}.")
            out.append(a)
        return out[0], out[1]
