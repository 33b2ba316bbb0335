"""The exact correction: what the latent search left, closed exactly and smoothly.

After the search (:mod:`ems.constraints.search`) the motion is near its constraints; this
closes the last centimetres as an animator's tools do:

* **the loop** (:func:`close_loop`, on the features, before anything else): the last second is
  bent by a smooth cubic offset so that its last two frames lead into the first at the first
  frames' velocity: played twice, the seam is a step like any other;
* **the root** (:func:`follow_root`): the residual at each root target (waypoints, path points
  every :data:`PATH_KNOT_SECONDS`, placed key poses) is interpolated by a clamped cubic spline
  (zero at the start, continuous acceleration, held after the last target) and added to the
  pelvis's ground path; the body turns with its new path (the change of the path's direction is
  added to the heading while it moves), and facing targets are met by a second spline of the
  heading's residuals;
* **key poses** (:func:`hold_key_poses`): every joint's local rotation, the pelvis's tilt and
  height are slerped to the pose's, with a weight rising smoothly to 1 at the key's frame over
  :data:`KEY_BLEND_SECONDS` on each side (less where key poses are nearer);
* **reach targets** (:func:`reach_targets`): the limb's two-bone inverse kinematics
  (:func:`ems.contact.two_bone_ik`) moves the wrist or ankle by the missing offset, eased in and
  out the same way.

The foot cleanup runs after all of it (:mod:`ems.generate`), and the key poses and reach targets
are set once more after the cleanup (it moves the legs), so that they stay exact. :func:`errors` measures what is
left, in the units a user gave (metres, degrees).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

from ..features import HEADING_SMOOTHING, VELOCITIES
from ..motion import Motion
from ..rotations import matrix_to_quat, quat_to_matrix, rot_y, slerp
from ..skeleton import NUM_JOINTS, joint
from ..tuning import (FACING_BLEND_SECONDS, KEY_BLEND_SECONDS, LOOP_BLEND_SECONDS, PATH_KNOT_SECONDS,
                      TURN_WITH_PATH_SPEED)
from . import KeyPose, Loop, Reach, RootPath, Waypoint, facing_targets, root_targets



def bump(frames: int, centre: int, half: float) -> np.ndarray:
    """(frames,) 1 at ``centre``, falling smoothly (smoothstep) to 0 at ``half`` frames away."""
    k = np.arange(frames, dtype=np.float64)
    x = np.clip(1.0 - np.abs(k - centre) / max(half, 1.0), 0.0, 1.0)
    return x * x * (3 - 2 * x)


def frame_of(time: float, fps: float, frames: int) -> int:
    return int(min(max(round(time * fps), 0), frames - 1))


def at_time(values: np.ndarray, time: float, fps: float) -> np.ndarray:
    """``values`` (F, ...) linearly interpolated at ``time`` seconds (frame k is at k / fps); numpy
    arrays or torch tensors (the latent search differentiates through it)."""
    u = min(max(time * fps, 0.0), len(values) - 1.0)
    i = int(math.floor(u))
    j = min(i + 1, len(values) - 1)
    return (1 - (u - i)) * values[i] + (u - i) * values[j]


# -- the loop -------------------------------------------------------------------------------------
def close_loop(raw: np.ndarray, fps: float, blend: float = LOOP_BLEND_SECONDS, columns=None,
               before: np.ndarray | None = None) -> np.ndarray:
    """Raw features (F, 136) whose last :data:`LOOP_BLEND_SECONDS` are bent so that the motion
    repeats: the last two frames become the two that lead into the first, by a cubic offset that
    starts with zero value and slope. ``before``: those two frames (2, 136) where
    they are known, else one and two steps before the first at the first frames' velocity.
    ``columns``: bend only these feature columns (the legs', after the foot cleanup)."""
    f = np.array(raw, dtype=np.float64, copy=True)
    F = len(f)
    if before is None:
        start = f[0].copy()
        start[VELOCITIES] = f[min(1, F - 1), VELOCITIES]  # frame 0 of a repeat is already moving
        step = f[min(1, F - 1)] - start
        before = np.stack([start - 2 * step, start - step])
    L = max(3, min(int(round(blend * fps)), F - 1))
    # the offset over the last L frames: a cubic c2 u^2 + c3 u^3 of the frames u since it began (no
    # jump or kink there), through before[0] - f[-2] and before[1] - f[-1] at the last two frames
    d0, d1 = before[0] - f[-2], before[1] - f[-1]
    n = float(L)
    a = np.array([[(n - 1) ** 2, (n - 1) ** 3], [n ** 2, n ** 3]])
    c2, c3 = np.linalg.solve(a, np.stack([d0, d1]))
    u = np.arange(1, L + 1, dtype=np.float64)[:, None]  # frames F-L .. F-1
    offset = c2 * u ** 2 + c3 * u ** 3
    if columns is None:
        f[F - L:] += offset
    else:
        f[F - L:, columns] += offset[:, columns]
    return f


def repeated(motion: Motion, times: int = 2) -> Motion:
    """A looped motion played ``times`` in a row, each repeat carrying on from where the last ended
    (its root motion), from the features: what :func:`seam` measures and the loop picture shows."""
    from ..features import FeatureTransform

    t = FeatureTransform(fps=motion.fps)
    f = motion.features(t)
    again = f.copy()
    again[0, VELOCITIES] = f[min(1, len(f) - 1), VELOCITIES]
    return Motion.from_features(np.concatenate([f] + [again] * (times - 1)), t, skeleton=motion.skeleton)


def seam(motion: Motion) -> dict:
    """The loop's seam played twice: the mean joint jump (m) and velocity jump (m/s) from the last
    frame to the first of the repeat (body frame), beside the same measures inside the motion
    (median over its frames), which a seamless loop matches."""
    j = repeated(motion).local_joints
    F = motion.num_frames
    step = np.linalg.norm(j[1:] - j[:-1], axis=-1).mean(-1)  # (2F-1,) per frame-to-frame step
    vel = (j[1:] - j[:-1]) * motion.fps
    dv = np.linalg.norm(vel[1:] - vel[:-1], axis=-1).mean(-1)
    inside = np.r_[step[:F - 2], step[F:]]
    inside_dv = np.r_[dv[:F - 3], dv[F + 1:]]
    return {"joint_jump": float(step[F - 1]), "velocity_jump": float(max(dv[F - 2], dv[F - 1])),
            "step_median": float(np.median(inside)), "step_p95": float(np.percentile(inside, 95)),
            "velocity_change_median": float(np.median(inside_dv)),
            "velocity_change_p95": float(np.percentile(inside_dv, 95))}


# -- the root -----------------------------------------------------------------------------------
def _knots(constraints) -> list[tuple[float, float, float]]:
    """Root targets with a dense path thinned to a point every :data:`PATH_KNOT_SECONDS`."""
    others = [c for c in constraints if not isinstance(c, RootPath)]
    out = root_targets(others)
    for c in constraints:
        if isinstance(c, RootPath):
            pts, last = [], -math.inf
            for p in c.points:
                if p[0] - last >= PATH_KNOT_SECONDS - 1e-9 or p is c.points[-1]:
                    pts.append(p)
                    last = p[0]
            out += pts
    out = sorted(out)
    merged = []  # two targets closer than a frame apart: keep the later
    for p in out:
        if merged and p[0] - merged[-1][0] < 1e-3:
            merged[-1] = p
        else:
            merged.append(p)
    return merged


def _spline(times: np.ndarray, knots: list[tuple[float, np.ndarray]]) -> np.ndarray:
    """A clamped cubic spline through (0, 0) and the knots, held at its last value after them."""
    t = np.array([0.0] + [k for k, _ in knots])
    v = np.concatenate([np.zeros((1,) + np.shape(knots[0][1]))] + [np.asarray(x)[None] for _, x in knots])
    if t[1] < 1e-9:  # a target at the very start
        t, v = t[1:], v[1:]
    if len(t) == 1:
        return np.broadcast_to(v[0], (len(times),) + v.shape[1:]).copy()
    s = CubicSpline(t, v, bc_type="clamped")
    return s(np.clip(times, t[0], t[-1]))


def follow_root(motion: Motion, constraints) -> tuple[Motion, float]:
    """``motion`` with its pelvis on its root targets and facing its facing targets (see the
    module text), and the fastest the correction moves the root (m/s)."""
    knots = _knots(constraints)
    facings = facing_targets(constraints)
    if not knots and not facings:
        return motion, 0.0
    fps, F = motion.fps, motion.num_frames
    times = np.arange(F) / fps
    last = times[-1]  # a target at the timeline's end is met at its last frame
    knots = [(min(t, last), x, z) for t, x, z in knots]
    facings = [(min(t, last), a) for t, a in facings]
    root = motion.root.copy()
    rotations = motion.rotations.copy()
    speed = 0.0
    if knots:
        xz = root[:, [0, 2]]
        residual = [(t, np.array([x, z]) - at_time(xz, t, fps)) for t, x, z in knots]
        c = _spline(times, residual)
        speed = float(np.linalg.norm(np.gradient(c, axis=0) * fps, axis=-1).max()) if F > 1 else 0.0
        new = xz + c
        # turn the body with its path where it moves: the change in the smoothed path's direction
        sigma = 0.25 * fps
        v0 = gaussian_filter1d(np.gradient(xz, axis=0), sigma, axis=0, mode="nearest") * fps
        v1 = gaussian_filter1d(np.gradient(new, axis=0), sigma, axis=0, mode="nearest") * fps
        turn = np.unwrap(np.arctan2(v1[:, 0], v1[:, 1])) - np.unwrap(np.arctan2(v0[:, 0], v0[:, 1]))
        turn = (turn + np.pi) % (2 * np.pi) - np.pi
        moving = np.clip(np.minimum(np.linalg.norm(v0, axis=-1), np.linalg.norm(v1, axis=-1))
                         / TURN_WITH_PATH_SPEED, 0.0, 1.0)
        turn = gaussian_filter1d(turn * moving * moving * (3 - 2 * moving), sigma, mode="nearest")
        rotations[:, 0] = rot_y(turn) @ rotations[:, 0]
        root[:, [0, 2]] = new
    frames = [frame_of(t, fps, F) for t, _ in facings]
    for (t, want), k, half in zip(facings, frames, _halves(frames, fps, FACING_BLEND_SECONDS)):
        h = motion.derive(rotations=rotations, root=root).heading[k]
        w = bump(F, k, half)
        w = w / gaussian_filter1d(w, HEADING_SMOOTHING * fps, mode="nearest")[k]  # the heading is the yaw smoothed
        rotations[:, 0] = rot_y(w * ((want - h + np.pi) % (2 * np.pi) - np.pi)) @ rotations[:, 0]
    return motion.derive(rotations=rotations, root=root), speed


# -- key poses and reach targets ----------------------------------------------------------------
def _halves(frames: list[int], fps: float, seconds: float = None) -> list[float]:
    """Each key frame's blend half-width: ``seconds`` (default :data:`KEY_BLEND_SECONDS`), or less
    where another is nearer."""
    out = []
    for i, k in enumerate(frames):
        near = [abs(k - o) for j, o in enumerate(frames) if j != i and o != k]
        out.append(min([(KEY_BLEND_SECONDS if seconds is None else seconds) * fps] + near))
    return out


def _timed(motion: Motion, constraints, kind) -> list[tuple]:
    """(constraint, its frame, its blend half-width) of each constraint of type ``kind``."""
    items = [c for c in constraints if isinstance(c, kind)]
    frames = [frame_of(c.time, motion.fps, motion.num_frames) for c in items]
    return list(zip(items, frames, _halves(frames, motion.fps)))


def hold_key_poses(motion: Motion, constraints) -> Motion:
    """``motion`` in each key pose at its frame, eased in and out (see the module text)."""
    keys = _timed(motion, constraints, KeyPose)
    if not keys:
        return motion
    F = motion.num_frames
    rotations, root = motion.rotations.copy(), motion.root.copy()
    turn = rot_y(motion.heading)
    for key, k, half in keys:
        w = bump(F, k, half)
        on = np.flatnonzero(w > 0)
        target = np.broadcast_to(key.rotations, (len(on), NUM_JOINTS, 3, 3)).copy()
        target[:, 0] = turn[on] @ key.rotations[0]  # the pose's tilt on the body's own heading
        q = slerp(matrix_to_quat(rotations[on]), matrix_to_quat(target), w[on][:, None])
        rotations[on] = quat_to_matrix(q)
        root[on, 1] += w[on] * (key.height - root[on, 1])
    return motion.derive(rotations=rotations, root=root)


def reach_targets(motion: Motion, constraints) -> Motion:
    """``motion`` with each reach target's wrist or ankle on it at its frame (two-bone IK), eased."""
    from ..contact import two_bone_ik
    from ..skeleton import forward_kinematics

    reaches = _timed(motion, constraints, Reach)
    if not reaches:
        return motion
    F = motion.num_frames
    rotations = motion.rotations.copy()
    for c, k, half in reaches:
        side, part = c.joint.split("_")
        limb = side if part == "ankle" else f"{side}_arm"
        pos = forward_kinematics(rotations, motion.root, motion.skeleton)
        end = pos[:, joint(c.joint)]
        w = bump(F, k, half)
        on = np.flatnonzero(w > 0)
        goal = end[on] + w[on][:, None] * (np.asarray(c.position) - end[k])
        rotations[on] = two_bone_ik(rotations[on], motion.root[on], motion.skeleton, limb, goal, soft=0.0)
    return motion.derive(rotations=rotations, root=motion.root)


def correct(motion: Motion, constraints) -> tuple[Motion, float]:
    """Every exact step but the loop's (done on the features first): root, key poses, reach."""
    motion, speed = follow_root(motion, constraints)
    return reach_targets(hold_key_poses(motion, constraints), constraints), speed


# -- what is left ---------------------------------------------------------------------------------
def errors(motion: Motion, constraints) -> list[dict]:
    """Per constraint, what is left: ``error`` in metres (a waypoint's distance, a path's median
    and ``p95`` over its points, a key pose's mean joint distance in the body frame, a reach
    target's distance) and, for a facing, ``facing_error`` in degrees; for the loop, :func:`seam`."""
    fps, F = motion.fps, motion.num_frames
    xz = motion.root[:, [0, 2]]
    out = []
    for c in constraints:
        if isinstance(c, Waypoint):
            e = {"kind": c.kind, "time": c.time, "error": float(np.linalg.norm(at_time(xz, c.time, fps) - [c.x, c.z]))}
            if c.facing is not None:
                d = math.degrees(at_time(motion.heading, c.time, fps)) - c.facing
                e["facing_error"] = abs((d + 180) % 360 - 180)
        elif isinstance(c, RootPath):
            d = [np.linalg.norm(at_time(xz, t, fps) - [x, z]) for t, x, z in c.points]
            e = {"kind": c.kind, "time": c.time, "error": float(np.median(d)), "p95": float(np.percentile(d, 95))}
        elif isinstance(c, KeyPose):
            k = frame_of(c.time, fps, F)
            body = motion.local_joints[k]
            e = {"kind": c.kind, "time": c.time, "error": float(np.linalg.norm(body - c.joints, axis=-1).mean())}
            if c.placed is not None:
                e["place_error"] = float(np.linalg.norm(xz[k] - np.array(c.placed[:2])))
        elif isinstance(c, Reach):
            k = frame_of(c.time, fps, F)
            e = {"kind": c.kind, "time": c.time, "joint": c.joint,
                 "error": float(np.linalg.norm(motion.joints[k, joint(c.joint)] - np.asarray(c.position)))}
        elif isinstance(c, Loop):
            e = {"kind": c.kind} | seam(motion)
        out.append(e)
    return out

