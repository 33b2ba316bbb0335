"""The command line's forms of constraints (``ems generate``), each read into a constraint of
:mod:`ems.constraints` with one clear message when it is malformed:

* ``--waypoint T:X:Z[:FACING]``: seconds, metres, metres[, degrees];
* ``--path FILE``: a JSON list of ``[t, x, z]`` (or ``{"points": [...]}``), or a CSV / text file
  of ``t, x, z`` lines (a header line and ``#`` comments are skipped);
* ``--key-pose T:FILE#FRAME``: the pose of frame FRAME (0-based, at the file's own rate) of a
  ``.bvh`` / ``.bvh.gz`` / ems ``.npz`` file, held at T seconds;
* ``--reach T:JOINT:X:Y:Z``: a wrist or an ankle at a point at T seconds;
* ``--loop``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import EmsError
from ..limits import number
from . import REACH_JOINTS, KeyPose, Reach, RootPath, Waypoint, as_constraint, key_pose_from_motion, reach_joint


def _fields(item: str, flag: str, form: str, counts: tuple[int, ...], example: str) -> list[str]:
    fields = [f.strip() for f in str(item).split(":")]
    if len(fields) not in counts or not all(fields):
        raise EmsError(f"{flag} needs {form}, e.g. {example}, got '{item}'")
    return fields


def parse_waypoint(item: str) -> Waypoint:
    f = _fields(item, "--waypoint", "T:X:Z[:FACING] (seconds, metres, metres, degrees)", (3, 4), "'4:0:5' or '8:-3:5:-90'")
    what = f"--waypoint '{item}'"
    facing = number(f[3], f"{what}: the facing") if len(f) == 4 else None
    return Waypoint(number(f[0], f"{what}: the time"), number(f[1], f"{what}: x"), number(f[2], f"{what}: z"), facing)


def parse_reach(item: str) -> Reach:
    f = _fields(item, "--reach", f"T:JOINT:X:Y:Z (JOINT one of {', '.join(REACH_JOINTS)})", (5,),
                "'2:right_wrist:-0.3:1.5:0.4'")
    what = f"--reach '{item}'"
    return Reach(number(f[0], f"{what}: the time"), reach_joint(f[1], what),
                 tuple(number(v, f"{what}: the position") for v in f[2:]))


def parse_key_pose(item: str):
    """``T:FILE#FRAME`` -> a key pose (the file is read here)."""
    time, sep, rest = str(item).partition(":")
    path, hash_, frame = rest.rpartition("#")
    if not sep or not hash_ or not path.strip() or not frame.strip():
        raise EmsError(f"--key-pose needs T:FILE#FRAME, e.g. '3:squat.bvh#40' (the pose of frame 40 held at 3 s), "
                       f"got '{item}'")
    return key_pose_from_file(path.strip(), frame.strip(), number(time, f"--key-pose '{item}': the time"),
                              what=f"--key-pose '{item}'")


def key_pose_from_file(path, frame, time: float, base=None, what: str = "key pose") -> KeyPose:
    """The pose at ``frame`` of a ``.bvh`` / ``.bvh.gz`` / ems ``.npz`` file (relative to ``base``)."""
    from ..export import load_motion

    p = Path(path)
    if base is not None and not p.is_absolute():
        p = Path(base) / p
    if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)):
        try:
            frame = int(str(frame))
        except ValueError:
            raise EmsError(f"{what}: the frame must be a whole number, got {frame!r}") from None
    return key_pose_from_motion(load_motion(p), frame, time, f"{p.name}#{frame}")


def read_constraint(item, what: str = "constraint", base=None):
    """:func:`ems.constraints.as_constraint`, and a key pose's ``"file"`` (with ``"frame"``) read
    relative to ``base`` (the timeline file's folder)."""
    if isinstance(item, dict) and item.get("type") == "key_pose" and "file" in item:
        extra = sorted(set(item) - {"type", "time", "file", "frame"})
        if extra:
            raise EmsError(f"{what} (key_pose from a file) has unknown keys {', '.join(extra)}; it takes time, file, frame")
        if "time" not in item:
            raise EmsError(f"{what} (key_pose) needs a \"time\" in seconds from the start")
        return key_pose_from_file(item["file"], item.get("frame", 0), number(item["time"], f"{what}: time"), base, what)
    return as_constraint(item, what)


def read_path(path) -> RootPath:
    """A dense root path from a JSON or CSV file (see the module text)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise EmsError(f"--path {p}: no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise EmsError(f"--path {p} cannot be read as text ({e})") from None
    if p.suffix.lower() == ".json" or text.lstrip()[:1] in "[{":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise EmsError(f"--path {p} is not valid JSON ({e})") from None
        points = data.get("points") if isinstance(data, dict) else data
        return as_constraint({"type": "path", "points": points}, f"--path {p}")
    rows = []
    for n, line in enumerate(text.splitlines(), 1):
        line = line.split("#")[0].strip()
        if not line:
            continue
        cells = [c for c in line.replace(";", ",").replace("\t", ",").replace(" ", ",").split(",") if c]
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            if rows:
                raise EmsError(f"--path {p}, line {n}: '{line}' is not three numbers t, x, z") from None
            continue  # a header line
        if len(rows[-1]) != 3:
            raise EmsError(f"--path {p}, line {n}: '{line}' is not three numbers t, x, z")
    return as_constraint({"type": "path", "points": rows}, f"--path {p}")


def from_arguments(args) -> list:
    """The constraints of ``ems generate``'s flags, in the order: waypoints, path, key poses,
    reach targets, loop."""
    out = [parse_waypoint(w) for w in args.waypoints or []]
    if args.path:
        out.append(read_path(args.path))
    out += [parse_key_pose(k) for k in args.key_poses or []]
    out += [parse_reach(r) for r in args.reaches or []]
    if args.loop:
        out.append(as_constraint({"type": "loop"}))
    return out
