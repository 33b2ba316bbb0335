"""The Gradio page: the timeline editor, Generate, the two animated 3D bodies side by side, a
stick-figure video of both, downloads, and "regenerate this row".

Every callback here only moves values between the page and the plain functions of
:mod:`ems.demo.timeline` and :mod:`ems.demo.results`, and turns any error into the message box
(never a traceback). The page's components are named in an :class:`ems.demo.page.Page`: a callback
reads a dict of their values and returns a dict of the ones it changes. :func:`build` makes the
components, :func:`connect` their events. Generation runs in Gradio's queue, one at a time (2 CPU cores).
"""
from __future__ import annotations

import functools
import hashlib
import traceback
from functools import partial
from pathlib import Path

from ..errors import EmsError
from ..limits import usable_cores
from ..data.labels import STYLES
from .loading import DemoModel
from .placing import (WAYPOINT_COLUMNS, click_on_floor, describe_keys, floor_view, key_pose_from_upload,
                      page_constraints, with_click)
from .results import (Result, check_rig, error_markdown, generate_both, regenerate_row, render_video,
                      results_root, status_markdown, timeline_plot, write_on_rig)
from .page import Page, RowWidgets, TrackWidgets
from .timeline import (DEFAULT_EXAMPLE, MAX_ROWS, MAX_TRACK_ROWS, PART_CHOICES, Row, TrackRow, add_row,
                       check_rows, check_track_rows, composed_preview, constraints_from_json, example_rows,
                       example_tracks, examples_for, move_row, remove_row, timeline_from_json, timeline_json)

INTRO = """# EMS: compose a motion from atomic actions
One row per atomic action and how long it lasts, then **Generate**. Model `{model}`, trained on 2 CPU cores on {data}."""
#: what the page explains, folded under the title
ABOUT = """Left of the results: the factorized EMS motion (each action from its own text, refined and connected
to its neighbours by the connection net). Right: what the same model makes of the whole description at once, as one
paragraph (the paper's "Ours (full)"). The label above each body names the action playing; the body's left limbs are
blue, its right limbs orange. **↻** regenerates one row and leaves the rest of the motion as it was, which a
full-description model cannot do. **While** rows layer an action over one body part as the rows play (waving while
walking): the factorized side generates it on its own and hands that part its motion; the full side reads it joined
into the paragraph ("walks forward while waves with the left hand")."""
#: what the page says of the data a model saw, by whether it knows HDM05's actions
DATA_NOTE = {False: "the Bandai-Namco motion-capture datasets, **CC BY-NC 4.0: non-commercial use only**",
             True: "the Bandai-Namco motion-capture datasets (**CC BY-NC 4.0: non-commercial use only**) and 11 "
                   "actions of the HDM05 database (**CC BY-SA 3.0**; \"The data used in this project was obtained "
                   "from HDM05\")"}
SIDE_CHOICES = [("as typed", ""), ("left", "left"), ("right", "right"), ("both", "both")]
SPEED_CHOICES = [("as typed", ""), ("slowly", "slowly"), ("quickly", "quickly")]
STYLE_CHOICES = [("as typed", "")] + [(s, s) for s in STYLES if s != "normal"] + [("normal (no style)", "normal")]
MODES = ("sampled", "deterministic (z = μ)")


def suggestions(actions) -> list[str]:
    """Offered while typing an action (any other text may be typed too): two phrasings of every
    action the model was trained on (a label ems has no texts for is offered as itself)."""
    from ..text.vocab import model_phrasings

    by_label: dict[str, list[str]] = {}
    for label, text in model_phrasings(actions):
        by_label.setdefault(label, []).append(text)
    return [t for texts in by_label.values() for t in texts[:2]]


#: saved timelines kept (one per distinct timeline the page showed; the oldest go first)
KEEP_TIMELINES = 64
#: generations the server makes at a time (``ems demo --generations``): two lowered the 20-user p95
#: on 2 cores against one at a time (benchmarks/demo_concurrency.py, docs/demo.md)
GENERATIONS = 2


def saved_timeline(rows: list[Row], tracks: list[TrackRow] = (), constraints=()) -> str | None:
    """A file holding the rows' timeline JSON (named by its content), or None if a row is invalid."""
    try:
        text = timeline_json(rows, tracks, constraints)
    except EmsError:
        return None
    folder = results_root() / "timelines"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"timeline-{hashlib.sha1(text.encode()).hexdigest()[:10]}.json"
    if not path.is_file():
        from ..io import atomic_write_bytes

        old = sorted(folder.glob("timeline-*.json"), key=lambda p: p.stat().st_mtime if p.exists() else 0)
        for p in old[:max(0, len(old) - KEEP_TIMELINES + 1)]:
            p.unlink(missing_ok=True)
        atomic_write_bytes(path, text.encode())
    return str(path)


def _loaded(model):
    """The model of a :class:`DemoModel` (waiting for it), or ``model`` itself."""
    return model.get() if isinstance(model, DemoModel) else model


def _smpl(model):
    """The SMPL model file the page's 3D results wear, or None (the default body)."""
    return model.smpl if isinstance(model, DemoModel) else None


def guarded(fn):
    """Decorate a callback whose first argument is the :class:`Page`: an EmsError (or any other
    exception) becomes the message box, and every other output is left as it was: never a
    traceback on the page."""
    @functools.wraps(fn)
    def wrapped(page, *args):
        try:
            return fn(page, *args)
        except EmsError as e:
            message = error_markdown(e)
        except Exception as e:  # a bug: say so plainly, keep the page alive
            traceback.print_exc()
            message = error_markdown(f"Something went wrong inside the demo ({type(e).__name__}: {e}). "
                                     "Please report it with the timeline that caused it.")
        return {page.message: message}
    return wrapped


# ----------------------------------------------------------------------------- the callbacks
# Each takes the Page first and, where it reads the timeline, the dict of the page's values
# (component -> value); each returns the dict of the components it changes (ems.demo.page).

@guarded
def on_add(page: Page, values: dict) -> dict:
    return page.show_rows(*add_row(page.rows(values)))


@guarded
def on_remove(page: Page, k: int, values: dict) -> dict:
    return page.show_rows(*remove_row(page.rows(values), k))


@guarded
def on_move(page: Page, k: int, step: int, values: dict) -> dict:
    return page.show_rows(move_row(page.rows(values), k, step), "")


def show_page(page: Page, rows: list[Row], tracks: list[TrackRow], note: str = "", constraints=()) -> dict:
    """A whole timeline on the page: its rows, its "while" rows and its constraints."""
    return page.show_rows(rows, note) | page.show_tracks(tracks) | page.show_constraints(constraints)


@guarded
def on_example(page: Page, name: str) -> dict:
    return show_page(page, example_rows(name), example_tracks(name))


@guarded
def on_upload(page: Page, data) -> dict:
    rows, tracks = timeline_from_json(data)
    constraints = constraints_from_json(data)
    layered = f' and {len(tracks)} "while" rows' if tracks else ""
    placed = f", {len(constraints)} constraints" if constraints else ""
    return show_page(page, rows, tracks, f"Opened a timeline of {len(rows)} rows{layered}{placed}.", constraints)


def _while_note(rows: list[Row], tracks: list[TrackRow]) -> str:
    """What is wrong with the "while" rows, or "" (nothing, or rows not valid yet: they say so)."""
    try:
        total = sum(s for _, s in check_rows(rows))
    except EmsError:
        return ""
    try:
        check_track_rows(tracks, total)
    except EmsError as e:
        return error_markdown(e)
    return ""


def on_refresh(page: Page, model, values: dict) -> dict:
    """Per row the text the model reads (or what is wrong, or that it is far from everything the
    model was trained on), the timeline plot, what is wrong with the "while" rows or the
    constraints, the saved JSON."""
    rows, tracks = page.rows(values), page.tracks(values)
    model = model.current() if isinstance(model, DemoModel) else model
    said = composed_preview(rows, model.vocabulary.nearest if model is not None else None)
    note = _while_note(rows, tracks)
    try:
        constraints = page_constraints(*page.constraint_values(values), sum(s for _, s in check_rows(rows)))
    except EmsError as e:
        constraints, note = (), note or error_markdown(e)
    out = {w.said: text for w, text in zip(page.row_widgets, said + [""] * (MAX_ROWS - len(said)))}
    return out | {page.plot: timeline_plot(rows, tracks), page.while_note: note,
                  page.save: saved_timeline(rows, tracks, constraints)}


def viewer(res: Result, which: str):
    """The 3D viewer's new value: the GLB whose world moves under the body (the viewer looks at
    the middle of the scene, where the body stays), from as far as the download's camera."""
    import gradio as gr

    return gr.Model3D(value=str(res.folder / "view" / f"{which}.glb"), camera_position=(None, None, res.view_distance))


def show_result(page: Page, res: Result, message: str, *, full: bool = True) -> dict:
    """A result on the page: both 3D viewers (the factorized one alone after an edit of one row,
    ``full`` False), both downloads, the floor view, the Result kept for the session, the message."""
    image, maps = floor_view(res, res.constraints)
    out = {page.factorized_3d: viewer(res, "factorized"), page.factorized_files: res.files("factorized"),
           page.full_files: res.files("full"), page.last: res, page.floor: image, page.floor_maps: maps,
           page.message: message}
    return out | ({page.full_3d: viewer(res, "full")} if full else {})


@guarded
def on_generate(page: Page, model, values: dict) -> dict:
    rows = page.rows(values)
    constraints = page_constraints(*page.constraint_values(values), sum(s for _, s in check_rows(rows)))
    res = generate_both(_loaded(model), rows, values[page.seed], values[page.mode] == MODES[1],
                        bool(values[page.plant]), smpl=_smpl(model), tracks=page.tracks(values),
                        constraints=constraints)
    return show_result(page, res, status_markdown(res))


@guarded
def on_regenerate(page: Page, model, k: int, values: dict) -> dict:
    """Row k again, with a new seed per edit (the same seed would give the same motion back)."""
    res = values[page.last]
    edits = (res.edits if res is not None else 0) + 1
    edit_seed = (int(float(values[page.seed] or 0)) + 1000 * edits) % 2**31
    new, note = regenerate_row(_loaded(model), res, page.rows(values), k, edit_seed, bool(values[page.plant]),
                               smpl=_smpl(model), tracks=page.tracks(values))
    new.edits = edits
    return show_result(page, new, status_markdown(new, f"{note} (seed {edit_seed})"), full=False)


@guarded
def on_open(page: Page, model) -> dict:
    """The page as it opens: the default example made at start-up, on both 3D viewers (which
    also loads the browser's 3D viewer before the first click)."""
    import gradio as gr

    nothing = {page.message: gr.skip()}
    if not isinstance(model, DemoModel):
        return nothing
    model.get()  # waits for the start-up; says so if loading failed
    res = model.example
    if res is None or not res.folder.is_dir():
        return nothing
    return show_result(page, res, "The default example, made when the demo started (seed 0). Edit the rows, "
                                  "then **Generate**.")


def _video(res, which: str):
    """``render_video`` of a result, or None when there is none or its files were cleared
    meanwhile (the demo keeps its newest ones)."""
    try:
        return None if res is None else render_video(res, which)
    except EmsError:
        return None


def on_preview(page: Page, res) -> dict:
    """The stick-figure video of both, side by side with the timeline (the quick look)."""
    import gradio as gr

    video = _video(res, "both")
    return {page.video: gr.skip() if video is None else video}


@guarded
def on_video_files(page: Page, res) -> dict:
    """Each result's mp4 (shaded bodies where they can be drawn) added to its downloads: made only
    when asked (a button), so that Generate never waits for them."""
    import time

    if res is None:
        raise EmsError("Generate first: the videos are made of the results on the page.")
    t = time.perf_counter()
    for which in ("factorized", "full"):
        render_video(res, which)  # says so if the result's files were cleared meanwhile
    return {page.factorized_files: _downloads(res, "factorized"), page.full_files: _downloads(res, "full"),
            page.message: f"Videos added to the downloads (*factorized.mp4*, *full.mp4*) in "
                          f"{time.perf_counter() - t:.1f} s."}


def _downloads(res, which: str) -> list[str]:
    """A result's files, with its mp4 once rendered."""
    video = res.folder / f"{which}.mp4"
    return res.files(which) + ([str(video)] if video.is_file() else [])


@guarded
def on_rig(page: Page, data, res) -> dict:
    """An uploaded rig (bytes, never a path): kept for this page, and the motions on it added to the
    downloads."""
    rig = check_rig(data)
    if res is None or not res.folder.is_dir():
        return {page.rig: rig, page.message: f"Rig read ({len(rig.names)} joints): the next motions' downloads "
                                             "include a BVH on it."}
    write_on_rig(res, rig)
    return {page.rig: rig, page.factorized_files: _downloads(res, "factorized"),
            page.full_files: _downloads(res, "full"),
            page.message: f"Rig read ({len(rig.names)} joints): *factorized_on_your_rig.bvh* and "
                          "*full_on_your_rig.bvh* are in the downloads."}


@guarded
def on_rig_files(page: Page, res, rig) -> dict:
    """After a generation: the new motions on the page's rig, if one was uploaded."""
    import gradio as gr

    if rig is None or res is None or not res.folder.is_dir():
        return {page.message: gr.skip()}
    write_on_rig(res, rig)
    return {page.factorized_files: _downloads(res, "factorized"), page.full_files: _downloads(res, "full")}


@guarded
def on_floor(page: Page, values: dict) -> dict:
    """The floor view redrawn with the page's constraints (and the last result's motions)."""
    import gradio as gr

    try:
        constraints = page_constraints(*page.constraint_values(values))
    except EmsError:
        return {page.message: gr.skip()}  # the refresh says what is wrong
    res = values[page.last]
    image, maps = floor_view(res if res is not None and res.folder.is_dir() else None, constraints)
    return {page.floor: image, page.floor_maps: maps}


@guarded
def on_floor_click(page: Page, maps, time, table, evt=None) -> dict:
    """A click on the floor view (``evt``: where): a waypoint there at the time in the box."""
    if evt is None or evt.index is None:
        raise EmsError("Click inside one of the floor plots to add a waypoint there.")
    x, z = click_on_floor(maps, *evt.index[:2])
    return {page.table: with_click(table, time, x, z),
            page.message: f"Waypoint added: ({x:.2f}, {z:.2f}) m at {float(time):g} s."}


@guarded
def on_key_pose(page: Page, data, frame, time, keys) -> dict:
    """Hold frame ``frame`` of the uploaded BVH (bytes, never a path) at ``time``."""
    key = key_pose_from_upload(data, frame, time)
    keys = sorted([*(keys or []), key], key=lambda k: k.time)
    return {page.keys: keys, page.key_list: describe_keys(keys),
            page.message: f"Key pose added: {key.source} held at {key.time:g} s."}


def api_generate(model, timeline: str, seed=0, deterministic=False):
    """The API (``gradio_client``): a timeline JSON in; the two GLBs and the numbers out."""
    import gradio as gr

    try:
        rows, tracks = timeline_from_json(timeline)
        res = generate_both(_loaded(model), rows, seed, bool(deterministic), smpl=_smpl(model), tracks=tracks,
                            constraints=constraints_from_json(timeline), views=False)
    except EmsError as e:
        raise gr.Error(str(e)) from None
    info = {"texts": [t for t, _ in res.actions], "durations": [s for _, s in res.actions],
            "tracks": [t.to_json() for t in res.tracks], "description": res.description, "seconds": res.seconds,
            "constraints": {"factorized": (res.factorized.generation or {}).get("constraints"),
                            "full": (res.full.generation or {}).get("constraints")},
            "frames": {"factorized": res.factorized.num_frames, "full": res.full.num_frames},
            "segments": [[s.text, s.start, s.end] for s in res.factorized.segments]}
    return str(res.folder / "factorized.glb"), str(res.folder / "full.glb"), info


# ----------------------------------------------------------------------------- the page

def timeline_editor(gr, offered: list[str], rows0: list[Row]) -> list[RowWidgets]:
    """The rows of the timeline: MAX_ROWS of them, the first ``len(rows0)`` shown; each one line of
    fields and buttons over the line the model reads."""
    widgets = []
    for i in range(MAX_ROWS):
        r = rows0[i] if i < len(rows0) else Row()
        with gr.Column(visible=i < len(rows0), elem_id=f"row-{i}", variant="panel") as box:
            with gr.Row(equal_height=True):
                text = gr.Dropdown(offered, value=r.text, label=f"{i + 1}. atomic action", scale=4, min_width=160,
                                   allow_custom_value=True, filterable=True, elem_id=f"row-{i}-text")
                secs = gr.Textbox(str(r.seconds), label="seconds", scale=1, min_width=64, max_lines=1,
                                  elem_id=f"row-{i}-seconds")
                side = gr.Dropdown(SIDE_CHOICES, value=r.side, label="side", elem_id=f"row-{i}-side", scale=1,
                                   min_width=104)
                speed = gr.Dropdown(SPEED_CHOICES, value=r.speed, label="speed", elem_id=f"row-{i}-speed", scale=1,
                                    min_width=104)
            with gr.Row(equal_height=True):
                style = gr.Dropdown(STYLE_CHOICES, value=r.style, label="style", elem_id=f"row-{i}-style", scale=1,
                                    min_width=110, container=False)
                said = gr.Textbox(show_label=False, container=False, interactive=False, max_lines=2, scale=3,
                                  min_width=150, placeholder="what the model reads", elem_id=f"row-{i}-composed")
                up = gr.Button("↑", size="sm", min_width=32, scale=0)
                down = gr.Button("↓", size="sm", min_width=32, scale=0)
                rm = gr.Button("✕", size="sm", min_width=32, scale=0, elem_id=f"row-{i}-remove")
                again = gr.Button("↻", size="sm", min_width=32, scale=0, elem_id=f"row-{i}-regenerate")
        widgets.append(RowWidgets(box, text, secs, side, speed, style, said, up, down, rm, again))
    return widgets


def while_rows(gr, offered: list[str], tracks0: list[TrackRow]) -> list[TrackWidgets]:
    """The "while" rows: MAX_TRACK_ROWS of them."""
    widgets = []
    for i in range(MAX_TRACK_ROWS):
        t = tracks0[i] if i < len(tracks0) else TrackRow()
        with gr.Row(equal_height=True, elem_id=f"while-{i}"):
            widgets.append(TrackWidgets(
                gr.Dropdown(offered, value=t.text, label=f"while {i + 1}: action", scale=4, min_width=200,
                            allow_custom_value=True, filterable=True, elem_id=f"while-{i}-text"),
                gr.Textbox(str(t.start), label="start (s)", scale=1, min_width=70, max_lines=1, elem_id=f"while-{i}-start"),
                gr.Textbox(str(t.end), label="end (s)", scale=1, min_width=70, max_lines=1, elem_id=f"while-{i}-end"),
                gr.Dropdown(PART_CHOICES, value=t.part, label="body part", scale=2, min_width=140,
                            allow_custom_value=True, elem_id=f"while-{i}-part")))
    return widgets


def build(gr, model: DemoModel, generations: int = 1):
    """The page's components (named in a :class:`Page`) and the events that connect them."""
    rows0 = example_rows(DEFAULT_EXAMPLE)
    offered = suggestions(model.actions)
    gr.set_static_paths([results_root()])  # results are served from where they are written, not copied
    with gr.Blocks(title="EMS: compose atomic actions", delete_cache=(3600, 3600)) as app:
        n_rows = gr.State(len(rows0))
        rig = gr.State(None)  # the user's rig (a Bvh read from the uploaded bytes), for BVH downloads on it
        last = gr.State(None)  # the last Result (its factorized motion is what a row regenerates)
        gr.Markdown(INTRO.format(model=model.name, data=DATA_NOTE["hdm05" in model.sources]))
        with gr.Accordion("What the two results are", open=False, elem_id="about"):
            gr.Markdown(ABOUT)
        with gr.Row(equal_height=False):
            with gr.Column(scale=5, min_width=440, elem_id="timeline-column"):  # what you edit
                with gr.Row(equal_height=True):
                    example = gr.Dropdown(examples_for(model.sources), value=DEFAULT_EXAMPLE, label="example timelines",
                                          scale=3, min_width=200)
                    go = gr.Button("Generate", variant="primary", elem_id="generate", scale=1, min_width=120)
                with gr.Row(equal_height=True):
                    load_example = gr.Button("Load example", size="sm", min_width=80)
                    upload = gr.UploadButton("Open .json", file_types=[".json"], type="binary", size="sm",
                                             min_width=80, elem_id="open-timeline")
                    save = gr.DownloadButton("Save .json", value=saved_timeline(rows0), size="sm", min_width=80,
                                             elem_id="save-timeline")
                message = gr.Markdown(elem_id="message")
                row_widgets = timeline_editor(gr, offered, rows0)
                add = gr.Button("+ Add row", elem_id="add-row", size="sm")
                tracks0 = example_tracks(DEFAULT_EXAMPLE)
                with gr.Accordion('"While" rows: an action over one body part meanwhile', open=bool(tracks0),
                                  elem_id="while-rows") as while_box:
                    gr.Markdown("An action layered over one body part from its start to its end second, as the rows "
                                "play; the rest of the body keeps the rows' motion.")
                    track_widgets = while_rows(gr, offered, tracks0)
                while_note = gr.Markdown(elem_id="while-note")
                with gr.Accordion("Where it goes: waypoints, key poses, a loop", open=False,
                                  elem_id="constraints") as constraints_box:
                    gr.Markdown("Metres on the floor, seen from above: the body starts at x = z = 0 facing +z (up the "
                                "plot), its left on +x (to the left). Click the floor to add a waypoint at the time in "
                                "the box, or type rows; both sides meet the same constraints (docs/constraints.md).")
                    floor = gr.Image(label="the floor from above: click to add a waypoint", interactive=False,
                                     elem_id="floor", buttons=[])
                    with gr.Row(equal_height=True):
                        click_time = gr.Number(3.0, label="a click adds a waypoint at (s)", elem_id="click-time")
                        loop = gr.Checkbox(False, label="loop: end as it starts (pose and velocity), to repeat "
                                                        "without a seam", elem_id="loop")
                    table = gr.Dataframe(headers=WAYPOINT_COLUMNS, value=[], column_count=4,
                                         interactive=True, label="waypoints", elem_id="waypoints")
                    clear = gr.Button("Clear waypoints", size="sm")
                    with gr.Row(equal_height=True):
                        key_frame = gr.Number(0, precision=0, label="key pose: frame of the .bvh", elem_id="key-frame")
                        key_time = gr.Number(2.0, label="hold it at (s)", elem_id="key-time")
                        key_upload = gr.UploadButton("Key pose from a .bvh", file_types=[".bvh"], type="binary",
                                                     elem_id="key-upload")
                        key_clear = gr.Button("Clear key poses", size="sm")
                    key_list = gr.Markdown(describe_keys([]), elem_id="key-list")
                with gr.Accordion("Settings: seed, sampling, foot cleanup", open=False, elem_id="settings"):
                    with gr.Row(equal_height=True):
                        seed = gr.Number(0, precision=0, label="seed", minimum=0, elem_id="seed")
                        mode = gr.Radio(list(MODES), value=MODES[0], label="latent", elem_id="mode")
                        plant = gr.Checkbox(True, label="foot contact cleanup (ems.contact)")
                plot = gr.Plot(label="timeline", elem_id="timeline")  # drawn as the page loads, not before serving
            with gr.Column(scale=6, min_width=440, elem_id="results-column"):  # what you get, beside it
                with gr.Row(equal_height=True):
                    with gr.Column(min_width=200):
                        fact3d = gr.Model3D(label="EMS, factorized (animated)", height=400, elem_id="factorized-3d",
                                            clear_color=(0.96, 0.96, 0.98, 1.0))
                    with gr.Column(min_width=200):
                        full3d = gr.Model3D(label="the whole description at once", height=400, elem_id="full-3d",
                                            clear_color=(0.96, 0.96, 0.98, 1.0))
                with gr.Row(equal_height=True):
                    fact_files = gr.File(label="downloads: factorized", file_count="multiple",
                                         elem_id="factorized-files")
                    full_files = gr.File(label="downloads: full description", file_count="multiple",
                                         elem_id="full-files")
                make_videos = gr.Button("Make the videos of both for the downloads (mp4, shaded bodies: ~10 s)",
                                        size="sm", elem_id="make-videos")
                with gr.Row(equal_height=True):
                    gr.Markdown("Your own character: upload its BVH (any humanoid skeleton: Mixamo, CMU, Unreal, "
                                "Blender, ...) and the downloads add each motion on its skeleton.")
                    rig_upload = gr.UploadButton("Your rig (.bvh)", file_types=[".bvh"], type="binary", scale=0,
                                                 elem_id="rig-upload")
                video = gr.Video(label="stick figures, side by side (with the timeline)", autoplay=True, height=300,
                                 elem_id="video")
        keys = gr.State([])  # the key poses (ems.constraints.KeyPose) held on this page
        floor_maps = gr.State(None)  # the floor view's pixel maps (ems.views.plan.PlanAxes), for clicks
        with gr.Column(visible=False):  # the API for gradio_client: POST /generate_timeline
            api_in = [gr.Textbox(), gr.Number(0, precision=0), gr.Checkbox(False)]
            api_out = [gr.File(), gr.File(), gr.JSON()]
            api_go = gr.Button()
        page = Page(n_rows=n_rows, row_widgets=row_widgets, track_widgets=track_widgets, table=table, loop=loop,
                    keys=keys, seed=seed, mode=mode, plant=plant, message=message, plot=plot, while_note=while_note,
                    save=save, factorized_3d=fact3d, full_3d=full3d, factorized_files=fact_files,
                    full_files=full_files, last=last, floor=floor, floor_maps=floor_maps, video=video, rig=rig,
                    key_list=key_list, while_box=while_box, constraints_box=constraints_box)
        connect(gr, app, page, model, generations=generations, example=example, load_example=load_example,
                upload=upload, add=add, go=go,
                click_time=click_time, clear=clear, key_frame=key_frame, key_time=key_time, key_upload=key_upload,
                key_clear=key_clear, rig_upload=rig_upload, make_videos=make_videos, api=(api_in, api_out, api_go))
    app.ems_page = page
    return app


def connect(gr, app, page: Page, model, *, generations, example, load_example, upload, add, go, click_time, clear,
            key_frame,
            key_time, key_upload, key_clear, rig_upload, make_videos, api) -> None:
    """The page's events: the editor, the refresh of what the model reads, the floor, generation."""
    # the page's own callbacks stay out of the API: a script sees /generate_timeline only (and the
    # page, whose HTML carries the API description, stays small enough to serve at once)
    private = dict(api_visibility="private")
    timeline = page.timeline_inputs()
    rows_out = {page.n_rows, page.message, *(c for r in page.row_widgets for c in (*r.fields, r.box))}
    whole_out = rows_out | {c for t in page.track_widgets for c in t.fields} | page.constraint_inputs() | \
        {page.while_box, page.constraints_box}
    refresh_in = timeline | page.constraint_inputs()
    refreshed = {page.plot, page.while_note, page.save, *(r.said for r in page.row_widgets)}
    refresh = partial(on_refresh, page, model)
    refreshing = dict(concurrency_id="refresh", **private)  # one queue: refreshes land in the order asked
    for i, r in enumerate(page.row_widgets):
        for button, fn in ((r.up, partial(on_move, page, i, -1)), (r.down, partial(on_move, page, i, +1)),
                           (r.remove, partial(on_remove, page, i))):
            button.click(fn, timeline, rows_out, **private).then(refresh, refresh_in, refreshed, **refreshing)
    add.click(partial(on_add, page), timeline, rows_out, **private).then(refresh, refresh_in, refreshed, **refreshing)
    load_example.click(partial(on_example, page), [example], whole_out, **private) \
        .then(refresh, refresh_in, refreshed, **refreshing)
    upload.upload(partial(on_upload, page), [upload], whole_out, **private).then(refresh, refresh_in, refreshed,
                                                                                 **refreshing)
    # one listener for every field, so that "always last" holds across fields: a slow refresh started
    # by one field can never land after (and undo) the refresh of a later edit to another; leaving a
    # "while" field refreshes too, so its note follows what the field shows once it is left
    fields = (timeline - {page.n_rows}) | page.constraint_inputs()
    leaving = [c.blur for t in page.track_widgets for c in t.fields if hasattr(c, "blur")]
    gr.on([comp.change for comp in fields] + leaving, refresh, refresh_in, refreshed, trigger_mode="always_last",
          show_progress="hidden", **refreshing)
    floor_in, floor_out = page.constraint_inputs() | {page.last}, {page.floor, page.floor_maps, page.message}
    for comp in page.constraint_inputs():
        comp.change(partial(on_floor, page), floor_in, floor_out, trigger_mode="always_last", show_progress="hidden",
                    **private)
    def floor_click(maps, time, table, evt=None):
        return on_floor_click(page, maps, time, table, evt)

    floor_click.__annotations__["evt"] = gr.SelectData  # Gradio hands the click's pixel to ``evt``

    page.floor.select(floor_click, [page.floor_maps, click_time, page.table], [page.table, page.message], **private)
    clear.click(lambda: [], [], [page.table], **private)
    key_upload.upload(partial(on_key_pose, page), [key_upload, key_frame, key_time, page.keys],
                      [page.keys, page.key_list, page.message], **private)
    key_clear.click(lambda: {page.keys: [], page.key_list: describe_keys([])}, [], [page.keys, page.key_list],
                    **private)

    # ---- generation: both 3D results first, then the videos
    results = {page.factorized_3d, page.full_3d, page.factorized_files, page.full_files, page.last, page.floor,
               page.floor_maps, page.message}
    downloads = [page.factorized_files, page.full_files]
    generate_in = timeline | page.constraint_inputs() | {page.seed, page.mode, page.plant}

    def then_videos(event):
        return event.then(partial(on_rig_files, page), [page.last, page.rig], [*downloads, page.message], **private) \
            .then(partial(on_preview, page), [page.last], [page.video], concurrency_id="render", **private)

    # the model's queue: ``generations`` at a time, for the page and the API alike; a click waiting
    # there sees its place in it over the 3D views ("queue: 2/5")
    model_queue = dict(concurrency_id="model", concurrency_limit=generations)
    then_videos(go.click(partial(on_generate, page, model), generate_in, results, **model_queue, **private))
    for i, r in enumerate(page.row_widgets):
        then_videos(r.again.click(partial(on_regenerate, page, model, i), timeline | {page.last, page.seed, page.plant},
                                  results, **model_queue, **private))
    make_videos.click(partial(on_video_files, page), [page.last], [*downloads, page.message], concurrency_id="render",
                      show_progress="full", **private)
    rig_upload.upload(partial(on_rig, page), [rig_upload, page.last], [page.rig, *downloads, page.message], **private)
    api_in, api_out, api_go = api
    api_go.click(partial(api_generate, model), api_in, api_out, api_name="generate_timeline", **model_queue)
    app.load(refresh, refresh_in, refreshed, **refreshing)
    app.load(partial(on_open, page, model), [], results, concurrency_limit=None, **private)


def build_app(model=None, checkpoint=None, smpl=None, generations: int = GENERATIONS):
    """The Gradio Blocks app around ``model`` (an :class:`ems.MotionModel` or a :class:`DemoModel`), or
    the checkpoint folder (default: ``$EMS_CHECKPOINT`` or the best shipped model), which is
    checked now and loaded by :func:`launch` once the page is served. ``generations``: how many
    the server makes at a time (:data:`GENERATIONS`); the others wait in the queue."""
    if not (isinstance(generations, int) and 1 <= generations <= 8):
        raise EmsError(f"generations at a time must be a whole number from 1 to 8; got {generations!r}.")
    try:
        import gradio as gr
    except ImportError:
        raise EmsError('the demo needs Gradio: pip install -c constraints.txt -e ".[demo]"') from None
    slot = model if isinstance(model, DemoModel) else DemoModel(model, checkpoint)
    if smpl:  # checked now, not at the first click
        from ..views.body import smpl_body

        smpl_body(smpl)
        slot.smpl = Path(smpl).resolve()
    app = build(gr, slot, generations)
    app.ems_model, app.ems_generations = slot, generations
    return app


def launch(app, host: str = "127.0.0.1", port: int = 7860, share: bool = False, warm: bool = True, **kw):
    """Serve the app through Gradio's queue (``build_app``'s generations at a time, at most 32 waiting; with
    more than one, torch's threads in this process are shared out between them); then
    load the model behind the page and warm it up (``warm``; clicks meanwhile wait for it). When
    blocking, a model that fails to load closes the app and raises its :class:`EmsError`."""
    block = not kw.pop("prevent_thread_lock", False)
    generations = getattr(app, "ems_generations", 1)
    if generations > 1:  # the cores shared out: torch's threads per generation
        import torch

        torch.set_num_threads(max(1, usable_cores() // generations))
    app.queue(default_concurrency_limit=1, max_size=32).launch(
        server_name=host, server_port=port, share=share, show_error=False, prevent_thread_lock=True, **kw)
    slot = getattr(app, "ems_model", None)
    if slot is not None and (warm or slot.model is None):
        slot.start(warm)
    if block:
        try:
            while slot is not None and not slot.loaded.wait(0.5):
                pass
        except KeyboardInterrupt:
            app.close()
            raise
        if slot is not None and slot.error:
            app.close()
            raise EmsError(slot.error)
        app.block_thread()
    return app


def add_arguments(ap) -> None:
    ap.add_argument("--checkpoint", help="checkpoint folder, or a shipped model by name (ems-small-hdm05: more actions); "
                    "default: $EMS_CHECKPOINT or ems-small")
    ap.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1: this machine only)")
    ap.add_argument("--port", type=int, default=7860, help="port (default 7860)")
    ap.add_argument("--share", action="store_true", help="also make a public gradio.live link (needs network)")
    ap.add_argument("--generations", type=int, default=GENERATIONS, metavar="N",
                    help=f"generations made at a time, 1 to 8 (default {GENERATIONS}); more users wait in the queue")
    ap.add_argument("--smpl", metavar="MODEL.npz", help="show an SMPL / SMPL-H / SMPL-X body instead of the "
                    "mannequin (a model .npz you have)")


def serve(args) -> None:
    """Serve the demo as the parsed arguments of :func:`add_arguments` say (``ems demo`` and
    ``python demo/app.py`` both come here)."""
    app = build_app(checkpoint=args.checkpoint, smpl=args.smpl, generations=args.generations)
    print(f"ems demo: serving on http://{args.host}:{args.port} (Ctrl+C stops it)", flush=True)
    launch(app, args.host, args.port, args.share)


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="ems demo", description="The browser demo of EMS (Gradio).")
    add_arguments(ap)
    serve(ap.parse_args(argv))
    return 0
