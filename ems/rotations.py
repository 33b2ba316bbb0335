"""Rotation helpers: quaternions, the 6D representation (Zhou et al., ref. [50]), heading, slerp.

Conventions: rotation matrices act on column vectors; quaternions are ``(w, x, y, z)``;
y is up, and a positive heading (yaw) turns counter-clockwise seen from above (a person facing
+z who turns left ends up facing +x). Functions take numpy arrays with any leading batch
shape; the 6D functions also accept torch tensors (the model decodes 6D in torch).
"""
from __future__ import annotations

import numpy as np


def matrix_to_6d(m):
    """First two columns of a rotation matrix, flattened: (..., 3, 3) -> (..., 6) (Zhou et al.)."""
    return m[..., :, :2].swapaxes(-1, -2).reshape(*m.shape[:-2], 6) if isinstance(m, np.ndarray) \
        else m[..., :, :2].transpose(-1, -2).reshape(*m.shape[:-2], 6)


def sixd_to_matrix(d6):
    """Gram-Schmidt of the two 3-vectors in (..., 6) to a rotation matrix (..., 3, 3)."""
    if isinstance(d6, np.ndarray):
        a1, a2 = d6[..., :3], d6[..., 3:]
        b1 = a1 / np.maximum(np.linalg.norm(a1, axis=-1, keepdims=True), 1e-12)
        a2 = a2 - (b1 * a2).sum(-1, keepdims=True) * b1
        b2 = a2 / np.maximum(np.linalg.norm(a2, axis=-1, keepdims=True), 1e-12)
        return np.stack([b1, b2, np.cross(b1, b2)], axis=-1)
    import torch

    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = torch.nn.functional.normalize(a1, dim=-1)
    b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    return torch.stack([b1, b2, torch.linalg.cross(b1, b2, dim=-1)], dim=-1)


def rot_y(angle) -> np.ndarray:
    """Rotation about +y (heading) by ``angle`` radians: (...,) -> (..., 3, 3)."""
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    z, o = np.zeros_like(angle), np.ones_like(angle)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def heading_of(rot: np.ndarray) -> np.ndarray:
    """Heading angle (radians) of rotations (..., 3, 3): where they send +z (forward), in the
    ground plane. Forward is estimated twice, from the rotated +z and from the rotated +x (left)
    turned a quarter right, and the two are summed: each weighs by how horizontal it is, so the
    heading stays defined when the body pitches or rolls by 90 degrees (lying, crawling)."""
    fwd_x = rot[..., 0, 2] - rot[..., 2, 0]
    fwd_z = rot[..., 2, 2] + rot[..., 0, 0]
    return np.arctan2(fwd_x, fwd_z)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Rotation matrices to unit quaternions (w >= 0), numerically stable (Shepperd's method)."""
    from scipy.spatial.transform import Rotation

    shape = m.shape[:-2]
    xyzw = Rotation.from_matrix(m.reshape(-1, 3, 3)).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    return q.reshape(*shape, 4)


def continuous_quats(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip signs along ``axis`` (time) so consecutive quaternions lie in the same hemisphere."""
    q = np.moveaxis(q.copy(), axis, 0)
    dots = (q[1:] * q[:-1]).sum(-1)
    flips = np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)
    q[1:] *= flips[..., None]
    return np.moveaxis(q, 0, axis)


def slerp(q0: np.ndarray, q1: np.ndarray, t) -> np.ndarray:
    """Spherical linear interpolation between unit quaternions, elementwise; ``t`` broadcasts."""
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = (q0 * q1).sum(-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot).clip(max=1.0)
    theta = np.arccos(dot)
    sin = np.sin(theta)
    small = sin < 1e-6
    w0 = np.where(small, 1 - t, np.sin((1 - t) * theta) / np.where(small, 1, sin))
    w1 = np.where(small, t, np.sin(t * theta) / np.where(small, 1, sin))
    out = w0 * q0 + w1 * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def resample_times(num_frames: int, src_fps: float, dst_fps: float) -> np.ndarray:
    """Source-frame positions (fractional) of the frames of a resampling to ``dst_fps``.

    Each frame lasts 1/fps, so a motion of F frames lasts F/src_fps seconds and keeps that
    duration: it gets round(F * dst_fps / src_fps) frames, spaced 1/dst_fps apart from the first,
    holding the last source frame where the new frames run past it.
    """
    if num_frames < 1:
        raise ValueError("cannot resample an empty motion")
    count = max(1, int(round(num_frames * dst_fps / src_fps)))
    return np.minimum(np.arange(count) * (src_fps / dst_fps), num_frames - 1)


def interpolate_quats(q: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Slerp the time axis (axis 0) of ``q`` (F, ..., 4) at fractional frame ``positions``."""
    lo = np.floor(positions).astype(int).clip(0, len(q) - 1)
    hi = np.minimum(lo + 1, len(q) - 1)
    t = (positions - lo).reshape(-1, *([1] * (q.ndim - 2)))
    return slerp(q[lo], q[hi], np.broadcast_to(t, q[lo].shape[:-1]))


def interpolate_linear(x: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Linear interpolation of the time axis (axis 0) of ``x`` at fractional ``positions``."""
    lo = np.floor(positions).astype(int).clip(0, len(x) - 1)
    hi = np.minimum(lo + 1, len(x) - 1)
    t = (positions - lo).reshape(-1, *([1] * (x.ndim - 1)))
    return x[lo] * (1 - t) + x[hi] * t
