"""A skeleton's up axis and units, found from its joints: the up axis the one the body stands along,
the unit the one that gives a human height (:func:`up_rotation`, :func:`body_up`, :func:`units`)."""
from __future__ import annotations

import numpy as np

from ..errors import EmsError
from ..skeleton import DEFAULT_SKELETON, JOINT_NAMES

#: the units a file may be in, metres per unit
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254}

def up_rotation(pelvis: np.ndarray, head: np.ndarray, first: int | None = None,
                feet: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """The axis-aligned rotation that makes the body point along +y, and the file's up axis
    (``"y"``, ``"z"``, ``"-z"``, ...).

    The up axis is the one the body (head minus ``feet``, else minus the pelvis) points along in
    most of the ``first`` frames (all when None): capture starts standing, while later frames may
    bend over or lie down for most of a clip (HDM05's lie-downs and put-downs; an average over the
    clip took a bent-over spine for the up axis in a tenth of them)."""
    base = pelvis if feet is None else feet
    d = (head - base)[: first or None]
    k = np.argmax(np.abs(d), axis=1)
    signs = np.sign(d[np.arange(len(d)), k])
    votes = np.zeros((3, 2))
    np.add.at(votes, (k, (signs > 0).astype(int)), 1)
    k, positive = np.unravel_index(int(np.argmax(votes)), votes.shape)
    sign = 1.0 if positive else -1.0
    axis = ("-" if sign < 0 else "") + "xyz"[k]
    up = np.zeros(3)
    up[k] = sign
    target = np.array([0.0, 1.0, 0.0])
    if np.allclose(up, target):
        return np.eye(3), axis
    if np.allclose(up, -target):
        return np.diag([1.0, -1.0, -1.0]), axis
    w = np.cross(up, target)  # a quarter turn about w takes up to +y
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return np.eye(3) + K + K @ K, axis


def body_up(joints: np.ndarray, fps: float) -> tuple[np.ndarray, str]:
    """:func:`up_rotation` of SMPL-22 joints (F, 22, 3) as every reader finds it: the axis the body
    (head over the ankles) stands along in most of the first second."""
    feet = 0.5 * (joints[:, JOINT_NAMES.index("left_ankle")] + joints[:, JOINT_NAMES.index("right_ankle")])
    return up_rotation(joints[:, 0], joints[:, JOINT_NAMES.index("head")], first=max(1, int(round(fps))), feet=feet)


def _height(joints: np.ndarray) -> float:
    """Standing height of the leg and spine chain (F, 22, 3): bone lengths, whatever the pose."""
    chain = [("head", "neck"), ("neck", "spine3"), ("spine3", "spine2"), ("spine2", "spine1"), ("spine1", "pelvis"),
             ("pelvis", "left_hip"), ("left_hip", "left_knee"), ("left_knee", "left_ankle")]
    idx = {n: i for i, n in enumerate(JOINT_NAMES)}
    return float(sum(np.median(np.linalg.norm(joints[:, idx[a]] - joints[:, idx[b]], axis=-1)) for a, b in chain))


REFERENCE_HEIGHT = _height(DEFAULT_SKELETON.rest_joints()[None])


def units(joints: np.ndarray, unit: str | None = None) -> tuple[float, str]:
    """(metres per file unit, its name): ``unit`` when given (one of :data:`UNITS`), else the unit
    that gives a human height, else ``"unknown"`` and the factor that gives the default body's
    height. (A guess from height: a child-sized skeleton in centimetres reads as inches.)"""
    if unit is not None:
        if unit not in UNITS:
            raise EmsError(f"unknown unit {unit!r}: choose one of {', '.join(UNITS)}")
        return UNITS[unit], unit
    h = _height(joints)
    if not h > 0:
        raise EmsError("this skeleton has no height: its joints all sit at one place")
    name, scale = min(UNITS.items(), key=lambda kv: abs(np.log(h * kv[1] / REFERENCE_HEIGHT)))
    if abs(np.log(h * scale / REFERENCE_HEIGHT)) > np.log(1.6):
        return REFERENCE_HEIGHT / h, "unknown"
    return scale, name
