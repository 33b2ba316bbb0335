"""Foot contact cleanup: planted feet stay where they were planted (not in the paper).

A decoder that regresses rotations and root velocity from a latent smooths the legs a little
more than the root, so the standing foot of a generated walk slides along the ground with the
body (``metrics.foot_skating``: 0.5 m/s against 0.04 m/s for real walking, and even the motion
autoencoder's own reconstructions of real clips slide that much). This is the classic
footskate problem of motion editing, and this module applies the classic fix (Kovar, Schreiner
and Gleicher, "Footskate cleanup for motion capture editing", SCA 2002): find the frames in
which each foot is planted, pin the toe to one place per contact, and bend that leg with
two-bone inverse kinematics (hip and knee) to reach it. The root trajectory, the upper body and
every joint's rotation outside the legs stay exactly as generated, so APE root, speed, heading
and the hands are untouched; the legs now sweep back under the body as real legs do.

A foot is planted as :func:`ems.metrics.planted_feet` says (the one rule of ``ems``: its toe at
most ``max_height`` above the ground and either the lower toe, not rising or falling faster than
``max_vertical_speed`` (a run's foot on its way down or up is not pinned: pinning it added the
acceleration spikes the cleanup is meant not to), or barely moving: standing on both feet). Each contact's toe position is that of its
middle frame; between two contacts the correction is carried across the swing by a curve that
keeps the toe's velocity continuous (cubic Hermite), and where there is no next contact it comes
to rest the same way, so the cleanup adds no acceleration spike. Where a pinned toe is out of the
leg's reach the leg is stretched as far as it goes.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .metrics import planted_feet
from .tuning import MAX_VERTICAL_SPEED, PLANTED_MAX_HEIGHT, SOFT_REACH, STILL_SPEED
from .skeleton import PARENTS, forward_kinematics, joint

LEGS = {"left": ("left_hip", "left_knee", "left_ankle", "left_foot"),
        "right": ("right_hip", "right_knee", "right_ankle", "right_foot")}
LEG_JOINTS = tuple(joint(n) for leg in LEGS.values() for n in leg[:3])  # the joints whose rotations change
#: the two-bone chains :func:`two_bone_ik` bends (root, middle, end joint): the legs by side, the arms
LIMBS = {side: names[:3] for side, names in LEGS.items()} | {
    f"{side}_arm": (f"{side}_shoulder", f"{side}_elbow", f"{side}_wrist") for side in ("left", "right")}


def _intervals(flags: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True as half-open [start, end) frame ranges."""
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def contact_intervals(joints: np.ndarray, fps: float) -> list[tuple[str, int, int]]:
    """(side, start, end) of each contact: the half-open frame runs in which a foot is planted
    (:func:`ems.metrics.planted_feet`, default rule), left foot first (the footprints of the views)."""
    planted = planted_feet(joints, fps)
    return [(side, int(a), int(b)) for col, side in enumerate(("left", "right")) for a, b in _intervals(planted[:, col])]


def _hermite(p0: np.ndarray, m0: np.ndarray, p1: np.ndarray, m1: np.ndarray, steps: int) -> np.ndarray:
    """The cubic Hermite curve from ``p0`` (slope ``m0`` per frame) to ``p1`` (slope ``m1``) over
    ``steps`` frames, at the ``steps - 1`` frames strictly between its ends: value and velocity
    are continuous at both ends, so the curve adds no velocity jump (no acceleration spike)."""
    u = (np.arange(1, steps) / steps)[:, None]
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    return h00 * p0 + h10 * steps * m0 + h01 * p1 + h11 * steps * m1


def toe_offsets(toe: np.ndarray, planted: np.ndarray, fade: int = 3, bridge: int = 10,
                blend: str = "hermite") -> np.ndarray:
    """(F, 2) horizontal (x, z) corrections that pin the toe, per contact, at its position in
    the contact's middle frame.

    Between contacts the correction is carried from one contact's last frame to the next one's
    first by a cubic Hermite curve that matches the correction's value and per-frame change at
    both (:func:`_hermite`), when they are at most ``bridge`` frames apart; otherwise, and before
    the first and after the last contact, it goes to 0 over ``fade`` frames by the same kind of
    curve (ending at rest). The corrected toe's velocity is continuous everywhere outside the
    contacts, so the cleanup adds no acceleration spike at lift-off or touch-down.
    ``blend="linear"``: the earlier rule, kept for comparison (``benchmarks/foot_cleanup.py``):
    a linear fade over ``fade`` frames on either side, averaged where two fades meet."""
    F = len(toe)
    out = np.zeros((F, 2))
    runs = _intervals(planted)
    if blend == "linear":
        weight = np.zeros(F)
        for a, b in runs:
            pin = toe[(a + b - 1) // 2, [0, 2]]
            out[a:b] += pin - toe[a:b][:, [0, 2]]
            weight[a:b] += 1
            for k in range(1, fade + 1):
                w = 1 - k / (fade + 1)
                for t, edge in ((a - k, a), (b - 1 + k, b - 1)):
                    if 0 <= t < F and not planted[t]:
                        out[t] += w * (pin - toe[edge, [0, 2]])
                        weight[t] += w
        return np.where(weight[:, None] > 1, out / np.maximum(weight, 1)[:, None], out)
    if blend != "hermite":
        raise ValueError(f"blend must be 'hermite' or 'linear', got {blend!r}")
    slope = []  # per contact: the correction's per-frame change at its first and last frame
    for a, b in runs:
        out[a:b] = toe[(a + b - 1) // 2, [0, 2]] - toe[a:b][:, [0, 2]]
        d = out[a + 1] - out[a] if b - a > 1 else np.zeros(2)
        e = out[b - 1] - out[b - 2] if b - a > 1 else np.zeros(2)
        slope.append((d, e))
    zero = np.zeros(2)
    for k, (a, b) in enumerate(runs):
        before = a - (runs[k - 1][1] if k else 0)  # free frames since the previous contact (or the start)
        if k == 0 or before > bridge:  # from rest: the previous contact's correction is not carried here
            n = min(fade, before if k == 0 else (before - 1) // 2)  # at rest in between
            if n:
                out[a - n:a] = _hermite(zero, zero, out[a], slope[k][0], n + 1)
        after = (runs[k + 1][0] if k + 1 < len(runs) else F) - b
        if k + 1 < len(runs) and after <= bridge:  # carried across the swing to the next contact
            nxt = runs[k + 1][0]
            out[b:nxt] = _hermite(out[b - 1], slope[k][1], out[nxt], slope[k + 1][0], nxt - b + 1)
        else:  # to rest
            n = min(fade, after if k + 1 == len(runs) else (after - 1) // 2)
            if n:
                out[b:b + n] = _hermite(out[b - 1], slope[k][1], zero, zero, n + 1)
    return out


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) from unit axes (N, 3) and angles (N,)."""
    return Rotation.from_rotvec(axis * angle[:, None]).as_matrix()


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 1e-9, v / np.maximum(n, 1e-12), fallback)


def soft_reach(d: np.ndarray, reach: np.ndarray, soft: float = SOFT_REACH) -> np.ndarray:
    """The hip-ankle distance the leg is given for a target ``d`` away: ``d`` up to
    ``(1 - soft)`` of the leg's ``reach``, then eased exponentially towards the full reach
    ("soft IK"), so that a target at or past the reach leaves the knee slightly bent and its
    angle smooth in time instead of snapping straight (a knee angle's arccos is steepest there)."""
    start = (1 - soft) * reach
    span = np.maximum(reach - start, 1e-9)
    return np.where(d > start, start + span * (1 - np.exp(-(d - start) / span)), d)


def two_bone_ik(rotations: np.ndarray, root: np.ndarray, skeleton, leg: str, ankle_target: np.ndarray,
                kinematics: tuple[np.ndarray, np.ndarray] | None = None, soft: float = SOFT_REACH) -> np.ndarray:
    """New local rotations (F, J, 3, 3) in which the ``leg``'s ankle reaches ``ankle_target``
    (F, 3) as closely as the leg allows, by turning the hip and bending the knee; the foot
    keeps its orientation in the world and no other joint changes. ``kinematics``: the
    positions and world rotations of ``forward_kinematics(..., return_global=True)``, if known
    (the limbs are separate chains, so one call serves all). ``soft``: :func:`soft_reach`'s share
    of the leg's length (0: the target is reached exactly wherever the leg can). ``leg`` may be
    any chain of :data:`LIMBS`: an arm's wrist reaches its target the same way (shoulder, elbow),
    the hand keeping its orientation in the world."""
    hip, knee, ankle = (joint(n) for n in LIMBS[leg])
    pos, glob = kinematics or forward_kinematics(rotations, root, skeleton, return_global=True)
    H, K, A = pos[:, hip], pos[:, knee], pos[:, ankle]
    a = np.linalg.norm(K - H, axis=-1)
    b = np.linalg.norm(A - K, axis=-1)
    d = np.linalg.norm(ankle_target - H, axis=-1)
    d = np.clip(soft_reach(d, a + b, soft) if soft > 0 else d, np.abs(a - b) + 1e-4, a + b - 1e-4)
    # 1. the knee: bend it so that the hip-ankle distance becomes d (law of cosines)
    knee_axis_fallback = glob[:, knee, :, 0]  # the knee's own x axis when the leg is straight
    n = _unit(np.cross(H - K, A - K), knee_axis_fallback)
    cur = np.arccos(np.clip(np.sum(_unit(H - K, n) * _unit(A - K, n), -1), -1, 1))
    want = np.arccos(np.clip((a * a + b * b - d * d) / (2 * a * b), -1, 1))
    bend = _axis_angle(n, want - cur)
    A1 = K + np.einsum("fab,fb->fa", bend, A - K)
    # 2. the hip: swing the whole leg so that the ankle points at the target
    u, v = A1 - H, ankle_target - H
    m = _unit(np.cross(u, v), n)
    swing = _axis_angle(m, np.arccos(np.clip(np.sum(_unit(u, m) * _unit(v, m), -1), -1, 1)))
    g_hip = swing @ glob[:, hip]
    g_knee = swing @ bend @ glob[:, knee]
    out = rotations.copy()
    out[:, hip] = np.swapaxes(glob[:, PARENTS[hip]], -1, -2) @ g_hip
    out[:, knee] = np.swapaxes(g_hip, -1, -2) @ g_knee
    out[:, ankle] = np.swapaxes(g_knee, -1, -2) @ glob[:, ankle]  # the foot keeps its world orientation
    return out


def plant_feet(motion, *, max_height: float = PLANTED_MAX_HEIGHT, still_speed: float = STILL_SPEED, fade: float = 0.25,
               bridge: float = 0.8, blend: str = "hermite", soft: float = SOFT_REACH, frames: slice | None = None,
               max_vertical_speed: float | None = MAX_VERTICAL_SPEED):
    """``motion`` with its planted feet pinned (see the module text); the same object if no
    foot is planted. ``fade`` and ``bridge`` are in seconds (:func:`toe_offsets`: how long a
    correction takes to go to rest, and the longest swing it is carried across); ``blend`` and
    ``soft`` as in :func:`toe_offsets` and :func:`two_bone_ik` (``blend="linear", fade=0.16,
    soft=0`` is the cleanup as it was before, for comparison); ``frames``
    limits the change to those frames (local editing)."""
    kinematics = forward_kinematics(motion.rotations, motion.root, motion.skeleton, return_global=True)
    j = kinematics[0]
    planted = planted_feet(j, motion.fps, max_height, still_speed, max_vertical_speed)
    rotations = motion.rotations
    changed = False
    for side, col in (("left", 0), ("right", 1)):
        off = toe_offsets(j[:, joint(LEGS[side][3])], planted[:, col], max(1, int(round(fade * motion.fps))),
                          int(round(bridge * motion.fps)), blend)
        if not np.abs(off).max() > 1e-9:
            continue
        target = j[:, joint(LEGS[side][2])].copy()
        target[:, [0, 2]] += off
        rotations = two_bone_ik(rotations, motion.root, motion.skeleton, side, target, kinematics, soft)
        changed = True
    if not changed:
        return motion
    if frames is not None:
        keep = np.ones(len(rotations), bool)
        keep[frames] = False
        rotations[keep] = motion.rotations[keep]
    return motion.derive(rotations=rotations, root=motion.root)
