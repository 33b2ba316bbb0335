"""APE / AVE (docs/metrics.md) on hand-computed cases, and the motion-quality measures on real clips."""
from __future__ import annotations

import numpy as np
import pytest

from ems.errors import EmsError
from ems.metrics import (APEAVE, ape_ave, canonicalize, displacement_along_facing, facing_drift, foot_height_range,
                         foot_skating, heading_change, planar_speed, softmin, wave_oscillation, wrist_wave_distance)
from ems.skeleton import DEFAULT_SKELETON, joint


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
    # the fidelity issue's own measures
    assert wrist_wave_distance(wave.joints, "left_wrist", 30) > 2 * wrist_wave_distance(wave.joints, "right_wrist", 30)
    assert 0.08 < foot_height_range(walk.joints) < 0.3  # toes lift about a hand's breadth when walking
    assert facing_drift(walk.joints, 30) < 10 < 60 < facing_drift(turn.joints, 30)


# -- the fidelity issue's measures, on hand-computed cases

def test_wrist_wave_distance_of_a_sine_on_a_walk():
    fps, frames, amplitude = 9.0, 44, 0.2  # 1 s = 9 frames = 3 periods of a 3 Hz wave; 44 - 8 frames measured
    j = standing(frames)
    t = np.arange(frames) / fps
    wrist = joint("left_wrist")
    j[:, wrist, 0] += amplitude * np.sin(2 * np.pi * 3.0 * t) + 1.3 * t  # waving while walking sideways
    # the centred 9-frame average is the walk alone; the wave's samples are 0, +-sqrt(3)/2 A, and the
    # 36 measured frames are 12 whole periods: mean distance (0 + 2 * sqrt(3) / 2) / 3 * A = A / sqrt(3)
    assert wrist_wave_distance(j, "left_wrist", fps) == pytest.approx(amplitude / np.sqrt(3))
    assert wrist_wave_distance(j, "right_wrist", fps) == pytest.approx(0.0, abs=1e-12)
    assert wrist_wave_distance(standing(4), "left_wrist", fps) == pytest.approx(0.0, abs=1e-12)  # under 1 s


def test_foot_height_range_of_feet_bouncing_between_known_heights():
    j = standing(100)
    up = (np.arange(100) // 5) % 2 == 1  # 5 frames down, 5 up
    j[:, joint("left_foot"), 1] = np.where(up, 0.30, 0.0)
    j[:, joint("right_foot"), 1] = np.where(up, 0.15, 0.05)
    # each foot's 5th percentile is its low height, its 95th its high one: ((0.30 - 0) + (0.15 - 0.05)) / 2
    assert foot_height_range(j) == pytest.approx(0.2)
    assert foot_height_range(j, ("left_foot",)) == pytest.approx(0.3)


def turning(angles: np.ndarray) -> np.ndarray:
    """A standing body turned about the vertical by ``angles`` (radians), frame by frame."""
    rest = standing(1)[0]
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    return np.stack([c * rest[:, 0] + s * rest[:, 2], np.broadcast_to(rest[:, 1], (len(angles), len(rest))),
                     -s * rest[:, 0] + c * rest[:, 2]], -1)


def test_facing_drift_of_a_steady_turn_with_stride_sway_and_of_a_sudden_turn():
    fps, frames = 10.0, 50  # 1 s end windows of 10 frames
    t = np.arange(frames) / fps
    sway = np.radians(8.0) * np.cos(2 * np.pi * t)  # one sway cycle a second: nothing over either window
    # turning right at 20 deg/s: the windows' mean facings are 40 frames = 4 s apart -> 80 deg
    assert facing_drift(turning(np.radians(-20.0) * t + sway), fps) == pytest.approx(80.0)
    # a quarter turn in the middle counts fully
    assert facing_drift(turning(np.where(t < 2.5, 0.0, np.radians(90.0)) + sway), fps) == pytest.approx(90.0)
    assert facing_drift(standing(20), fps) == pytest.approx(0.0, abs=1e-9)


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


def test_dominant_frequency_reads_a_sine_between_the_bins():
    from ems.metrics import dominant_frequency

    fps, t = 12.5, np.arange(62) / 12.5  # 5 s: FFT bins 0.2 Hz apart; the padding reads between them
    wave = np.sin(2 * np.pi * 1.7 * t)
    assert dominant_frequency(wave, fps) == pytest.approx(1.7, abs=0.03)
    # columns add their power: the strong 1.1 Hz column wins over a weak 2.5 Hz one, whatever the offset
    two = np.stack([3.0 * np.sin(2 * np.pi * 1.1 * t) + 5.0, 0.5 * np.sin(2 * np.pi * 2.5 * t)], -1)
    assert dominant_frequency(two, fps) == pytest.approx(1.1, abs=0.03)
    assert dominant_frequency(np.full(62, 2.0), fps) == 0.0
    assert dominant_frequency(np.sin(2 * np.pi * 0.2 * t), fps) == pytest.approx(0.5, abs=0.05)  # below the band: its edge


def test_wrist_rise_by_hand():
    from ems.metrics import wrist_rise
    from ems.skeleton import joint

    j = np.zeros((4, 22, 3))
    j[:, joint("left_wrist"), 1] = [1.0, 1.2, 1.7, 1.1]  # starts at 1.0, highest 1.7
    assert wrist_rise(j, "left_wrist") == pytest.approx(0.7)
    assert wrist_rise(j, joint("left_wrist")) == pytest.approx(0.7)
    assert wrist_rise(j, "right_wrist") == 0.0
