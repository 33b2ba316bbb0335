"""Synthetic samples (paper 3.3): mirroring and speed change, each with its text.

* :func:`mirror`: the motion reflected in the body's sagittal plane (x -> -x), left and right
  joints swapped, and "left" <-> "right" swapped in its texts. A mirrored left-hand wave is a
  right-hand wave (``benchmarks/mirror_check.py`` measures it on the real clips).
* :func:`change_speed`: the motion played ``ratio`` times faster (``ratio > 1``: fewer frames
  for the same content) and resampled to its frame rate; a fast or a slow word
  (``ems.text.edits.FAST_WORDS`` / ``SLOW_WORDS``) is added to its texts by the direction
  of the change. The paper draws the ratio from [0.3, 3].
"""
from __future__ import annotations

import numpy as np

from .errors import EmsError
from .motion import Motion, Segment, Track
from .skeleton import MIRROR

SPEED_RANGE = (0.3, 3.0)
_REFLECT = np.diag([-1.0, 1.0, 1.0])


def mirror_text(text: str) -> str:
    from .text import swap_sides

    return swap_sides(text)


def mirror_part(part: str) -> str:
    """A body part's mirror image (``left_arm`` <-> ``right_arm``; the others are their own)."""
    return part.replace("left", "\0").replace("right", "left").replace("\0", "right")


def mirror(motion: Motion) -> Motion:
    """Reflect a motion left <-> right (rotations ``M R M`` of the mirror joint, root x negated),
    its segments' and tracks' texts mirrored and its tracks on the mirrored parts."""
    segments = [Segment(mirror_text(s.text), s.start, s.end) for s in motion.segments]
    tracks = [Track(mirror_text(t.text), t.start, t.end, tuple(map(mirror_part, t.parts))) for t in motion.tracks]
    skeleton = motion.skeleton.mirrored()
    if not motion.has_rotations:
        return motion.derive(joints=motion.joints[:, MIRROR] @ _REFLECT, skeleton=skeleton, segments=segments,
                             tracks=tracks)
    return motion.derive(rotations=_REFLECT @ motion.rotations[:, MIRROR] @ _REFLECT, root=motion.root @ _REFLECT,
                         skeleton=skeleton, segments=segments, tracks=tracks)


def speed_text(text: str, ratio: float, rng=None) -> str:
    from .text import add_speed

    return add_speed(text, ratio, rng)


def change_speed(motion: Motion, ratio: float, rng=None, relabel: bool = True) -> Motion:
    """The motion ``ratio`` times faster (``ratio < 1``: slower), at the same frame rate; its
    segments' texts say so (``relabel``), its segments and tracks keep their place in the motion."""
    if not np.isfinite(ratio) or ratio <= 0:
        raise EmsError(f"speed ratio must be a positive number, got {ratio}")
    # the same frames shown ratio times faster, then resampled back to the original rate
    faster = Motion(motion.rotations, motion.root, fps=motion.fps * ratio, skeleton=motion.skeleton)
    out = faster.resample(motion.fps)
    segments = [Segment(speed_text(s.text, ratio, rng) if relabel else s.text, s.start / ratio, s.end / ratio)
                for s in motion.segments]
    tracks = [Track(t.text, t.start / ratio, t.end / ratio, t.parts) for t in motion.tracks]
    return motion.derive(rotations=out.rotations, root=out.root, segments=segments, tracks=tracks)


def random_speed_ratio(rng: np.random.Generator, low: float = SPEED_RANGE[0], high: float = SPEED_RANGE[1]) -> float:
    """A speed ratio from [low, high], uniform in log space (as many slow-downs as speed-ups)."""
    return float(np.exp(rng.uniform(np.log(low), np.log(high))))
