"""The timeline file: one format, one reader, one writer, one set of messages, for
``ems generate --json``, the demo's Open / Save and its API.

The command line's short forms of one action and one track (``--action TEXT:SECONDS``,
``--while TEXT:START:END[:PARTS]``) are :func:`parse_action` and :func:`parse_track`.

A JSON object::

    {"texts": ["a person walks forward", "waves with the left hand"],   # the atomic actions
     "durations": [3, 2.5],                                             # their seconds
     "tracks": [{"text", "start", "end", "parts"}, ...],                # optional: ems.tracks
     "constraints": [{"type": "waypoint", "time": 4, "x": 0, "z": 5}],  # optional: ems.constraints
     "rows": [{"text", "seconds", "side", "speed", "style"}, ...]}      # optional: the demo's controls

Files written before tracks, constraints or rows existed stay valid. A key pose may name a
``"file"`` (read relative to the timeline's folder) where files may be read (the command line);
the demo, which never opens a path a user typed, refuses it with a message.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from .errors import EmsError
from .limits import is_number, number


@dataclass
class Timeline:
    """A timeline file's contents: (text, seconds) per action, the tracks and constraints as
    written (dicts, checked where they are used), and the demo's row controls if present."""

    actions: list = field(default_factory=list)
    tracks: list = field(default_factory=list)
    constraints: list = field(default_factory=list)
    rows: list | None = None


def parse_timeline(data: bytes | str, where: str = "The timeline file") -> Timeline:
    """A :class:`Timeline` from JSON text; every message starts with ``where``."""
    try:
        doc = json.loads(data.decode("utf-8") if isinstance(data, (bytes, bytearray)) else data)  # JSON is UTF-8
    except (ValueError, UnicodeDecodeError) as e:
        raise EmsError(f'{where} is not valid JSON ({e}). Expected {{"texts": [...], "durations": [...]}}.') from None
    if not isinstance(doc, dict):
        raise EmsError(f'{where} must be a JSON object {{"texts": [...], "durations": [...]}}.')
    rows = doc.get("rows")
    if rows is not None and (not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows)):
        raise EmsError(f'{where}\'s "rows" must be a list of objects.')
    texts, durations = doc.get("texts"), doc.get("durations")
    if rows is None and not (isinstance(texts, list) and isinstance(durations, list)):
        raise EmsError(f'{where} must be a JSON object {{"texts": [...], "durations": [...]}}.')
    actions = []
    if isinstance(texts, list) and isinstance(durations, list):
        if len(texts) != len(durations):
            raise EmsError(f"{where} has {len(texts)} texts but {len(durations)} durations.")
        if any(not isinstance(t, str) for t in texts):
            raise EmsError(f'Every entry of {where}\'s "texts" must be text.')
        actions = list(zip(texts, durations))
    out = Timeline(actions, doc.get("tracks", []), doc.get("constraints", []), rows)
    for key, form in (("tracks", '{"text", "start", "end", "parts"}'), ("constraints", '{"type": ..., "time": ...}')):
        items = getattr(out, key)
        if not isinstance(items, list) or not all(isinstance(t, dict) for t in items):
            raise EmsError(f'{where}\'s "{key}" must be a list of {form} objects.')
    return out


def read_timeline(path) -> Timeline:
    """:func:`parse_timeline` of a file (messages name it)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise EmsError(f"{path}: no such file") from None
    except OSError as e:
        raise EmsError(f"{path} cannot be read ({e.strerror})") from None
    return parse_timeline(data, str(path))


def timeline_json(actions, tracks=(), constraints=(), rows: list | None = None) -> str:
    """The JSON of a timeline: ``actions`` [(text, seconds)], tracks (:class:`ems.motion.Track`),
    constraints (:mod:`ems.constraints`), and the demo's row controls if given."""
    doc = {"texts": [t for t, _ in actions], "durations": [s for _, s in actions]}
    if rows is not None:
        doc["rows"] = rows
    if tracks:
        doc["tracks"] = [t.to_json() for t in tracks]
    if constraints:
        from .constraints import to_json

        doc["constraints"] = to_json(constraints)
    return json.dumps(doc, indent=2)


def parse_action(item: str) -> tuple[str, float]:
    """``TEXT:SECONDS`` (``ems generate --action``) -> (text, seconds), checked later by
    :func:`ems.limits.check_actions`."""
    text, sep, seconds = str(item).rpartition(":")
    if not sep or not text.strip():
        raise EmsError(f"--action needs TEXT:SECONDS, e.g. 'walks forward:3', got '{item}'")
    return text.strip(), number(seconds, f"--action '{item}': the duration", "seconds")


def parse_track(item: str):
    """``TEXT:START:END[:PARTS]`` -> a track tuple (checked later by :func:`ems.tracks.check_tracks`)."""
    from .tracks import PARTS

    fields = str(item).rsplit(":", 3)
    parts = None
    if len(fields) == 4 and not is_number(fields[3]):
        parts = fields.pop()
    elif len(fields) == 4:  # a ':' inside the text: put it back
        fields = [fields[0] + ":" + fields[1], fields[2], fields[3]]
    if len(fields) != 3 or not fields[0].strip() or not all(is_number(f) for f in fields[1:]):
        raise EmsError(f"--while needs TEXT:START:END[:PARTS], e.g. 'waves with the left hand:1:4:left_arm' "
                       f"(PARTS: {', '.join(PARTS)}), got '{item}'")
    return fields[0].strip(), float(fields[1]), float(fields[2]), parts
