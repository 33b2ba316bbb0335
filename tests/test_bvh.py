"""BVH reading and writing: real clips, hand-made files, truncated and corrupt files."""
from __future__ import annotations

import gzip

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ems.data.bvh import Bvh, read_bvh, read_bvh_header, write_bvh
from ems.errors import BvhError

from .conftest import clip_path

CLIPS = ["dataset-2_wave-left-hand_normal_001", "dataset-2_walk-turn-right_active_010",
         "dataset-1_bow_happy_001", "dataset-1_walk-back_normal_001"]


@pytest.fixture(scope="module")
def walk(bandai_dir) -> Bvh:
    return read_bvh(clip_path("dataset-2_walk_normal_001"))


def test_reads_bandai_hierarchy_and_frames(walk):
    assert walk.names[:3] == ["joint_Root", "Hips", "Spine"] and len(walk.names) == 22
    assert walk.rotations.shape == (walk.num_frames, 22, 3, 3)
    assert walk.fps == pytest.approx(30.0, rel=1e-4)
    assert walk.euler_order(walk.index("Hips")) == "ZXY"


def test_header_matches_full_read(walk):
    frames, frame_time = read_bvh_header(clip_path("dataset-2_walk_normal_001"))
    assert (frames, frame_time) == (walk.num_frames, walk.frame_time)


def test_hips_take_their_position_channels_not_their_offset(walk):
    # docs/data.md: the Hips OFFSET is about -427 cm in z and unused; hips stand 0.88-0.92 m high
    _, pos = walk.global_transforms()
    height = pos[:, walk.index("Hips"), 1] / 100
    assert 0.8 < height.mean() < 1.0


def test_walking_speed_matches_lessons(walk):
    _, pos = walk.global_transforms()
    hips = pos[:, walk.index("Hips")] / 100
    speed = np.linalg.norm(hips[-1, [0, 2]] - hips[0, [0, 2]]) / (walk.num_frames / walk.fps)
    assert 0.9 < speed < 1.5  # docs/data.md: walks 1.16 m/s


@pytest.mark.parametrize("name", CLIPS)
def test_write_then_read_reproduces_real_clip(bandai_dir, tmp_path, name):
    original = read_bvh(clip_path(name))
    copy = read_bvh(write_bvh(tmp_path / "copy.bvh", original))
    assert copy.names == original.names and (copy.parents == original.parents).all()
    np.testing.assert_allclose(copy.offsets, original.offsets, atol=1e-6)
    np.testing.assert_allclose(copy.positions, original.positions, atol=1e-6)
    np.testing.assert_allclose(copy.rotations, original.rotations, atol=1e-6)
    assert copy.frame_time == pytest.approx(original.frame_time)


def test_gzip_output_reads_back(walk, tmp_path):
    path = write_bvh(tmp_path / "walk.bvh.gz", walk)
    assert path.read_bytes()[:2] == b"\x1f\x8b"
    np.testing.assert_allclose(read_bvh(path).rotations, walk.rotations, atol=1e-6)


HAND_MADE = """HIERARCHY
ROOT root
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
  JOINT arm
  {
    OFFSET 10 0 0
    CHANNELS 3 Yrotation Xrotation Zrotation
    End Site
    {
      OFFSET 5 0 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
1 2 3 0 0 90 0 0 0
0 0 0 0 0 0 90 0 0
"""


def test_three_channel_joints_and_other_euler_orders(tmp_path):
    path = tmp_path / "hand.bvh"
    path.write_text(HAND_MADE)
    b = read_bvh(path)
    assert b.euler_order(0) == "XYZ" and b.euler_order(1) == "YXZ"
    assert b.end_sites[1] == pytest.approx([5, 0, 0])
    _, pos = b.global_transforms()
    # frame 0: root at (1,2,3) turned 90 deg about z, so the arm's +x offset points to +y
    np.testing.assert_allclose(pos[0, 1], [1, 12, 3], atol=1e-9)
    # frame 1: the arm's own 90 deg about y does not move the arm joint itself
    np.testing.assert_allclose(pos[1, 1], [10, 0, 0], atol=1e-9)
    expected = Rotation.from_euler("YXZ", [90, 0, 0], degrees=True).as_matrix()
    np.testing.assert_allclose(b.rotations[1, 1], expected, atol=1e-12)
    again = read_bvh(write_bvh(tmp_path / "again.bvh", b))
    np.testing.assert_allclose(again.rotations, b.rotations, atol=1e-9)


def _lines(name):
    return gzip.decompress(clip_path(name).read_bytes()).decode().splitlines()


def test_truncated_frames_name_file_and_line(bandai_dir, tmp_path):
    lines = _lines(CLIPS[0])
    cut = tmp_path / "cut.bvh"
    # cut in the middle of a frame line, as an interrupted copy does
    cut.write_text("\n".join(lines[:200]) + "\n" + lines[200][: len(lines[200]) // 2])
    with pytest.raises(BvhError) as e:
        read_bvh(cut)
    assert "cut.bvh, line 201" in str(e.value) and "truncated" in str(e.value)


def test_missing_frames_are_reported(bandai_dir, tmp_path):
    lines = _lines(CLIPS[0])
    cut = tmp_path / "short.bvh"
    cut.write_text("\n".join(lines[:250]) + "\n")
    with pytest.raises(BvhError, match=r"declares \d+ frames but the file has \d+"):
        read_bvh(cut)


def test_truncated_gzip_stream(bandai_dir, tmp_path):
    raw = clip_path(CLIPS[0]).read_bytes()
    cut = tmp_path / "cut.bvh.gz"
    cut.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(BvhError, match="cut.bvh.gz: the gzip stream is broken or truncated"):
        read_bvh(cut)


def test_truncated_hierarchy(bandai_dir, tmp_path):
    cut = tmp_path / "head.bvh"
    cut.write_text("\n".join(_lines(CLIPS[0])[:40]))
    with pytest.raises(BvhError, match="hierarchy ends before its joints are closed"):
        read_bvh(cut)


def test_non_numeric_value_names_its_line(tmp_path):
    path = tmp_path / "bad.bvh"
    path.write_text(HAND_MADE.replace("0 0 0 0 0 0 90 0 0", "0 0 0 0 zero 0 90 0 0"))
    with pytest.raises(BvhError, match="bad.bvh, line 20: frame 1 has a value that is not a number"):
        read_bvh(path)


def test_not_a_bvh(tmp_path):
    path = tmp_path / "notes.bvh"
    path.write_text("hello\n")
    with pytest.raises(BvhError, match="not a BVH file"):
        read_bvh(path)


def test_missing_file(tmp_path):
    with pytest.raises(BvhError, match="no such file"):
        read_bvh(tmp_path / "nothing.bvh")


def test_rounded_frame_time_means_a_round_rate(walk, tmp_path):
    assert walk.frame_time == pytest.approx(0.0333333) and walk.fps == 30.0
    assert read_bvh(write_bvh(tmp_path / "w.bvh", walk)).fps == 30.0


def test_joint_without_channels_is_written_with_channels_0(tmp_path):
    path = tmp_path / "hand.bvh"
    path.write_text(HAND_MADE)
    b = read_bvh(path)
    b.channels[1] = ()
    text = (write_bvh(tmp_path / "none.bvh", b)).read_text()
    assert "CHANNELS 0" in text
    assert read_bvh(tmp_path / "none.bvh").channels[1] == ()
