"""Joint-position files as a :class:`~ems.motion.Motion`: HumanML3D's and KIT-ML's ``new_joints/{id}.npy``.

A file holds (T, J, 3) joint positions, y up: HumanML3D the 22 SMPL joints at 20 fps in metres,
KIT-ML the 21 MMM joints at 12.5 fps (:data:`KINDS`). :func:`joints_motion` reads one into a
joints-only motion on a skeleton fitted to the clip (:func:`ems.skeleton.skeleton_from_joints`),
so rotations recovered by IK reproduce the joints. It is what :func:`ems.data.files.clip_motion`
calls for a ``.npy`` path (the one path from a file to a Motion); :mod:`ems.data.humanml3d`
indexes the folders.

KIT's MMM joints are mapped onto SMPL-22 first (:data:`MMM_JOINTS`, :func:`mmm_to_smpl`);
KIT-ML's release stores millimetres (its viewers put the camera ~2000 units away), turned into
metres here. Files are read with ``allow_pickle=False``, always.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataNotFound, EmsError
from ..motion import Motion
from ..skeleton import JOINT_NAMES, skeleton_from_joints

KINDS = {"humanml3d": dict(fps=20.0, joints=22, features=263),
         "kit": dict(fps=12.5, joints=21, features=251)}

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


def check_kind(kind: str) -> str:
    if kind not in KINDS:
        raise EmsError(f"unknown dataset kind {kind!r}: choose one of {', '.join(KINDS)}")
    return kind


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


def load_npy(path: Path, what: str, mmap: bool = False) -> np.ndarray:
    """An ``.npy`` file (never unpickled; ``mmap``: only its header is read until the data is used)."""
    path = Path(path)
    if not path.is_file():
        raise DataNotFound(f"{what} {path} does not exist.")
    try:
        return np.load(path, allow_pickle=False, mmap_mode="r" if mmap else None)
    except (ValueError, OSError, EOFError) as e:
        raise EmsError(f"{path}: cannot read this .npy file ({e}).") from None


def _check_shape(path: Path, shape: tuple, kind: str) -> None:
    want = KINDS[check_kind(kind)]["joints"]
    if len(shape) != 3 or shape[1:] != (want, 3) or shape[0] < 1:
        raise EmsError(f"{path}: expected (T, {want}, 3) joints for {kind}, got {shape}.")


def joints_frames(path, kind: str = "humanml3d") -> int:
    """The number of frames of a joints file, from its header alone (its shape checked)."""
    a = load_npy(Path(path), "joints file", mmap=True)
    _check_shape(Path(path), a.shape, kind)
    return int(a.shape[0])


def read_joints(path, kind: str = "humanml3d") -> np.ndarray:
    """A joints file as stored: (T, 22 or 21, 3), float64."""
    path = Path(path)
    j = load_npy(path, "joints file").astype(np.float64)
    _check_shape(path, j.shape, kind)
    return j


def in_millimetres(smpl_joints: np.ndarray) -> bool:
    """Whether SMPL-22 joints are in millimetres (a median pelvis-to-head distance above 5 units)."""
    return bool(np.median(np.linalg.norm(smpl_joints[:, 15] - smpl_joints[:, 0], axis=-1)) > 5)


def smpl_joints_of(joints: np.ndarray, kind: str) -> np.ndarray:
    """A file's joints (:func:`read_joints`) as SMPL-22 joints in metres."""
    if check_kind(kind) == "kit":
        joints = mmm_to_smpl(joints)
        if in_millimetres(joints):
            joints = joints / 1000.0
    return joints


def joints_motion(path, kind: str = "humanml3d", name: str = "") -> Motion:
    """A joints file as a joints-only SMPL-22 motion (metres) at its dataset's rate, on a skeleton
    fitted to the clip; no segments (the data source adds its texts)."""
    j = smpl_joints_of(read_joints(path, kind), kind)
    return Motion(joints=j, fps=KINDS[kind]["fps"], skeleton=skeleton_from_joints(j), name=name or Path(path).stem)
