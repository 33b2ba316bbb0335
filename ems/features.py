"""Per-frame motion features (paper 3.1, "Motion Representation", after TEMOS), exactly invertible.

One frame of the model's representation (``FEATURE_SIZE = 136`` numbers)::

    [0]        root height (m)
    [1:3]      root planar velocity (x, z) in the body frame (m/s)
    [3]        heading velocity (rad/s, + = counter-clockwise seen from above)
    [4:136]    6D rotations (Zhou et al.) of the 22 SMPL joints; the root's with its heading removed

The heading is the pelvis's yaw, low-pass filtered (a Gaussian of ``heading_smoothing``
seconds) so that the stride's pelvis sway stays in the root rotation instead of swinging the
body frame (docs/data.md). Velocities are backward differences with 0 at frame 0, so integrating
them back starts every motion at the origin, facing +z: the features do not depend on where a
clip starts or which way it faces. :meth:`FeatureTransform.motion_parts` inverts
:meth:`FeatureTransform.features` exactly (up to float rounding).

The transform also owns its normalisation statistics (``mean``/``std`` fitted on training
features) and serialises them with its settings, so a checkpoint carries everything needed to
turn model outputs back into motion.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .config import MODEL_FPS
from .rotations import heading_of, matrix_to_6d, rot_y, sixd_to_matrix
from .skeleton import NUM_JOINTS

FEATURE_SIZE = 4 + 6 * NUM_JOINTS
ROOT_HEIGHT, PLANAR_VELOCITY, HEADING_VELOCITY, ROTATIONS = slice(0, 1), slice(1, 3), slice(3, 4), slice(4, None)
ROOT = slice(0, 4)  # height, planar and heading velocity: what moves the body through the world
VELOCITIES = slice(1, 4)  # planar and heading velocity: 0 at frame 0 by definition
STD_FLOOR = 1e-2
HEADING_SMOOTHING = 0.2  # seconds (Gaussian sigma)


def joint_rotation(j: int) -> slice:
    """The 6 numbers of joint ``j``'s 6D rotation in a feature frame."""
    return slice(ROTATIONS.start + 6 * j, ROTATIONS.start + 6 * (j + 1))


def moving_start(features):
    """Features (F, 136) whose frame 0 has frame 1's velocities (in place; returned): a clip cut out
    of a longer motion is already moving at its first frame, where the definition puts 0."""
    features[0, VELOCITIES] = features[min(1, len(features) - 1), VELOCITIES]
    return features


def ramp(k: int) -> np.ndarray:
    """Raised-cosine cross-fade weights rising from near 0 to near 1 over ``k`` frames (both ends
    excluded): how features are blended wherever two motions meet."""
    return 0.5 - 0.5 * np.cos(np.pi * (np.arange(k) + 1) / (k + 1))


def smoothed_heading(root_rotations: np.ndarray, fps: float, sigma_seconds: float) -> np.ndarray:
    """Unwrapped pelvis yaw (F,) low-pass filtered with a Gaussian of ``sigma_seconds``."""
    h = np.unwrap(heading_of(root_rotations))
    if sigma_seconds > 0 and len(h) > 1:
        h = gaussian_filter1d(h, sigma_seconds * fps, mode="nearest")
    return h


@dataclass
class FeatureTransform:
    """Rotations + root trajectory <-> per-frame features, with normalisation statistics."""

    fps: float = MODEL_FPS
    heading_smoothing: float = HEADING_SMOOTHING
    mean: np.ndarray | None = field(default=None, repr=False)
    std: np.ndarray | None = field(default=None, repr=False)

    # -- raw features ----------------------------------------------------------------------
    def features(self, rotations: np.ndarray, root: np.ndarray) -> np.ndarray:
        """Local rotations (F, 22, 3, 3) and root positions (F, 3) -> features (F, 136)."""
        F = len(rotations)
        heading = smoothed_heading(rotations[:, 0], self.fps, self.heading_smoothing)
        unturn = rot_y(-heading)
        rots = rotations.copy()
        rots[:, 0] = unturn @ rotations[:, 0]
        vel = np.zeros((F, 3))
        vel[1:] = (root[1:] - root[:-1]) * self.fps
        vel_body = np.einsum("fab,fb->fa", unturn, vel)
        dheading = np.zeros(F)
        dheading[1:] = np.diff(heading) * self.fps
        out = np.empty((F, FEATURE_SIZE))
        out[:, ROOT_HEIGHT] = root[:, 1:2]
        out[:, PLANAR_VELOCITY] = vel_body[:, [0, 2]]
        out[:, HEADING_VELOCITY] = dheading[:, None]
        out[:, ROTATIONS] = matrix_to_6d(rots).reshape(F, -1)
        return out

    def motion_parts(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Features (F, 136) -> local rotations (F, 22, 3, 3) and root positions (F, 3).

        The motion starts at the origin facing +z (heading 0)."""
        features = np.asarray(features, dtype=np.float64)
        F = len(features)
        heading = np.cumsum(features[:, HEADING_VELOCITY.start]) / self.fps
        turn = rot_y(heading)
        rots = sixd_to_matrix(features[:, ROTATIONS].reshape(F, NUM_JOINTS, 6))
        rots[:, 0] = turn @ rots[:, 0]
        vel_body = np.zeros((F, 3))
        vel_body[:, [0, 2]] = features[:, PLANAR_VELOCITY]
        vel = np.einsum("fab,fb->fa", turn, vel_body) / self.fps
        root = np.cumsum(vel, axis=0)
        root[:, 1] = features[:, ROOT_HEIGHT.start]
        return rots, root

    def same_features(self, other: "FeatureTransform") -> bool:
        """Do both compute the same raw features (same frame rate and heading smoothing; the
        normalisation statistics do not enter raw features)?"""
        return other is self or (other.fps == self.fps and other.heading_smoothing == self.heading_smoothing)

    # -- normalisation -----------------------------------------------------------------------
    def fit(self, feature_arrays) -> "FeatureTransform":
        """Set ``mean``/``std`` from training features (a list of (F, 136) arrays or one array)."""
        x = np.concatenate(list(feature_arrays), 0) if not isinstance(feature_arrays, np.ndarray) \
            else feature_arrays
        x = x.astype(np.float64)
        self.mean = x.mean(0)
        self.std = np.maximum(x.std(0), STD_FLOOR)
        return self

    def _stats(self, like):
        if self.mean is None:
            raise RuntimeError("this FeatureTransform has no statistics yet: call fit() first")
        if isinstance(like, np.ndarray):
            return self.mean.astype(like.dtype), self.std.astype(like.dtype)
        import torch

        return (torch.as_tensor(self.mean, dtype=like.dtype, device=like.device),
                torch.as_tensor(self.std, dtype=like.dtype, device=like.device))

    def normalize(self, x):
        mean, std = self._stats(x)
        return (x - mean) / std

    def denormalize(self, x):
        mean, std = self._stats(x)
        return x * std + mean

    # -- serialisation -----------------------------------------------------------------------
    def to_dict(self) -> dict:
        d = {"fps": self.fps, "heading_smoothing": self.heading_smoothing, "feature_size": FEATURE_SIZE}
        if self.mean is not None:
            d["mean"] = np.asarray(self.mean, dtype=np.float64).tolist()
            d["std"] = np.asarray(self.std, dtype=np.float64).tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "FeatureTransform":
        if d.get("feature_size", FEATURE_SIZE) != FEATURE_SIZE:
            from .errors import EmsError

            raise EmsError(f"feature size {d['feature_size']} does not match this version of ems "
                           f"({FEATURE_SIZE}); the checkpoint was made by an incompatible version.")
        t = cls(fps=float(d["fps"]), heading_smoothing=float(d["heading_smoothing"]))
        if "mean" in d:
            t.mean, t.std = np.asarray(d["mean"]), np.asarray(d["std"])
        return t

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_json(cls, text: str) -> "FeatureTransform":
        return cls.from_dict(json.loads(text))
