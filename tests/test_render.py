"""ems.views.render (and the stick scene, ems.views.stick): videos and stills of real Bandai-Namco clips, timelines, and bad input."""
from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest

from ems.errors import EmsError
from ems.views import Panel, current_segment, plot_timeline, render_frames, render_video, save_frame_png
from ems.views import stick

from .conftest import clip_path

FPS = 30.0
SIZE = 160  # small panels keep the tests quick
WALK_SEGMENTS = [("start walking", 0.0, 1.0), ("walk forward at a normal pace", 1.0, 3.0),
                 SimpleNamespace(text="keep walking", start=3.0, end=9.1)]


def _clip(name: str, caption: str, segments=()) -> Panel:
    from ems.data.bvh import read_bvh

    bvh = read_bvh(clip_path(f"dataset-2_{name}"))
    _, pos = bvh.global_transforms()
    left = [i for i, n in enumerate(bvh.names) if n.endswith("_L")]
    right = [i for i, n in enumerate(bvh.names) if n.endswith("_R")]
    return Panel(pos / 100.0, bvh.parents, caption, segments, left, right)


@pytest.fixture(scope="module")
def walk(bandai_dir) -> Panel:  # bandai_dir: the data is there (or the test says where it looked)
    return _clip("walk_normal_001", "walk normal", WALK_SEGMENTS)


@pytest.fixture(scope="module")
def wave(bandai_dir) -> Panel:
    return _clip("wave-left-hand_normal_001", "wave left hand",
                 [("raise the left hand", 0.0, 1.5), ("wave", 1.5, 4.5), ("lower it", 4.5, 6.6)])


def _cut(p: Panel, n: int) -> Panel:
    return Panel(p.joints[:n], p.parents, p.caption, p.segments, p.left, p.right)


def _bone_pixels(frames: np.ndarray) -> np.ndarray:
    """Per frame, the number of strongly red or blue pixels (the coloured limbs) in the view."""
    f = frames[:, 30 * SIZE // 360: 30 * SIZE // 360 + SIZE].astype(int)  # below the caption row
    return ((np.abs(f[..., 0] - f[..., 2]) > 90)).sum(axis=(1, 2))


def test_mp4_written_readable_with_frame_count(tmp_path, walk, wave):
    out = render_video([_cut(walk, 45), _cut(wave, 30)], tmp_path / "pair.mp4", FPS, size=SIZE,
                       title="t")
    assert out == tmp_path / "pair.mp4" and out.stat().st_size > 1000
    assert imageio_ffmpeg.count_frames_and_secs(str(out))[0] == 45  # the longer panel sets the length
    frames = iio.imread(out, plugin="FFMPEG", index=None)
    assert frames.shape[0] == 45 and frames.shape[1] % 2 == 0 and frames.shape[2] == 2 * SIZE
    assert [p.name for p in tmp_path.iterdir()] == ["pair.mp4"]  # no temporary file left


def test_frames_drawn_by_two_processes_make_the_same_video(tmp_path, walk, wave):
    """``workers=2``: two forked processes each draw and encode a run of frames and ffmpeg joins
    them: every frame there, in order (each decoded frame is the one-process video's frame), no
    part left beside the file."""
    panels = [_cut(walk, 120), _cut(wave, 90)]
    one = render_video(panels, tmp_path / "one.mp4", FPS, size=SIZE)
    two = render_video(panels, tmp_path / "two.mp4", FPS, size=SIZE, workers=2)
    a = iio.imread(one, plugin="FFMPEG", index=None).astype(int)
    b = iio.imread(two, plugin="FFMPEG", index=None).astype(int)
    assert a.shape == b.shape and a.shape[0] == 120

    def moved(x, y):  # pixels that differ by more than H.264's rounding: a figure drawn elsewhere
        return (np.abs(x - y).max(-1) > 48).sum(axis=(1, 2))

    same, early, late = moved(a[1:-1], b[1:-1]), moved(a[:-2], b[1:-1]), moved(a[2:], b[1:-1])
    assert same.max() < 20 and (early > same).all() and (late > same).all(), (same.max(), early.min(), late.min())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.mp4", "two.mp4"]
    from ems.views.video import frame_runs, frame_workers

    runs = [list(r) for r in frame_runs(5, 2)]
    assert runs[0] + runs[1] == [0, 1, 2, 3, 4] and {len(r) for r in runs} == {2, 3} and len(frame_runs(1, 4)) == 1
    assert frame_workers(10) == 1 and 1 <= frame_workers(10_000) <= 4


def test_gif_written_readable_with_frame_count(tmp_path, wave):
    out = render_video(_cut(wave, 20), tmp_path / "wave.GIF", FPS, size=SIZE)
    frames = iio.imread(out, index=None)
    assert frames.shape[:3] == (20, *render_frames(_cut(wave, 20), [0], size=SIZE).shape[1:3])
    assert frames.std(axis=0).max() > 0  # it is animated


def test_two_panels_are_wider_than_one(walk, wave):
    one = render_frames(walk, [0], size=SIZE)
    two = render_frames([walk, wave], [0], size=SIZE)
    assert one.dtype == np.uint8 and one.ndim == 4 and one.shape[-1] == 3
    assert two.shape[2] == 2 * one.shape[2] and two.shape[1] == one.shape[1]


def test_figure_moves_and_a_walk_stays_in_view(walk):
    idx = np.arange(0, len(walk.joints), 15)
    frames = render_frames(walk, idx, size=SIZE)
    view = frames[:, : SIZE]
    assert np.abs(view[0].astype(int) - view[2]).sum() > 1000  # the figure moved
    assert (_bone_pixels(frames) > 200).all()  # limbs in view and full size in every frame of 10 m


def test_shorter_panel_holds_its_last_frame(walk, wave):
    short = _cut(wave, 10)
    frames = render_frames([walk, short], [9, 40, 80], size=SIZE)
    right = frames[:, 30 * SIZE // 360: 30 * SIZE // 360 + SIZE, SIZE:]  # right panel's view
    assert np.array_equal(right[1], right[2]) and np.array_equal(right[0], right[1])


def test_static_dummy_root_is_not_drawn(walk):
    # Bandai's joint_Root stays at the origin: dropping it must change nothing in the picture
    par = walk.parents[1:] - 1
    par[par < 0] = -1
    bare = Panel(walk.joints[:, 1:], par, walk.caption, walk.segments,
                 [i - 1 for i in walk.left], [i - 1 for i in walk.right])
    assert np.array_equal(render_frames(walk, [0, 100], size=SIZE),
                          render_frames(bare, [0, 100], size=SIZE))


def test_current_segment():
    segs = [("a", 0.0, 1.0), ("b", 1.0, 2.0), ("gap then c", 2.5, 4.0), ("overlapping d", 3.5, 4.0)]
    assert [current_segment(segs, t) for t in (0.0, 0.99, 1.0, 2.2, 3.0, 3.7, 4.0, 9.0)] == \
        [0, 0, 1, -1, 2, 3, 3, -1]
    assert current_segment([], 1.0) == -1
    assert current_segment([SimpleNamespace(text="x", start=0, end=1)], 0.5) == 0


def test_timeline_shows_the_current_action(walk):
    # frames 15 and 20 are both in segment 0; frame 45 is in segment 1
    frames = render_frames(walk, [15, 20, 45], size=SIZE).astype(int)
    strip = frames[:, -30 * SIZE // 360:]  # the current-action row under the timeline
    assert np.abs(strip[0] - strip[1]).sum() < np.abs(strip[0] - strip[2]).sum()
    view_h = 30 * SIZE // 360 + SIZE
    timeline = frames[:, view_h:]
    assert np.abs(timeline[0] - timeline[2]).sum() > 0


def test_png_still_and_timeline_plot(tmp_path, walk, wave):
    out = save_frame_png([walk, wave], 60, tmp_path / "still.png", size=SIZE, title="a still")
    img = iio.imread(out)
    assert img.shape[1] == 2 * SIZE and img.shape[2] in (3, 4)
    fig = plot_timeline(WALK_SEGMENTS, tmp_path / "timeline.svg", total=10.0, title="walk")
    assert (tmp_path / "timeline.svg").read_text().lstrip().startswith("<?xml")
    assert len(fig.axes[0].patches) == 3
    plot_timeline(WALK_SEGMENTS, tmp_path / "timeline.png")
    assert iio.imread(tmp_path / "timeline.png").ndim == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["still.png", "timeline.png", "timeline.svg"]


@pytest.mark.parametrize("name, message", [
    ("clip.avi", "must end in"), ("clip", "must end in"),
    ("no/such/folder/clip.mp4", "does not exist"),
])
def test_bad_paths(tmp_path, wave, name, message):
    with pytest.raises(EmsError, match=message):
        render_video(_cut(wave, 5), tmp_path / name, FPS, size=SIZE)
    with pytest.raises(EmsError, match="is a directory"):
        render_video(_cut(wave, 5), tmp_path, FPS, size=SIZE)
    with pytest.raises(EmsError, match="must end in"):
        plot_timeline(WALK_SEGMENTS, tmp_path / "plot.txt")


def test_unwritable_folder(tmp_path, wave, monkeypatch):
    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")
    import ems.io

    monkeypatch.setattr(ems.io.tempfile, "mkstemp", denied)
    with pytest.raises(EmsError, match="Permission denied; choose a folder you can write to"):
        render_video(_cut(wave, 5), tmp_path / "clip.mp4", FPS, size=SIZE)


def _unwritable_folder(tmp_path) -> Path:
    """A real folder this process cannot create files in. As root (CI's containers) a mode 0o500
    folder would not do: there it is Linux's /sys, where nobody, root included, creates files."""
    if os.name == "posix" and os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        return ro
    if Path("/sys/kernel").is_dir():
        return Path("/sys")
    pytest.skip("root can write anywhere, and there is no sysfs here to stand in for a read-only folder")


def test_read_only_folder(tmp_path, wave):
    ro = _unwritable_folder(tmp_path)
    with pytest.raises(EmsError, match="choose a folder you can write to"):
        render_video(_cut(wave, 5), ro / "clip.gif", FPS, size=SIZE)
    assert not (ro / "clip.gif").exists()


def test_bad_inputs(wave, tmp_path):
    j, par = wave.joints[:5], wave.parents
    nan = j.copy()
    nan[3, 2, 1] = np.nan
    cases = [
        (Panel(j[:0], par), "at least one frame"),
        (Panel(j[:, :, :2], par), r"shape \(frames, joints, 3\)"),
        (Panel(nan, par, "broken"), r"panel 0 \('broken'\).*NaN.*first frame 3"),
        (Panel(j, par[:-1]), "parents must give, for each of the 22 joints"),
        (Panel(j, np.arange(22)), "parents must give"),
        ([], "nothing to render"),
    ]
    for panels, message in cases:
        with pytest.raises(EmsError, match=message):
            render_video(panels, tmp_path / "bad.mp4", FPS, size=SIZE)
        with pytest.raises(EmsError, match=message):
            render_frames(panels, [0], size=SIZE)
    with pytest.raises(EmsError, match="fps must be a positive number"):
        render_video(Panel(j, par), tmp_path / "bad.mp4", 0, size=SIZE)
    with pytest.raises(EmsError, match=r"frame indices must lie in \[0, 5\)"):
        render_frames(Panel(j, par), [5], size=SIZE)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("ext", [".mp4", ".gif"])
def test_failure_leaves_no_temp_file_and_keeps_old_file(tmp_path, wave, monkeypatch, ext):
    target = tmp_path / f"clip{ext}"
    target.write_bytes(b"old")
    real = stick.StickScene.frame

    def broken(self, i):
        if i == 3:
            raise RuntimeError("boom")
        return real(self, i)
    monkeypatch.setattr(stick.StickScene, "frame", broken)
    with pytest.raises(RuntimeError, match="boom"):
        render_video(_cut(wave, 10), target, FPS, size=SIZE)
    assert [p.name for p in tmp_path.iterdir()] == [target.name] and target.read_bytes() == b"old"


def test_trace_plot_of_generated_against_real(tmp_path):
    from ems.views import TracePanel, plot_traces

    t = np.arange(50) / 12.5
    panels = [TracePanel("wrist", "x (m)", [0.1 * np.sin(4 * t)], [0.2 * np.sin(5 * t), 0.2 * np.cos(5 * t)]),
              TracePanel("foot", "height (m)", [np.abs(np.sin(3 * t))], [])]
    out = plot_traces(panels, tmp_path / "traces.png", 12.5, title="generated against real")
    img = iio.imread(out)
    assert img.ndim == 3 and img.shape[0] > img.shape[1] / 2  # two stacked panels
    assert [p.name for p in tmp_path.iterdir()] == ["traces.png"]  # written atomically, nothing left behind
    with pytest.raises(EmsError, match="at least one series"):
        plot_traces([TracePanel("empty", "", [], [])], tmp_path / "empty.png", 12.5)
    with pytest.raises(EmsError, match="must end in"):
        plot_traces(panels, tmp_path / "traces.jpg", 12.5)
