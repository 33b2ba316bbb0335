"""Constraints on the timeline: where the body goes and how it ends (not in the paper).

Text says what the body does; a constraint says where it is at a time. A timeline may carry,
beside its actions and tracks, a list of constraints, each at a time in seconds from the start:

* :class:`Waypoint`: the root (pelvis) over a point (x, z) of the floor, optionally facing a way;
* :class:`RootPath`: a dense path, timed points (t, x, z) the root follows between them;
* :class:`KeyPose`: the whole body in a pose (its 22 joints), from a frame of a ``.bvh`` /
  ``.npz``, of a motion, or given as joint positions (then also placed where they are);
* :class:`Reach`: a wrist or an ankle at a 3D point;
* :class:`Loop`: the motion ends in the pose and velocity it starts with, so it repeats seamlessly.

Coordinates are metres in the frame of the motion's first frame: y up, the body starts over
x = z = 0 facing +z, its left on +x. A facing is in degrees about the vertical: 0 faces +z, 90
faces +x (a quarter turn to the body's left), -90 faces -x.

Generation meets them in two steps (docs/constraints.md): a search of the actions' and
connections' latents against the constraint errors, kept likely under the model's own
distributions (:mod:`ems.constraints.search`), then an exact correction of what is left
(:mod:`ems.constraints.exact`); the foot cleanup runs after. This module holds the structures,
their JSON form and the checks that give each impossible request one clear message; it is free
of torch, so the command line and the demo check a request before a model loads.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Sequence

import numpy as np

from ..errors import EmsError
from ..limits import bounded_list, number
from ..skeleton import DEFAULT_SKELETON, JOINT_NAMES, NUM_JOINTS, forward_kinematics, joint
from ..tuning import MAX_GROUND_SPEED, MAX_JOINT_SPEED

#: the joints a :class:`Reach` may place, and other names for them
REACH_JOINTS = ("left_wrist", "right_wrist", "left_ankle", "right_ankle")
JOINT_ALIASES = {"left_hand": "left_wrist", "right_hand": "right_wrist"}
#: how far above the floor a wrist / an ankle can be (m): the default skeleton on tiptoe with the
#: arm straight up, and a kick with the leg swung up to 0.9 of the way to horizontal, on tiptoe
TIPTOE = 0.10
MAX_CONSTRAINTS = 64
MAX_PATH_POINTS = 10_000
#: a root constraint at time 0 must be at the start (m)
START_TOLERANCE = 0.01


def _rest_heights() -> dict[str, float]:
    rest = DEFAULT_SKELETON.rest_joints()
    floor = rest[:, 1].min()
    arm = np.linalg.norm(rest[joint("left_wrist")] - rest[joint("left_shoulder")])
    leg = np.linalg.norm(rest[joint("left_ankle")] - rest[joint("left_hip")])
    return {"wrist": float(rest[joint("left_shoulder"), 1] - floor + arm + TIPTOE),
            "ankle": float(rest[joint("left_hip"), 1] - floor + leg * 0.9 + TIPTOE),
            "wrist_span": float(np.linalg.norm(rest[joint("left_wrist")] - rest[0])),
            "ankle_span": float(np.linalg.norm(rest[joint("left_ankle")] - rest[0]))}


REST = _rest_heights()


@dataclass(frozen=True)
class Waypoint:
    """The root over (x, z) at ``time`` seconds; ``facing`` in degrees (0 = +z, 90 = +x) or None."""

    time: float
    x: float
    z: float
    facing: float | None = None
    kind = "waypoint"

    def to_json(self) -> dict:
        d = {"type": self.kind, "time": self.time, "x": self.x, "z": self.z}
        return d | ({"facing": self.facing} if self.facing is not None else {})


@dataclass(frozen=True)
class RootPath:
    """A dense root path: timed floor points ``((t, x, z), ...)``, times increasing; the root
    follows the straight line between consecutive points at a steady speed."""

    points: tuple[tuple[float, float, float], ...]
    kind = "path"

    @property
    def time(self) -> float:
        return self.points[0][0]

    @property
    def end(self) -> float:
        return self.points[-1][0]

    def at(self, times: np.ndarray) -> np.ndarray:
        """(len(times), 2) the path's point at each time (inside its span)."""
        p = np.asarray(self.points, dtype=np.float64)
        return np.stack([np.interp(times, p[:, 0], p[:, 1]), np.interp(times, p[:, 0], p[:, 2])], -1)

    def to_json(self) -> dict:
        return {"type": self.kind, "points": [list(p) for p in self.points]}


@dataclass(frozen=True, eq=False)
class KeyPose:
    """The body in a pose at ``time``: local rotations (22, 3, 3) with the root's heading taken
    out and the pelvis ``height`` above the floor; ``placed`` = (x, z, facing in degrees) when the
    pose also says where the body is (a pose given as joint positions), else None (the pose
    wherever the body is then). ``source`` names where it came from, for messages."""

    time: float
    rotations: np.ndarray = field(repr=False)
    height: float
    placed: tuple[float, float, float] | None = None
    source: str = ""
    kind = "key_pose"

    @cached_property
    def joints(self) -> np.ndarray:
        """(22, 3) joint positions on the default skeleton, pelvis over the origin facing +z
        (computed once: the latent search reads them every step)."""
        return forward_kinematics(self.rotations[None], np.array([[0.0, self.height, 0.0]]), DEFAULT_SKELETON)[0]

    def to_json(self) -> dict:
        from ..rotations import matrix_to_6d

        d = {"type": self.kind, "time": self.time, "rotations": np.round(matrix_to_6d(self.rotations), 6).tolist(),
             "height": round(float(self.height), 6)}
        if self.placed is not None:
            d["placed"] = list(self.placed)
        return d | ({"source": self.source} if self.source else {})


@dataclass(frozen=True)
class Reach:
    """``joint`` (a wrist or an ankle) at ``position`` (x, y, z) at ``time``."""

    time: float
    joint: str
    position: tuple[float, float, float]
    kind = "reach"

    def to_json(self) -> dict:
        return {"type": self.kind, "time": self.time, "joint": self.joint, "position": list(self.position)}


@dataclass(frozen=True)
class Loop:
    """The motion ends in the pose and velocity it starts with (it repeats without a seam; the
    root carries on from where it ended, as a game engine plays a loop with root motion)."""

    kind = "loop"

    def to_json(self) -> dict:
        return {"type": self.kind}


Constraint = Waypoint | RootPath | KeyPose | Reach | Loop
KINDS = ("waypoint", "path", "key_pose", "reach", "loop")


# -- building one -------------------------------------------------------------------------------
def _triple(value, what: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise EmsError(f"{what} must be three numbers [x, y, z] in metres, got {value!r}")
    return tuple(number(v, what) for v in value)


def reach_joint(name, what: str = "a reach target") -> str:
    """The joint name a :class:`Reach` places (aliases resolved), or one clear error."""
    key = str(name).strip().lower().replace(" ", "_").replace("-", "_")
    key = JOINT_ALIASES.get(key, key)
    if key not in REACH_JOINTS:
        known = "; it is a joint, but" if key in JOINT_NAMES else ":"
        raise EmsError(f"{what}: unknown joint {name!r}{known} a target can place {', '.join(REACH_JOINTS)} "
                       f"(or {', '.join(JOINT_ALIASES)})")
    return key


def key_pose_from_motion(motion, frame: int, time: float, source: str = "") -> KeyPose:
    """The pose of ``motion`` at ``frame`` (0-based, at the motion's own frame rate) as a key pose
    at ``time``; its pelvis height keeps the pose's lowest joint as high above the floor as in
    ``motion`` (which may be of another skeleton)."""
    from ..rotations import heading_of, rot_y

    n = motion.num_frames
    if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)) or not 0 <= frame < n:
        raise EmsError(f"{source or 'the motion'} has frames 0-{n - 1}; frame {frame!r} is not one of them")
    rotations = motion.rotations[frame].copy()
    rotations[0] = rot_y(-float(heading_of(rotations[0]))) @ rotations[0]
    lowest = float(motion.joints[frame, :, 1].min())
    ours = forward_kinematics(rotations[None], np.zeros((1, 3)), DEFAULT_SKELETON)[0]
    return KeyPose(float(time), rotations, lowest - float(ours[:, 1].min()), None, source)


def key_pose_from_joints(joints, time: float, source: str = "joint positions") -> KeyPose:
    """A key pose from 22 joint positions (m, in the motion's first frame; SMPL order), placed
    where they are: the pelvis over (x, z) and facing the way the hips face."""
    from ..rotations import heading_of, rot_y
    from ..skeleton import inverse_kinematics

    try:
        j = np.asarray(joints, dtype=np.float64)
    except (TypeError, ValueError):
        j = None
    if j is None or j.shape != (NUM_JOINTS, 3) or not np.isfinite(j).all():
        raise EmsError(f"{source}: a key pose needs {NUM_JOINTS} joint positions [x, y, z] in SMPL order "
                       f"({', '.join(JOINT_NAMES[:3])}, ...), got {np.shape(joints) if j is None else j.shape}")
    if np.linalg.norm(j[1:] - j[DEFAULT_SKELETON.parents[1:]], axis=-1).min() < 1e-3:
        raise EmsError(f"{source}: two joints of the key pose are at the same place; give a real pose")
    rotations = inverse_kinematics(j[None], DEFAULT_SKELETON)[0]
    facing = float(heading_of(rotations[0]))
    rotations[0] = rot_y(-facing) @ rotations[0]
    return KeyPose(float(time), rotations, float(j[0, 1]), (float(j[0, 0]), float(j[0, 2]), math.degrees(facing)),
                   source)


def _rotations_6d(value, what: str) -> np.ndarray:
    from ..rotations import sixd_to_matrix

    try:
        r = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        r = None
    if r is None or r.shape != (NUM_JOINTS, 6) or not np.isfinite(r).all():
        raise EmsError(f"{what}: \"rotations\" must be {NUM_JOINTS} 6D rotations (as ems writes them)")
    return sixd_to_matrix(r)


def as_constraint(item, what: str = "constraint") -> Constraint:
    """A constraint from a constraint object or its JSON dict (``{"type": "waypoint", "time": 2,
    "x": 1, "z": 3}``, ...; see docs/constraints.md), but a key pose from a ``"file"``, which
    :func:`ems.constraints.arguments.read_constraint` reads."""
    if isinstance(item, (Waypoint, RootPath, KeyPose, Reach, Loop)):
        return item
    if not isinstance(item, dict) or item.get("type") not in KINDS:
        raise EmsError(f"{what} must be an object with a \"type\" of {', '.join(KINDS)}, got {item!r}"[:300])
    kind = item["type"]
    allowed = {"waypoint": {"time", "x", "z", "facing"}, "path": {"points"},
               "key_pose": {"time", "file", "frame", "joints", "rotations", "height", "placed", "source"},
               "reach": {"time", "joint", "position"}, "loop": set()}[kind]
    extra = sorted(set(item) - allowed - {"type"})
    if extra:
        raise EmsError(f"{what} ({kind}) has unknown keys {', '.join(extra)}; it takes {', '.join(sorted(allowed))}")
    if kind == "loop":
        return Loop()
    if kind == "path":
        pts = item.get("points")
        if not isinstance(pts, list) or len(pts) < 2:
            raise EmsError(f"{what}: a path needs \"points\", at least two [t, x, z]")
        if len(pts) > MAX_PATH_POINTS:
            raise EmsError(f"{what}: {len(pts)} path points is more than the limit of {MAX_PATH_POINTS}")
        out = []
        for k, p in enumerate(pts, 1):
            if not isinstance(p, (list, tuple)) or len(p) != 3:
                raise EmsError(f"{what}: path point {k} must be [t, x, z] (seconds, metres, metres), got {p!r}")
            out.append(tuple(number(v, f"{what}: path point {k}") for v in p))
        return RootPath(tuple(out))
    if "time" not in item:
        raise EmsError(f"{what} ({kind}) needs a \"time\" in seconds from the start")
    t = number(item["time"], f"{what}: time")
    if kind == "waypoint":
        if "x" not in item or "z" not in item:
            raise EmsError(f"{what}: a waypoint needs \"x\" and \"z\" (metres on the floor)")
        facing = item.get("facing")
        return Waypoint(t, number(item["x"], f"{what}: x"), number(item["z"], f"{what}: z"),
                        None if facing is None else number(facing, f"{what}: facing"))
    if kind == "reach":
        if "joint" not in item or "position" not in item:
            raise EmsError(f"{what}: a reach target needs \"joint\" and \"position\" [x, y, z]")
        return Reach(t, reach_joint(item["joint"], what), _triple(item["position"], f"{what}: position"))
    # a key pose: from a file's frame, from joint positions, or as ems writes it (rotations + height)
    given = [k for k in ("file", "joints", "rotations") if k in item]
    if len(given) != 1:
        raise EmsError(f"{what}: a key pose needs one of \"file\" (with \"frame\"), \"joints\" (22 positions) or "
                       f"\"rotations\" (with \"height\")")
    if "joints" in item:
        return key_pose_from_joints(item["joints"], t, f"{what}")
    if "rotations" in item:
        placed = item.get("placed")
        if placed is not None:
            placed = _triple(placed, f"{what}: placed (x, z, facing)")
        return KeyPose(t, _rotations_6d(item["rotations"], what), number(item.get("height", 0.9), f"{what}: height"),
                       placed, str(item.get("source", "")))
    raise EmsError(f"{what}: a key pose from a file is read where files are (ems.constraints.arguments.read_constraint, "
                   "the command line's --json); in Python, use key_pose_from_motion(ems.export.load_motion(path), frame, time)")


def to_json(constraints: Sequence[Constraint]) -> list[dict]:
    return [c.to_json() for c in constraints]


# -- checking a list ----------------------------------------------------------------------------
def _anchors(constraints, label=lambda k: f"constraint {k}") -> list[tuple[float, np.ndarray, float, str]]:
    """(time, floor point, slack, name) of everything that fixes where the body is: the start,
    waypoints, path points, placed key poses, and reach targets (slack: how far from the pelvis
    the joint can be)."""
    out = [(0.0, np.zeros(2), 0.0, "the start")]
    for k, c in constraints:
        if isinstance(c, Waypoint):
            out.append((c.time, np.array([c.x, c.z]), 0.0, f"{label(k)} (waypoint at {c.time:g} s)"))
        elif isinstance(c, RootPath):
            out += [(t, np.array([x, z]), 0.0, f"{label(k)} (path point at {t:g} s)") for t, x, z in c.points]
        elif isinstance(c, KeyPose) and c.placed is not None:
            out.append((c.time, np.array(c.placed[:2]), 0.0, f"{label(k)} (key pose at {c.time:g} s)"))
        elif isinstance(c, Reach):
            span = REST["wrist_span" if "wrist" in c.joint else "ankle_span"]
            out.append((c.time, np.array([c.position[0], c.position[2]]), span,
                        f"{label(k)} ({c.joint.replace('_', ' ')} at {c.time:g} s)"))
    return sorted(out, key=lambda a: a[0])


def check_constraints(constraints, total_seconds: float, label=lambda k: f"constraint {k}") -> list:
    """Validate constraints over a timeline of ``total_seconds``; one clear message for a time
    outside the timeline, a position out of a human body's reach (a ground speed above
    :data:`MAX_GROUND_SPEED` from the start or between two constraints, a wrist or an ankle higher
    than it goes), key poses closer in time than a body moves between them
    (:data:`MAX_JOINT_SPEED`), an unknown joint, or a second loop."""
    if constraints is None:
        return []
    items = bounded_list(constraints, "constraints", MAX_CONSTRAINTS, "constraint objects or dicts")
    out = [as_constraint(c, label(k)) for k, c in enumerate(items, 1)]
    end = float(total_seconds)
    for k, c in enumerate(out, 1):
        times = [p[0] for p in c.points] if isinstance(c, RootPath) else [] if isinstance(c, Loop) else [c.time]
        for t in times:
            if not -1e-9 <= t <= end + 1e-6:
                raise EmsError(f"{label(k)} ({c.kind}) is at {t:g} s, outside the timeline's 0-{end:g} s")
        if isinstance(c, RootPath) and any(b[0] <= a[0] for a, b in zip(c.points, c.points[1:])):
            raise EmsError(f"{label(k)}: the path's times must increase from point to point")
        if isinstance(c, Waypoint) and c.time < 1e-9 and math.hypot(c.x, c.z) > START_TOLERANCE:
            raise EmsError(f"{label(k)}: a waypoint at 0 s must be at x = z = 0, where every motion starts; "
                           "give it a later time")
        if isinstance(c, RootPath) and c.time < 1e-9 and math.hypot(*c.points[0][1:]) > START_TOLERANCE:
            raise EmsError(f"{label(k)}: the path's point at 0 s must be at x = z = 0, where every motion starts")
        if isinstance(c, Reach):
            part = "wrist" if "wrist" in c.joint else "ankle"
            if not 0.0 <= c.position[1] <= REST[part]:
                raise EmsError(f"{label(k)}: the {c.joint.replace('_', ' ')} at {c.position[1]:g} m above the floor is "
                               f"out of a body's reach (0-{REST[part]:.2f} m); y is the height in metres")
    if sum(isinstance(c, Loop) for c in out) > 1:
        raise EmsError("a timeline has one loop at most")
    anchors = _anchors(list(enumerate(out, 1)), label)
    for (t0, p0, s0, n0), (t1, p1, s1, n1) in zip(anchors, anchors[1:]):
        gap = max(0.0, float(np.linalg.norm(p1 - p0)) - s0 - s1)
        if gap > MAX_GROUND_SPEED * (t1 - t0) + 1e-6:
            need = gap / max(t1 - t0, 1e-9)
            raise EmsError(f"{n1} is {gap:.1f} m from {n0}, {t1 - t0:g} s before it: {need:.1f} m/s, faster than a "
                           f"person runs ({MAX_GROUND_SPEED:g} m/s); give it more time or bring it nearer")
    poses = sorted(((c.time, k, c) for k, c in enumerate(out, 1) if isinstance(c, KeyPose)), key=lambda p: p[0])
    for (t0, k0, a), (t1, k1, b) in zip(poses, poses[1:]):
        move = float(np.linalg.norm((a.joints - a.joints[0]) - (b.joints - b.joints[0]), axis=-1).max())
        if move > MAX_JOINT_SPEED * (t1 - t0) + 1e-6:
            raise EmsError(f"{label(k0)} and {label(k1)} (key poses at {t0:g} and {t1:g} s) differ by {move:.2f} m in a "
                           f"joint, more than a body moves in {t1 - t0:g} s ({MAX_JOINT_SPEED:g} m/s); put them further "
                           "apart in time")
    return out


def root_targets(constraints) -> list[tuple[float, float, float]]:
    """(time, x, z) of every constraint that fixes the root on the floor, sorted by time."""
    out = []
    for c in constraints:
        if isinstance(c, Waypoint):
            out.append((c.time, c.x, c.z))
        elif isinstance(c, RootPath):
            out += list(c.points)
        elif isinstance(c, KeyPose) and c.placed is not None:
            out.append((c.time, c.placed[0], c.placed[1]))
    return sorted(out)


def facing_targets(constraints) -> list[tuple[float, float]]:
    """(time, facing in radians) of every constraint that fixes the way the body faces."""
    out = [(c.time, math.radians(c.facing)) for c in constraints if isinstance(c, Waypoint) and c.facing is not None]
    out += [(c.time, math.radians(c.placed[2])) for c in constraints if isinstance(c, KeyPose) and c.placed is not None]
    return sorted(out)


def has_loop(constraints) -> bool:
    return any(isinstance(c, Loop) for c in constraints)


def describe_report(report: dict) -> str:
    """One line of what each constraint was left with (a generated motion's
    ``generation["constraints"]["after"]``, :func:`ems.constraints.exact.errors`)."""
    parts = []
    for k, e in enumerate(report["after"], 1):
        if e["kind"] == "loop":
            parts.append(f"{k} loop seam {100 * e['joint_jump']:.1f} cm (a step inside: {100 * e['step_median']:.1f})")
        else:
            parts.append(f"{k} {e['kind'].replace('_', ' ')} {100 * e['error']:.1f} cm"
                         + (f" {e['facing_error']:.1f}°" if "facing_error" in e else ""))
    return "; ".join(parts)
