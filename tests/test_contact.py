"""Foot contact cleanup (ems.contact): hand-computed pinning, IK geometry, real walking clips."""
import numpy as np
import pytest

from benchmarks.foot_cleanup import measures
from ems.contact import SOFT_REACH, plant_feet, soft_reach, toe_offsets, two_bone_ik
from ems.metrics import planted_feet
from ems.tuning import MAX_VERTICAL_SPEED
from ems.metrics import foot_skating, foot_swing
from ems.motion import Motion
from ems.skeleton import forward_kinematics, joint


def test_a_sliding_toe_is_pinned_at_its_middle_frame_and_brought_to_rest_smoothly():
    toe = np.zeros((10, 3))
    toe[:, 0] = 0.1 * np.arange(10)  # slides 0.1 m a frame along x
    planted = np.zeros(10, bool)
    planted[3:8] = True  # frames 3-7; middle frame 5, at x = 0.5
    off = toe_offsets(toe, planted, fade=2)
    assert off[3:8, 0] == pytest.approx([0.2, 0.1, 0.0, -0.1, -0.2])
    assert (toe[3:8, 0] + off[3:8, 0]) == pytest.approx([0.5] * 5)  # pinned
    # before: the cubic Hermite from rest (0, slope 0) at frame 0 to (0.2, slope -0.1) at frame 3,
    # h01(u) 0.2 + h11(u) 3 (-0.1) at u = 1/3, 2/3
    assert off[1, 0] == pytest.approx(2 / 27) and off[2, 0] == pytest.approx(26 / 135)
    assert off[8, 0] == pytest.approx(-26 / 135) and off[9, 0] == pytest.approx(-2 / 27)  # the mirror image
    assert off[0, 0] == 0 and np.all(off[:, 1] == 0)


def test_the_earlier_linear_fade_is_kept_for_comparison():
    toe = np.zeros((10, 3))
    toe[:, 0] = 0.1 * np.arange(10)
    planted = np.zeros(10, bool)
    planted[3:8] = True
    off = toe_offsets(toe, planted, fade=2, blend="linear")
    assert off[2, 0] == pytest.approx(2 / 3 * 0.2) and off[1, 0] == pytest.approx(1 / 3 * 0.2)
    assert off[8, 0] == pytest.approx(2 / 3 * -0.2) and off[9, 0] == pytest.approx(1 / 3 * -0.2)
    with pytest.raises(ValueError, match="blend"):
        toe_offsets(toe, planted, blend="cubic")


def test_a_swing_between_contacts_is_bridged_with_no_velocity_jump():
    toe = np.zeros((30, 3))
    toe[:, 0] = 0.1 * np.arange(30)  # a foot sliding at 0.1 m a frame through two contacts
    planted = np.zeros(30, bool)
    planted[3:8] = planted[12:17] = True
    off = toe_offsets(toe, planted, fade=3, bridge=10)
    fixed = toe[:, 0] + off[:, 0]
    assert fixed[3:8] == pytest.approx([0.5] * 5) and fixed[12:17] == pytest.approx([1.4] * 5)
    # the corrected toe leaves and reaches each pin at rest (Hermite slopes = the correction's own)
    step = np.diff(fixed)
    assert abs(step[7]) < 0.1 and abs(step[11]) < 0.1 and step[8:11].min() > step[7]
    # the largest acceleration of the corrected toe is below the linear fade's
    linear = toe[:, 0] + toe_offsets(toe, planted, fade=3, blend="linear")[:, 0]
    assert np.abs(np.diff(fixed, 2)).max() < np.abs(np.diff(linear, 2)).max()
    # farther apart than ``bridge``: each contact's correction comes to rest on its own
    far = toe_offsets(toe, planted, fade=3, bridge=3)
    # (a gap of 4 free frames: 1 frame to rest on either side, at rest between; Hermite at u = 1/2)
    assert far[8:12, 0] == pytest.approx([-0.125, 0.0, 0.0, 0.125])


def test_a_lower_toe_on_its_way_down_is_not_planted():
    """Both toes slide 0.5 m/s (so the still-foot rule does not apply); the left, the lower, comes
    down 9 -> 6 -> 3 -> 2 cm and stays. Its vertical speed by central differences, at 12.5 fps:
    frame 1 (0.09 - 0.03) / 2 x 12.5 = 0.375 m/s (and frame 0 the same), frame 2 0.25, then 0.06
    and 0: planted from frame 2 on; with the rule off (checkpoints trained before it), from frame
    0. The right toe, 5 cm higher, is never planted."""
    fps, F = 12.5, 8
    j = np.zeros((F, 22, 3))
    j[:, joint("left_foot"), 1] = [0.09, 0.06, 0.03, 0.02, 0.02, 0.02, 0.02, 0.02]
    j[:, joint("right_foot"), 1] = j[:, joint("left_foot"), 1] + 0.05
    j[:, [joint("left_foot"), joint("right_foot")], 0] = 0.04 * np.arange(F)[:, None]
    assert MAX_VERTICAL_SPEED == pytest.approx(0.3)
    assert planted_feet(j, fps)[:, 0].tolist() == [False, False] + [True] * 6
    assert planted_feet(j, fps, max_vertical_speed=None)[:, 0].all()
    assert not planted_feet(j, fps)[:, 1].any()


def test_soft_reach_leaves_short_targets_alone_and_eases_long_ones():
    reach = np.full(5, 1.0)
    d = np.array([0.5, 0.96, 0.98, 1.0, 1.5])
    got = soft_reach(d, reach, soft=0.04)
    assert got[:2] == pytest.approx(d[:2])  # up to 96 % of the reach: as asked
    assert np.all(np.diff(got) > 0) and np.all(got < 1.0)  # then ever closer to the reach, never at it
    assert got[2] == pytest.approx(0.96 + 0.04 * (1 - np.exp(-0.5)))
    eps = 1e-6  # slope 1 on both sides of the start: no kink where the easing begins
    assert (soft_reach(np.array([0.96 + eps]), reach[:1])[0] - 0.96) / eps == pytest.approx(1.0, rel=1e-4)


@pytest.fixture(scope="module")
def walk(dataset, prepared):
    return prepared.motion(dataset.names(split="test", content="walk")[0])


def test_two_bone_ik_reaches_the_target_and_changes_nothing_else(walk):
    target = walk.joints[:, joint("left_ankle")] + np.array([0.06, 0.02, -0.05])
    rot = two_bone_ik(walk.rotations, walk.root, walk.skeleton, "left", target)
    j, g = forward_kinematics(rot, walk.root, walk.skeleton, return_global=True)
    _, g0 = forward_kinematics(walk.rotations, walk.root, walk.skeleton, return_global=True)
    hip = walk.joints[:, joint("left_hip")]
    reach = np.linalg.norm(walk.joints[0, joint("left_knee")] - hip[0]) + \
        np.linalg.norm(walk.joints[0, joint("left_ankle")] - walk.joints[0, joint("left_knee")])
    short = np.linalg.norm(target - hip, axis=-1) <= (1 - SOFT_REACH) * reach  # not eased by soft_reach
    assert short.mean() > 0.3
    miss = np.linalg.norm(j[:, joint("left_ankle")] - target, axis=-1)
    assert miss[short].max() < 1e-6 and miss.max() < SOFT_REACH * reach
    np.testing.assert_allclose(g[:, joint("left_ankle")], g0[:, joint("left_ankle")], atol=1e-9)  # foot keeps its turn
    leg = [joint(n) for n in ("left_hip", "left_knee", "left_ankle")]
    others = [k for k in range(rot.shape[1]) if k not in leg]
    np.testing.assert_array_equal(rot[:, others], walk.rotations[:, others])
    moved = [k for k in range(22) if np.abs(j[:, k] - walk.joints[:, k]).max() > 1e-9]
    assert moved == [joint(n) for n in ("left_knee", "left_ankle", "left_foot")]


def test_an_unreachable_target_straightens_the_leg_towards_it(walk):
    hip = walk.joints[:, joint("left_hip")]
    target = hip + np.array([0.0, -5.0, 0.0])  # 5 m below the hip
    rot = two_bone_ik(walk.rotations, walk.root, walk.skeleton, "left", target)
    j = forward_kinematics(rot, walk.root, walk.skeleton)
    reach = np.linalg.norm(walk.joints[0, joint("left_knee")] - hip[0]) + \
        np.linalg.norm(walk.joints[0, joint("left_ankle")] - walk.joints[0, joint("left_knee")])
    leg = j[:, joint("left_ankle")] - hip
    assert np.linalg.norm(leg, axis=-1) == pytest.approx(np.full(len(leg), reach), abs=1e-3)  # eased to 1 - e^-100
    assert np.all(leg[:, 1] < -0.99 * reach)  # straight down


def test_real_walking_is_left_almost_alone(walk):
    planted = plant_feet(walk)
    np.testing.assert_array_equal(planted.root, walk.root)
    assert np.abs(planted.joints - walk.joints).max() < 0.1  # real feet are planted already
    assert planted_feet(walk.joints, walk.fps).any(1).mean() > 0.8  # a walk has a foot down nearly always


def test_a_gliding_walk_gets_its_feet_planted_and_its_legs_swinging(walk):
    """The real walk with 0.5 m/s of extra root speed: the feet glide as a regressed
    generation's do; the cleanup must plant them again without touching root or upper body."""
    facing = walk.root[-1] - walk.root[0]
    facing = facing / np.linalg.norm(facing[[0, 2]])
    root = walk.root + np.arange(walk.num_frames)[:, None] / walk.fps * 0.5 * facing * np.array([1, 0, 1])
    glide = Motion(walk.rotations, root, fps=walk.fps)
    planted = plant_feet(glide)
    fps = walk.fps
    assert foot_skating(glide.joints, fps) > 4 * foot_skating(walk.joints, fps)
    assert foot_skating(planted.joints, fps) < 0.3 * foot_skating(glide.joints, fps)
    assert foot_swing(planted.joints, fps) > 1.1 * foot_swing(glide.joints, fps)  # the legs sweep back further
    np.testing.assert_array_equal(planted.root, glide.root)
    upper = [joint(n) for n in ("head", "left_wrist", "right_wrist", "spine3")]
    np.testing.assert_allclose(planted.joints[:, upper], glide.joints[:, upper], atol=1e-9)


def test_generation_plants_feet_by_default_and_only_touches_the_legs(tiny):
    actions = [("a person walks forward", 3.0), ("runs forward", 2.0)]
    raw, planted = tiny.generate(actions, seed=1, plant_feet=False), tiny.generate(actions, seed=1)
    f_raw, f_planted = raw.features(tiny.transform), planted.features(tiny.transform)
    np.testing.assert_array_equal(f_planted[:, :4], f_raw[:, :4])  # root height, velocities, heading: bit-exact
    legs = [joint(n) for n in ("left_hip", "left_knee", "left_ankle", "right_hip", "right_knee", "right_ankle")]
    rest = [k for k in range(22) if k not in legs]
    np.testing.assert_allclose(planted.rotations[:, rest], raw.rotations[:, rest], atol=1e-6)
    np.testing.assert_allclose(planted.root, raw.root, atol=1e-9)
    assert planted.generation["plant_feet"] and not raw.generation["plant_feet"]


def _acc_spread_and_peak(motion) -> tuple[float, float]:
    """The capture test's reading of acceleration, as benchmarks/foot_cleanup.py takes it."""
    m = measures(motion)
    return m["acc_spread"], m["acc_peak"]


def test_cleanup_of_real_walking_adds_no_acceleration(walk):
    spread, peak = _acc_spread_and_peak(walk)
    cleaned, cleaned_peak = _acc_spread_and_peak(plant_feet(walk))
    assert cleaned <= 1.05 * spread and cleaned_peak <= 1.05 * peak


@pytest.mark.parametrize("content", ["walk", "walk-turn-left"])
def test_cleanup_of_generated_walks_pins_the_feet_without_acceleration_spikes(shipped_model, dataset, prepared,
                                                                            content):
    """The shipped model's raw walks slide their feet about 0.5 m/s; cleaned, they slide no more
    than real walks do, and the cleanup's largest acceleration stays within 1.1 x the raw motion's
    (the earlier 2-frame linear fade: 1.2-1.5 x, ``benchmarks/foot_cleanup.py``)."""
    from ems.text.describe import describe

    real = np.median([foot_skating(m.joints, m.fps) for m in
                      (prepared.motion(n) for n in dataset.names(split="test", content=content))])
    peaks, skates = [], []
    for seed in range(5):
        raw = shipped_model.generate([(describe(content), 5.0)], seed=seed, plant_feet=False)
        cleaned = plant_feet(raw)
        peaks.append(_acc_spread_and_peak(cleaned)[1] / _acc_spread_and_peak(raw)[1])
        skates.append(foot_skating(cleaned.joints, cleaned.fps))
    assert foot_skating(raw.joints, raw.fps) > 3 * real  # there is sliding to clean up
    assert np.median(skates) <= 1.1 * real
    assert np.median(peaks) <= 1.1
