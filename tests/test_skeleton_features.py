"""Retargeting, kinematics and the feature representation, on real clips."""
from __future__ import annotations

import numpy as np
import pytest

from ems.data.bvh import read_bvh
from ems.data.retarget import bandai_joints, retarget, smpl_skeleton
from ems.features import FEATURE_SIZE, FeatureTransform
from ems.motion import Motion
from ems.rotations import matrix_to_6d, rot_y, sixd_to_matrix
from ems.skeleton import (DEFAULT_SKELETON, MIRROR, forward_kinematics, inverse_kinematics, joint)

from .conftest import clip_path

CLIPS = ["dataset-2_walk-turn-left_normal_001", "dataset-2_wave-right-hand_elderly_005",
         "dataset-2_run_active_010", "dataset-1_walk-back_normal_001", "dataset-1_kick_normal_001"]


@pytest.fixture(scope="module", params=CLIPS)
def clip(request, bandai_dir):
    bvh = read_bvh(clip_path(request.param))
    rotations, root, skeleton = retarget(bvh)
    return bvh, Motion(rotations, root, fps=bvh.fps, skeleton=skeleton, name=request.param)


def test_retargeted_joints_equal_the_bandai_joints(clip):
    bvh, motion = clip
    assert np.abs(motion.joints - bandai_joints(bvh)).max() < 1e-6


def test_forward_kinematics_preserves_bone_lengths(clip):
    _, motion = clip
    p = motion.skeleton.parents
    lengths = np.linalg.norm(motion.joints[:, 1:] - motion.joints[:, p[1:]], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(motion.skeleton.bone_lengths, lengths.shape), atol=1e-9)


def test_default_skeleton_is_the_bandai_one(bandai_dir):
    sk = smpl_skeleton(read_bvh(clip_path(CLIPS[0])))
    np.testing.assert_allclose(sk.offsets, DEFAULT_SKELETON.offsets, atol=1e-6)


def test_rest_pose_is_a_tpose_facing_z():
    rest = DEFAULT_SKELETON.rest_joints()
    assert rest[joint("left_ankle"), 1] < -0.8  # legs straight down
    assert rest[joint("head"), 1] > 0.45  # spine up
    assert rest[joint("left_wrist"), 0] > 0.5 and rest[joint("right_wrist"), 0] < -0.5  # arms out, left = +x
    assert abs(rest[joint("left_wrist"), 1] - rest[joint("left_shoulder"), 1]) < 1e-6  # horizontal arms
    assert rest[joint("left_foot"), 2] > rest[joint("left_ankle"), 2] + 0.1  # feet point forward (+z)


def test_standing_pose_is_near_the_rest_pose_except_the_arms(bandai_dir):
    bvh = read_bvh(clip_path("dataset-2_wave-left-hand_normal_001"))
    rotations, _, _ = retarget(bvh)
    angle = np.degrees(np.arccos(np.clip((np.trace(rotations[0], axis1=-2, axis2=-1) - 1) / 2, -1, 1)))
    arms = [joint("left_shoulder"), joint("right_shoulder")]
    assert (np.delete(angle, arms) < 35).all()  # a standing person is close to the T-pose...
    assert (angle[arms] > 60).all()  # ...but with arms down rather than out


def test_left_hand_clip_lifts_the_left_wrist(bandai_dir):
    bvh = read_bvh(clip_path("dataset-2_raise-up-left-hand_normal_001"))
    rotations, root, sk = retarget(bvh)
    j = Motion(rotations, root, fps=30, skeleton=sk).joints
    rise = j[:, :, 1].max(0) - j[0, :, 1]
    assert rise[joint("left_wrist")] > 0.4 and rise[joint("right_wrist")] < 0.15


def test_features_round_trip_exactly(clip):
    _, motion = clip
    m = motion.resample(12.5)
    t = FeatureTransform(fps=12.5)
    f = m.features(t)
    assert f.shape == (m.num_frames, FEATURE_SIZE)
    back = Motion.from_features(f, t, skeleton=m.skeleton)
    np.testing.assert_allclose(back.joints, m.placed().joints, atol=1e-6)
    np.testing.assert_allclose(Motion(back.rotations, back.root, fps=12.5).features(t), f, atol=1e-8)


def test_features_ignore_where_a_clip_starts_and_faces(clip):
    _, motion = clip
    t = FeatureTransform(fps=motion.fps)
    moved = motion.placed(position=(3.0, -7.5), heading=2.1)
    assert moved.root[0, 0] == pytest.approx(3.0) and moved.heading[0] == pytest.approx(2.1)
    np.testing.assert_allclose(moved.features(t), motion.features(t), atol=1e-8)


def test_heading_velocity_integrates_to_the_turn(bandai_dir):
    bvh = read_bvh(clip_path("dataset-2_walk-turn-left_normal_001"))
    rotations, root, sk = retarget(bvh)
    f = FeatureTransform(fps=30).features(rotations, root)
    turned = np.degrees(f[:, 3].sum() / 30)
    assert 60 < turned < 130  # docs/data.md: about +93 deg (counter-clockwise = left)


def test_walking_forward_has_positive_forward_velocity(bandai_dir):
    bvh = read_bvh(clip_path("dataset-2_walk_normal_001"))
    rotations, root, sk = retarget(bvh)
    f = FeatureTransform(fps=30).features(rotations, root)
    forward, sideways = f[30:-30, 2].mean(), f[30:-30, 1].mean()
    assert 0.9 < forward < 1.6 and abs(sideways) < 0.2


def test_normalisation_statistics_travel_with_the_transform(prepared):
    t = FeatureTransform(fps=prepared.fps).fit(prepared.features)
    again = FeatureTransform.from_json(t.to_json())
    x = prepared.features[:100]
    np.testing.assert_allclose(again.normalize(x), t.normalize(x), atol=1e-6)
    np.testing.assert_allclose(t.denormalize(t.normalize(x)), x, atol=1e-5)
    assert abs(t.normalize(prepared.features).mean()) < 1e-3


def test_sixd_round_trip_numpy_and_torch():
    import torch

    r = rot_y(np.linspace(-3, 3, 7)) @ np.linalg.qr(np.random.default_rng(0).normal(size=(7, 3, 3)))[0]
    r *= np.sign(np.linalg.det(r))[:, None, None]
    np.testing.assert_allclose(sixd_to_matrix(matrix_to_6d(r)), r, atol=1e-12)
    back = sixd_to_matrix(torch.as_tensor(matrix_to_6d(r)))
    np.testing.assert_allclose(back.numpy(), r, atol=1e-12)


def test_inverse_kinematics_reproduces_real_joints(clip):
    _, motion = clip
    rotations = inverse_kinematics(motion.joints, motion.skeleton)
    again = forward_kinematics(rotations, motion.root, motion.skeleton)
    assert np.abs(again - motion.joints).max() < 1e-6


def test_joints_only_motion_gets_rotations_by_ik(clip):
    _, motion = clip
    m = Motion(joints=motion.joints, fps=motion.fps)  # skeleton fitted to the joints
    assert np.abs(m.joints - forward_kinematics(m.rotations, m.root, m.skeleton)).max() < 1e-4


def test_mirror_map_is_an_involution():
    assert (MIRROR[MIRROR] == np.arange(22)).all()
    assert MIRROR[joint("left_wrist")] == joint("right_wrist") and MIRROR[joint("head")] == joint("head")


def test_heading_survives_lying_down():
    from ems.rotations import heading_of

    lying = rot_y(0.7) @ np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # pitched 90 deg: +z points up
    assert heading_of(lying) == pytest.approx(0.7)
    assert heading_of(rot_y(np.array([2.5, -1.0]))) == pytest.approx([2.5, -1.0])
