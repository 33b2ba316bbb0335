"""Any humanoid BVH onto the model's SMPL-22 skeleton, by what each joint is.

The joints are matched by :mod:`ems.data.joint_matching` (by their names' words and their place in
the chain from the root; joints the model needs and the skeleton lacks placed on the bones around
them) and the up axis and units found by :mod:`ems.data.body_frame`; this module reads a file's
motion through them (:func:`smpl_joints`, :func:`bvh_to_motion`).

The retargeting reads joint *positions* (forward kinematics of the file), so no rest pose is
assumed (T-pose, A-pose or any other), nor any Euler order; the rotations of the result come
from inverse kinematics on the SMPL skeleton (:class:`ems.motion.Motion` built from joints), which
cannot see twist about a bone. The up axis is the one the spine points along; the units are the
one of metres, centimetres, millimetres or inches that gives a human height, else the skeleton
is scaled to the default body's height.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import EmsError
from ..motion import Motion
from ..skeleton import JOINT_NAMES, PARENTS, Skeleton
from .body_frame import body_up, units
from .bvh import Bvh
from .joint_matching import map_skeleton


@dataclass(frozen=True)
class Reading:
    """What :func:`smpl_joints` found in a file."""

    convention: str
    up: str
    unit: str
    fps: float


def smpl_joints(bvh: Bvh, user_map: dict | None = None, source: str = "this BVH") -> tuple[np.ndarray, Reading]:
    """SMPL-22 joint positions (F, 22, 3) in metres, y up, of any humanoid BVH, and what was found."""
    mapping = map_skeleton(bvh, user_map, source)
    rot, pos = bvh.global_transforms()
    joints = mapping.positions(pos, rot)
    R, up = body_up(joints, bvh.fps)
    scale, unit = units(joints)
    return (joints @ R.T) * scale, Reading(mapping.convention, up, unit, bvh.fps)


def bvh_to_motion(bvh: Bvh, name: str = "", joint_map: dict | None = None) -> Motion:
    """A BVH to a Motion: SMPL-named (as :func:`save_bvh` writes) and Bandai-Namco skeletons
    exactly, with their rotations; any other humanoid skeleton by its joint positions
    (:mod:`ems.data.humanoid`; ``joint_map``: SMPL joint -> file joint, for what it cannot tell)."""
    if joint_map is not None:
        return _humanoid_motion(bvh, name, joint_map)
    if set(JOINT_NAMES) <= set(bvh.names):
        order = [bvh.names.index(n) for n in JOINT_NAMES]
        parents = [bvh.names[p] if p >= 0 else None for p in bvh.parents[order]]
        if parents != [JOINT_NAMES[p] if p >= 0 else None for p in PARENTS]:
            raise EmsError(f"{name or 'this BVH'}: has SMPL joint names but not SMPL's hierarchy")
        return Motion(bvh.rotations[:, order], bvh.positions[:, order[0]] / 100.0, fps=bvh.fps,
                      skeleton=Skeleton(bvh.offsets[order] / 100.0), name=name)
    from .retarget import JOINT_MAP, retarget

    if not all(j in bvh.names for j in JOINT_MAP.values() if j):
        return _humanoid_motion(bvh, name, None)
    rotations, root, skeleton = retarget(bvh)
    return Motion(rotations, root, fps=bvh.fps, skeleton=skeleton, name=name)


def _humanoid_motion(bvh: Bvh, name: str, joint_map: dict | None) -> Motion:
    joints, _ = smpl_joints(bvh, joint_map, source=name or "this BVH")
    return Motion(joints=joints, fps=bvh.fps, name=name)
