"""The animated GLB: container layout, joint animation equal to the motion's joints, skinning, labels."""
import json
import struct

import numpy as np
import pytest

from ems.errors import EmsError
from ems.motion import Motion
from ems.rotations import quat_to_matrix, rot_y
from ems.skeleton import NUM_JOINTS, joint
from ems.views.glb import (BODY_FILL, VIEW_FOV, VIEW_PITCH, follow_path, motion_to_glb, read_glb, save_glb,
                           standing_height)
from ems.views.body import default_body


def _array(gltf, blob, k):
    a = gltf["accessors"][k]
    v = gltf["bufferViews"][a["bufferView"]]
    dtype = {5126: np.float32, 5123: np.uint16, 5125: np.uint32}[a["componentType"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}[a["type"]]
    out = np.frombuffer(blob, dtype, a["count"] * width, v["byteOffset"])
    return out.reshape(a["count"], width) if width > 1 else out


def _posed_nodes(gltf, blob, frame, roots=(0,)):
    """World matrices of the nodes under ``roots`` (default: the joints; ``gltf["scenes"][0]["nodes"]``:
    the whole scene) at one animation key, computed from the file alone."""
    trs = {i: {"t": np.array(n.get("translation", [0, 0, 0]), float),
               "r": np.array(n.get("rotation", [0, 0, 0, 1.0]), float)}
           for i, n in enumerate(gltf["nodes"])}
    anim = gltf["animations"][0]
    for ch in anim["channels"]:
        s = anim["samplers"][ch["sampler"]]
        path = ch["target"]["path"]
        if path in ("translation", "rotation") and s["interpolation"] == "LINEAR":
            trs[ch["target"]["node"]][path[0]] = _array(gltf, blob, s["output"])[frame].astype(float)
    world = {}

    def visit(i, parent):
        m = np.eye(4)
        x, y, z, w = trs[i]["r"]
        m[:3, :3] = quat_to_matrix(np.array([w, x, y, z]))
        m[:3, 3] = trs[i]["t"]
        world[i] = parent @ m
        for c in gltf["nodes"][i].get("children", []):
            visit(c, world[i])

    for i in roots:
        visit(i, np.eye(4))
    return world


@pytest.fixture(scope="module")
def turning_motion():
    """A T-pose that walks 2 m along +z while turning 90 degrees and lifting its left arm."""
    f = 30
    rot = np.tile(np.eye(3), (f, NUM_JOINTS, 1, 1))
    rot[:, 0] = rot_y(np.linspace(0, np.pi / 2, f))
    lift = np.linspace(0, np.pi / 2, f)
    c, s = np.cos(lift), np.sin(lift)
    rot[:, joint("left_shoulder")] = np.stack([np.stack([c, -s, 0 * c], -1), np.stack([s, c, 0 * c], -1),
                                               np.stack([0 * c, 0 * c, 1 + 0 * c], -1)], 1)
    root = np.c_[np.zeros(f), np.full(f, 0.95), np.linspace(0, 2, f)]
    return Motion(rot, root, fps=10.0, segments=[("walks", 0.0, 1.5), ("raises the left arm", 1.5, 3.0)])


def test_container_layout_and_bad_files(turning_motion, tmp_path):
    data = motion_to_glb(turning_motion)
    magic, version, total = struct.unpack_from("<4sII", data)
    assert (magic, version, total) == (b"glTF", 2, len(data)) and len(data) % 4 == 0
    gltf, blob = read_glb(data)
    assert gltf["asset"]["version"] == "2.0" and gltf["buffers"][0]["byteLength"] == len(blob)
    for v in gltf["bufferViews"]:
        assert v["byteOffset"] % 4 == 0 and v["byteOffset"] + v["byteLength"] <= len(blob)
    with pytest.raises(EmsError, match="not a GLB"):
        read_glb(b"PK\x03\x04" + data[4:])
    with pytest.raises(EmsError, match="bytes"):
        read_glb(data[:-4])
    with pytest.raises(EmsError, match=".glb"):
        save_glb(tmp_path / "x.gltf", turning_motion)
    assert save_glb(tmp_path / "x.glb", turning_motion).read_bytes() == data


def test_animated_joints_are_the_motions_joints(turning_motion):
    gltf, blob = read_glb(motion_to_glb(turning_motion))
    for frame in (0, 14, 29):
        world = _posed_nodes(gltf, blob, frame)
        got = np.array([world[j][:3, 3] for j in range(NUM_JOINTS)])
        np.testing.assert_allclose(got, turning_motion.joints[frame], atol=1e-5)
    times = _array(gltf, blob, gltf["animations"][0]["samplers"][0]["input"])
    np.testing.assert_allclose(times[[0, -1]], [0.0, 2.9], atol=1e-6)


def test_skinned_body_follows_its_bones(turning_motion):
    """Every vertex, skinned as a viewer does (world x inverse bind), stays on the capsule of its
    bone: near the joints it hangs from, whatever the pose; the left arm's vertices are blue."""
    gltf, blob = read_glb(motion_to_glb(turning_motion))
    body = next(n for n in gltf["nodes"] if n.get("name") == "body")
    prim = gltf["meshes"][body["mesh"]]["primitives"][0]["attributes"]
    pos, jnt = _array(gltf, blob, prim["POSITION"]), _array(gltf, blob, prim["JOINTS_0"])[:, 0]
    wts = _array(gltf, blob, prim["WEIGHTS_0"])
    np.testing.assert_allclose(wts.sum(1), 1.0)
    ibm = _array(gltf, blob, gltf["skins"][body["skin"]]["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)
    frame = 29
    world = _posed_nodes(gltf, blob, frame)
    skin = np.stack([world[j] @ ibm[j] for j in range(NUM_JOINTS)])
    posed = np.einsum("vab,vb->va", skin[jnt], np.c_[pos, np.ones(len(pos))])[:, :3]
    joints = turning_motion.joints[frame]
    # a vertex hangs from joint j: it lies within its bone's length + radius of that joint
    reach = np.linalg.norm(turning_motion.skeleton.offsets, axis=1).max() + 0.13
    assert (np.linalg.norm(posed - joints[jnt], axis=1) < reach).all()
    left_arm = jnt == joint("left_shoulder")
    assert left_arm.any()
    # the lifted left upper arm points up: its vertices sit above the shoulder
    assert posed[left_arm, 1].mean() > joints[joint("left_shoulder"), 1] + 0.05
    colours = _array(gltf, blob, prim["COLOR_0"])
    assert (colours[left_arm, 2] > colours[left_arm, 0]).all()  # blue
    right_arm = jnt == joint("right_shoulder")
    assert (colours[right_arm, 0] > colours[right_arm, 2]).all()  # orange


def test_one_label_per_action_shown_during_its_segment(turning_motion):
    gltf, blob = read_glb(motion_to_glb(turning_motion))
    names = [n["name"] for n in gltf["nodes"]]
    labels = [i for i, n in enumerate(names) if n.startswith("action ")]
    assert [names[i] for i in labels] == ["action 0: walks", "action 1: raises the left arm"]
    anim = gltf["animations"][0]
    at = np.array([0.0, 0.2, 1.0, 1.49, 1.51, 2.0, 2.9])  # the actions change at 1.5 s; the motion ends at 2.9
    for k, node in enumerate(labels):
        ch = next(c for c in anim["channels"] if c["target"] == {"node": node, "path": "scale"})
        s = anim["samplers"][ch["sampler"]]
        # LINEAR keys (a viewer's STEP keys of scale can go wrong when it loops), evaluated as a viewer does
        keys, scale = _array(gltf, blob, s["input"]), _array(gltf, blob, s["output"])[:, 0]
        assert s["interpolation"] == "LINEAR" and (np.diff(keys) > 0).all() and keys[-1] == pytest.approx(2.9)
        shown = np.interp(at, keys, scale) > 0.5
        assert (shown == ((at < 1.5) if k == 0 else (at >= 1.5))).all(), (k, np.interp(at, keys, scale))
        assert np.interp(at, keys, scale)[~shown].max() < 1e-3
    png = gltf["bufferViews"][gltf["images"][0]["bufferView"]]
    assert blob[png["byteOffset"]:png["byteOffset"] + 8] == b"\x89PNG\r\n\x1a\n"
    # each quad shows its own action's text: the atlas's pixels under its texture coordinates
    # (glTF's v runs down the image) are those of that text drawn alone
    import io

    from PIL import Image

    from ems.views.glb import label_atlas

    atlas = np.asarray(Image.open(io.BytesIO(blob[png["byteOffset"]:png["byteOffset"] + png["byteLength"]])))
    for k, node in enumerate(labels):
        prim = gltf["meshes"][gltf["nodes"][node]["mesh"]]["primitives"][0]
        uv = _array(gltf, blob, prim["attributes"]["TEXCOORD_0"])[:4]
        assert uv[2, 1] < uv[0, 1]  # the quad's top corners take the row's top
        rows = slice(round(uv[:, 1].min() * atlas.shape[0]), round(uv[:, 1].max() * atlas.shape[0]))
        alone = np.asarray(Image.open(io.BytesIO(label_atlas((turning_motion.segments[k].text,))[0])))
        np.testing.assert_array_equal(atlas[rows], alone)
    assert "images" not in read_glb(motion_to_glb(turning_motion, labels=False))[0]
    json.dumps(gltf)  # plain JSON throughout


def _node(gltf, name):
    return next(i for i, n in enumerate(gltf["nodes"]) if n.get("name") == name)


def test_the_camera_follows_the_body_and_frames_it_at_half_the_view(turning_motion):
    """The file's camera keeps the pelvis's averaged path straight ahead, from the front and
    VIEW_PITCH above, at the distance where a standing body spans BODY_FILL of its field of view."""
    gltf, blob = read_glb(motion_to_glb(turning_motion))
    cam = _node(gltf, "camera")
    assert gltf["cameras"][gltf["nodes"][cam]["camera"]]["perspective"]["yfov"] == VIEW_FOV
    look = follow_path(turning_motion.root[:, [0, 2]], turning_motion.fps)
    height = standing_height(default_body(turning_motion.skeleton))
    for frame in (0, 15, 29):
        m = _posed_nodes(gltf, blob, frame, gltf["scenes"][0]["nodes"])[cam]
        eye, forward = m[:3, 3], -m[:3, 2]  # a glTF camera looks down its -z
        assert np.isclose(np.degrees(np.arcsin(-forward[1])), np.degrees(VIEW_PITCH), atol=0.01)
        assert forward[2] < 0 and abs(forward[0]) < 1e-6  # towards the body, from in front of it
        np.testing.assert_allclose(eye[[0, 2]] - [0, np.hypot(*(eye[[0, 2]] - look[frame]))], look[frame], atol=1e-4)
        # a body standing where the camera looks, feet on the floor: its top and feet's angles
        flat = np.hypot(*(eye[[0, 2]] - look[frame]))
        span = np.arctan2(eye[1], flat) + np.arctan2(height - eye[1], flat)
        assert abs(span / VIEW_FOV - BODY_FILL) < 0.05


def test_a_centred_file_moves_the_world_under_the_body_and_animates_the_same_joints(turning_motion):
    """``centred``: a node ``world`` holds the joints, the floor and the labels and moves back by
    the camera's path, so the pelvis stays near the origin in the scene while it walks 2 m; the
    joints' own channels are those of the plain file, and the camera stands still."""
    plain, plain_blob = read_glb(motion_to_glb(turning_motion))
    gltf, blob = read_glb(motion_to_glb(turning_motion, centred=True))
    world = gltf["nodes"][_node(gltf, "world")]
    held = {0, _node(gltf, "floor"), _node(gltf, "labels"), _node(gltf, "where the body went")}
    assert held <= set(world["children"])
    scene = gltf["scenes"][0]["nodes"]
    for frame in (0, 15, 29):
        pelvis = _posed_nodes(gltf, blob, frame, scene)[0][:3, 3]
        assert np.hypot(pelvis[0], pelvis[2]) < 0.35, (frame, pelvis)
        np.testing.assert_allclose([_posed_nodes(gltf, blob, frame)[j][:3, 3] for j in range(NUM_JOINTS)],
                                   turning_motion.joints[frame], atol=1e-5)
    # the scene's bounds: two points, a box centred on the body that holds the floor wherever it slides
    bounds = gltf["meshes"][gltf["nodes"][_node(gltf, "bounds")]["mesh"]]["primitives"][0]["attributes"]["POSITION"]
    lo, hi = np.array(gltf["accessors"][bounds]["min"]), np.array(gltf["accessors"][bounds]["max"])
    np.testing.assert_allclose(lo[[0, 2]], -hi[[0, 2]])
    assert lo[1] == 0 and hi[1] > 1.5  # from the floor to above the head
    floor = gltf["accessors"][gltf["meshes"][gltf["nodes"][_node(gltf, "floor")]["mesh"]]["primitives"][0][
        "attributes"]["POSITION"]]
    for frame in (0, 15, 29):
        shift = _posed_nodes(gltf, blob, frame, scene)[_node(gltf, "floor")][:3, 3]
        assert (np.array(floor["min"]) + shift >= lo - 1e-6).all()
        assert (np.array(floor["max"]) + shift <= hi + 1e-6).all()
    moved = {c["target"]["node"] for c in gltf["animations"][0]["channels"]}
    assert _node(gltf, "camera") not in moved and _node(plain, "camera") in {
        c["target"]["node"] for c in plain["animations"][0]["channels"]}


def test_the_floor_shows_where_the_body_went(turning_motion):
    gltf, blob = read_glb(motion_to_glb(turning_motion))
    trail = gltf["nodes"][_node(gltf, "where the body went")]
    xyz = _array(gltf, blob, gltf["meshes"][trail["mesh"]]["primitives"][0]["attributes"]["POSITION"])
    assert np.all(xyz[:, 1] > 0) and np.all(xyz[:, 1] < 0.01)  # on the floor, just above it
    path = turning_motion.root[:, [0, 2]]
    near = np.linalg.norm(xyz[:, None, [0, 2]] - path[None], axis=-1).min(1)
    assert near.max() < 0.05 and np.ptp(xyz[:, 2]) > 1.9  # along the whole 2 m walk


def _fake_smpl(path, family="smpl"):
    """A format-faithful synthetic model file (tests/smpl_files.py) on the default skeleton, its
    pelvis 25 cm up as SMPL's is; returns the 22 body joints' rest positions."""
    from ems.skeleton import DEFAULT_SKELETON

    from .smpl_files import write_smpl_file

    rest = DEFAULT_SKELETON.rest_joints() + [0.0, 0.25, 0.0]  # SMPL's pelvis is not at the origin
    write_smpl_file(path, family, rest)
    return rest


def test_an_smpl_model_file_dresses_the_motion(turning_motion, tmp_path, monkeypatch):
    from ems.views.body import smpl_body

    rest = _fake_smpl(tmp_path / "SMPL_FAKE.npz")
    body = smpl_body(tmp_path / "SMPL_FAKE.npz")
    np.testing.assert_allclose(body.rest, rest - rest[0], atol=1e-6)
    assert body.joints.max() < NUM_JOINTS  # the hand joints handed their skin to the wrists
    hand = body.joints[:, 0] == joint("left_wrist")
    assert hand.sum() >= 6 and (body.colours[hand, 2] > body.colours[hand, 0]).all()
    monkeypatch.setenv("EMS_SMPL_MODEL", str(tmp_path / "SMPL_FAKE.npz"))
    gltf, blob = read_glb(motion_to_glb(turning_motion))
    assert gltf["meshes"][0]["name"] == "smpl (SMPL_FAKE)"
    world = _posed_nodes(gltf, blob, 29)
    got = np.array([world[j][:3, 3] for j in range(NUM_JOINTS)])
    np.testing.assert_allclose(got, turning_motion.joints[29], atol=1e-5)  # same bones: same joints


def test_smpl_files_that_are_not_usable(tmp_path, monkeypatch):
    from ems.views.body import smpl_body

    (tmp_path / "model.pkl").write_bytes(b"\x80\x04not unpickled")
    with pytest.raises(EmsError, match="pickles, which ems never loads"):
        smpl_body(tmp_path / "model.pkl")
    with pytest.raises(EmsError, match="no such SMPL model file"):
        smpl_body(tmp_path / "missing.npz")
    np.savez(tmp_path / "other.npz", v_template=np.zeros((3, 3)))
    with pytest.raises(EmsError, match="no f, weights, J_regressor, kintree_table, shapedirs, posedirs array"):
        smpl_body(tmp_path / "other.npz")
    (tmp_path / "junk.npz").write_bytes(b"junk")
    with pytest.raises(EmsError, match="not a readable SMPL model"):
        smpl_body(tmp_path / "junk.npz")
    monkeypatch.setenv("EMS_SMPL_MODEL", str(tmp_path / "gone.npz"))
    from ems.views.body import default_body

    with pytest.raises(EmsError, match="EMS_SMPL_MODEL=.*gone.npz: no such file"):
        default_body(None)
