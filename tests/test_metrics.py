"""APE / AVE (METRICS.md) on hand-computed cases, and the motion-quality measures on real clips."""
from __future__ import annotations

import numpy as np
import pytest

from ems.errors import EmsError
from ems.metrics import (APEAVE, ape_ave, canonicalize, displacement_along_facing, foot_skating, heading_change,
                         planar_speed, softmin, wave_oscillation)
from ems.skeleton import DEFAULT_SKELETON


def standing(frames: int) -> np.ndarray:
    rest = DEFAULT_SKELETON.rest_joints()
    rest[:, 1] -= rest[:, 1].min()  # feet on the floor
    return np.repeat(rest[None], frames, 0)


def test_softmin_is_temos_formula():
    x = np.array([0.0, 1.0, 2.0])
    # -(max(-x) + log(0.5 + exp(min(-x) - max(-x)))) = -(0 + log(0.5 + e^-2))
    assert softmin(x) == pytest.approx(-np.log(0.5 + np.exp(-2.0)))


def test_identical_sequences_have_zero_error():
    s = standing(5)
    assert all(v == pytest.approx(0.0, abs=1e-12) for v in ape_ave([(s, s)]).values())


def test_start_position_and_heading_do_not_count():
    s = standing(4)
    c, sn = np.cos(1.0), np.sin(1.0)
    turned = s @ np.array([[c, 0, -sn], [0, 1, 0], [sn, 0, c]]).T + np.array([5.0, 0.0, -2.0])
    assert ape_ave([(turned, s)])["APE global"] == pytest.approx(0.0, abs=1e-9)


def test_walking_away_versus_standing_by_hand():
    gt = standing(3)
    gen = gt.copy()
    gen[..., 2] += np.array([0.0, 1.0, 2.0])[:, None]  # 1 m a frame forward
    r = ape_ave([(gen, gt)])
    # root and trajectory: errors 0, 1, 2 over 3 frames -> mean 1
    assert r["APE root"] == pytest.approx(1.0) and r["APE traj"] == pytest.approx(1.0)
    assert r["APE local"] == pytest.approx(0.0, abs=1e-12)
    # variance of z over time: (1 + 0 + 1) / (3 - 1) = 1 for gen, 0 for gt
    assert r["AVE root"] == pytest.approx(1.0) and r["AVE traj"] == pytest.approx(1.0)


def test_frames_are_pooled_across_sequences():
    gt = standing(3)
    far = gt.copy()
    far[..., 2] += np.array([0.0, 1.0, 2.0])[:, None]
    acc = APEAVE()
    acc.add(far, gt)  # root errors 0, 1, 2
    acc.add(standing(5), standing(5))  # five zero errors
    assert acc.result()["APE root"] == pytest.approx(3.0 / 8.0)


def test_floor_is_found_from_the_feet():
    s = standing(3) + np.array([0.0, 0.7, 0.0])  # floating 0.7 m
    c = canonicalize(s)
    assert c["root"][0, 1] == pytest.approx(canonicalize(standing(3))["root"][0, 1], abs=0.05)


def test_single_frame_is_rejected():
    with pytest.raises(EmsError, match="at least 2 frames"):
        ape_ave([(standing(1), standing(1))])


def test_quality_measures_on_real_clips(dataset):
    walk = dataset.motion("dataset-2_walk_normal_001")
    turn = dataset.motion("dataset-2_walk-turn-left_normal_001")
    wave = dataset.motion("dataset-2_wave-left-hand_normal_001")
    back = dataset.motion("dataset-1_walk-back_normal_001")
    assert 0.9 < planar_speed(walk.joints, 30) < 1.5
    assert foot_skating(walk.joints, 30) < 0.1 * planar_speed(walk.joints, 30)  # the planted foot stays put
    assert 60 < heading_change(turn.joints) < 130  # a left turn is positive
    assert wave_oscillation(wave.joints, "left_wrist", 30) > 2 * wave_oscillation(wave.joints, "right_wrist", 30)
    assert displacement_along_facing(back.joints) < -1.0 < displacement_along_facing(walk.joints)


# -- table 3 and transition metrics, on hand-computed cases

def test_frechet_distance_of_a_shifted_copy_is_the_squared_shift():
    from ems.metrics import frechet_distance

    a = np.random.default_rng(0).normal(size=(500, 3))
    assert frechet_distance(a, a) == pytest.approx(0.0, abs=1e-6)
    assert frechet_distance(a, a + np.array([3.0, 0.0, 4.0])) == pytest.approx(25.0, rel=1e-6)
    # 1-D: N(0, 1) vs N(0, 4): (1 + 4 - 2 * 2) = 1
    x = np.array([-1.0, 1.0] * 50)[:, None]  # variance 100 / 99 (unbiased)
    assert frechet_distance(x, 2 * x) == pytest.approx((1 + 4 - 2 * 2) * 100 / 99)


def test_top_k_accuracy_counts_labels_among_the_k_best():
    from ems.metrics import top_k_accuracy

    logits = np.array([[0.1, 0.7, 0.2], [0.5, 0.1, 0.4], [0.1, 0.3, 0.4]])
    labels = np.array([1, 2, 0])
    assert top_k_accuracy(logits, labels, 1) == pytest.approx(1 / 3)
    assert top_k_accuracy(logits, labels, 2) == pytest.approx(2 / 3)
    assert top_k_accuracy(logits, labels, 3) == 1.0


def test_diversity_and_multimodality_on_an_equilateral_triangle():
    from ems.metrics import diversity, multimodality

    tri = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, np.sqrt(3.0)]])  # every pair 2 apart
    assert diversity(tri, pairs=50) == pytest.approx(2.0)
    far = tri * 10 + 100
    both = np.vstack([tri, far])
    labels = ["a"] * 3 + ["b"] * 3
    assert multimodality(both, labels, pairs=30) == pytest.approx((2.0 + 20.0) / 2)
    assert diversity(both, pairs=400) > 20.0  # pairs across the groups are far apart


def test_jerk_of_a_cubic_is_constant_and_peaks_at_a_jump():
    from ems.metrics import jerk_curve, transition_jerk

    fps = 10.0
    t = np.arange(20) / fps
    joints = np.zeros((20, 22, 3))
    joints[..., 0] = (t ** 3)[:, None]  # x = t^3: jerk 6 m/s^3 everywhere
    np.testing.assert_allclose(jerk_curve(joints, fps), 6.0, rtol=1e-9)
    step = np.zeros((20, 22, 3))
    step[10:, :, 1] = 0.1  # a 10 cm jump at frame 10
    tj = transition_jerk(step, [10], fps, seconds=0.3)
    assert tj["peak_jerk"] == pytest.approx(0.2 * fps ** 3)  # a step's third difference is [1, -2, 1] * 0.1
    assert tj["area_under_jerk"] == pytest.approx((0.1 + 0.2 + 0.1) * fps ** 3 / fps)
    smooth = transition_jerk(joints, [10], fps, seconds=0.3)
    assert smooth["peak_jerk"] == pytest.approx(6.0) and smooth["boundaries"] == 1
