"""The camera of every view: an orthographic oblique look (yaw 35 deg, elevation 20 deg) that
follows the body when it travels and frames its whole path when it stays (:func:`camera_track`)."""
from __future__ import annotations

import numpy as np

YAW, ELEVATION = np.radians(35.0), np.radians(20.0)
_sy, _cy, _se, _ce = np.sin(YAW), np.cos(YAW), np.sin(ELEVATION), np.cos(ELEVATION)
CAMERA = np.array([[_cy, 0.0, -_sy],  # world -> (screen right, screen up, towards the camera)
                   [-_se * _sy, _ce, -_se * _cy],
                   [_ce * _sy, _se, _ce * _cy]])


def camera_track(j: np.ndarray, fps: float) -> np.ndarray:
    """Horizontal camera centre (F, 2) as (x, z): the middle of the trajectory if the body stays
    within its height of it, else the body's centre smoothed over 1 s (no swaying with the hips)."""
    track = np.median(j[:, :, [0, 2]], axis=1)  # robust to a limb far out
    if np.ptp(track, axis=0).max() < max(np.ptp(j[..., 1]), 0.5):
        return np.broadcast_to((track.min(0) + track.max(0)) / 2, track.shape)
    w = max(1, int(fps / 2))
    pad = np.pad(track, ((w, w), (0, 0)), mode="edge")
    box = np.ones(2 * w + 1) / (2 * w + 1)
    return np.stack([np.convolve(pad[:, d], box, "valid") for d in (0, 1)], 1)
