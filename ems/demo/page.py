"""The demo page's components by name, and how their values become a timeline and back.

Gradio hands a callback whose inputs are a *set* of components one dict, component -> value, and
takes back from it a dict, component -> new value, of the outputs it changes. Every callback of
the page that reads or writes the timeline uses that form: :class:`Page` names each component,
:meth:`Page.rows` / :meth:`Page.tracks` / :meth:`Page.constraint_values` read a dict of values, and
:meth:`Page.show_rows` / :meth:`Page.show_tracks` / :meth:`Page.show_constraints` write one. So no
callback counts positions in a flat list, and a component added to the page changes no other.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .timeline import FIELDS, TRACK_FIELDS, Row, TrackRow


@dataclass
class RowWidgets:
    """One timeline row: its container (shown or hidden), its fields (``FIELDS``: text, seconds,
    side, speed, style), the text the model reads, and its buttons."""

    box: Any
    text: Any
    seconds: Any
    side: Any
    speed: Any
    style: Any
    said: Any
    up: Any
    down: Any
    remove: Any
    again: Any

    @property
    def fields(self) -> tuple:
        return tuple(getattr(self, name) for name in FIELDS)


@dataclass
class TrackWidgets:
    """One "while" row: its fields (``TRACK_FIELDS``: text, start, end, part)."""

    text: Any
    start: Any
    end: Any
    part: Any

    @property
    def fields(self) -> tuple:
        return tuple(getattr(self, name) for name in TRACK_FIELDS)


@dataclass
class Page:
    """Every component a callback reads or writes, by what it is."""

    n_rows: Any                  # how many rows are shown (a State)
    row_widgets: list[RowWidgets]      # MAX_ROWS of them; the first n_rows shown
    track_widgets: list[TrackWidgets]  # MAX_TRACK_ROWS "while" rows
    table: Any                   # the waypoints (a Dataframe)
    loop: Any                    # the loop checkbox
    keys: Any                    # the key poses held (a State of ems.constraints.KeyPose)
    seed: Any
    mode: Any
    plant: Any
    message: Any                 # the message box: where every error is said
    plot: Any                    # the timeline plot
    while_note: Any              # what is wrong with the "while" rows or the constraints
    save: Any                    # the "Save timeline" download
    factorized_3d: Any
    full_3d: Any
    factorized_files: Any
    full_files: Any
    last: Any                    # the last Result (a State): what a row's ↻ edits
    floor: Any                   # the floor seen from above
    floor_maps: Any              # its pixel maps, for clicks (a State)
    video: Any                   # the stick-figure video of both
    rig: Any                     # the uploaded rig (a State)
    key_list: Any                # the key poses held, listed
    while_box: Any               # the folded "while" rows (opened when a timeline has some)
    constraints_box: Any         # the folded constraints (opened when a timeline has some)

    # -- reading ------------------------------------------------------------------------------
    def timeline_inputs(self) -> set:
        """The rows' and the "while" rows' components, and how many rows are shown."""
        return {self.n_rows, *(c for r in self.row_widgets for c in r.fields),
                *(c for t in self.track_widgets for c in t.fields)}

    def constraint_inputs(self) -> set:
        return {self.table, self.loop, self.keys}

    def rows(self, values: dict) -> list[Row]:
        """The shown rows of a dict of values."""
        n = min(int(values[self.n_rows]), len(self.row_widgets))
        return [Row(*(values[c] for c in r.fields)) for r in self.row_widgets[:n]]

    def tracks(self, values: dict) -> list[TrackRow]:
        """The "while" rows of a dict of values (unused ones included: their text is empty)."""
        return [TrackRow(*(values[c] for c in t.fields)) for t in self.track_widgets]

    def constraint_values(self, values: dict) -> tuple:
        """(waypoint table, loop, key poses) of a dict of values."""
        return values.get(self.table, []), bool(values.get(self.loop, False)), values.get(self.keys, [])

    # -- writing ------------------------------------------------------------------------------
    def _row_fields(self, rows: list[Row]) -> dict:
        """How many rows, and each row's fields showing ``rows`` (blank rows after them)."""
        out = {self.n_rows: len(rows)}
        for i, widgets in enumerate(self.row_widgets):
            row = rows[i] if i < len(rows) else Row()
            out |= {c: getattr(row, name) for c, name in zip(widgets.fields, FIELDS)}
        return out

    def show_rows(self, rows: list[Row], note: str | None = None) -> dict:
        """Updates that show ``rows`` (and blank hidden rows after them), and ``note`` if given."""
        import gradio as gr

        out = self._row_fields(rows) | {w.box: gr.update(visible=i < len(rows)) for i, w in enumerate(self.row_widgets)}
        return out | ({self.message: note} if note is not None else {})

    def _track_fields(self, tracks: list[TrackRow]) -> dict:
        """Each "while" row's fields showing ``tracks`` (empty ones after)."""
        out = {}
        for i, widgets in enumerate(self.track_widgets):
            t = tracks[i] if i < len(tracks) else TrackRow()
            out |= dict(zip(widgets.fields, (t.text, "" if t.start is None else str(t.start),
                                             "" if t.end is None else str(t.end), t.part)))
        return out

    def show_tracks(self, tracks: list[TrackRow]) -> dict:
        """Updates that show ``tracks`` in the "while" rows, unfolded if any is used."""
        import gradio as gr

        return self._track_fields(tracks) | ({self.while_box: gr.Accordion(open=True)} if any(t.used for t in tracks)
                                             else {})

    def show_constraints(self, constraints=()) -> dict:
        """Updates that show ``constraints``: the waypoint table, the loop, the key poses held."""
        from ..constraints import KeyPose, Loop, Waypoint
        from .placing import table_rows

        out = {self.table: table_rows([c for c in constraints if isinstance(c, Waypoint)]),
               self.loop: any(isinstance(c, Loop) for c in constraints),
               self.keys: [c for c in constraints if isinstance(c, KeyPose)]}
        if constraints:
            import gradio as gr

            out[self.constraints_box] = gr.Accordion(open=True)
        return out

    def values(self, rows: list[Row], tracks: list[TrackRow] = (), table=(), loop: bool = False, keys=(),
               **others) -> dict:
        """The dict of values the page would hand a callback showing these (for scripts and tests);
        ``others``: more components' values by their :class:`Page` field name (``seed=3``)."""
        out = self._row_fields(rows) | self._track_fields(list(tracks))
        out |= {self.table: list(table), self.loop: loop, self.keys: list(keys)}
        return out | {getattr(self, name): value for name, value in others.items()}


__all__ = ["Page", "RowWidgets", "TrackWidgets"]
