"""The demo's constraints (:mod:`ems.constraints`): a waypoint table, clicks on the floor seen
from above, key poses from an uploaded ``.bvh``, and the loop checkbox, each checked with one
clear message; both sides of the page get the same constraints, so the comparison stays honest.
"""
from __future__ import annotations

import math

from ..constraints import KeyPose, Loop, Waypoint, check_constraints, key_pose_from_motion
from ..errors import EmsError
from ..limits import number

WAYPOINT_COLUMNS = ["time (s)", "x (m)", "z (m)", "facing (°)"]
MAX_WAYPOINT_ROWS = 32


def _cells(value) -> list[list]:
    """A Gradio Dataframe's value (a pandas DataFrame, a dict with "data", or rows) as rows."""
    if value is None:
        return []
    if hasattr(value, "values") and hasattr(value, "columns"):
        return [list(r) for r in value.values.tolist()]
    if isinstance(value, dict):
        return [list(r) for r in value.get("data", [])]
    return [list(r) for r in value]


def _blank(cell) -> bool:
    return cell is None or (isinstance(cell, float) and math.isnan(cell)) or str(cell).strip() == ""


def waypoints_from_table(value) -> list[Waypoint]:
    """The table's rows as waypoints (empty rows skipped); "Waypoint row k: ..." if one is wrong."""
    rows = [r for r in _cells(value) if not all(_blank(c) for c in r)]
    if len(rows) > MAX_WAYPOINT_ROWS:
        raise EmsError(f"The waypoint table has {len(rows)} rows; the page takes {MAX_WAYPOINT_ROWS}.")
    out = []
    for k, r in enumerate(rows, 1):
        r = (r + [None] * 4)[:4]
        if any(_blank(c) for c in r[:3]):
            raise EmsError(f"Waypoint row {k}: give its time (s), x and z (m); the facing may stay empty.")
        what = f"Waypoint row {k}"
        out.append(Waypoint(number(r[0], f"{what}: the time"), number(r[1], f"{what}: x"), number(r[2], f"{what}: z"),
                            None if _blank(r[3]) else number(r[3], f"{what}: the facing")))
    return out


def table_rows(waypoints) -> list[list]:
    """Waypoints as the table's rows (what an opened timeline file shows)."""
    return [[w.time, w.x, w.z, "" if w.facing is None else w.facing] for w in waypoints]


def with_click(value, time, x: float, z: float) -> list[list]:
    """The table with a waypoint added at (x, z) at ``time`` seconds, rows sorted by time."""
    t = number(time, "The time of a clicked waypoint")
    rows = [(r + [None] * 4)[:4] for r in _cells(value) if not all(_blank(c) for c in r)]
    rows.append([round(t, 2), round(x, 2), round(z, 2), ""])
    return sorted(rows, key=lambda r: float(r[0]) if not _blank(r[0]) else math.inf)


def key_pose_from_upload(data: bytes, frame, time) -> KeyPose:
    """The pose of ``frame`` of an uploaded BVH (bytes, never a path), to hold at ``time``."""
    from ..data.humanoid import bvh_to_motion
    from ..rig import read_rig

    if not data:
        raise EmsError("The key-pose file is empty: upload a .bvh of a motion (any humanoid skeleton).")
    bvh, _ = read_rig(bytes(data))
    motion = bvh_to_motion(bvh, name="the uploaded pose")
    try:
        f = int(float(frame))
    except (TypeError, ValueError):
        raise EmsError(f"The key pose's frame must be a whole number, got {frame!r}.") from None
    return key_pose_from_motion(motion, f, number(time, "The key pose's time"), f"uploaded .bvh#{f}")


def describe_keys(keys) -> str:
    if not keys:
        return "No key poses."
    return "Key poses: " + ", ".join(f"{k.source} at {k.time:g} s" for k in keys) + "."


def page_constraints(table, loop: bool, keys, total_seconds: float | None = None) -> list:
    """Everything the page asks for, checked against the timeline's length when it is known."""
    out = [*waypoints_from_table(table), *(keys or []), *([Loop()] if loop else [])]
    if total_seconds is not None:
        out = check_constraints(out, total_seconds, label=lambda k: _label(out, k))
    return out


def _label(items, k: int) -> str:
    c = items[k - 1]
    if isinstance(c, Waypoint):
        return f"Waypoint row {k}"
    if isinstance(c, KeyPose):
        return f"Key pose {c.source}"
    return "The loop"


def floor_view(result=None, constraints=()):
    """The floor from above (:mod:`ems.views.plan`): both motions of the last result (or an empty
    floor), the asked path and targets; and each panel's pixel map, for clicks."""
    from ..views.plan import plan_image

    motions = [result.factorized, result.full] if result is not None else []
    captions = ["EMS, factorized", "the whole description at once"] if result is not None else \
        ["click to add a waypoint"]
    image, maps = plan_image(motions, constraints, captions, size=3.6)
    return image, maps


def click_on_floor(maps, column: float, row: float) -> tuple[float, float]:
    """The floor point (x, z) of a click at pixel (column, row), or one clear error."""
    for m in maps or []:
        if m.inside(column, row):
            return m.floor(column, row)
    raise EmsError("Click inside one of the floor plots to add a waypoint there.")
