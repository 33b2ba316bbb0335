"""ems.tracks: actions layered over body parts while the main timeline plays. The easing weights
and the layering of features by small hand-computed cases (no model); the checks of a track
list; then the shipped model: outside a track's parts nothing changes, inside them the track's
own motion plays, the edges stay smooth; the command line, the JSON timeline and the .npz."""
from __future__ import annotations

import json

import numpy as np
import pytest

from ems.errors import EmsError
from ems.features import FEATURE_SIZE, ROOT, joint_rotation
from ems.motion import Track
from ems.rotations import matrix_to_6d, sixd_to_matrix
from ems.skeleton import JOINT_NAMES, NUM_JOINTS, joint
from ems.tracks import PARTS, check_tracks, layer, part_joints, parts_for, track_seed, weights

LW, RW = joint("left_wrist"), joint("right_wrist")


def test_weights_ease_in_and_out_and_leave_the_edges_to_the_main_track():
    # 11 frames at 10 fps, 0.3 s of easing = 3 frames: smoothstep(k / 3) = 3x^2 - 2x^3
    w = weights(11, 10.0, 0.3)
    s = lambda x: 3 * x * x - 2 * x ** 3  # noqa: E731
    np.testing.assert_allclose(w, [0, s(1 / 3), s(2 / 3), 1, 1, 1, 1, 1, s(2 / 3), s(1 / 3), 0])
    # a short track eases over at most half of itself: 7 frames -> 3 frames of easing each way
    np.testing.assert_allclose(weights(7, 10.0, 1.0), [0, s(1 / 3), s(2 / 3), 1, s(2 / 3), s(1 / 3), 0])
    # the shortest (0.5 s at 12.5 fps: 6 frames) still eases: no frame jumps from 0 to 1
    assert np.diff(weights(6, 12.5)).max() <= 0.5


def _rz(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def _features(frames: int, turn: dict[str, float], root=(0.9, 0.0, 1.0, 0.0)) -> np.ndarray:
    """Raw features: every joint at rest except ``turn`` (joint name -> angle about z), and the
    root's four numbers constant."""
    f = np.zeros((frames, FEATURE_SIZE))
    f[:, ROOT] = root
    for j in range(NUM_JOINTS):
        f[:, joint_rotation(j)] = matrix_to_6d(_rz(turn.get(JOINT_NAMES[j], 0.0)))
    return f


def _angle(f: np.ndarray, name: str) -> np.ndarray:
    r = sixd_to_matrix(f[:, joint_rotation(joint(name))])
    return np.arctan2(r[:, 1, 0], r[:, 0, 0])


def test_layering_takes_the_owned_joints_from_the_track_and_nothing_else():
    fps = 10.0
    main = _features(30, {"left_shoulder": 0.0, "right_shoulder": -0.2})
    track_motion = _features(11, {"left_shoulder": 1.2, "left_elbow": 0.6, "right_shoulder": 0.9, "left_knee": 0.5},
                             root=(0.5, 0.3, 0.0, 0.4))
    track = Track("waves with the left hand", 1.0, 2.0, ("left_arm",))  # frames 10-20
    out = layer(main, [(track, track_motion)], fps, blend=0.3)
    owned = [j for j in range(NUM_JOINTS) if JOINT_NAMES[j] in PARTS["left_arm"]]
    others = np.setdiff1d(np.arange(NUM_JOINTS), owned)
    # outside the span, and every joint not owned, and the root: the main track's numbers exactly
    np.testing.assert_array_equal(out[:10], main[:10]), np.testing.assert_array_equal(out[20:], main[20:])
    for j in others:
        np.testing.assert_array_equal(out[:, joint_rotation(j)], main[:, joint_rotation(j)])
    np.testing.assert_array_equal(out[:, ROOT], main[:, ROOT])
    # inside: the left shoulder eases from 0 to the track's 1.2 rad and back, by the weights
    np.testing.assert_allclose(_angle(out[10:21], "left_shoulder")[:-1], 1.2 * weights(10, fps, 0.3), atol=1e-9)
    np.testing.assert_allclose(_angle(out[10:20], "left_elbow"), 0.6 * weights(10, fps, 0.3), atol=1e-9)
    np.testing.assert_allclose(_angle(out, "right_shoulder"), -0.2)  # the other arm: not the track's
    # owning the legs brings the root's numbers too (blended linearly) and the knee
    legs = layer(main, [(Track("walks", 1.0, 2.0, ("legs",)), track_motion)], fps, blend=0.3)
    w = weights(10, fps, 0.3)[:, None]
    np.testing.assert_allclose(legs[10:20, ROOT], (1 - w) * main[10:20, ROOT] + w * track_motion[:10, ROOT])
    np.testing.assert_allclose(_angle(legs[10:20], "left_knee"), 0.5 * w[:, 0], atol=1e-9)
    np.testing.assert_array_equal(legs[:, joint_rotation(joint("left_shoulder"))],
                                  main[:, joint_rotation(joint("left_shoulder"))])


def test_body_parts_and_what_a_text_implies():
    assert part_joints(["left_arm"]) == [joint(n) for n in ("left_collar", "left_shoulder", "left_elbow", "left_wrist")]
    assert set(part_joints(["both_arms"])) == set(part_joints(["left_arm"])) | set(part_joints(["right_arm"]))
    assert set(part_joints(["upper_body"])) > set(part_joints(["both_arms"])) | {joint("spine3"), joint("head")}
    assert joint("pelvis") in part_joints(["legs"]) and joint("left_foot") in part_joints(["legs"])
    assert not set(part_joints(["legs"])) & set(part_joints(["upper_body"]))  # the whole body, split in two
    assert len(set(part_joints(["legs", "upper_body"]))) == NUM_JOINTS
    assert parts_for("waves with the left hand") == ("left_arm",)
    assert parts_for("raises the right arm") == ("right_arm",)
    assert parts_for("raises both hands") == ("both_arms",)
    assert parts_for("waves.") == ("both_arms",)  # a gesture, no side: both arms (punctuation aside)
    assert parts_for("kicks with the right leg") == ("legs",)
    assert parts_for("turns left") == ("upper_body",)  # a side alone does not make it an arm's
    assert parts_for("bows") == ("upper_body",)


def test_track_lists_are_checked_with_one_clear_message_each():
    ok = check_tracks([("waves with the left hand", 1, 3, "left_arm"),
                       {"text": "raises the right hand", "start": 2, "end": 4, "parts": ["right_arm"]},
                       Track("bows", 4.5, 6.0, ("upper_body",))], total_seconds=6.0)
    assert [t.parts for t in ok] == [("left_arm",), ("right_arm",), ("upper_body",)]
    assert check_tracks([{"text": "waves with the left hand", "start": 0, "end": 2}], 3.0)[0].parts == ("left_arm",)
    assert check_tracks([("x", 0, 1, "left_arm+right_arm+left_arm")], 3.0)[0].parts == ("left_arm", "right_arm")
    for bad, message in [
        ([("waves", 1, 5, "left_arm")], "must lie within the timeline's 0-4 s"),
        ([("waves", 2, 1, "left_arm")], "its end after its start"),
        ([("waves", 1, 1.2, "left_arm")], "outside the supported 0.5-10 s"),
        ([("waves", 0, 2, "left_leg")], "unknown body part 'left_leg'; use one or more of left_arm"),
        ([("waves", "soon", 2, "left_arm")], "start must be a number of seconds"),
        ([("", 0, 2, "left_arm")], "empty text"),
        ([{"text": "waves", "start": 0}], "needs end"),
        ([{"text": "waves", "start": 0, "end": 2, "part": "left_arm"}], "unknown keys part"),
        ([("waves with the left hand", 0, 3, "left_arm"), ("bows", 2, 4, "upper_body")],
         "track 1 and track 2 both move the left collar between 2 and 3 s"),
        (["waves"], "must be \\(text, start, end, parts\\)"),
    ]:
        with pytest.raises(EmsError, match=message):
            check_tracks(bad, 4.0)
    # the same joints one after the other are fine
    assert len(check_tracks([("waves", 0, 2, "left_arm"), ("bows", 2, 4, "upper_body")], 4.0)) == 2


# -- on the shipped model ------------------------------------------------------------------------

MAIN = [("a person walks forward", 4.0)]
WAVE = Track("waves with the left hand", 0.8, 3.2, ("left_arm",))  # frames 10-40 at 12.5 fps


def test_a_track_moves_its_parts_and_nothing_else(shipped_model):
    plain = shipped_model.generate(MAIN, seed=3)
    layered = shipped_model.generate(MAIN, seed=3, tracks=[WAVE])
    alone = shipped_model.generate([(WAVE.text, WAVE.duration)], seed=track_seed(3, 0))
    assert layered.tracks == (WAVE,) and layered.num_frames == plain.num_frames
    owned = part_joints(WAVE.parts)
    others = np.setdiff1d(np.arange(NUM_JOINTS), owned)
    # the root's path, the legs (and so the feet's contacts and their cleanup) and every joint
    # outside the left arm: as the main track alone
    np.testing.assert_allclose(layered.root, plain.root, atol=1e-9)
    np.testing.assert_allclose(layered.rotations[:, others], plain.rotations[:, others], atol=1e-9)
    # the left arm: the track's own motion where the track owns it fully (weight 1)
    a = 10
    full = np.flatnonzero(weights(30, layered.fps) == 1.0)
    np.testing.assert_allclose(layered.rotations[a + full][:, owned], alone.rotations[full][:, owned], atol=1e-6)
    # and it does what the texts say: walks on, hand high; the main track alone keeps it low
    rise = lambda m: m.joints[:, LW, 1].max() - m.joints[0, LW, 1]  # noqa: E731
    assert rise(layered) > 0.3 > rise(plain)
    # no jump where the track starts and ends: the biggest step of any joint there is no bigger
    # than the walk's own or the wave's own biggest step
    step = lambda m: np.linalg.norm(np.diff(m.joints, axis=0), axis=-1).max(-1)  # noqa: E731
    edges = np.r_[a - 2:a + 4, a + 30 - 4:a + 30 + 2]
    assert step(layered)[edges].max() <= 1.1 * max(step(plain).max(), step(alone).max())


def test_tracks_on_the_command_line_in_the_json_timeline_and_the_npz(shipped_model, tmp_path, capsys):
    from ems.cli import main
    from ems.export import load_motion

    from .conftest import SHIPPED

    out = tmp_path / "w.npz"
    args = ["generate", "--checkpoint", str(SHIPPED), "--action", "a person walks forward:4", "--seed", "3"]
    assert main([*args, "--while", "waves with the left hand:0.8:3.2:left_arm", "--out", str(out)]) == 0
    assert "1 layered" in capsys.readouterr().out
    saved = load_motion(out)
    assert saved.tracks == (WAVE,)
    assert saved.resample(30.0).crop(5).tracks[0].start == pytest.approx(WAVE.start - 5 / 30)  # carried along
    expected = shipped_model.generate(MAIN, seed=3, tracks=[WAVE])
    np.testing.assert_allclose(saved.joints, expected.joints, atol=1e-4)  # float32 on disk
    # the JSON timeline's optional "tracks", parts given as a list
    timeline = tmp_path / "t.json"
    timeline.write_text(json.dumps({"texts": ["a person walks forward"], "durations": [4],
                                    "tracks": [WAVE.to_json()]}))
    assert main(["generate", "--checkpoint", str(SHIPPED), "--json", str(timeline), "--seed", "3",
                 "--out", str(tmp_path / "j.npz")]) == 0
    np.testing.assert_allclose(load_motion(tmp_path / "j.npz").joints, saved.joints, atol=1e-6)
    capsys.readouterr()
    for bad, message in [(["--while", "waves:1"], "--while needs TEXT:START:END"),
                         (["--while", "waves:1:9"], "within the timeline's 0-4 s"),
                         (["--while", "waves:1:3:tail"], "unknown body part 'tail'")]:
        assert main([*args, *bad, "--out", str(tmp_path / "bad.npz")]) == 2
        assert message in capsys.readouterr().err
    assert main(["generate", "--checkpoint", str(SHIPPED), "--full", "walks", "--seconds", "3", "--while",
                 "waves:1:2", "--out", str(tmp_path / "bad.npz")]) == 2
    assert "--while layers actions over a factorized timeline" in capsys.readouterr().err
    assert not (tmp_path / "bad.npz").exists()
    # an .npz whose tracks name a body part ems does not know is refused, not half read
    import numpy as np_

    from ems.export import TRACK_DTYPE
    arrays = dict(np_.load(out, allow_pickle=False))
    arrays["tracks"] = np_.array([("waves", 0.0, 1.0, "tail")], dtype=TRACK_DTYPE)
    np_.savez(tmp_path / "odd.npz", **arrays)
    with pytest.raises(EmsError, match="unknown body parts \\['tail'\\]"):
        load_motion(tmp_path / "odd.npz")


def test_an_edit_keeps_the_tracks_it_does_not_touch_and_refuses_one_it_would_lose(shipped_model):
    actions = [("a person walks forward", 3.0), ("raises both hands", 2.0), ("walks forward", 3.0)]
    motion = shipped_model.generate(actions, seed=1, tracks=[("waves with the left hand", 5.5, 8.0, "left_arm")])
    with pytest.raises(EmsError, match="overlaps track 1"):
        shipped_model.regenerate(motion, 2, text="walks backward")
    edited = shipped_model.regenerate(motion, 0, text="walks backward", seconds=2.0)  # 1 s shorter
    (track,) = edited.tracks
    assert track.start == pytest.approx(4.5, abs=0.05) and track.end == pytest.approx(7.0, abs=0.05)
