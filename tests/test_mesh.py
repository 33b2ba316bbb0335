"""ems.views.mesh: shaded bodies rendered offscreen with pyrender (the render extra): skinning by
hand-computed cases, the pelvis height, pictures of a raised left arm and of a real walk's
footprints, videos, and the command line's --view."""
from __future__ import annotations

import imageio_ffmpeg
import numpy as np
import pytest

from ems.errors import EmsError
from ems.motion import Motion
from ems.skeleton import DEFAULT_SKELETON, joint
from ems.views.body import Body, mannequin

from .conftest import clip_path

SIZE = 200


@pytest.fixture(scope="module")
def mesh():
    from ems.views import mesh

    reason = mesh.unavailable()
    if reason:
        pytest.skip(f"shaded rendering needs the render extra and offscreen OpenGL: {reason}")
    return mesh


def _still(motion: Motion, arm_up: bool = False) -> Motion:
    """``motion`` with the left shoulder turned so the left arm points up (or as it is)."""
    rot = motion.rotations.copy()
    if arm_up:
        a = np.pi / 2  # about z: the left arm (+x in the T-pose) turns up to +y
        rot[:, joint("left_shoulder")] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
    return Motion(rot, motion.root, fps=motion.fps, skeleton=motion.skeleton)


def _t_pose(frames: int = 10) -> Motion:
    rot = np.broadcast_to(np.eye(3), (frames, 22, 3, 3)).copy()
    root = np.tile([0.0, DEFAULT_SKELETON.rest_joints()[0, 1] + 0.0, 0.0], (frames, 1))
    return Motion(rot, root, fps=30.0, skeleton=DEFAULT_SKELETON)


def test_skinning_blends_the_joints_transforms_by_weight():
    from ems.views.mesh import skin

    # two joints: 0 at the origin (still), 1 at (1, 0, 0) turned a quarter about z; a vertex at
    # (2, 0, 0) half on each: 0.5 * (2, 0, 0) + 0.5 * ((1, 0, 0) + Rz(90) (1, 0, 0)) = (1.5, 0.5, 0)
    body = Body(np.array([[2.0, 0, 0]], np.float32), np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32),
                np.array([[0, 1, 0, 0]], np.uint16), np.array([[0.5, 0.5, 0, 0]], np.float32),
                np.zeros((0, 3), np.uint32), np.array([[0.0, 0, 0], [1.0, 0, 0]]))
    glob = np.stack([np.eye(3), [[0, -1, 0], [1, 0, 0], [0, 0, 1]]])
    positions = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    np.testing.assert_allclose(skin(body, glob, positions), [[1.5, 0.5, 0.0]], atol=1e-6)


def test_a_body_with_longer_legs_stands_its_pelvis_higher():
    from ems.views.mesh import pose

    motion = _t_pose(3)
    body = mannequin(DEFAULT_SKELETON)
    glob, pos = pose(motion, body)
    np.testing.assert_allclose(pos, np.broadcast_to(motion.joints, pos.shape), atol=1e-6)  # its own body
    np.testing.assert_allclose(glob[:, 0], np.broadcast_to(np.eye(3), (3, 3, 3)))
    bigger = Body(body.positions * 1.25, body.normals, body.colours, body.joints, body.weights, body.faces,
                  body.rest * 1.25, "bigger")
    _, pos_big = pose(motion, bigger)
    feet = [joint("left_foot"), joint("right_foot")]
    # the feet stay on the same floor: the pelvis rises by the difference in leg length
    np.testing.assert_allclose(pos_big[:, feet, 1].min(1), pos[:, feet, 1].min(1), atol=1e-6)
    assert pos_big[0, 0, 1] > pos[0, 0, 1] + 0.1


def _blue_rows(image: np.ndarray) -> np.ndarray:
    """Row indices of the mannequin's left-limb blue pixels."""
    r, g, b = (image[..., k].astype(int) for k in range(3))
    return np.flatnonzero(((b > r + 60) & (b > g + 30)).any(1))


def test_the_left_arm_raised_shows_blue_above_the_head(mesh):
    down, up = (mesh.MeshView(_still(_t_pose(), arm_up=flag)).image(0, SIZE) for flag in (False, True))
    for image in (down, up):
        assert image.shape == (SIZE, SIZE, 3) and image.dtype == np.uint8
        assert (image.reshape(-1, 3).std(0) > 10).all()  # a picture, not a blank
    assert _blue_rows(up).min() < _blue_rows(down).min() - 10  # the blue (left) hand is far higher


def test_a_real_walk_leaves_footprints_as_its_feet_plant(mesh, bandai_dir):
    from ems.export import load_motion

    walk = load_motion(clip_path("dataset-2_walk_normal_001")).resample(12.5)
    view = mesh.MeshView(walk)
    starts = sorted(s for s, _ in view.prints)
    assert len(starts) >= 4  # both feet plant again and again over the clip
    last = walk.num_frames - 1
    assert view.prints_at(0) < view.prints_at(last // 2) < view.prints_at(last) == len(view.prints)
    view.image(last, 64)  # the last frame (nothing drawn ahead of it) shows every print
    assert view.prints_shown == len(view.prints)
    # the camera follows: the body's pelvis projects near the middle of the picture at both ends
    for f in (0, walk.num_frames - 1):
        pelvis = view.positions[f, 0]
        assert np.linalg.norm(view.track[f] - pelvis[[0, 2]]) < 1.0


def test_a_mesh_video_has_every_frame(mesh, tmp_path, bandai_dir):
    from ems.export import load_motion, save

    wave = load_motion(clip_path("dataset-2_wave-left-hand_normal_001")).crop(0, 40)
    out = save(wave, tmp_path / "wave.mp4", fps=wave.fps, view="mesh")
    assert imageio_ffmpeg.count_frames_and_secs(str(out))[0] == wave.num_frames
    gif = save(wave.crop(0, 8), tmp_path / "wave.gif", fps=wave.fps, view="mesh")
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    with pytest.raises(EmsError, match="makes a video"):
        save(wave, tmp_path / "wave.bvh", view="mesh")
    with pytest.raises(EmsError, match="unknown view"):
        save(wave, tmp_path / "w.mp4", view="cartoon")


def test_the_command_line_renders_a_mesh_video_and_refuses_it_for_other_files(mesh, tmp_path, shipped_model,
                                                                            capsys):
    from ems.cli import main

    from .conftest import SHIPPED

    args = ["generate", "--checkpoint", str(SHIPPED), "--action", "waves with the left hand:1", "--view", "mesh"]
    assert main([*args, "--out", str(tmp_path / "w.mp4")]) == 0
    assert 28 <= imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "w.mp4"))[0] <= 31  # 1 s at 30 fps
    capsys.readouterr()
    assert main([*args, "--out", str(tmp_path / "w.npz")]) == 2
    assert "the mesh view (--view mesh) makes a video" in capsys.readouterr().err
    assert not (tmp_path / "w.npz").exists()


def _walking_t_pose(seconds: float = 2.0, fps: float = 12.5) -> Motion:
    """A T-pose gliding 1 m/s along +x: a path for the trail to spread along."""
    frames = int(seconds * fps)
    m = _t_pose(frames)
    root = m.root.copy()
    root[:, 0] = np.arange(frames) / fps
    return Motion(m.rotations, root, fps=fps, skeleton=m.skeleton)


def _orange(image: np.ndarray) -> int:
    r, g, b = (image[..., k].astype(int) for k in range(3))
    return int(((r > b + 60) & (r > g + 20)).sum())


def test_the_trail_colours_each_pose_by_its_action(mesh, tmp_path):
    from ems.views.trail import save_trail_png, trail_image

    walk = _walking_t_pose()
    one = walk.with_segments([("walks", 0.0, 2.0)])
    two = walk.with_segments([("walks", 0.0, 1.0), ("keeps walking", 1.0, 2.0)])
    a, b = trail_image(one, 320, 160), trail_image(two, 320, 160)
    assert a.shape == (160, 320, 3) and (a.reshape(-1, 3).std(0) > 10).all()
    assert _orange(a) < 20 < _orange(b)  # the second action's poses take the second colour (orange)
    out = save_trail_png([two, one], tmp_path / "trail.png", captions=["two actions", "one"], width=320, height=160)
    from PIL import Image

    with Image.open(out) as im:
        assert im.size[0] == 2 * 320 + 10 and im.format == "PNG"
    with pytest.raises(EmsError, match="positive"):
        trail_image(one, every=0)
