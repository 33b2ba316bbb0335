"""The bodies an animated GLB can wear (:mod:`ems.views.glb`), each skinned to SMPL's 22 joints.

* :func:`mannequin`: built here from capsules, one per bone of the motion's own skeleton, each
  rigidly skinned to the joint it hangs from (ball-jointed like a wooden artist's mannequin).
  License-free: nothing is shipped, it is made from the bone lengths.
* :func:`smpl_body`: the SMPL / SMPL-H / SMPL-X mesh, when the user has a model file (licensed
  by the Max Planck Institute, not shipped), through ``smplx`` (:mod:`ems.views.smpl`). Read from
  ``.npz`` with ``allow_pickle=False``: the official ``.pkl`` files are pickles and are never
  loaded; convert them once (docs/demo.md, "SMPL bodies", says how). Its hand, jaw and eye joints
  hand their skin to the wrist or the head.

A body's rest pose is the T-pose with world-aligned joint frames (SMPL's convention, and the
one of :mod:`ems.skeleton`), so a motion's local rotations drive either body as they are.
"""
from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import EmsError
from ..skeleton import JOINT_NAMES, LEFT, RIGHT, joint

#: capsule radius (m) of the bone ending at each joint (the bone hangs from that joint's parent)
BONE_RADIUS = {"left_hip": 0.085, "right_hip": 0.085, "spine1": 0.11, "spine2": 0.115, "spine3": 0.125,
               "left_knee": 0.068, "right_knee": 0.068, "left_ankle": 0.052, "right_ankle": 0.052,
               "left_foot": 0.042, "right_foot": 0.042, "neck": 0.055, "left_collar": 0.06,
               "right_collar": 0.06, "head": 0.05, "left_shoulder": 0.055, "right_shoulder": 0.055,
               "left_elbow": 0.048, "right_elbow": 0.048, "left_wrist": 0.04, "right_wrist": 0.04}
WOOD, LEFT_BLUE, RIGHT_ORANGE = (0.55, 0.36, 0.2), (0.06, 0.18, 0.65), (0.8, 0.26, 0.04)  # linear RGB


def capsule(a: np.ndarray, b: np.ndarray, r: float, n: int = 10) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices, normals and triangles of a capsule of radius ``r`` from point a to point b."""
    lat = np.linspace(-np.pi / 2, np.pi / 2, n // 2 * 2 + 1)
    lon = np.linspace(0, 2 * np.pi, n, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    nrm = np.stack([np.cos(la) * np.cos(lo), np.sin(la), np.cos(la) * np.sin(lo)], -1).reshape(-1, 3)
    axis = b - a
    length = float(np.linalg.norm(axis))
    y = axis / length if length > 1e-9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(y, [0.0, 0.0, 1.0] if abs(y[2]) < 0.9 else [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    frame = np.stack([x, y, np.cross(x, y)], 1)  # columns: the capsule's x, y (the bone), z
    nrm = nrm @ frame.T
    upper = (la.reshape(-1) > 0)[:, None]  # the upper hemisphere sits at b, the lower at a
    pos = np.where(upper, b, a) + r * nrm
    rows, cols = len(lat), len(lon)
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(cols), indexing="ij")
    v0, v1 = i * cols + j, i * cols + (j + 1) % cols
    v2, v3 = v0 + cols, v1 + cols
    tri = np.concatenate([np.stack([v0, v2, v1], -1).reshape(-1, 3), np.stack([v1, v2, v3], -1).reshape(-1, 3)])
    return pos, nrm, tri


def _capsule_parts(rest: np.ndarray, parents: np.ndarray, names=JOINT_NAMES):
    """The capsules in the rest pose: positions, normals, colours, joint of each vertex, triangles."""
    parts = []
    for j in range(1, len(names)):
        p = parents[j]
        parts.append((rest[p], rest[j], BONE_RADIUS.get(names[j], 0.05), p, names[j]))
    head = joint("head")
    parts.append((rest[head] + [0, 0.02, 0.01], rest[head] + [0, 0.12, 0.02], 0.1, head, "head"))
    for side in ("left", "right"):  # hands continue the forearm
        w, e = joint(f"{side}_wrist"), joint(f"{side}_elbow")
        d = rest[w] - rest[e]
        parts.append((rest[w], rest[w] + 0.09 * d / np.linalg.norm(d), 0.045, w, f"{side}_hand"))
    pos, nrm, col, jnt, tri, base = [], [], [], [], [], 0
    for a, b, r, attached, name in parts:
        v, n, t = capsule(np.asarray(a, float), np.asarray(b, float), r)
        colour = LEFT_BLUE if name.startswith("left_") else RIGHT_ORANGE if name.startswith("right_") else WOOD
        if name.endswith(("_hip", "_collar")):
            colour = WOOD  # the pelvis and the shoulder girdle stay wooden
        pos.append(v), nrm.append(n), tri.append(t + base)
        col.append(np.tile(colour, (len(v), 1))), jnt.append(np.full(len(v), attached))
        base += len(v)
    return (np.concatenate(pos), np.concatenate(nrm), np.concatenate(col), np.concatenate(jnt),
            np.concatenate(tri))


@dataclass(frozen=True, eq=False)
class Body:
    """A mesh in its rest pose, skinned to the 22 joints (at most 4 joints per vertex)."""

    positions: np.ndarray  # (V, 3) float32, metres, y up, facing +z
    normals: np.ndarray    # (V, 3) float32
    colours: np.ndarray    # (V, 3) float32, linear RGB
    joints: np.ndarray     # (V, 4) uint16
    weights: np.ndarray    # (V, 4) float32, rows sum to 1
    faces: np.ndarray      # (F, 3) uint32
    rest: np.ndarray       # (22, 3) joint positions of the rest pose, pelvis at the origin
    name: str = "body"
    smpl: object = None    # the ems.views.smpl.SmplModel that poses an SMPL-family body, else None

    @property
    def pelvis_height(self) -> float:
        return pelvis_height(self.rest)


def pelvis_height(rest: np.ndarray) -> float:
    """How far the pelvis is above the toes in the rest pose."""
    return float(rest[0, 1] - rest[[joint("left_foot"), joint("right_foot")], 1].min())


@functools.lru_cache(maxsize=8)
def mannequin(skeleton) -> Body:
    """The capsule mannequin on ``skeleton``'s bones (built once per skeleton)."""
    rest = skeleton.rest_joints()
    pos, nrm, col, jnt, tri = _capsule_parts(rest, skeleton.parents, skeleton.names)
    joints4 = np.zeros((len(pos), 4), np.uint16)
    joints4[:, 0] = jnt
    weights = np.zeros((len(pos), 4), np.float32)
    weights[:, 0] = 1
    return Body(pos.astype(np.float32), nrm.astype(np.float32), col.astype(np.float32), joints4, weights,
                tri.astype(np.uint32), rest, "mannequin")


def _to_22(n: int) -> np.ndarray:
    """Which of the 22 body joints takes over each joint of an SMPL-family model."""
    head, lw, rw = joint("head"), joint("left_wrist"), joint("right_wrist")
    extra = {24: [lw, rw],                                     # SMPL: the two hand joints
             52: [lw] * 15 + [rw] * 15,                        # SMPL-H: 15 finger joints a hand
             55: [head] * 3 + [lw] * 15 + [rw] * 15}           # SMPL-X: jaw, eyes, fingers
    if n not in extra:
        raise EmsError(f"an SMPL-family model has 24 (SMPL), 52 (SMPL-H) or 55 (SMPL-X) joints, not {n}")
    return np.r_[np.arange(22), extra[n]]


def vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Unit vertex normals (V, 3) of a triangle mesh: the area-weighted sum of its faces' normals."""
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def smpl_body(path) -> Body:
    """An SMPL / SMPL-H / SMPL-X model file (``.npz``; :func:`ems.views.smpl.load_smpl` reads it
    through ``smplx`` without unpickling), at rest and skinned to the 22 joints.

    The posing itself is ``smplx``'s (:func:`ems.views.smpl.posed_vertices`, kept as ``.smpl``);
    what stays here is what ``smplx`` does not do: the skin handed to the 22 animated joints,
    4 per vertex at most (glTF's limit, for the GLB, whose viewer does the skinning), with the
    hand, jaw and eye joints' weights given to the wrist or the head."""
    from .smpl import load_smpl

    model = load_smpl(path)
    v, f, w = model.rest_vertices, model.faces, model.weights
    take = _to_22(w.shape[1])
    w22 = np.zeros((len(v), 22))
    np.add.at(w22.T, take, w.T)
    top = np.argsort(-w22, axis=1)[:, :4]
    tw = np.take_along_axis(w22, top, 1)
    tw /= np.maximum(tw.sum(1, keepdims=True), 1e-12)
    rest = model.rest_joints[:22]
    v, rest = v - rest[0], rest - rest[0]
    main = top[:, 0]
    colour = np.tile(np.float32(WOOD), (len(v), 1))
    colour[np.isin(main, LEFT_LIMBS)] = LEFT_BLUE
    colour[np.isin(main, RIGHT_LIMBS)] = RIGHT_ORANGE
    return Body(v.astype(np.float32), vertex_normals(v, f).astype(np.float32), colour, top.astype(np.uint16),
                tw.astype(np.float32), f.astype(np.uint32), rest, f"{model.family} ({Path(path).stem})", model)


#: the joints whose skin is coloured as a left / right limb (SMPL's hip joint moves the thigh)
LEFT_LIMBS = [j for j in LEFT if not JOINT_NAMES[j].endswith("_collar")]
RIGHT_LIMBS = [j for j in RIGHT if not JOINT_NAMES[j].endswith("_collar")]


@functools.lru_cache(maxsize=4)
def _cached_smpl(path: str, mtime: float) -> Body:
    return smpl_body(path)


def default_body(skeleton, smpl=None) -> Body:
    """The SMPL body of the model file ``smpl`` if given, else of ``$EMS_SMPL_MODEL`` if set (each
    file read once), else the mannequin."""
    path = str(smpl) if smpl else os.environ.get("EMS_SMPL_MODEL")
    if not path:
        return mannequin(skeleton)
    try:
        mtime = os.path.getmtime(path)
    except OSError:
        where = path if smpl else f"EMS_SMPL_MODEL={path}"
        raise EmsError(f"{where}: no such file; name an SMPL model .npz you have, or none for the mannequin") from None
    return _cached_smpl(path, mtime)
