"""Constraints on the timeline (ems.constraints): their checks and JSON form, the exact
correction on small hand-made motions, the command line's forms, the floor plan's pixel map,
and, with the shipped model, the latent search and the whole generation meeting them."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ems.constraints import (KeyPose, Loop, MAX_GROUND_SPEED, Reach, RootPath, Waypoint, as_constraint,
                             check_constraints, key_pose_from_joints, key_pose_from_motion, to_json)
from ems.constraints.arguments import parse_key_pose, parse_reach, parse_waypoint, read_constraint, read_path
from ems.constraints.exact import (at_time, bump, close_loop, errors, follow_root, hold_key_poses, reach_targets,
                                   repeated, seam)
from ems.errors import EmsError
from ems.motion import Motion
from ems.rotations import rot_y
from ems.skeleton import DEFAULT_SKELETON, NUM_JOINTS, joint

FPS = 12.5


def standing(seconds: float = 6.0, speed: float = 0.0) -> Motion:
    """The rest pose (arms out), its feet on the floor, moving up +z at ``speed`` m/s."""
    F = int(round(seconds * FPS))
    rotations = np.broadcast_to(np.eye(3), (F, NUM_JOINTS, 3, 3)).copy()
    rest = DEFAULT_SKELETON.rest_joints()
    root = np.zeros((F, 3))
    root[:, 1] = -rest[:, 1].min()
    root[:, 2] = speed * np.arange(F) / FPS
    return Motion(rotations, root, fps=FPS)


def raised_arm(time: float) -> KeyPose:
    """A key pose of the rest pose with the left arm swung down to the side."""
    m = standing(1.0)
    rot = m.rotations.copy()
    rot[:, joint("left_shoulder")] = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    return key_pose_from_motion(Motion(rot, m.root, fps=FPS), 0, time)


# -- checks ---------------------------------------------------------------------------------------
def test_each_impossible_request_gets_one_clear_message():
    cases = [
        ([Waypoint(7.0, 0, 1)], "outside the timeline's 0-6 s"),
        ([Waypoint(2.0, 0, 30)], f"faster than a person runs ({MAX_GROUND_SPEED:g} m/s)"),
        ([Waypoint(1.0, 0, 5), Waypoint(1.5, 0, 12)], "constraint 2 (waypoint at 1.5 s) is 7.0 m from constraint 1"),
        ([Waypoint(0.0, 1, 0)], "a waypoint at 0 s must be at x = z = 0"),
        ([RootPath(((0, 0, 0), (2, 0, 1), (1, 0, 2)))], "the path's times must increase"),
        ([Reach(1.0, "left_wrist", (0, 3.5, 0))], "out of a body's reach"),
        ([Reach(1.0, "right_ankle", (0, -0.2, 0))], "out of a body's reach"),
        ([Reach(0.5, "left_wrist", (6, 1, 0))], "faster than a person runs"),
        ([Loop(), Loop()], "one loop at most"),
        ([raised_arm(2.0), key_pose_from_motion(standing(1), 0, 2.02)], "put them further apart in time"),
        (["waypoint"], 'must be an object with a "type"'),
        ([{"type": "waypoint", "time": 1, "x": 0}], 'needs "x" and "z"'),
        ([{"type": "waypoint", "time": 1, "x": 0, "z": 1, "speed": 2}], "unknown keys speed"),
        ([{"type": "reach", "time": 1, "joint": "left_elbow", "position": [0, 1, 0]}], "unknown joint 'left_elbow'"),
        ([{"type": "path", "points": [[0, 0, 0]]}], "at least two [t, x, z]"),
        ([{"type": "key_pose", "time": 1, "joints": [[0, 1, 0]] * 3}], "needs 22 joint positions"),
        ([{"type": "waypoint", "time": "soon", "x": 0, "z": 1}], "time must be a number"),
    ]
    for constraints, message in cases:
        with pytest.raises(EmsError) as e:
            check_constraints(constraints, 6.0)
        assert message in str(e.value), (constraints, str(e.value))
    # what a body can do passes: 10 m in 4 s, a wrist above the head, key poses a second apart
    ok = check_constraints([Waypoint(4.0, 0, 10), Reach(5.0, "left_wrist", (0, 1.7, 10.2)), raised_arm(1.0),
                            key_pose_from_motion(standing(1), 0, 2.0), Loop()], 6.0)
    assert len(ok) == 5


def test_every_constraint_survives_its_json_form():
    rest = DEFAULT_SKELETON.rest_joints() + np.array([1.0, 0.9, 2.0])
    items = [Waypoint(1.0, 0.5, 1.0, 45.0), Waypoint(2.0, 0, 2), RootPath(((0, 0, 0), (1.0, 0.2, 1.1))),
             Reach(2.5, "right_wrist", (0.1, 1.2, 0.4)), Loop(), raised_arm(3.0), key_pose_from_joints(rest, 4.0)]
    back = [as_constraint(d) for d in json.loads(json.dumps(to_json(items)))]
    for a, b in zip(items, back):
        if isinstance(a, KeyPose):
            np.testing.assert_allclose(b.rotations, a.rotations, atol=1e-5)
            assert b.height == pytest.approx(a.height, abs=1e-6) and b.time == a.time
            assert (b.placed is None) == (a.placed is None)
        else:
            assert a == b


def test_a_key_pose_from_joint_positions_is_placed_where_they_are():
    turned = (DEFAULT_SKELETON.rest_joints() @ rot_y(math.radians(90)).T) + np.array([1.0, 0.95, 2.0])
    k = key_pose_from_joints(turned, 1.0)
    assert k.placed == pytest.approx((1.0, 2.0, 90.0), abs=1e-6)
    np.testing.assert_allclose(k.joints - k.joints[0], (turned - turned[0]) @ rot_y(math.radians(-90)).T, atol=1e-6)


# -- the exact correction -------------------------------------------------------------------------
def test_bump_and_at_time_by_hand():
    np.testing.assert_allclose(bump(5, 2, 2.0), [0, 0.5, 1, 0.5, 0])
    values = np.array([[0.0], [1.0], [4.0]])
    assert at_time(values, 0.04, 12.5)[0] == pytest.approx(0.5)  # halfway between frames 0 and 1
    assert at_time(values, 99.0, 12.5)[0] == 4.0  # past the end: the last frame


def test_the_root_goes_through_every_waypoint_and_turns_with_its_path():
    walk = standing(8.0, speed=1.0)
    moved, speed = follow_root(walk, [Waypoint(4.0, 1.0, 4.0), Waypoint(8.0, 2.0, 8.0, facing=40.0)])
    e = errors(moved, [Waypoint(4.0, 1.0, 4.0), Waypoint(8.0, 2.0, 8.0, facing=40.0)])
    assert e[0]["error"] < 1e-6 and e[1]["error"] < 1e-6 and e[1]["facing_error"] < 0.5
    assert np.allclose(moved.root[0], walk.root[0])  # the start stays where it was
    accel = np.diff(moved.root[:, [0, 2]], 2, axis=0) * FPS ** 2
    assert np.abs(accel).max() < 0.5  # one smooth spline, no kink at a waypoint
    # moving, the body faces where its new path goes (atan2(dx, dz) of the path), before the last facing
    k = int(2.0 * FPS)
    d = moved.root[k + 1, [0, 2]] - moved.root[k - 1, [0, 2]]
    assert moved.heading[k] == pytest.approx(math.atan2(d[0], d[1]), abs=0.03)
    assert speed == pytest.approx(np.linalg.norm(np.gradient(moved.root[:, [0, 2]] - walk.root[:, [0, 2]], axis=0),
                                                 axis=-1).max() * FPS, rel=0.05)


def test_a_key_pose_is_held_at_its_frame_and_eased_in_and_out():
    body = standing(4.0)
    key = raised_arm(2.0)
    held = hold_key_poses(body, [key])
    k = int(2.0 * FPS)
    np.testing.assert_allclose(held.rotations[k], key.rotations, atol=1e-9)
    assert errors(held, [key])[0]["error"] < 1e-6
    far = slice(0, k - int(0.5 * FPS))
    np.testing.assert_allclose(held.rotations[far], body.rotations[far], atol=1e-12)
    arm = held.joints[:, joint("left_wrist"), 1]
    assert np.all(np.diff(arm[far.stop - 1:k + 1]) <= 1e-9)  # on its way down, no overshoot


def test_a_reach_target_puts_the_wrist_there_and_moves_nothing_else():
    body = standing(3.0)
    start = body.joints[0, joint("right_wrist")]
    target = (start[0] + 0.15, start[1] + 0.2, start[2] + 0.15)
    out = reach_targets(body, [Reach(1.5, "right_wrist", target)])
    k = int(round(1.5 * FPS))
    assert np.linalg.norm(out.joints[k, joint("right_wrist")] - target) < 1e-3
    others = [j for j in range(NUM_JOINTS) if j not in (joint("right_elbow"), joint("right_wrist"))]
    np.testing.assert_allclose(out.joints[:, others], body.joints[:, others], atol=1e-9)
    np.testing.assert_allclose(out.joints[0], body.joints[0], atol=1e-12)  # outside its half second


def test_closing_a_loop_makes_its_last_frames_lead_into_its_first():
    rng = np.random.default_rng(0)
    F = 40
    f = np.cumsum(rng.normal(0, 0.02, (F, 136)), axis=0)
    closed = close_loop(f, FPS)
    L = int(round(1.0 * FPS))
    np.testing.assert_array_equal(closed[:F - L], f[:F - L])  # only the last second bends
    start = f[0].copy()
    start[1:4] = f[1, 1:4]
    step = f[1] - start
    np.testing.assert_allclose(closed[-1], start - step, atol=1e-12)  # one step before the first frame
    np.testing.assert_allclose(closed[-1] - closed[-2], step, atol=1e-12)  # at the first frames' velocity
    before = rng.normal(size=(2, 136))
    legs = [10, 11]
    only = close_loop(f, FPS, columns=legs, before=before)
    np.testing.assert_allclose(only[-1, legs], before[1, legs], atol=1e-12)
    np.testing.assert_array_equal(np.delete(only, legs, axis=1), np.delete(f, legs, axis=1))


def test_a_seam_is_measured_on_the_loop_played_twice():
    walk = standing(4.0, speed=1.0)
    twice = repeated(walk)
    assert twice.num_frames == 2 * walk.num_frames
    assert twice.root[-1, 2] == pytest.approx(2 * walk.root[-1, 2] + 1 / FPS, abs=1e-6)  # the repeat walks on
    s = seam(walk)
    assert s["joint_jump"] < 1e-9 and s["velocity_jump"] < 1e-6  # a steady glide repeats without a seam


# -- the command line's forms ---------------------------------------------------------------------
def test_the_command_line_forms(tmp_path):
    assert parse_waypoint("8:-3:5:-90") == Waypoint(8.0, -3.0, 5.0, -90.0)
    assert parse_waypoint("4:0:5") == Waypoint(4.0, 0.0, 5.0)
    assert parse_reach("2:left_hand:0.1:1.5:0.4") == Reach(2.0, "left_wrist", (0.1, 1.5, 0.4))
    csv = tmp_path / "p.csv"
    csv.write_text("t,x,z\n0,0,0\n# a comment\n2, 0.5, 2\n4;1;4\n")
    assert read_path(csv) == RootPath(((0.0, 0.0, 0.0), (2.0, 0.5, 2.0), (4.0, 1.0, 4.0)))
    js = tmp_path / "p.json"
    js.write_text(json.dumps({"points": [[0, 0, 0], [3, 1, 2]]}))
    assert read_path(js).points == ((0, 0, 0), (3, 1, 2))
    from ems.export import save_npz

    save_npz(tmp_path / "pose.npz", Motion(raised_arm(0).rotations[None].repeat(3, 0), np.tile([[0, 0.95, 0]], (3, 1)),
                                          fps=FPS))
    k = parse_key_pose(f"2.5:{tmp_path / 'pose.npz'}#1")
    assert k.time == 2.5 and k.source == "pose.npz#1"
    np.testing.assert_allclose(k.rotations, raised_arm(0).rotations, atol=1e-5)
    k2 = read_constraint({"type": "key_pose", "time": 1, "file": "pose.npz", "frame": 2}, base=tmp_path)
    np.testing.assert_allclose(k2.rotations, k.rotations, atol=1e-9)
    for bad, message in [(lambda: parse_waypoint("4:0"), "--waypoint needs T:X:Z[:FACING]"),
                         (lambda: parse_waypoint("a:0:1"), "the time must be a number"),
                         (lambda: parse_reach("1:nose:0:1:0"), "unknown joint 'nose'"),
                         (lambda: parse_key_pose("3:pose.npz"), "--key-pose needs T:FILE#FRAME"),
                         (lambda: parse_key_pose(f"3:{tmp_path / 'pose.npz'}#9"), "frame 9 is not one of them"),
                         (lambda: read_path(tmp_path / "none.csv"), "no such file"),
                         (lambda: read_path(csv.with_name("q.csv")) if csv.with_name("q.csv").write_text("0,0,0\n1,2\n")
                          else None, "line 2: '1,2' is not three numbers")]:
        with pytest.raises(EmsError, match=message.replace("[", "\\[").replace("]", "\\]").replace("(", "\\(")
                           .replace(")", "\\)")):
            bad()


def test_the_floor_plan_maps_a_click_back_to_the_floor():
    from ems.views.plan import plan_image

    walk = standing(4.0, speed=1.0)
    image, (axes,) = plan_image([walk], [Waypoint(2.0, 1.0, 2.0)])
    assert image.ndim == 3 and image.shape[2] == 3
    x, z = axes.floor((axes.left + axes.right) / 2, (axes.top + axes.bottom) / 2)
    assert x == pytest.approx((axes.x_left + axes.x_right) / 2) and z == pytest.approx((axes.z_top + axes.z_bottom) / 2)
    assert axes.x_left > axes.x_right  # a view from above: +x (the start's left) to the left
    assert axes.z_top > axes.z_bottom  # forward up the page
    # the pixel of the waypoint's ring is red, the drawn path is grey where the body walked
    col = axes.left + (1.0 - axes.x_left) / (axes.x_right - axes.x_left) * (axes.right - axes.left)
    row = axes.top + (2.0 - axes.z_top) / (axes.z_bottom - axes.z_top) * (axes.bottom - axes.top)
    ring = image[int(row) - 12:int(row) + 12, int(col) - 12:int(col) + 12].reshape(-1, 3).astype(int)
    assert ((ring[:, 0] > 180) & (ring[:, 1] < 90)).any()


# -- with the model ---------------------------------------------------------------------------------
WALKS = [("walks forward", 4.0)] * 3


def test_the_search_and_the_correction_meet_waypoints_and_a_dense_path(shipped_model):
    corner = [Waypoint(4, 0, 4.8), Waypoint(8, -4.8, 4.8, -90.0), Waypoint(12, -9.6, 4.8)]
    free = shipped_model.generate(WALKS, seed=1)
    m = shipped_model.generate(WALKS, seed=1, constraints=corner)
    report = m.generation["constraints"]
    assert report["search"]["loss_after"] < 0.5 * report["search"]["loss_before"]
    assert all(e["error"] < 0.01 for e in report["after"])
    assert report["after"][1]["facing_error"] < 3.0
    assert m.segments == free.segments and m.num_frames == free.num_frames
    t = np.linspace(0, 12, 49)
    circle = RootPath(tuple((float(s), float(2 - 2 * np.cos(s * np.pi / 6)), float(2 * np.sin(s * np.pi / 6)))
                            for s in t))
    c = shipped_model.generate(WALKS, seed=1, constraints=[circle]).generation["constraints"]["after"][0]
    assert c["error"] < 0.03 and c["p95"] < 0.06
    # unconstrained generation is what it was (the golden outputs check the numbers)
    np.testing.assert_array_equal(shipped_model.generate(WALKS, seed=1).joints, free.joints)


def test_a_key_pose_a_reach_target_and_a_loop_from_the_model(shipped_model):
    from ems.metrics import foot_skating

    source = shipped_model.generate([("raises both hands", 3.0)], seed=3)
    key = key_pose_from_motion(source, 25, 4.5)
    m = shipped_model.generate([("walks forward", 3.0), ("raises both hands", 3.0)], seed=0, constraints=[key])
    assert m.generation["constraints"]["after"][0]["error"] < 0.02
    wave = [("waves with the right hand", 4.0)]
    r = shipped_model.generate(wave, seed=0, constraints=[Reach(2.0, "right_wrist", (-0.25, 1.45, 0.45))])
    assert r.generation["constraints"]["after"][0]["error"] < 0.01 and not r.generation["constraints"]["warnings"]
    for text in ("walks forward", "waves with the right hand"):
        loop = shipped_model.generate([(text, 4.0)], seed=0, constraints=[Loop()])
        s = loop.generation["constraints"]["after"][0]
        assert s["joint_jump"] <= 1.5 * s["step_median"] + 0.005 and s["velocity_jump"] <= s["velocity_change_p95"]
        assert foot_skating(loop.joints, loop.fps) < 0.15
    with pytest.raises(EmsError, match="editing one action alone would not keep"):
        shipped_model.regenerate(m, 0, text="walks forward")
    # the full-description side meets the same constraints
    full = shipped_model.generate_full("a person walks forward", 6.0, constraints=[Waypoint(6.0, 1.0, 6.0)])
    assert full.generation["constraints"]["after"][0]["error"] < 0.01


def test_constraints_on_the_command_line_and_in_the_json_timeline(shipped_model, tmp_path, capsys):
    from ems.cli import main
    from ems.export import load_motion

    from .conftest import SHIPPED

    base = ["generate", "--checkpoint", str(SHIPPED), "--action", "walks forward:4", "--action", "walks forward:4"]
    assert main([*base, "--waypoint", "4:0:4.5", "--waypoint", "8:-3:7:-45", "--out", str(tmp_path / "a.npz")]) == 0
    out = capsys.readouterr().out
    assert "constraints: 1 waypoint 0.0 cm; 2 waypoint 0.0 cm 0.0°" in out
    a = load_motion(tmp_path / "a.npz")
    assert np.linalg.norm(a.root[-1, [0, 2]] - [-3, 7]) < 0.05  # at 30 fps, the last frame is 8 s - 1/30
    timeline = tmp_path / "t.json"
    timeline.write_text(json.dumps({"texts": ["walks forward", "walks forward"], "durations": [4, 4],
                                    "constraints": [{"type": "waypoint", "time": 4, "x": 0, "z": 4.5},
                                                    {"type": "waypoint", "time": 8, "x": -3, "z": 7, "facing": -45}]}))
    assert main(["generate", "--checkpoint", str(SHIPPED), "--json", str(timeline), "--out", str(tmp_path / "b.npz")]) == 0
    np.testing.assert_allclose(load_motion(tmp_path / "b.npz").joints, a.joints, atol=1e-5)
    capsys.readouterr()
    for bad, message in [(["--waypoint", "2:0:40"], "faster than a person runs"),
                         (["--waypoint", "9:0:4"], "outside the timeline's 0-8 s"),
                         (["--reach", "1:left_knee:0:1:0"], "unknown joint 'left_knee'"),
                         (["--path", str(tmp_path / "none.csv")], "no such file")]:
        assert main([*base, *bad, "--out", str(tmp_path / "bad.npz")]) == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "bad.npz").exists()


def test_the_demo_takes_waypoints_a_key_pose_and_a_loop_for_both_sides(shipped_model, demo_page):
    import gzip
    from types import SimpleNamespace

    from ems.demo import app
    from ems.demo.placing import click_on_floor, waypoints_from_table
    from ems.demo.timeline import Row, constraints_from_json, timeline_json

    from .conftest import clip_path

    rows = [Row("a person walks forward", 4), Row("walks forward", 4)]
    page = demo_page
    data = gzip.decompress(clip_path("dataset-2_raise-up-both-hands_active_086").read_bytes())
    added = app.on_key_pose(page, data, 40, 6.0, [])
    keys, listed = added[page.keys], added[page.key_list]
    assert "uploaded .bvh#40 at 6 s" in listed and "held at 6 s" in added[page.message]
    table = [[4, 0, 4.5, ""], [8, -3, 6, -90]]
    settings = dict(seed=0, mode=app.MODES[0], plant=True)
    values = page.values(rows, (), table, True, keys, **settings)
    out = app.on_generate(page, shipped_model, values)
    res, image, maps, message = out[page.last], out[page.floor], out[page.floor_maps], out[page.message]
    for motion in (res.factorized, res.full):  # both sides meet the same constraints
        after = motion.generation["constraints"]["after"]
        assert [e["kind"] for e in after] == ["waypoint", "waypoint", "key_pose", "loop"]
        assert after[0]["error"] < 0.01 and after[1]["error"] < 0.01 and after[2]["error"] < 0.02
    assert "Constraints, factorized: 1 waypoint" in message and "Constraints, full description" in message
    assert image.shape[2] == 3 and len(maps) == 2
    # a click on the floor view adds a waypoint there; outside the plots it says so
    m = maps[0]
    col = m.left + (-1.0 - m.x_left) / (m.x_right - m.x_left) * (m.right - m.left)
    row = m.top + (2.0 - m.z_top) / (m.z_bottom - m.z_top) * (m.bottom - m.top)
    assert click_on_floor(maps, col, row) == pytest.approx((-1.0, 2.0), abs=1e-6)
    clicked = app.on_floor_click(page, maps, 2.0, table, SimpleNamespace(index=[col, row]))
    added, note = clicked[page.table], clicked[page.message]
    assert waypoints_from_table(added)[0] == Waypoint(2.0, -1.0, 2.0)
    assert "outside" not in note and "Waypoint added" in note
    outside = app.on_floor_click(page, maps, 2.0, table, SimpleNamespace(index=[0, 0]))
    assert "Click inside one of the floor plots" in outside[page.message] and page.table not in outside
    # the saved timeline keeps them and opening it gives them back; one row of a constrained motion is not redone
    text = timeline_json(rows, (), waypoints_from_table(table) + keys)
    back = constraints_from_json(text)
    assert back[:2] == waypoints_from_table(table) and np.allclose(back[2].rotations, keys[0].rotations, atol=1e-5)
    redo = app.on_regenerate(page, shipped_model, 1, values | {page.last: res})
    assert "would not keep" in redo[page.message]
    bad = app.on_generate(page, shipped_model, page.values(rows, (), [[4, 0, ""]], False, [], **settings))
    assert "Waypoint row 1: give its time (s), x and z" in bad[page.message]
    bad = app.on_generate(page, shipped_model, page.values(rows, (), [[2, 0, 40]], False, [], **settings))
    assert "Waypoint row 1 (waypoint at 2 s) is 40.0 m from the start" in bad[page.message]
    assert "faster than a person" in bad[page.message]


def test_the_one_number_parser():
    from ems.limits import is_number, number

    assert number("2.5", "the start", "seconds") == 2.5 and number(3, "x") == 3.0
    for bad, message in [("soon", "the start must be a number of seconds, got 'soon'"),
                         ("inf", "the start must be a finite number of seconds, got 'inf'"),
                         (None, "the start must be a number of seconds, got None")]:
        with pytest.raises(EmsError, match=message):
            number(bad, "the start", "seconds")
    assert is_number("-0.5") and not is_number("left_arm") and not is_number("nan")
