"""Any humanoid BVH onto SMPL-22 (ems.data.humanoid): Bandai-Namco clips rebuilt as other
skeletons (renamed to each convention, with extra and missing joints, re-posed rests, z up,
other units) must come back as the same SMPL-22 joints as the Bandai retargeting gives."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ems.data.bvh import read_bvh, write_bvh
from ems.data.joint_matching import map_skeleton, words
from ems.data.humanoid import smpl_joints
from ems.data.retarget import bandai_joints
from ems.errors import EmsError
from ems.export import load_motion
from ems.skeleton import JOINT_NAMES

from benchmarks.skeletons import (BANDAI, BIOVISION, CONVENTIONS, renamed, reposed, scaled, with_joint,
                                  without_leaf, z_up)  # other skeletons built from a Bandai clip

from .conftest import clip_path

CLIP = "dataset-2_wave-left-hand_normal_001"
EXPECTED_CONVENTION = {"Mixamo": "Mixamo", "CMU": "CMU", "CMU (ASF)": "CMU", "Unreal": "Unreal",
                       "Blender": "Blender"}


@pytest.fixture(scope="module")
def bandai(bandai_dir):
    return read_bvh(clip_path(CLIP))


def test_a_skeleton_whose_toes_are_only_end_sites_puts_the_feet_there(bandai, tmp_path):
    biovision = without_leaf(without_leaf(renamed(bandai, BIOVISION), "LeftToe"), "RightToe")
    assert "LeftToe" not in biovision.names
    joints, reading = smpl_joints(biovision)
    assert reading.convention == "Biovision"
    np.testing.assert_allclose(joints, bandai_joints(bandai), atol=1e-6)
    # and back onto it: the ankles turn so that their End Sites (the toes) go where the motion's do
    from ems.export import save_bvh

    motion = load_motion(clip_path(CLIP))
    rig = dataclasses.replace(biovision, rotations=biovision.rotations[:1], positions=biovision.positions[:1])
    out = read_bvh(save_bvh(tmp_path / "on_biovision.bvh", motion, rig=rig))
    err = np.linalg.norm(smpl_joints(out)[0] - motion.joints, axis=-1)
    foot = [JOINT_NAMES.index("left_foot"), JOINT_NAMES.index("right_foot")]
    assert err[:, foot].mean() < 0.002 and err.mean() < 0.002


def test_joint_names_are_read_for_side_and_part():
    assert words("mixamorig:LeftForeArm") == ("left", "forearm")
    assert words("LHipJoint") == ("left", "hipjoint")
    assert words("thigh_l") == ("left", "thigh")
    assert words("upper_arm.R") == ("right", "upperarm")
    assert words("rhumerus") == ("right", "humerus")
    assert words("lowerneck") == (None, "lowerneck")  # a leading l is a side only before a limb's name
    assert words("spine_03") == (None, "spine")


@pytest.mark.parametrize("convention", list(CONVENTIONS))
def test_each_convention_maps_to_the_same_smpl_joints(bandai, convention):
    reference = bandai_joints(bandai)
    joints, reading = smpl_joints(renamed(bandai, CONVENTIONS[convention]))
    np.testing.assert_allclose(joints, reference, atol=1e-9)
    assert reading.convention == EXPECTED_CONVENTION[convention] and reading.unit == "cm" and reading.up == "y"


def test_extra_joints_fingers_twist_bones_props_and_a_zero_length_hip_are_ignored(bandai):
    mixamo = renamed(bandai, CONVENTIONS["Mixamo"])
    extra = with_joint(mixamo, "mixamorig:LeftHandIndex1", "mixamorig:LeftHand", [8.0, 0.5, 0.0])
    extra = with_joint(extra, "mixamorig:LeftHandIndex2", "mixamorig:LeftHandIndex1", [3.0, 0.0, 0.0])
    extra = with_joint(extra, "upperarm_twist_01_l", "mixamorig:LeftArm", [10.0, 0.0, 0.0])
    extra = with_joint(extra, "prop_sword", "mixamorig:RightHand", [0.0, -20.0, 0.0])
    extra = with_joint(extra, "mixamorig:LeftToe_End", "mixamorig:LeftToeBase", [0.0, 0.0, 5.0])
    extra = with_joint(extra, "LHipJoint", "mixamorig:Hips", [0.0, 0.0, 0.0], before="mixamorig:LeftUpLeg")
    joints, _ = smpl_joints(extra)
    np.testing.assert_allclose(joints, bandai_joints(bandai), atol=1e-9)


@pytest.mark.parametrize("k, unit", [(0.01, "m"), (1 / 2.54, "inch"), (10.0, "mm"), (1.0, "cm"), (4.0, "unknown")])
def test_any_rest_pose_up_axis_and_unit(bandai, k, unit):
    other = scaled(z_up(reposed(renamed(bandai, CONVENTIONS["Unreal"]), seed=int(k * 100))), k)
    joints, reading = smpl_joints(other)
    assert reading.up == "z" and reading.unit == unit
    reference = bandai_joints(bandai)
    if unit == "unknown":  # scaled to the default body's height: the same shape at another size
        ratio = np.linalg.norm(reference[0, 15] - reference[0, 0]) / np.linalg.norm(joints[0, 15] - joints[0, 0])
        assert 0.5 < ratio < 2.0
        joints = joints * ratio
    np.testing.assert_allclose(joints, reference, atol=1e-6)


def test_a_written_file_of_another_skeleton_loads_as_a_motion(bandai, tmp_path):
    path = write_bvh(tmp_path / "mixamo.bvh", renamed(bandai, CONVENTIONS["Mixamo"]))
    motion = load_motion(path)
    reference = bandai_joints(bandai)
    assert motion.num_frames == bandai.num_frames and motion.fps == bandai.fps
    err = np.linalg.norm(motion.joints - reference, axis=-1)
    assert err.mean() < 0.005 and err.max() < 0.03  # rotations by IK on the fitted skeleton, in metres
    assert motion.rotations.shape == (bandai.num_frames, 22, 3, 3)


def test_an_unreadable_skeleton_says_which_joints_and_a_map_fixes_it(bandai, tmp_path):
    opaque = renamed(bandai, {n: f"j{k:02d}" for k, n in enumerate(BANDAI)})
    with pytest.raises(EmsError, match=r"cannot tell which of its joints are the SMPL joints .*left_hip.*start from"):
        map_skeleton(opaque)
    user = {"pelvis": "j01", "spine1": "j02", "spine2": "j03", "neck": "j04", "head": "j05", "left_collar": "j06",
            "left_shoulder": "j07", "left_elbow": "j08", "left_wrist": "j09", "right_collar": "j10",
            "right_shoulder": "j11", "right_elbow": "j12", "right_wrist": "j13", "left_hip": "j14", "left_knee": "j15",
            "left_ankle": "j16", "left_foot": "j17", "right_hip": "j18", "right_knee": "j19", "right_ankle": "j20",
            "right_foot": "j21"}
    joints, _ = smpl_joints(opaque, user)
    np.testing.assert_allclose(joints, bandai_joints(bandai), atol=1e-9)
    with pytest.raises(EmsError, match="lacks: nothing_like_it"):
        map_skeleton(opaque, {"pelvis": "nothing_like_it"})
    with pytest.raises(EmsError, match="do not exist: tail"):
        map_skeleton(opaque, {"tail": "j01"})
    path = tmp_path / "map.json"
    path.write_text(__import__("json").dumps(user))
    bvh_path = write_bvh(tmp_path / "opaque.bvh", opaque)
    assert load_motion(bvh_path, joint_map=path).num_frames == bandai.num_frames


# ----------------------------------------------------------------------------- onto the user's rig

def _bone_directions(joints):
    from ems.skeleton import PARENTS

    v = joints[:, 1:] - joints[:, PARENTS[1:]]
    return v / np.linalg.norm(v, axis=-1, keepdims=True).clip(1e-12)


def test_a_clip_written_back_onto_its_own_rig_in_another_convention_comes_back(bandai, tmp_path):
    from ems.export import save_bvh

    motion = load_motion(clip_path(CLIP))  # the Bandai clip on SMPL-22
    rig = z_up(reposed(renamed(bandai, CONVENTIONS["Mixamo"]), seed=3))
    rig = dataclasses.replace(rig, rotations=rig.rotations[:1], positions=rig.positions[:1])
    out = read_bvh(save_bvh(tmp_path / "on_rig.bvh", motion, rig=rig))
    assert out.names == rig.names and out.channels[1] == rig.channels[1] and out.num_frames == motion.num_frames
    np.testing.assert_allclose(out.offsets, rig.offsets, atol=1e-5)  # the rig's own rest offsets
    joints, reading = smpl_joints(out)
    assert reading.up == "z" and reading.convention == "Mixamo"
    err = np.linalg.norm(joints - bandai_joints(bandai), axis=-1)
    assert err.mean() < 0.002 and err.max() < 0.01  # metres: the same motion, through SMPL-22 and back


def test_a_rig_of_other_proportions_gets_the_motions_directions_and_keeps_its_extra_joints(bandai, tmp_path):
    from ems.export import save_bvh

    motion = load_motion(clip_path(CLIP))
    rig = renamed(bandai, CONVENTIONS["Unreal"])
    long_arms = rig.offsets.copy()
    for n in ("upperarm_l", "lowerarm_l", "hand_l", "upperarm_r", "lowerarm_r", "hand_r"):
        long_arms[rig.names.index(n)] *= 1.4
    long_arms[rig.names.index("calf_l")] *= 0.8
    long_arms[rig.names.index("calf_r")] *= 0.8
    rig = dataclasses.replace(rig, offsets=long_arms, rotations=rig.rotations[:1], positions=long_arms[None].copy())
    rig = with_joint(rig, "index_01_l", "hand_l", [9.0, 0.0, 0.0])
    out = read_bvh(save_bvh(tmp_path / "long.bvh", motion, rig=rig))
    joints, _ = smpl_joints(out)
    cos = np.einsum("fjc,fjc->fj", _bone_directions(joints), _bone_directions(motion.joints))
    spine3 = JOINT_NAMES.index("spine3") - 1  # virtual on both: between the chest and the neck
    keep = [k for k in range(21) if k != spine3]
    assert cos[:, keep].min() > np.cos(np.radians(3))  # every bone points where the motion's does
    finger = out.names.index("index_01_l")
    assert np.allclose(out.rotations[:, finger], np.eye(3), atol=1e-5)  # extra joints stay at rest
    # the root moves as the motion's pelvis scaled by the legs (0.8x shins)
    travel = np.linalg.norm(joints[-1, 0, [0, 2]] - joints[0, 0, [0, 2]])
    travel_motion = np.linalg.norm(motion.joints[-1, 0, [0, 2]] - motion.joints[0, 0, [0, 2]])
    assert travel < travel_motion or travel_motion < 0.05


def test_a_rig_that_is_not_a_file_or_not_humanoid_gets_one_clear_error(bandai, tmp_path):
    from ems.export import save_bvh

    motion = load_motion(clip_path(CLIP))
    with pytest.raises(EmsError, match="no such rig file"):
        save_bvh(tmp_path / "x.bvh", motion, rig=tmp_path / "missing.bvh")
    opaque = renamed(bandai, {n: f"j{k:02d}" for k, n in enumerate(BANDAI)})
    with pytest.raises(EmsError, match="cannot tell which of its joints"):
        save_bvh(tmp_path / "x.bvh", motion, rig=opaque)
    assert not (tmp_path / "x.bvh").exists()
