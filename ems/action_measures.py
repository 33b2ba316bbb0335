"""One physical measure per HDM05 action: does a generated motion do what its text says?

Each content label of the HDM05 clips (:data:`ems.data.hdm05.CLASSES`) gets the one quantity
that tells its action apart, measured on global joints (F, 22, 3) in metres, y up, the floor at
height 0, as ``f(joints, fps) -> float``:

- ``squat``: pelvis drop (m): the standing pelvis height minus its lowest. A squat bends the knees.
- ``jump``: pelvis rise (m) over the standing height, counted only while both feet are off the
  floor (:func:`airborne`); 0 for a motion that never leaves the floor. A jump must take off, a
  bob of the hips is no jump. :func:`flight_height` is how high the feet got.
- ``lie-down``: head height (m) at the end, its mean over the last 0.3 s. Lying ends on the floor.
- ``kick-left-leg``: the highest left-ankle height (m). A kick lifts the foot well off the floor.
- ``reach-up-right-hand``: the right wrist's highest point above the standing pelvis (m), so that
  a taller body does not reach higher by its size alone.
- ``put-down-right-hand``: the right wrist's lowest height above the floor (m): it touches down.
- ``throw-ball``: peak wrist speed (m/s), the larger of the two wrists' after a 3-frame moving
  average of their positions (one noisy frame is no throw).
- ``circle-arms-backward``: mean wrist speed (m/s) of both wrists over the motion.
- ``elbow-to-knee``: the closest an elbow comes to the opposite knee (m) over the motion.
- ``jog-circle-left``: ground speed of the pelvis (m/s, :func:`ems.metrics.planar_speed`) and the
  turn (degrees, + = left, :func:`ems.metrics.heading_change`); both must hold.
- ``sneak``: ground speed (m/s).

The sided labels' mirrors (``reach-up-left-hand``, ``put-down-left-hand``, ``kick-right-leg``,
``jog-circle-right``, from :func:`ems.text.swap_sides`) are measured on the joints reflected left
<-> right (:func:`mirror_joints`): the left wrist, the right ankle, a turn to the right counting
positive, so that they are judged against the same real clips.

The pass rule: one generated (text, seed) passes when its measure lies between 0.6 and 1.6
times the median of the real test-actor clips of that label (measured at the model's 12.5 fps, so
that speeds compare). Where small is the goal (lie-down head height, put-down wrist height, the
elbow-knee distance) a ratio would demand a precision the data do not have: there the value must
be at most twice the real median plus 0.10 m.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .metrics import heading_change, planar_speed
from .skeleton import FEET, MIRROR, joint
from .text.edits import swap_sides

STAND_SECONDS = 0.3  # the standing pose at the start, the lying pose at the end
OFF_FLOOR = 0.05     # m: a foot joint this far above its planted height is off the floor
PELVIS, HEAD = joint("pelvis"), joint("head")
LW, RW, LA = joint("left_wrist"), joint("right_wrist"), joint("left_ankle")
LE, RE, LK, RK = (joint(n) for n in ("left_elbow", "right_elbow", "left_knee", "right_knee"))


def _frames(fps: float, seconds: float = STAND_SECONDS) -> int:
    return max(1, int(round(seconds * fps)))  # 4 frames at 12.5 fps


def standing_pelvis(joints: np.ndarray, fps: float) -> float:
    """The standing pelvis height (m): the median over the first 0.3 s (clips start standing)."""
    return float(np.median(joints[:_frames(fps), PELVIS, 1]))


def pelvis_drop(joints: np.ndarray, fps: float) -> float:
    """Standing pelvis height minus the lowest pelvis height (m)."""
    return standing_pelvis(joints, fps) - float(joints[:, PELVIS, 1].min())


def airborne(joints: np.ndarray) -> np.ndarray:
    """Per frame: are both feet off the floor? Every foot joint (both ankles and both toes) is at
    least :data:`OFF_FLOOR` above its planted height, its 10th percentile over the motion (a jump
    spends most of its frames on the floor; the percentile ignores a frame sunk into it)."""
    y = joints[:, FEET, 1]
    return ((y - np.percentile(y, 10, axis=0)) >= OFF_FLOOR).all(axis=1)


def flight_height(joints: np.ndarray, fps: float) -> float:
    """How high the feet got (m): the highest frame's lowest foot-joint rise over its planted height."""
    y = joints[:, FEET, 1]
    return float((y - np.percentile(y, 10, axis=0)).min(axis=1).max())


def jump_rise(joints: np.ndarray, fps: float) -> float:
    """The highest pelvis rise over the standing height (m) in the frames with both feet off the
    floor; 0 when no frame is airborne (or the pelvis never rises above standing)."""
    up = airborne(joints)
    if not up.any():
        return 0.0
    return max(0.0, float(joints[up, PELVIS, 1].max()) - standing_pelvis(joints, fps))


def end_head_height(joints: np.ndarray, fps: float) -> float:
    """Head height (m) averaged over the last 0.3 s."""
    return float(joints[-_frames(fps):, HEAD, 1].mean())


def left_ankle_height(joints: np.ndarray, fps: float) -> float:
    """The left ankle's highest height above the floor (m)."""
    return float(joints[:, LA, 1].max())


def right_wrist_reach(joints: np.ndarray, fps: float) -> float:
    """The right wrist's highest height above the standing pelvis height (m)."""
    return float(joints[:, RW, 1].max()) - standing_pelvis(joints, fps)


def right_wrist_low(joints: np.ndarray, fps: float) -> float:
    """The right wrist's lowest height above the floor (m)."""
    return float(joints[:, RW, 1].min())


def _wrist_speeds(joints: np.ndarray, fps: float, smooth: int = 1) -> np.ndarray:
    """(F-1, 2) frame-to-frame speeds (m/s) of both wrists, positions first averaged over ``smooth`` frames."""
    p = joints[:, [LW, RW]].astype(np.float64)
    if smooth > 1 and len(p) >= smooth:
        c = np.cumsum(np.concatenate([np.zeros((1, 2, 3)), p]), axis=0)
        p = (c[smooth:] - c[:-smooth]) / smooth
    if len(p) < 2:
        return np.zeros((1, 2))
    return np.linalg.norm(np.diff(p, axis=0), axis=-1) * fps


def peak_wrist_speed(joints: np.ndarray, fps: float) -> float:
    """The larger wrist's highest speed (m/s), positions averaged over 3 frames."""
    return float(_wrist_speeds(joints, fps, smooth=3).max())


def mean_wrist_speed(joints: np.ndarray, fps: float) -> float:
    """Mean speed (m/s) of both wrists over the motion."""
    return float(_wrist_speeds(joints, fps).mean())


def elbow_knee_distance(joints: np.ndarray, fps: float) -> float:
    """The closest an elbow comes to the opposite knee (m): min over frames of
    min(|left elbow - right knee|, |right elbow - left knee|)."""
    d = np.minimum(np.linalg.norm(joints[:, LE] - joints[:, RK], axis=-1),
                   np.linalg.norm(joints[:, RE] - joints[:, LK], axis=-1))
    return float(d.min())


def turn(joints: np.ndarray, fps: float) -> float:
    """Heading change (degrees, + = left / counter-clockwise), :func:`ems.metrics.heading_change`."""
    return heading_change(joints)


def mirror_joints(joints: np.ndarray) -> np.ndarray:
    """Joints reflected in x with left and right swapped (as :func:`ems.augment.mirror`)."""
    return np.asarray(joints)[:, MIRROR] * np.array([-1.0, 1.0, 1.0])


@dataclass(frozen=True)
class Measure:
    """One physical measure: its name, ``function(joints, fps) -> float``, unit, and whether the
    goal is a small value (judged by ``<= 2 x real + 0.10 m`` instead of a ratio). Call the
    measure itself, not ``function``: a mirrored one reflects the joints first."""

    name: str
    function: Callable[[np.ndarray, float], float]
    unit: str
    small_is_goal: bool = False
    mirrored: bool = False

    def __call__(self, joints: np.ndarray, fps: float) -> float:
        j = np.asarray(joints, np.float64)
        return float(self.function(mirror_joints(j) if self.mirrored else j, fps))


#: content label -> its measures (the jog has two: both must hold)
MEASURES: dict[str, tuple[Measure, ...]] = {
    "squat": (Measure("pelvis drop", pelvis_drop, "m"),),
    "jump": (Measure("airborne pelvis rise", jump_rise, "m"),),
    "lie-down": (Measure("end head height", end_head_height, "m", small_is_goal=True),),
    "kick-left-leg": (Measure("left ankle height", left_ankle_height, "m"),),
    "reach-up-right-hand": (Measure("right wrist over standing pelvis", right_wrist_reach, "m"),),
    "put-down-right-hand": (Measure("right wrist lowest height", right_wrist_low, "m", small_is_goal=True),),
    "throw-ball": (Measure("peak wrist speed", peak_wrist_speed, "m/s"),),
    "circle-arms-backward": (Measure("mean wrist speed", mean_wrist_speed, "m/s"),),
    "elbow-to-knee": (Measure("closest elbow-knee", elbow_knee_distance, "m", small_is_goal=True),),
    "jog-circle-left": (Measure("ground speed", planar_speed, "m/s"), Measure("left turn", turn, "deg")),
    "sneak": (Measure("ground speed", planar_speed, "m/s"),),
}
#: mirrored label -> the label whose real clips it is judged against
MIRRORED: dict[str, str] = {swap_sides(label): label for label in MEASURES if swap_sides(label) != label}
for _label, _source in MIRRORED.items():
    MEASURES[_label] = tuple(Measure(swap_sides(m.name), m.function, m.unit, m.small_is_goal, True)
                             for m in MEASURES[_source])


def real_label(label: str) -> str:
    """The label whose real clips a label is judged against (itself, or the unmirrored one)."""
    return MIRRORED.get(label, label)


def measure(label: str, joints: np.ndarray, fps: float) -> list[float]:
    """Every measure of ``label`` on one motion (joints (F, 22, 3), y up, floor at 0)."""
    return [m(joints, fps) for m in MEASURES[label]]


def passes(value: float, real_median: float, small_is_goal: bool) -> bool:
    """The pass rule: within 0.6-1.6 x the real median, or at most 2 x real + 0.10 m when small is the goal."""
    if not (np.isfinite(value) and np.isfinite(real_median)):
        return False
    if small_is_goal:
        return value <= 2.0 * real_median + 0.10
    lo, hi = sorted((0.6 * real_median, 1.6 * real_median))
    return lo <= value <= hi
