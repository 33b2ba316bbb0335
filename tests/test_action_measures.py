"""Tests for ems.action_measures: each HDM05 action's measure on hand-made joints with known
answers, the pass rule at its edges, the mirrored labels, and the real test-actor clips."""
from __future__ import annotations

import numpy as np
import pytest

from ems import action_measures as am
from ems.action_measures import MEASURES, MIRRORED, measure, mirror_joints, passes, real_label
from ems.skeleton import DEFAULT_SKELETON, FEET, joint
from ems.data.labels import DATASET_CONTENTS

from .conftest import SHARED_DATA

HDM05_DIR = SHARED_DATA / "hdm05-subset"
FPS = 10.0  # 0.3 s = 3 frames
LIFT = 0.873  # the rest pose's feet (y = -0.823) about 5 cm above the floor
P, HEAD, LW, RW, LA, RA = (joint(n) for n in ("pelvis", "head", "left_wrist", "right_wrist", "left_ankle", "right_ankle"))


def standing(frames: int = 20) -> np.ndarray:
    j = DEFAULT_SKELETON.rest_joints() + np.array([0.0, LIFT, 0.0])
    return np.repeat(j[None], frames, axis=0).astype(np.float64)


def turned(j: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Each frame turned about the vertical by its angle (radians; + turns +z towards +x, to the body's left)."""
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    x, z = j[..., 0], j[..., 2]
    return np.stack([c * x + s * z, j[..., 1], -s * x + c * z], -1)


def one(label: str, j: np.ndarray) -> float:
    (value,) = measure(label, j, FPS)
    return value


# ----------------------------------------------------------------------------- each measure

def test_pelvis_drop_is_standing_height_minus_the_lowest():
    j = standing()
    j[8:12, [i for i in range(22) if i not in FEET], 1] -= np.array([0.2, 0.45, 0.4, 0.1])[:, None]
    assert one("squat", j) == pytest.approx(0.45)
    assert one("squat", standing()) == pytest.approx(0.0)


def test_a_jump_counts_only_while_both_feet_are_off_the_floor():
    j = standing(25)
    j[10:15, :, 1] += np.array([0.1, 0.2, 0.25, 0.2, 0.1])[:, None]
    assert am.airborne(j).tolist() == [False] * 10 + [True] * 5 + [False] * 10
    assert one("jump", j) == pytest.approx(0.25)
    assert am.flight_height(j, FPS) == pytest.approx(0.25)
    bob = standing(25)  # the hips rise but the feet stay planted: no jump
    bob[10:15, [i for i in range(22) if i not in FEET], 1] += 0.25
    assert one("jump", bob) == 0.0
    one_foot = j.copy()  # the right foot stays down: not airborne
    one_foot[10:15, [RA, joint("right_foot")], 1] = LIFT - 0.823
    assert one("jump", one_foot) == 0.0
    low = standing(25)  # both feet only 4 cm up: still on the floor
    low[10:15, :, 1] += 0.04
    assert not am.airborne(low).any() and one("jump", low) == 0.0


def test_lie_down_is_the_head_height_over_the_last_0_3_s():
    j = standing()
    j[-3:, HEAD, 1] = [0.1, 0.2, 0.3]
    assert one("lie-down", j) == pytest.approx(0.2)


def test_kick_is_the_highest_ankle_and_its_mirror_the_other_ankle():
    j = standing()
    j[9, LA, 1] = 0.9
    assert one("kick-left-leg", j) == pytest.approx(0.9)
    assert one("kick-right-leg", j) == pytest.approx(0.05, abs=1e-3)  # the resting right ankle
    assert one("kick-right-leg", mirror_joints(j)) == pytest.approx(0.9)


def test_reach_up_is_the_wrist_over_the_standing_pelvis():
    j = standing()
    j[12, RW, 1] = 1.6
    assert one("reach-up-right-hand", j) == pytest.approx(1.6 - LIFT)
    assert one("reach-up-left-hand", j) == pytest.approx(0.377, abs=1e-3)  # the rest pose's wrist height over the pelvis
    assert one("reach-up-left-hand", mirror_joints(j)) == pytest.approx(1.6 - LIFT)


def test_put_down_is_the_wrist_lowest_height_above_the_floor():
    j = standing()
    j[12, RW, 1] = 0.15
    assert one("put-down-right-hand", j) == pytest.approx(0.15)
    assert one("put-down-left-hand", mirror_joints(j)) == pytest.approx(0.15)


def test_throw_is_the_peak_wrist_speed_smoothed_over_3_frames():
    j = standing()
    j[5:, RW, 0] += 0.1 * np.minimum(np.arange(15), 8)  # 0.1 m a frame for 8 frames, then still
    assert one("throw-ball", j) == pytest.approx(1.0)
    spike = standing()  # one frame 0.3 m off: the average spreads it over three frames
    spike[10, LW, 2] += 0.3
    assert one("throw-ball", spike) == pytest.approx(1.0)


def test_arm_circles_are_the_mean_speed_of_both_wrists():
    r, step = 0.6, np.radians(30)  # 30 degrees a frame on a 0.6 m circle
    j = standing(13)
    a = step * np.arange(13)
    for w in (LW, RW):
        j[:, w, 1] = 1.4 + r * np.cos(a)
        j[:, w, 2] = r * np.sin(a)
    assert one("circle-arms-backward", j) == pytest.approx(2 * r * np.sin(step / 2) * FPS)


def test_elbow_to_knee_is_the_closest_elbow_to_the_opposite_knee():
    j = standing()
    assert one("elbow-to-knee", j) > 0.5
    j[7, joint("left_elbow")] = j[7, joint("right_knee")] + [0.0, 0.06, 0.0]
    j[9, joint("right_elbow")] = j[9, joint("left_knee")] + [0.08, 0.0, 0.0]
    j[11, joint("left_elbow")] = j[11, joint("left_knee")]  # the same side's knee does not count
    assert one("elbow-to-knee", j) == pytest.approx(0.06)


def test_jog_is_ground_speed_and_a_left_turn_and_its_mirror_a_right_turn():
    frames = 24
    angles = np.radians(np.concatenate([np.zeros(5), np.linspace(0, 90, frames - 10), np.full(5, 90)]))
    j = turned(standing(frames), angles)
    j[:, :, 0] += 1.5 / FPS * np.arange(frames)[:, None]  # 1.5 m/s along x
    speed, left_turn = measure("jog-circle-left", j, FPS)
    assert speed == pytest.approx(1.5) and left_turn == pytest.approx(90.0)
    assert measure("jog-circle-right", j, FPS) == pytest.approx([1.5, -90.0])
    assert measure("jog-circle-right", mirror_joints(j), FPS) == pytest.approx([1.5, 90.0])
    assert one("sneak", j) == pytest.approx(1.5)


# ----------------------------------------------------------------------------- the table and the rule

def test_every_hdm05_label_and_the_four_mirrors_have_measures():
    assert set(DATASET_CONTENTS["hdm05"]) <= set(MEASURES)
    assert MIRRORED == {"reach-up-left-hand": "reach-up-right-hand", "put-down-left-hand": "put-down-right-hand",
                        "kick-right-leg": "kick-left-leg", "jog-circle-right": "jog-circle-left"}
    assert set(MEASURES) == set(DATASET_CONTENTS["hdm05"]) | set(MIRRORED)
    assert real_label("squat") == "squat" and real_label("kick-right-leg") == "kick-left-leg"
    small = {label for label, ms in MEASURES.items() if any(m.small_is_goal for m in ms)}
    assert small == {"lie-down", "put-down-right-hand", "put-down-left-hand", "elbow-to-knee"}
    assert [m.name for m in MEASURES["jog-circle-right"]] == ["ground speed", "right turn"]


def test_the_pass_rule_at_its_edges():
    assert passes(0.6, 1.0, False) and passes(1.6, 1.0, False) and passes(1.0, 1.0, False)
    assert not passes(0.59, 1.0, False) and not passes(1.61, 1.0, False) and not passes(0.0, 1.0, False)
    assert passes(-60.0, -50.0, False) and not passes(60.0, -50.0, False)  # a negative median: the same band
    assert passes(0.30, 0.10, True) and passes(0.0, 0.10, True) and passes(0.10, 0.0, True)
    assert not passes(0.31, 0.10, True) and not passes(0.11, 0.0, True)
    assert not passes(float("nan"), 1.0, False) and not passes(1.0, float("nan"), True)


# ----------------------------------------------------------------------------- the real clips

def test_the_real_test_actor_clips_pass_their_own_measures():
    if not HDM05_DIR.is_dir():
        pytest.skip(f"the HDM05 subset is not at {HDM05_DIR} (set EMS_TEST_SHARED_DATA to the shared/data folder)")
    from ems.data.hdm05 import HDM05

    ds = HDM05(HDM05_DIR)
    values = {}
    for label in DATASET_CONTENTS["hdm05"]:
        names = ds.names(split="test", content=label)
        assert names, label
        motions = [ds.motion(n, fps=12.5) for n in names]
        values[label] = np.array([measure(label, m.joints, m.fps) for m in motions])
        if label == "jump":  # docs/data.md: a jump leaves the floor, its pelvis rising well above standing
            assert all(am.airborne(m.joints).any() and am.flight_height(m.joints, m.fps) > 0.1 for m in motions)
    # docs/data.md: a squat's pelvis falls about 0.5 m, a lie-down ends with the head near the floor
    assert np.all((values["squat"] > 0.4) & (values["squat"] < 0.65))
    assert np.all(values["lie-down"] < 0.15)
    assert np.all(values["jump"] > 0.1)
    shares = {}
    for label, v in values.items():
        median = np.median(v, axis=0)
        ok = [all(passes(x, m, ms.small_is_goal) for x, m, ms in zip(row, median, MEASURES[label])) for row in v]
        shares[label] = float(np.mean(ok))
    assert all(s > 0.5 for s in shares.values()), shares
    assert np.mean([s for s in shares.values()]) >= 0.9, shares
