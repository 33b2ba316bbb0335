"""A motion written onto a user's own rig: their hierarchy, joint names, rest offsets and channels.

    save_bvh("walk.bvh", motion, rig="my_character.bvh")       # ems.export
    ems generate --action "walks forward:3" --rig my_character.bvh --out walk.bvh

The rig's joints are matched to SMPL's 22 as any humanoid BVH's are (:mod:`ems.data.joint_matching`).
Each matched joint is turned so that its bones point where the motion's do (body-relative
directions: the rig keeps its own proportions), by the rotation that best aligns its rest bones
to the motion's (Kabsch over its matched children; the shortest arc from its parent's turn for a
single child, so no twist is invented). Joints the model does not drive (fingers, twist bones,
props, a dummy root) keep their rest pose relative to their parent. The root moves as the
motion's pelvis, scaled by the ratio of the rig's leg length to the motion's, in the rig's units
and up axis (the ones reading the rig's own frames finds: its rest may lie down or face any
way); frames are the motion's (resample first for another rate).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .data.bvh import Bvh, read_bvh
from .data.body_frame import body_up, units
from .data.joint_matching import map_skeleton
from .errors import EmsError
from .motion import Motion
from .skeleton import JOINT_NAMES

_POSITION = ("Xposition", "Yposition", "Zposition")


def rest_positions(rig: Bvh) -> np.ndarray:
    """World positions (J, 3) of a rig's joints at rest (every channel 0, the offsets alone)."""
    pos = np.zeros((len(rig.names), 3))
    for j, p in enumerate(rig.parents):
        pos[j] = rig.offsets[j] + (pos[p] if p >= 0 else 0.0)
    return pos


def _leg(points, idx) -> float:
    a, b, c = (points[..., idx[n], :] for n in ("left_hip", "left_knee", "left_ankle"))
    return float(np.median(np.linalg.norm(a - b, axis=-1) + np.linalg.norm(b - c, axis=-1)))


def _kabsch(rest: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rotations (F, 3, 3) that best turn rest vectors (K, 3) onto target vectors (F, K, 3)."""
    H = np.einsum("ka,fkb->fab", rest, target)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(np.swapaxes(Vt, -1, -2) @ np.swapaxes(U, -1, -2)))
    D = np.zeros_like(H)
    D[:, 0, 0] = D[:, 1, 1] = 1.0
    D[:, 2, 2] = d
    return np.swapaxes(Vt, -1, -2) @ D @ np.swapaxes(U, -1, -2)


def _frame(across: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Orthonormal frames (..., 3, 3), columns: the across axis, up made perpendicular to it, their cross."""
    x = across / np.linalg.norm(across, axis=-1, keepdims=True).clip(1e-12)
    y = up - np.sum(up * x, axis=-1, keepdims=True) * x
    y = y / np.linalg.norm(y, axis=-1, keepdims=True).clip(1e-12)
    return np.stack([x, y, np.cross(x, y)], -1)


def _branch(kids: list, rest_vecs: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """World rotations (F, 3, 3) of a joint with several children (the pelvis: hips and spine; the
    chest: collars and neck): the left-right line between its sided children and the direction
    of the others match the motion's exactly, whatever the rig's own shape there (its hips may sit
    lower, its collars wider); without a left-right pair (or with both sides at one place), the best
    rotation of all the children's vectors (Kabsch)."""
    sides = [next((k for k, (_, n) in enumerate(kids) if n.startswith(s)), None) for s in ("left_", "right_")]
    others = [k for k, (_, n) in enumerate(kids) if not n.startswith(("left_", "right_"))]
    if None in sides or not others:
        return _kabsch(rest_vecs, goal)
    left, right = sides
    if np.linalg.norm(rest_vecs[left] - rest_vecs[right]) < 0.05 * np.linalg.norm(rest_vecs, axis=-1).max():
        return _kabsch(rest_vecs, goal)  # both sides start at one place (CMU's collars): no left-right line
    rest_frame = _frame(rest_vecs[left] - rest_vecs[right], rest_vecs[others].mean(0))
    goal_frame = _frame(goal[:, left] - goal[:, right], goal[:, others].mean(1))
    return goal_frame @ rest_frame.T


def _arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shortest-arc rotations (F, 3, 3) turning directions a (F, 3) onto b (F, 3)."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True).clip(1e-12)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True).clip(1e-12)
    v, c = np.cross(a, b), np.einsum("fa,fa->f", a, b)
    K = np.zeros((len(a), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K = K - np.swapaxes(K, -1, -2)
    out = np.eye(3) + K + K @ K / (1 + c).clip(1e-9)[:, None, None]
    opposite = c < -1 + 1e-9  # half a turn: about any axis perpendicular to a
    if opposite.any():
        axis = np.cross(a[opposite], np.eye(3)[np.argmin(np.abs(a[opposite]), axis=-1)])
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        out[opposite] = 2 * np.einsum("fa,fb->fab", axis, axis) - np.eye(3)
    return out


def rig_frame(rig: Bvh, mapping, unit: str | None = None) -> tuple[np.ndarray, float]:
    """(R, metres per unit): R turns the rig's axes to y up (as reading the rig's own frames finds
    its up axis: its rest may lie down), the unit ``unit`` or as :func:`ems.data.body_frame.units`
    reads it from the rig's height."""
    rot, pos = rig.global_transforms()
    animated = mapping.positions(pos, rot)
    R, _ = body_up(animated, rig.fps)
    return R, units(animated, unit)[0]


def motion_on_rig(motion: Motion, rig: Bvh, joint_map: dict | None = None, source: str = "the rig") -> Bvh:
    """``motion`` as an animation of ``rig`` (a :class:`ems.data.bvh.Bvh`, e.g. the rig's BVH)."""
    mapping = map_skeleton(rig, joint_map, source)
    key = {int(v): n for n, v in mapping.joints.items() if isinstance(v, (int, np.integer))}
    rest = rest_positions(rig)
    R, scale_to_m = rig_frame(rig, mapping)
    idx = {n: k for k, n in enumerate(JOINT_NAMES)}
    # the motion in the rig's frame and units, scaled to the rig's legs
    target = (motion.joints / scale_to_m) @ R  # R maps rig -> y-up, so R^T (row vectors: @ R) maps back
    rest_m = mapping.positions(rest[None])[0]
    legs = _leg(rest_m[None], idx) / _leg(target, idx)
    F, J = motion.num_frames, len(rig.names)

    def key_parent(j):
        p = int(rig.parents[j])
        while p >= 0 and p not in key:
            p = int(rig.parents[p])
        return p

    # each key joint's children on the SMPL skeleton: (rest vector in the rig, the SMPL joint it points to)
    key_children = {k: [(rest[c] - rest[k], key[c]) for c in key if key_parent(c) == k] for k in key}
    for n, v in mapping.joints.items():  # a toe that is the ankle's End Site
        if not isinstance(v, (int, np.integer)) and v[0] == "end" and v[1] in key:
            key_children[v[1]].append((np.asarray(v[2], float), n))
    glob = np.empty((F, J, 3, 3))
    for j in range(J):  # parents before children
        p = int(rig.parents[j])
        parent = glob[:, p] if p >= 0 else np.broadcast_to(np.eye(3), (F, 3, 3))
        kids = key_children.get(j, [])
        if j not in key or not kids:
            glob[:, j] = parent  # at rest relative to its parent
            continue
        rest_vecs = np.stack([vec for vec, _ in kids])
        goal = np.stack([target[:, idx[n]] - target[:, idx[key[j]]] for _, n in kids], 1)
        if len(kids) == 1:
            glob[:, j] = _arc(np.einsum("fab,b->fa", parent, rest_vecs[0]), goal[:, 0]) @ parent
        else:
            glob[:, j] = _branch(kids, rest_vecs, goal)
    local = np.empty_like(glob)
    for j in range(J):
        p = int(rig.parents[j])
        local[:, j] = glob[:, j] if p < 0 else np.swapaxes(glob[:, p], -1, -2) @ glob[:, j]
    positions = np.broadcast_to(rig.offsets, (F, J, 3)).copy()
    root = int(np.flatnonzero(rig.parents < 0)[0])
    pelvis = mapping.joints["pelvis"]
    pelvis_at = target[:, 0] * legs  # where the (scaled) motion's pelvis is, in the rig's frame
    channels = list(rig.channels)
    if pelvis != root and any(c in _POSITION for c in channels[pelvis]):
        # a dummy root (Unreal's root, Bandai's joint_Root) follows the pelvis along the floor at its
        # rest height; the pelvis's own position channels put it exactly where the motion's is
        up = R.T @ np.array([0.0, 1.0, 0.0])  # the rig's up axis in its own frame
        positions[:, root] = pelvis_at - np.outer(pelvis_at @ up, up) + (rig.offsets[root] @ up) * up
        chain = [pelvis]
        while int(rig.parents[chain[-1]]) != root:
            chain.append(int(rig.parents[chain[-1]]))
        where, turn = positions[:, root], glob[:, root]
        for j in reversed(chain[1:]):  # the joints between the root and the pelvis, at their rest
            where = where + np.einsum("fab,b->fa", turn, rig.offsets[j])
            turn = glob[:, j]
        positions[:, pelvis] = np.einsum("fba,fb->fa", turn, pelvis_at - where)
    else:  # the root moves so that the pelvis lands where the motion's is
        below = rest[pelvis] - rest[root]
        positions[:, root] = pelvis_at - np.einsum("fab,b->fa", glob[:, root], below)
    if not any(c in _POSITION for c in channels[root]):
        channels[root] = _POSITION + tuple(channels[root])
    return dataclasses.replace(rig, channels=channels, frame_time=1.0 / motion.fps, rotations=local,
                               positions=positions)


def read_rig(rig) -> tuple[Bvh, str]:
    """A rig given as a :class:`Bvh`, a path or BVH bytes (the demo's upload); (rig, its name)."""
    if isinstance(rig, Bvh):
        return rig, "the rig"
    if isinstance(rig, (bytes, bytearray)):
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "rig.bvh"
            path.write_bytes(bytes(rig))
            try:
                return read_bvh(path), "the uploaded rig"
            except EmsError as e:  # name the upload, not the temporary file
                raise EmsError(str(e).replace(str(path), "the uploaded rig")) from None
    path = Path(rig)
    if not path.is_file():
        raise EmsError(f"{path}: no such rig file; give the BVH of your character (its hierarchy and rest pose)")
    return read_bvh(path), str(path)
