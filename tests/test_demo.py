"""The demo's callbacks, without a browser: the timeline editor, every bad input's message,
generation of both results with the shipped checkpoint, files, and regenerating one row."""
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gradio", reason="the demo needs Gradio: pip install -e '.[demo]'")

from ems.timeline import read_timeline  # noqa: E402
from ems.demo import app  # noqa: E402
from ems.demo.results import generate_both, regenerate_row  # noqa: E402
from ems.demo.timeline import (EXAMPLES, MAX_ROWS, Row, add_row, check_rows, composed_preview,  # noqa: E402
                               move_row, remove_row, rows_from_json, timeline_json)
from ems.errors import EmsError  # noqa: E402
from ems.export import load_npz  # noqa: E402
from ems.views.glb import read_glb  # noqa: E402

FIG1 = [Row(*r) for r in EXAMPLES[next(iter(EXAMPLES))]]


def _values(page, rows, tracks=(), **others):
    """The page's values showing ``rows`` (and Generate's settings: seed 0, sampled, feet planted)."""
    return page.values(rows, tracks, **({"seed": 0, "mode": app.MODES[0], "plant": True} | others))


# ----------------------------------------------------------------------------- the editor


def test_rows_round_trip_through_the_page_values(demo_page):
    page = demo_page
    values = page.values(FIG1)
    assert page.rows(values) == FIG1 and page.rows(values | {page.n_rows: 2}) == FIG1[:2]
    shown = page.show_rows(FIG1[:2], "")  # what a callback writes is what the next one reads
    assert page.rows(values | shown) == FIG1[:2] and shown[page.message] == ""
    assert [shown[r.box]["visible"] for r in page.row_widgets] == [True, True] + [False] * (MAX_ROWS - 2)


def test_controls_compose_into_the_text_the_model_reads():
    rows = [Row("waves", 3, "left"), Row("walks forward", 4, "", "quickly"), Row("walks forward", 3, "", "", "happy"),
            Row("kicks", 2, "both"), Row("turns left", 2, "both"), Row("", 2)]
    said = composed_preview(rows)
    assert said[:4] == ["waves with the left hand", "walks forward quickly", "walks forward happily",
                        "kicks with both feet"]
    assert said[4].startswith("⚠ Row 5:") and "both" in said[4]
    assert said[5] == ""  # an empty row is not yet an error in the preview


@pytest.mark.parametrize("row, words", [
    (Row("", 3), ["Row 1", "empty"]),
    (Row("   ", 3), ["Row 1", "empty"]),
    (Row("walks", 0), ["Row 1", "positive"]),
    (Row("walks", -2), ["Row 1", "positive"]),
    (Row("walks", "three"), ["Row 1", "number of seconds", "three"]),
    (Row("walks", ""), ["Row 1", "number of seconds"]),
    (Row("walks", None), ["Row 1", "number of seconds"]),
    (Row("walks", "nan"), ["Row 1", "positive"]),
    (Row("walks", "inf"), ["Row 1", "positive"]),
    (Row("walks", 1e9), ["Row 1", "outside", "split"]),
    (Row("walks", 0.1), ["Row 1", "outside"]),
    (Row("w" * 301, 3), ["Row 1", "301 characters"]),
    (Row("marche en avant, très vite", 3), ["Row 1", "è", "plain English"]),
    (Row("walks 🚶", 3), ["Row 1", "plain English"]),
])
def test_each_bad_row_gets_one_clear_message(row, words, demo_page):
    with pytest.raises(EmsError) as e:
        check_rows([row])
    for w in words:
        assert w in str(e.value)
    out = app.on_generate(demo_page, None, _values(demo_page, [row]))
    message = out[demo_page.message]
    assert all(w in message for w in words) and message.startswith("⚠") and set(out) == {demo_page.message}


def test_timeline_limits():
    with pytest.raises(EmsError, match="empty"):
        check_rows([])
    with pytest.raises(EmsError, match=f"more than this page's {MAX_ROWS}"):
        check_rows([Row("walks", 1)] * (MAX_ROWS + 1))
    with pytest.raises(EmsError, match="add up to 63 s"):
        check_rows([Row("walks", 9)] * 7)
    assert len(check_rows([Row("walks", 10)] * 6)) == 6  # exactly at the 60 s limit


def test_add_remove_and_move_rows():
    rows, note = add_row(FIG1)
    assert len(rows) == 5 and rows[-1].text == "" and note == ""
    full = [Row(f"walks {i}", 1) for i in range(MAX_ROWS)]
    same, note = add_row(full)
    assert same == full and f"at most {MAX_ROWS}" in note
    rows, _ = remove_row(FIG1, 1)
    assert [r.text for r in rows] == [FIG1[0].text, FIG1[2].text, FIG1[3].text]
    assert remove_row(FIG1[:1], 0) == (FIG1[:1], "⚠ The timeline needs at least one row.")
    moved = move_row(FIG1, 1, -1)
    assert moved[0] == FIG1[1] and moved[1] == FIG1[0] and moved[2:] == FIG1[2:]
    assert move_row(FIG1, 0, -1) == FIG1 and move_row(FIG1, 3, +1) == FIG1  # at the ends: nothing moves


def test_editor_callbacks_return_the_whole_page(demo_page):
    page = demo_page
    out = app.on_move(page, 1, +1, page.values(FIG1))
    assert out[page.n_rows] == 4 and page.rows(out) == move_row(FIG1, 1, +1)
    assert [out[r.box]["visible"] for r in page.row_widgets] == [True] * 4 + [False] * (MAX_ROWS - 4)
    assert app.on_add(page, page.values(FIG1))[page.n_rows] == 5
    assert app.on_remove(page, 0, page.values(FIG1))[page.n_rows] == 3
    for name in EXAMPLES:
        check_rows(page.rows(app.on_example(page, name)))  # every example is valid
    out = app.on_example(page, "no such example")
    assert "Unknown example" in out[page.message] and set(out) == {page.message}  # the page is left as it was
    said = app.on_refresh(page, None, page.values(FIG1))
    assert said[page.row_widgets[1].said] == "waves with the left hand" and said[page.plot] is not None
    assert json.loads(open(said[page.save]).read())["texts"][1] == "waves with the left hand"
    assert app.on_refresh(page, None, page.values([Row("walks", -1)]))[page.save] is None  # no file for a bad row


def test_every_edit_refreshes_through_one_listener_so_the_last_edit_wins(demo_app, demo_page):
    # one "always last" listener for all the fields (and one queue for the refreshes after the
    # buttons): a refresh started by an earlier edit to one field cannot land after a later
    # edit's to another and leave, say, a stale "give its end" under a whole "while" row
    refreshes = [f for f in demo_app.fns.values() if getattr(f.fn, "func", None) is app.on_refresh]
    on_change = [f for f in refreshes if len(f.targets) > 1]
    assert len(on_change) == 1 and on_change[0].trigger_mode == "always_last"
    fields = {c._id for c in (demo_page.timeline_inputs() - {demo_page.n_rows}) | demo_page.constraint_inputs()}
    assert {block for block, event in on_change[0].targets if event == "change"} == fields
    assert {c._id for t in demo_page.track_widgets for c in t.fields} <= {
        block for block, event in on_change[0].targets if event == "blur"}
    assert {f.concurrency_id for f in refreshes} == {"refresh"}


def test_the_model_queue_makes_as_many_generations_at_a_time_as_asked(demo_app):
    """Generate, ↻ and the API share one queue, GENERATIONS at a time (benchmarks/demo_concurrency.py
    chose it), or as many as ``generations`` asks."""
    def limits(built):
        events = [f for f in built.fns.values() if f.concurrency_id == "model"]
        assert len(events) == 2 + MAX_ROWS  # Generate, each row's ↻, the API
        return {f.concurrency_limit for f in events}

    assert limits(demo_app) == {app.GENERATIONS}
    assert limits(app.build_app(generations=3)) == {3}
    with pytest.raises(EmsError, match="1 to 8"):
        app.build_app(generations=0)


def test_rows_far_from_the_trained_actions_say_so(shipped_model, demo_page):
    rows = [Row("walks forward", 3), Row("sits down on a chair", 2), Row("lowers the arms", 2)]
    out = app.on_refresh(demo_page, shipped_model, demo_page.values(rows))
    said = [out[r.said] for r in demo_page.row_widgets]
    assert said[0] == "walks forward"
    assert said[1].startswith("sits down on a chair  ⚠ far from every trained action") and "closest:" in said[1]
    # close to "raises both arms" in the embedding, but the other way: said why
    assert said[2].startswith("lowers the arms  ⚠ says 'lowers' where the closest trained action says 'raises'")


def test_timeline_json_round_trip_and_the_cli_reads_it(tmp_path):
    text = timeline_json(FIG1)
    assert rows_from_json(text) == FIG1
    assert rows_from_json(text.encode()) == FIG1
    (tmp_path / "t.json").write_text(text)
    assert read_timeline(tmp_path / "t.json").actions == [(r, s) for r, s in check_rows(FIG1)]
    plain = json.dumps({"texts": ["walks forward", "waves with the left hand"], "durations": [3, 2]})
    assert rows_from_json(plain) == [Row("walks forward", 3), Row("waves with the left hand", 2)]


@pytest.mark.parametrize("data, words", [
    (b"{not json", "not valid JSON"),
    (b"\xff\xfe\x00", "not valid JSON"),
    (b"[1, 2]", "must be a JSON object"),
    (b'{"texts": ["walks"], "durations": [1, 2]}', "1 texts but 2 durations"),
    (b'{"texts": [3], "durations": [1]}', "must be text"),
    (b'{"texts": ["walks"], "durations": [-1]}', "positive"),
    (b'{"rows": [1, 2]}', "list of objects"),
    (b'{"texts": [], "durations": []}', "empty"),
])
def test_malformed_timeline_files_get_a_message(data, words, demo_page):
    with pytest.raises(EmsError, match=words):
        rows_from_json(data)
    assert words in app.on_upload(demo_page, data)[demo_page.message]


# ----------------------------------------------------------------------------- generation


@pytest.fixture(scope="module")
def fig1_result(shipped_model, tmp_path_factory):
    return generate_both(shipped_model, FIG1, seed=0, root=tmp_path_factory.mktemp("demo"))


def test_generate_both_makes_both_motions_and_their_files(fig1_result):
    res = fig1_result
    fact, full = res.factorized, res.full
    assert [s.text for s in fact.segments] == [t for t, _ in check_rows(FIG1)]
    np.testing.assert_allclose([s.end for s in fact.segments], [3.0, 6.0, 8.0, 12.0], atol=0.5 / fact.fps)
    assert abs(fact.duration - 12.0) < 0.1 and abs(full.duration - 12.0) < 0.1
    assert res.description.startswith("The person firstly walks forward, then waves with the left hand")
    for which, motion in (("factorized", fact), ("full", full)):
        glb, bvh, npz = res.files(which)
        gltf, _ = read_glb(open(glb, "rb").read())
        assert gltf["animations"][0]["channels"]
        assert open(bvh).read(9) == "HIERARCHY"
        np.testing.assert_allclose(load_npz(npz).joints, motion.joints, atol=1e-5)
    assert set(res.seconds) == {"factorized", "full", "files"}


def test_the_left_wave_raises_the_left_wrist(fig1_result):
    """What the page shows does what the row says: during 'waves with the left hand' the left
    wrist is higher than the right one."""
    from ems.skeleton import joint

    fact = fig1_result.factorized
    fps = fact.fps
    wave = slice(int(3.5 * fps), int(5.5 * fps))
    j = fact.joints[wave]
    assert (j[:, joint("left_wrist"), 1] - j[:, joint("right_wrist"), 1]).mean() > 0.2


def test_generate_callback_deterministic_repeats(shipped_model, demo_page):
    page = demo_page
    a = app.on_generate(page, shipped_model, _values(page, FIG1, seed=5, mode=app.MODES[1]))
    b = app.on_generate(page, shipped_model, _values(page, FIG1, seed=5, mode=app.MODES[1]))
    assert "Generated in" in a[page.message] and {page.factorized_3d, page.full_3d, page.last, page.floor} <= set(a)
    np.testing.assert_array_equal(a[page.last].factorized.joints, b[page.last].factorized.joints)
    glb = a[page.factorized_3d].value
    assert (glb["path"] if isinstance(glb, dict) else str(glb)).endswith("factorized.glb")
    bad = app.on_generate(page, shipped_model, _values(page, FIG1, seed="x"))
    assert "seed must be a whole number" in bad[page.message]


def test_regenerate_changes_only_that_row(shipped_model, fig1_result, tmp_path, demo_page):
    res = fig1_result
    before = res.factorized.joints.copy(), res.full.joints.copy()
    new_res, note = regenerate_row(shipped_model, res, FIG1, 2, seed=7, root=tmp_path)
    new = new_res.factorized
    a, b = res.factorized.features(shipped_model.transform), new.features(shipped_model.transform)
    assert a.shape == b.shape
    changed = np.flatnonzero(np.abs(a - b).max(1) > 0)
    fps, P = new.fps, shipped_model.cfg.window
    start, end = round(6.0 * fps), round(8.0 * fps)
    assert changed.min() >= start - P and changed.max() < end + P and len(changed) > 0
    np.testing.assert_array_equal(new.joints[: start - P], res.factorized.joints[: start - P])
    assert "Row 3 regenerated" in note and "every other frame is identical" in note
    assert new_res.full is res.full  # the full-description side is not touched
    np.testing.assert_array_equal(res.factorized.joints, before[0])  # nor is the result it started from
    np.testing.assert_array_equal(res.full.joints, before[1])
    # another row edited since Generate: refused, with a way out
    edited = list(FIG1)
    edited[0] = Row("runs forward", 3)
    with pytest.raises(EmsError, match="Rows other than row 3 changed"):
        regenerate_row(shipped_model, res, edited, 2)
    with pytest.raises(EmsError, match="Generate first"):
        regenerate_row(shipped_model, None, FIG1, 2)
    # the row itself may change: a new text and duration
    changed_row = list(FIG1)
    changed_row[2] = Row("walks and turns right", 2.5)
    new_res, note = regenerate_row(shipped_model, res, changed_row, 2, seed=7, root=tmp_path)
    assert new_res.factorized.segments[2].text == "walks and turns right" and "later" in note
    page = demo_page
    out = app.on_regenerate(page, shipped_model, 2, _values(page, FIG1, last=res))
    assert "Row 3 regenerated" in out[page.message] and "(seed 1000)" in out[page.message]
    assert page.full_3d not in out  # the full-description side is left as it is on the page too
    out = app.on_regenerate(page, shipped_model, 2, _values(page, FIG1, last=None))
    assert "Generate first" in out[page.message]


def test_video_callbacks_make_the_quick_look_then_the_mp4_downloads(fig1_result, demo_page):
    page = demo_page
    video = app.on_preview(page, fig1_result)[page.video]
    files = app.on_video_files(page, fig1_result)
    fact_files, full_files = files[page.factorized_files], files[page.full_files]
    assert video.endswith("both.mp4") and open(video, "rb").read(12)[4:8] == b"ftyp"
    for files, stem in ((fact_files, "factorized"), (full_files, "full")):
        assert [Path(f).name for f in files] == [f"{stem}.{ext}" for ext in ("glb", "bvh", "npz", "mp4")]
        assert all(Path(f).stat().st_size > 1000 for f in files)
        assert open(files[-1], "rb").read(12)[4:8] == b"ftyp"  # the download is a real mp4
    from ems.views.mesh import unavailable

    if unavailable() is None:  # the downloads show shaded bodies on a checkered floor, the quick look sticks
        import imageio.v3 as iio

        def grey_share(path):
            frame = iio.imread(path, index=5)[:300]  # the picture, above the timeline
            return float((frame.max(-1) < 200).mean())

        assert grey_share(fact_files[-1]) > 0.2 > grey_share(video)


def test_api_generate_and_its_errors(shipped_model):
    import gradio as gr

    fact, full, info = app.api_generate(shipped_model, timeline_json(FIG1), 0, True)
    assert fact.endswith("factorized.glb") and full.endswith("full.glb")
    assert info["durations"] == [3.0, 3.0, 2.0, 4.0] and info["frames"]["factorized"] == 150
    with pytest.raises(gr.Error, match="not valid JSON"):
        app.api_generate(shipped_model, "{", 0, True)


def test_an_unexpected_failure_is_a_message_not_a_traceback(capsys, demo_page):
    out = app.on_generate(demo_page, "not a model", _values(demo_page, FIG1))
    message = out[demo_page.message]
    assert message.startswith("⚠") and "Something went wrong inside the demo" in message and len(out) == 1


def test_the_demo_keeps_a_bounded_number_of_results(tmp_path):
    """Each click writes a fresh folder; only the newest KEEP_RESULTS stay (the oldest go first),
    and the start-up example and saved timelines are left alone."""
    import os
    import time

    from ems.demo.results import KEEP_RESULTS, results_root, work_folder

    root = results_root(tmp_path)
    (root / "timelines").mkdir(parents=True)
    example = root / "example-1234"
    example.mkdir()
    made = []
    for k in range(KEEP_RESULTS + 10):
        made.append(work_folder(tmp_path))
        (made[-1] / "factorized.glb").write_bytes(b"x")
    now = time.time()
    for k, folder in enumerate(made[-KEEP_RESULTS:]):  # those still there, a second apart in click order
        os.utime(folder, (now - 100 + k, now - 100 + k))
    work_folder(tmp_path)
    kept = sorted(p for p in root.iterdir() if len(p.name) == 32)
    assert len(kept) == KEEP_RESULTS
    assert not any(f.exists() for f in made[:11]) and all(f.exists() for f in made[11:])
    assert example.is_dir() and (root / "timelines").is_dir()


def test_saved_timelines_are_bounded(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    for k in range(app.KEEP_TIMELINES + 5):
        path = app.saved_timeline([Row("walks forward", 1 + k / 100)])
    files = list((tmp_path / "ems-demo" / "timelines").glob("timeline-*.json"))
    assert len(files) == app.KEEP_TIMELINES and str(path) in map(str, files)
    assert json.loads(open(path).read())["durations"] == [1 + (app.KEEP_TIMELINES + 4) / 100]


def test_a_model_still_loading_is_waited_for_and_a_failed_one_is_a_message(shipped_model, tmp_path, demo_page):
    from ems.demo.loading import DemoModel

    ready = DemoModel(shipped_model)
    assert ready.get() is shipped_model and ready.current() is shipped_model
    with pytest.raises(EmsError, match="not an ems checkpoint"):
        DemoModel(checkpoint=tmp_path)  # checked at once, before anything is served
    (tmp_path / "config.json").write_text(json.dumps(shipped_model.meta))
    from safetensors.numpy import save_file

    save_file({"x": np.zeros(3, np.float32)}, str(tmp_path / "model.safetensors"))  # valid, but not these weights
    slot = DemoModel(checkpoint=tmp_path)
    assert slot.current() is None
    slot.start(warm=False).join(120)
    with pytest.raises(EmsError, match="does not match its config"):
        slot.get(timeout=1)
    out = app.on_generate(demo_page, slot, _values(demo_page, FIG1))
    assert "does not match its config" in out[demo_page.message]


def _rig_bytes(tmp_path) -> bytes:
    import dataclasses

    from ems.data.bvh import read_bvh, write_bvh

    from .conftest import clip_path
    from benchmarks.skeletons import CONVENTIONS, renamed, z_up

    from .test_humanoid import CLIP

    b = z_up(renamed(read_bvh(clip_path(CLIP)), CONVENTIONS["Unreal"]))
    b = dataclasses.replace(b, rotations=b.rotations[:1], positions=b.positions[:1])
    return write_bvh(tmp_path / "character.bvh", b).read_bytes()


def test_a_rig_upload_adds_the_motions_on_it_to_the_downloads(fig1_result, tmp_path, bandai_dir, demo_page):
    from ems.data.bvh import read_bvh

    page = demo_page
    data = _rig_bytes(tmp_path)
    out = app.on_rig(page, data, fig1_result)
    rig, fact_files, full_files = out[page.rig], out[page.factorized_files], out[page.full_files]
    assert "Rig read (22 joints)" in out[page.message]
    for files, stem in ((fact_files, "factorized"), (full_files, "full")):
        on_rig = [f for f in files if f.endswith(f"{stem}_on_your_rig.bvh")]
        assert on_rig and read_bvh(on_rig[0]).names[:3] == ["root", "pelvis", "spine_01"]
    # a generation after the upload writes its motions on the rig too
    fact_again = app.on_rig_files(page, fig1_result, rig)[page.factorized_files]
    assert any(f.endswith("factorized_on_your_rig.bvh") for f in fact_again)
    # bytes that are not a humanoid BVH: one message, nothing else changes
    out = app.on_rig(page, b"HIERARCHY\nROOT x\n{\n", fig1_result)
    assert "the uploaded rig, line 3: the hierarchy ends before its joints are closed" in out[page.message]
    out = app.on_rig(page, b"", fig1_result)
    assert "empty" in out[page.message] and set(out) == {page.message}


# ----------------------------------------------------------------------------- "while" rows (ems.tracks)

WALK_TURN = 'Walk and turn while waving (a "while" row)'


def test_while_rows_layer_a_gesture_and_join_the_paragraph(shipped_model, tmp_path, demo_page):
    from ems.demo.timeline import TrackRow, example_tracks, timeline_from_json
    from ems.skeleton import joint

    page = demo_page
    rows, tracks = [Row(*r) for r in EXAMPLES[WALK_TURN]], example_tracks(WALK_TURN)
    out = app.on_example(page, WALK_TURN)  # the example sets the while rows too
    assert page.tracks(out)[:2] == [TrackRow(t.text, str(t.start), str(t.end), t.part) for t in tracks]
    values = _values(page, rows, tracks)
    res = app.on_generate(page, shipped_model, values)[page.last]
    fact = res.factorized
    assert [t.parts for t in fact.tracks] == [("left_arm",), ("right_arm",)]
    assert "walks forward while waves with the left hand" in res.description  # the full side reads the pair
    lw = fact.joints[:, joint("left_wrist"), 1]
    fps = fact.fps
    assert lw[int(1.5 * fps):int(3.5 * fps)].mean() - lw[0] > 0.3  # the hand is up while walking
    # the timeline file keeps them; opening it gives the same rows and while rows back
    said = app.on_refresh(page, None, values)
    assert said[page.while_note] == ""  # no message about the while rows
    saved = json.loads(open(said[page.save]).read())
    assert [t["text"] for t in saved["tracks"]] == [t.text for t in tracks]
    assert timeline_from_json(open(said[page.save]).read())[1][0] == \
        TrackRow("waves with the left hand", 0.5, 4.0, "left_arm")
    # a bad while row: one message under the while rows, and on Generate
    bad = _values(page, rows, [TrackRow("waves with the left hand", 8, 12, "left_arm")])
    assert "must lie within the timeline's 0-9.5 s" in app.on_refresh(page, None, bad)[page.while_note]
    msg = app.on_generate(page, shipped_model, bad)[page.message]
    assert '"while" row 1' in msg and "0-9.5 s" in msg
    missing = _values(page, rows, [TrackRow("waves", "", 2, "")])
    assert "give its start" in app.on_generate(page, shipped_model, missing)[page.message]
    # ↻ with changed while rows, on a row a while row overlaps, or changing a row's duration: the
    # while rows would be lost or moved, so generate the whole timeline again; a row clear of them: fine
    with pytest.raises(EmsError, match='"while" rows changed'):
        regenerate_row(shipped_model, res, rows, 2, tracks=[], root=tmp_path)
    with pytest.raises(EmsError, match="Row 1 overlaps the \"while\" row 'waves with the left hand'"):
        regenerate_row(shipped_model, res, rows, 0, tracks=tracks, root=tmp_path)
    clear = [Row(*r) for r in EXAMPLES[WALK_TURN]]
    one = [tracks[0]]
    res1 = generate_both(shipped_model, clear, 0, root=tmp_path, tracks=one)
    clear[2] = Row("walks forward", 2.5)
    with pytest.raises(EmsError, match="Row 3's duration changed"):
        regenerate_row(shipped_model, res1, clear, 2, tracks=one, root=tmp_path)
    clear[2] = Row("walks backward", 3)
    new, note = regenerate_row(shipped_model, res1, clear, 2, tracks=one, root=tmp_path)
    assert new.factorized.tracks == res1.factorized.tracks and "Row 3 regenerated" in note
    # the API takes the tracks of a timeline JSON and says what it layered; a track the CLI would
    # refuse is refused here too, with the same message
    _, _, info = app.api_generate(shipped_model, json.dumps(saved), 0, True)
    assert [t["parts"] for t in info["tracks"]] == [["left_arm"], ["right_arm"]]
    import gradio as gr

    for track, words in (({"text": "waves", "start": 0, "end": 2, "part": "left_arm"}, "unknown keys part"),
                         ({"start": 0, "end": 2}, "needs text"),
                         ({"text": "waves", "start": 0, "end": 2, "parts": [1]}, "unknown body part '1'")):
        with pytest.raises(gr.Error, match=words):
            app.api_generate(shipped_model, json.dumps(saved | {"tracks": [track]}), 0, True)
