"""Retarget the Bandai-Namco BVH skeleton onto the SMPL-22 layout of :mod:`ems.skeleton`.

Joint map (Bandai -> SMPL)::

    Hips -> pelvis           Spine -> spine1         Chest -> spine2      (virtual) -> spine3
    Neck -> neck             Head -> head
    UpperLeg_L/R -> left/right_hip   LowerLeg -> knee   Foot -> ankle   Toes -> foot
    Shoulder_L/R -> left/right_collar   UpperArm -> shoulder   LowerArm -> elbow   Hand -> wrist

What is approximated: Bandai has no third spine joint. ``spine3`` is placed rigidly on the
Chest bone, halfway from Chest to Neck (its local rotation is the identity), and the neck and
collars hang from it. ``joint_Root`` (a static dummy) is dropped; the pelvis takes the Hips
position channels (docs/data.md). Everything else is exact: every retargeted joint position
equals the Bandai one (tested), bone lengths are the Bandai ones, centimetres become metres.

How: each Bandai joint frame ``G_bandai`` is re-expressed against a T-pose rest,
``G_smpl = G_bandai @ Q^T``, where ``Q`` is that joint's frame when the Bandai body stands in
the SMPL T-pose (legs down, spine up, arms out along +-x, feet forward, facing +z). Bandai
bones point along their local x (right-side bones along -x); ``Q`` is given below as the world
directions of the local x and y axes in that T-pose. The rest offsets become ``Q_parent @
offset``, so forward kinematics of the new rotations reproduces the Bandai joints exactly.
"""
from __future__ import annotations

import numpy as np

from ..skeleton import JOINT_NAMES, PARENTS, Skeleton
from .bvh import Bvh

CM = 0.01
SPINE3_FRACTION = 0.5  # spine3 sits this far along the Chest -> Neck bone

#: SMPL joint -> Bandai joint (spine3 has none: it is virtual)
JOINT_MAP = {
    "pelvis": "Hips", "left_hip": "UpperLeg_L", "right_hip": "UpperLeg_R", "spine1": "Spine",
    "left_knee": "LowerLeg_L", "right_knee": "LowerLeg_R", "spine2": "Chest",
    "left_ankle": "Foot_L", "right_ankle": "Foot_R", "spine3": None, "left_foot": "Toes_L",
    "right_foot": "Toes_R", "neck": "Neck", "left_collar": "Shoulder_L",
    "right_collar": "Shoulder_R", "head": "Head", "left_shoulder": "UpperArm_L",
    "right_shoulder": "UpperArm_R", "left_elbow": "LowerArm_L", "right_elbow": "LowerArm_R",
    "left_wrist": "Hand_L", "right_wrist": "Hand_R",
}

_X, _Y, _Z = np.eye(3)
#: Bandai joint -> (world direction of its local x, of its local y) in the T-pose
_TPOSE_AXES = {
    "Hips": (_Y, -_X),
    **{n: (_Y, _Z) for n in ("Spine", "Chest", "Neck", "Head")},
    **{n: (-_Y, _X) for n in ("UpperLeg_L", "LowerLeg_L")},
    **{n: (_Y, _X) for n in ("UpperLeg_R", "LowerLeg_R")},
    **{n: (_Z, _X) for n in ("Foot_L", "Toes_L")},
    **{n: (-_Z, _X) for n in ("Foot_R", "Toes_R")},
    **{n: (_X, _Y) for n in ("Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L")},
    **{n: (_X, -_Y) for n in ("Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R")},
}


def _tpose_frame(name: str) -> np.ndarray:
    x, y = _TPOSE_AXES[name]
    return np.stack([x, y, np.cross(x, y)], axis=1)


def _bandai_index(bvh: Bvh) -> dict[str, int]:
    missing = [n for n in JOINT_MAP.values() if n and n not in bvh.names]
    if missing:
        from ..errors import EmsError

        raise EmsError(f"this BVH lacks the Bandai-Namco joints {missing}; the retargeting in "
                       "ems.data.retarget only knows the Bandai-Namco skeleton.")
    return {n: bvh.names.index(n) for n in bvh.names}


def smpl_skeleton(bvh: Bvh) -> Skeleton:
    """The SMPL-22 rest skeleton (metres, T-pose) with the bone lengths of a Bandai BVH."""
    idx = _bandai_index(bvh)
    offsets = np.zeros((len(JOINT_NAMES), 3))
    chest_q = _tpose_frame("Chest")
    neck_off = bvh.offsets[idx["Neck"]]
    for j, name in enumerate(JOINT_NAMES):
        src = JOINT_MAP[name]
        if name == "pelvis":
            continue
        if name == "spine3":
            offsets[j] = chest_q @ (SPINE3_FRACTION * neck_off)
            continue
        parent = bvh.names[bvh.parents[idx[src]]]
        off = bvh.offsets[idx[src]]
        if parent == "Chest":  # neck and collars hang from the virtual spine3
            off = off - SPINE3_FRACTION * neck_off
        offsets[j] = _tpose_frame(parent) @ off
    return Skeleton(offsets * CM)


def retarget(bvh: Bvh) -> tuple[np.ndarray, np.ndarray, Skeleton]:
    """Bandai BVH -> (local rotations (F, 22, 3, 3), root positions (F, 3) in metres, skeleton)."""
    idx = _bandai_index(bvh)
    glob, pos = bvh.global_transforms()
    F = bvh.num_frames
    smpl_glob = np.empty((F, len(JOINT_NAMES), 3, 3))
    for j, name in enumerate(JOINT_NAMES):
        src = JOINT_MAP[name] or "Chest"  # spine3 turns with the chest
        smpl_glob[:, j] = glob[:, idx[src]] @ _tpose_frame(src).T
    local = np.empty_like(smpl_glob)
    local[:, 0] = smpl_glob[:, 0]
    local[:, 1:] = np.swapaxes(smpl_glob[:, PARENTS[1:]], -1, -2) @ smpl_glob[:, 1:]
    return local, pos[:, idx["Hips"]] * CM, smpl_skeleton(bvh)


def bandai_joints(bvh: Bvh) -> np.ndarray:
    """The Bandai joint positions (F, 22, 3) in metres, in SMPL order (spine3 interpolated)."""
    idx = _bandai_index(bvh)
    _, pos = bvh.global_transforms()
    out = []
    for name in JOINT_NAMES:
        if JOINT_MAP[name] is None:
            out.append((1 - SPINE3_FRACTION) * pos[:, idx["Chest"]] + SPINE3_FRACTION * pos[:, idx["Neck"]])
        else:
            out.append(pos[:, idx[JOINT_MAP[name]]])
    return np.stack(out, 1) * CM
