"""Foot contact cleanup (ems.contact): hand-computed pinning, IK geometry, real walking clips."""
import numpy as np
import pytest

from ems.contact import contacts, plant_feet, toe_offsets, two_bone_ik
from ems.metrics import foot_skating, foot_swing
from ems.motion import Motion
from ems.skeleton import forward_kinematics, joint


def test_a_sliding_toe_is_pinned_at_its_middle_frame_and_faded_out():
    toe = np.zeros((10, 3))
    toe[:, 0] = 0.1 * np.arange(10)  # slides 0.1 m a frame along x
    planted = np.zeros(10, bool)
    planted[3:8] = True  # frames 3-7; middle frame 5, at x = 0.5
    off = toe_offsets(toe, planted, fade=2)
    assert off[3:8, 0] == pytest.approx([0.2, 0.1, 0.0, -0.1, -0.2])
    assert (toe[3:8, 0] + off[3:8, 0]) == pytest.approx([0.5] * 5)  # pinned
    assert off[2, 0] == pytest.approx(2 / 3 * 0.2) and off[1, 0] == pytest.approx(1 / 3 * 0.2)
    assert off[8, 0] == pytest.approx(2 / 3 * -0.2) and off[9, 0] == pytest.approx(1 / 3 * -0.2)
    assert off[0, 0] == 0 and np.all(off[:, 1] == 0)


@pytest.fixture(scope="module")
def walk(dataset, prepared):
    return prepared.motion(dataset.names(split="test", content="walk")[0])


def test_two_bone_ik_reaches_the_target_and_changes_nothing_else(walk):
    target = walk.joints[:, joint("left_ankle")] + np.array([0.06, 0.02, -0.05])
    rot = two_bone_ik(walk.rotations, walk.root, walk.skeleton, "left", target)
    j, g = forward_kinematics(rot, walk.root, walk.skeleton, return_global=True)
    _, g0 = forward_kinematics(walk.rotations, walk.root, walk.skeleton, return_global=True)
    assert np.abs(j[:, joint("left_ankle")] - target).max() < 1e-6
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
    assert np.linalg.norm(leg, axis=-1) == pytest.approx(np.full(len(leg), reach), abs=1e-3)
    assert np.all(leg[:, 1] < -0.99 * reach)  # straight down


def test_real_walking_is_left_almost_alone(walk):
    planted = plant_feet(walk)
    np.testing.assert_array_equal(planted.root, walk.root)
    assert np.abs(planted.joints - walk.joints).max() < 0.1  # real feet are planted already
    assert contacts(walk.joints, walk.fps).any(1).mean() > 0.8  # a walk has a foot down nearly always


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
