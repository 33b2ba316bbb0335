"""Generated motion out onto the user's rig as GLB and from the command line (ems.rig,
ems.export.save, ems generate --rig); the BVH writer itself is tested in test_humanoid.py."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ems.cli import main
from ems.data.bvh import read_bvh, write_bvh
from ems.data.joint_matching import map_skeleton
from ems.export import load_motion, save
from ems.rig import motion_on_rig, rig_frame
from ems.views.glb import read_glb

from benchmarks.skeletons import CONVENTIONS, cmu_style_rig, renamed, reposed, z_up

from .conftest import SHIPPED, clip_path
from .test_humanoid import CLIP


@pytest.fixture(scope="module")
def rig(bandai_dir):
    """A Mixamo-named rig, re-posed rest, z up, centimetres: one frame of the Bandai clip."""
    b = z_up(reposed(renamed(read_bvh(clip_path(CLIP)), CONVENTIONS["Mixamo"]), seed=5))
    return dataclasses.replace(b, rotations=b.rotations[:1], positions=b.positions[:1])


def glb_positions(gltf: dict, blob: bytes, frame: int) -> dict[str, np.ndarray]:
    """World positions of the GLB's joint nodes at an animation frame (forward kinematics of TRS)."""
    nodes = gltf["nodes"]
    acc = gltf["accessors"]

    def read(i):
        a, v = acc[i], gltf["bufferViews"][acc[i]["bufferView"]]
        width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[a["type"]]
        start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        return np.frombuffer(blob, np.float32, a["count"] * width, start).reshape(a["count"], width)

    anim = gltf["animations"][0]
    local = {k: (np.array(n.get("translation", [0, 0, 0]), float), np.eye(3)) for k, n in enumerate(nodes)}
    for ch in anim["channels"]:
        value = read(anim["samplers"][ch["sampler"]]["output"])[frame]
        t, r = local[ch["target"]["node"]]
        local[ch["target"]["node"]] = ((value, r) if ch["target"]["path"] == "translation"
                                       else (t, Rotation.from_quat(value).as_matrix()))
    out = {}

    def walk(k, R, p):
        t, r = local[k]
        p2, R2 = p + R @ t, R @ r
        out[nodes[k]["name"]] = p2
        for c in nodes[k].get("children", []):
            walk(c, R2, p2)

    for root in gltf["scenes"][0]["nodes"]:
        if "mesh" not in nodes[root]:
            walk(root, np.eye(3), np.zeros(3))
    return out


def test_a_glb_on_the_rig_has_its_joints_and_plays_the_bvh_in_metres_y_up(rig, tmp_path, bandai_dir):
    motion = load_motion(clip_path(CLIP)).resample(30)
    gltf, blob = read_glb(save(motion, tmp_path / "on_rig.glb", rig=rig).read_bytes())
    names = [n["name"] for n in gltf["nodes"]]
    assert names[:len(rig.names)] == rig.names
    animated = motion_on_rig(motion, rig)
    R, metres = rig_frame(rig, map_skeleton(rig))
    assert metres == 0.01  # centimetres
    _, world = animated.global_transforms()
    for frame in (0, 40, motion.num_frames - 1):
        got = glb_positions(gltf, blob, frame)
        expected = metres * world[frame] @ R.T
        err = max(np.linalg.norm(got[n] - expected[j]) for j, n in enumerate(rig.names))
        assert err < 1e-4  # metres
        head, foot = got["mixamorig:Head"], got["mixamorig:LeftFoot"]
        assert head[1] - foot[1] > 1.2  # y up in the GLB, whatever the rig's own up axis
    # the mapped joints are the motion's (same proportions here: the same positions)
    pelvis = glb_positions(gltf, blob, 40)["mixamorig:Hips"]
    assert np.linalg.norm(pelvis - motion.joints[40, 0]) < 0.02


def test_ems_generate_writes_onto_a_rig_and_a_bad_rig_fails_first(rig, tmp_path, shipped_model, capsys):
    rig_path = write_bvh(tmp_path / "character.bvh", rig)
    args = ["generate", "--checkpoint", str(SHIPPED), "--action", "waves the left hand:2"]
    assert main([*args, "--rig", str(rig_path), "--out", str(tmp_path / "wave.bvh")]) == 0
    out = read_bvh(tmp_path / "wave.bvh")
    assert out.names == rig.names and out.num_frames == 60
    assert main([*args, "--rig", str(rig_path), "--out", str(tmp_path / "wave.glb")]) == 0
    assert read_glb((tmp_path / "wave.glb").read_bytes())[0]["nodes"][1]["name"] == "mixamorig:Hips"
    capsys.readouterr()
    assert main([*args, "--rig", str(tmp_path / "nope.bvh"), "--out", str(tmp_path / "x.bvh")]) == 2
    assert "no such rig file" in capsys.readouterr().err
    assert main([*args, "--rig", str(rig_path), "--out", str(tmp_path / "x.mp4")]) == 2
    assert "a rig (--rig) applies to .bvh, .bvh.gz or .glb output" in capsys.readouterr().err
    assert not (tmp_path / "x.bvh").exists() and not (tmp_path / "x.mp4").exists()


def test_a_cmu_style_rig_with_joints_at_one_place_gets_the_motions_limbs_and_spine(tmp_path, bandai_dir):
    from ems.data.humanoid import smpl_joints
    from ems.export import save_bvh
    from ems.skeleton import JOINT_NAMES

    rig = cmu_style_rig()
    mapping = map_skeleton(rig)
    named = {n: (rig.names[v] if isinstance(v, (int, np.integer)) else v) for n, v in mapping.joints.items()}
    assert named["neck"] == "Neck" and named["spine1"] == "Spine" and named["left_collar"] == "LeftShoulder"
    # the neck sits where Spine1 is: spine2 and spine3 are placed below it, not on it
    spine, neck = rig.names.index("Spine"), rig.names.index("Neck")
    assert named["spine2"][:2] == named["spine3"][:2] == (spine, neck)
    motion = load_motion(clip_path(CLIP))
    out = read_bvh(save_bvh(tmp_path / "cmu_style.bvh", motion, rig=rig))
    assert out.names == rig.names
    back, reading = smpl_joints(out)
    assert reading.unit == "unknown" and reading.convention == "CMU"
    i = {n: k for k, n in enumerate(JOINT_NAMES)}

    def direction(joints, a, b):
        v = joints[:, i[b]] - joints[:, i[a]]
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    for a, b in [("left_hip", "left_knee"), ("left_knee", "left_ankle"), ("right_ankle", "right_foot"),
                 ("left_shoulder", "left_elbow"), ("right_elbow", "right_wrist"), ("neck", "head"),
                 ("pelvis", "spine1")]:  # the limbs, the head and the lower back point where the clip's do
        cos = np.einsum("fc,fc->f", direction(back, a, b), direction(motion.joints, a, b))
        assert cos.min() > np.cos(np.radians(1.0)), (a, b)
    across = np.einsum("fc,fc->f", direction(back, "right_hip", "left_hip"), direction(motion.joints, "right_hip", "left_hip"))
    assert across.min() > np.cos(np.radians(1.0))  # the hip line too, though the rig's hips sit lower


def test_a_dummy_root_follows_the_pelvis_along_the_floor(rig, bandai_dir):
    """Unreal's root, Bandai's joint_Root: root motion under the pelvis, as game engines expect
    (the Bandai rig's own rest puts its Hips 4.5 m from the root, where the capture began)."""
    motion = load_motion(clip_path(CLIP))
    out = motion_on_rig(motion, rig)
    R, metres = rig_frame(rig, map_skeleton(rig))
    _, world = out.global_transforms()
    world = metres * world @ R.T  # metres, y up
    root, hips = out.names.index("Root"), out.names.index("mixamorig:Hips")
    assert np.abs(world[:, root, [0, 2]] - world[:, hips, [0, 2]]).max() < 1e-6  # right under the pelvis
    rest_height = metres * (R @ rig.offsets[root])[1]
    assert np.abs(world[:, root, 1] - rest_height).max() < 1e-6  # at its rest height: on the floor
    np.testing.assert_allclose(world[:, hips], motion.joints[:, 0], atol=1e-6)  # the pelvis is the motion's


def test_the_rigs_unit_can_be_given_when_its_height_would_mislead(tmp_path, bandai_dir, shipped_model):
    """A child-sized rig in centimetres reads as inches by its height; --rig-units cm sets the GLB right."""
    from ems.data.humanoid import smpl_joints

    b = renamed(read_bvh(clip_path(CLIP)), CONVENTIONS["Unreal"])
    small = b.offsets * 0.6
    child = dataclasses.replace(b, offsets=small, rotations=b.rotations[:1], positions=small[None].copy())
    assert smpl_joints(child)[1].unit == "inch"  # the guess
    motion = load_motion(clip_path(CLIP))
    heights = {}
    for unit in (None, "cm"):
        gltf, blob = read_glb(save(motion, tmp_path / f"child_{unit}.glb", rig=child, rig_units=unit).read_bytes())
        got = glb_positions(gltf, blob, 0)
        heights[unit] = got["head"][1] - min(got["foot_l"][1], got["foot_r"][1])
    assert heights[None] / heights["cm"] == pytest.approx(2.54, rel=1e-3)
    assert 0.6 < heights["cm"] < 1.1 and heights[None] > 1.8  # a child's head height, not a giant's
    rig_path = write_bvh(tmp_path / "child.bvh", child)
    args = ["generate", "--checkpoint", str(SHIPPED), "--action", "walks forward:2"]
    assert main([*args, "--rig", str(rig_path), "--rig-units", "cm", "--out", str(tmp_path / "c.glb")]) == 0
    assert main([*args, "--rig-units", "cm", "--out", str(tmp_path / "d.bvh")]) == 2
    assert not (tmp_path / "d.bvh").exists()
