"""The demo's timeline: rows of (atomic action text, seconds) with optional controls (body side,
speed, style) that compose into the text the model receives; "while" rows, actions layered over
a body part from a start to an end second (:mod:`ems.tracks`); the checks that give each bad row
one clear message; moving, adding and removing rows; the timeline JSON of ``ems generate --json``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

from ..errors import EmsError
from ..limits import MAX_FULL_SECONDS, check_seconds, check_text
from ..motion import Track
from ..text.controls import compose
from ..tracks import PARTS, as_track, check_tracks

MAX_ROWS = 12  # rows on the page (the library takes up to 256 actions)
MAX_TOTAL_SECONDS = MAX_FULL_SECONDS  # the full-description side decodes the whole timeline at once
FIELDS = ("text", "seconds", "side", "speed", "style")  # a row's fields (Row), as the page shows them
SPEED_CHOICES = ("slowly", "quickly")
EXAMPLES = {  # in the training vocabulary (ems.data.labels.CONTENTS)
    "Walk, wave, turn, walk back (like the paper's figure 1)": [
        ("a person walks forward", 3, "", "", ""), ("waves", 3, "left", "", ""),
        ("walks and turns left", 2, "", "", ""), ("walks forward", 4, "", "quickly", "")],
    "Walk, put the box down, squat, jump, lie down (both datasets)": [
        ("a person walks forward", 3, "", "", ""), ("puts the box on the floor", 3, "", "", ""),
        ("squats", 2, "", "", ""), ("jumps", 1.5, "", "", ""), ("lies down", 5, "", "", "")],
    "Run, throw a ball, wave (both datasets)": [
        ("runs", 3, "", "", ""), ("throws a ball", 3, "", "", ""), ("waves", 3, "right", "", "")],
    "Left hand, then right hand": [
        ("raises the left hand", 2.5, "", "", ""), ("waves with the right hand", 3, "", "", ""),
        ("raises both hands", 2.5, "", "", "")],
    "Styles: a happy walk, a tired walk": [
        ("walks forward", 3, "", "", "happy"), ("bows", 2, "", "", ""), ("walks forward", 3, "", "slowly", "tired")],
    "Run, kick, punch": [
        ("runs forward", 3, "", "", ""), ("kicks", 2, "right", "", ""), ("throws a punch", 2, "", "", "angry"),
        ("walks backward", 3, "", "", "")],
    "Walk and turn while waving (a \"while\" row)": [
        ("a person walks forward", 4, "", "", ""), ("walks and turns left", 2.5, "", "", ""),
        ("walks forward", 3, "", "", "")],
}
DEFAULT_EXAMPLE = next(iter(EXAMPLES))
#: examples that need a model trained on more than Bandai-Namco: the data sources they need
EXAMPLE_SOURCES = {"Walk, put the box down, squat, jump, lie down (both datasets)": ("bandai-namco", "hdm05"),
                   "Run, throw a ball, wave (both datasets)": ("bandai-namco", "hdm05")}


def examples_for(sources) -> list[str]:
    """The examples a model trained on ``sources`` can perform, in order."""
    return [name for name in EXAMPLES if set(EXAMPLE_SOURCES.get(name, ("bandai-namco",))) <= set(sources)]
#: the "while" rows of the examples that have some: (text, start, end, body part)
EXAMPLE_TRACKS = {"Walk and turn while waving (a \"while\" row)": [("waves with the left hand", 0.5, 4.0, "left_arm"),
                                                                    ("raises the right hand", 5.0, 8.5, "right_arm")]}
MAX_TRACK_ROWS = 3  # "while" rows on the page
TRACK_FIELDS = ("text", "start", "end", "part")
PART_CHOICES = [("from the text", "")] + [(p.replace("_", " ") + (" and root" if p == "legs" else ""), p)
                                          for p in PARTS]


@dataclass
class Row:
    """One atomic action as the page holds it: the typed text and the optional controls."""

    text: str = ""
    seconds: float | str | None = 3.0
    side: str = ""    # "" = as typed, or left / right / both
    speed: str = ""   # "" = as typed, or slowly / quickly
    style: str = ""   # "" = as typed, or a style label of the training data

    def composed(self) -> str:
        """The text the model receives: the typed text with the controls attached."""
        return compose(self.text, side=self.side or None, speed=self.speed or None, style=self.style or None)




@dataclass
class TrackRow:
    """A "while" row as the page holds it: an action layered over a body part (empty text: unused)."""

    text: str = ""
    start: float | str | None = ""
    end: float | str | None = ""
    part: str = ""   # "" = from the text (ems.tracks.parts_for), else a name of ems.tracks.PARTS

    @property
    def used(self) -> bool:
        return bool(str(self.text or "").strip())


def example_tracks(name: str = DEFAULT_EXAMPLE) -> list[TrackRow]:
    """The "while" rows of one of :data:`EXAMPLES` (none for most)."""
    return [TrackRow(*t) for t in EXAMPLE_TRACKS.get(name, [])]


def check_track_rows(tracks: list[TrackRow], total_seconds: float) -> list[Track]:
    """The used "while" rows as :class:`ems.motion.Track` over a timeline of ``total_seconds``,
    or one clear EmsError naming the row."""
    used = [(k, t) for k, t in enumerate(tracks, 1) if t.used]
    for k, t in used:
        bad = sorted({c for c in str(t.text) if not (c.isascii() and c.isprintable())})
        if bad:
            raise EmsError(f'"While" row {k}: the text has characters the model was not trained on '
                           f"({' '.join(bad)}); describe the motion in plain English.")
        for name, value in (("start", t.start), ("end", t.end)):
            if value is None or str(value).strip() == "":
                raise EmsError(f'"While" row {k}: give its {name}, in seconds from the timeline\'s start.')
    return check_tracks([(t.text, t.start, t.end, t.part or None) for _, t in used], total_seconds,
                        label=lambda n: f'"while" row {used[n - 1][0]}')


def example_rows(name: str = DEFAULT_EXAMPLE) -> list[Row]:
    """The rows of one of :data:`EXAMPLES`."""
    if name not in EXAMPLES:
        raise EmsError(f"Unknown example {name!r}.")
    return [Row(*r) for r in EXAMPLES[name]]


def check_row(k: int, row: Row) -> tuple[str, float]:
    """(composed text, seconds) of row ``k`` (1-based in messages), or one clear EmsError."""
    what = f"Row {k}"
    text = check_text(row.text if row.text is not None else "", what)
    bad = sorted({c for c in text if not (c.isascii() and c.isprintable())})
    if bad:
        raise EmsError(f"Row {k}: the text has characters the model was not trained on ({' '.join(bad)}); "
                       "describe the motion in plain English.")
    seconds = check_seconds(row.seconds, what)
    try:
        composed = Row(text, seconds, row.side, row.speed, row.style).composed()
    except EmsError as e:
        raise EmsError(f"Row {k}: {e}") from None
    return composed, seconds


def check_rows(rows: list[Row]) -> list[tuple[str, float]]:
    """The timeline the model receives, with every limit of the demo checked."""
    if not rows:
        raise EmsError("The timeline is empty: add a row and describe an action.")
    if len(rows) > MAX_ROWS:
        raise EmsError(f"{len(rows)} rows is more than this page's {MAX_ROWS}; use `ems generate --json` for longer timelines.")
    actions = [check_row(k, r) for k, r in enumerate(rows, 1)]
    total = sum(s for _, s in actions)
    if total > MAX_TOTAL_SECONDS:
        raise EmsError(f"The rows add up to {total:g} s; the limit is {MAX_TOTAL_SECONDS:g} s "
                       "(the full-description model decodes the whole timeline at once).")
    return actions


def composed_preview(rows: list[Row], nearest=None) -> list[str]:
    """Per row: the composed text, or what is wrong with the row; with ``nearest`` (a model's
    ``MotionModel.vocabulary.nearest``), a note after a text far from every trained action, naming the closest."""
    from ..text.vocab import far_reason, is_far

    out = []
    for k, r in enumerate(rows, 1):
        try:
            text = check_row(k, r)[0] if str(r.text or "").strip() else ""
        except EmsError as e:
            out.append(f"⚠ {e}")
            continue
        if text and nearest is not None:
            matches = nearest(text)
            if is_far(matches, text=text):
                close = ", ".join(f"'{m.example}'" for m in matches[:2])
                reason = far_reason(text, matches)
                text += (f"  ⚠ {reason}; closest: {close}" if reason else
                         f"  ⚠ far from every trained action ({matches[0].similarity:.2f}); closest: {close}")
        out.append(text)
    return out


def add_row(rows: list[Row]) -> tuple[list[Row], str]:
    if len(rows) >= MAX_ROWS:
        return rows, f"⚠ This page holds at most {MAX_ROWS} rows; use `ems generate --json` for longer timelines."
    return rows + [Row()], ""


def remove_row(rows: list[Row], k: int) -> tuple[list[Row], str]:
    if len(rows) <= 1:
        return rows, "⚠ The timeline needs at least one row."
    return rows[:k] + rows[k + 1:], ""


def move_row(rows: list[Row], k: int, step: int) -> list[Row]:
    j = k + step
    if not 0 <= k < len(rows) or not 0 <= j < len(rows):
        return rows
    rows = list(rows)
    rows[k], rows[j] = rows[j], rows[k]
    return rows


def timeline_json(rows: list[Row], tracks: list[TrackRow] = (), constraints=()) -> str:
    """The timeline file (:mod:`ems.timeline`) of the page: its actions, its "while" rows as
    ``"tracks"``, its waypoints, key poses and loop as ``"constraints"``, and the rows' controls."""
    from ..constraints import check_constraints
    from ..timeline import timeline_json as write

    actions = check_rows(rows)
    total = sum(s for _, s in actions)
    return write(actions, check_track_rows(list(tracks), total), check_constraints(constraints, total) if constraints
                 else (), rows=[asdict(r) for r in rows])


def constraints_from_json(data: bytes | str) -> list:
    """The constraints of a timeline file as the page holds them: waypoints, key poses carried in
    the file (their rotations) and the loop; a dense path, a reach target or a key pose naming a
    file is for ``ems generate --json``."""
    from ..constraints import KeyPose, Loop, Waypoint, as_constraint, check_constraints
    from ..timeline import parse_timeline

    out = []
    for k, item in enumerate(parse_timeline(data).constraints, 1):
        what = f"The timeline file's constraint {k}"
        if item.get("type") == "key_pose" and "file" in item:
            raise EmsError(f"{what} is a key pose from a file, which the page does not open; upload the file as a key "
                           "pose here, or run `ems generate --json` with the timeline.")
        c = as_constraint(item, what)
        if not isinstance(c, (Waypoint, KeyPose, Loop)):
            raise EmsError(f"{what} is a {c.kind.replace('_', ' ')}, which this page does not hold (waypoints, key "
                           "poses and the loop); run `ems generate --json` with the timeline.")
        out.append(c)
    return check_constraints(out, sum(s for _, s in check_rows(rows_from_json(data))))


def timeline_from_json(data: bytes | str) -> tuple[list[Row], list[TrackRow]]:
    """Rows and "while" rows from a timeline file (:mod:`ems.timeline`)."""
    from ..timeline import parse_timeline

    rows = rows_from_json(data)
    tracks = parse_timeline(data).tracks
    if len(tracks) > MAX_TRACK_ROWS:
        raise EmsError(f'The timeline file has {len(tracks)} tracks; this page holds {MAX_TRACK_ROWS} "while" rows '
                       "(use `ems generate --json` for more).")
    checked = [as_track(t, f"The timeline file's track {k}") for k, t in enumerate(tracks, 1)]  # as the CLI reads it
    out = [TrackRow(t.text, t.start, t.end, "+".join(t.parts)) for t in checked]
    check_track_rows(out, sum(s for _, s in check_rows(rows)))
    return rows, out


def rows_from_json(data: bytes | str) -> list[Row]:
    """Rows from a timeline file (:mod:`ems.timeline`): its ``"rows"`` (the page's controls) if
    present, else one row per text and duration."""
    from ..timeline import parse_timeline

    timeline = parse_timeline(data)
    if timeline.rows is not None:
        rows = [Row(**{f: r.get(f, Row.__dataclass_fields__[f].default) for f in FIELDS}) for r in timeline.rows]
    else:
        rows = [Row(t, d) for t, d in timeline.actions]
    check_rows(rows)
    return rows
