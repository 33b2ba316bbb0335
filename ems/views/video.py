"""Writing a scene's frames to a file: H.264 ``.mp4`` (``imageio_ffmpeg.write_frames``, yuv420p)
or a ``.gif`` quantized to one palette (Pillow), each written to a temporary file beside the target
and renamed onto it. A scene is anything with ``size`` (W, H), ``n_frames`` and ``frame(i)`` (RGBA)."""
from __future__ import annotations

import sys
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..errors import EmsError
from ..io import atomic_output


def atomic(path, suffixes, write) -> Path:
    """``write(tmp)`` to a temporary file beside ``path``, then rename it onto ``path``."""
    with atomic_output(path, tuple(suffixes)) as tmp:
        write(tmp)
    return Path(path)


def write_mp4(scene, tmp: Path, fps: float, workers: int = 1) -> None:
    """Every frame of ``scene`` to ``tmp`` as H.264. ``workers`` > 1 (Linux): that many processes,
    forked with the scene already built, each draw and encode one run of frames, and ffmpeg joins
    the runs without re-encoding (:func:`frame_workers` says how many a command may use). A run
    whose process failed is drawn again here, so its error, if any, is the one message."""
    runs = frame_runs(scene.n_frames, workers if sys.platform.startswith("linux") else 1)
    if len(runs) == 1:
        return _write_run(scene, tmp, fps, runs[0])
    import multiprocessing
    import shutil
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix=".ems-runs-", dir=tmp.parent))  # plain names for ffmpeg's list
    parts = [folder / f"run{k}.mp4" for k in range(len(runs))]
    fork = multiprocessing.get_context("fork")
    children = [fork.Process(target=_write_run, args=(scene, part, fps, run), daemon=True)
                for part, run in zip(parts[1:], runs[1:])]
    try:
        for child in children:
            child.start()
        _write_run(scene, parts[0], fps, runs[0])
        for child, part, run in zip(children, parts[1:], runs[1:]):
            child.join()
            if child.exitcode != 0:
                _write_run(scene, part, fps, run)
        _join_runs(parts, tmp)
    finally:
        for child in children:
            if child.is_alive():
                child.terminate()
            child.join()
        shutil.rmtree(folder, ignore_errors=True)


def frame_workers(n_frames: int) -> int:
    """How many processes a one-off command draws ``n_frames`` frames with: the cores it may use
    (at most 4), one per :data:`FRAMES_PER_WORKER` frames at least."""
    from ..limits import usable_cores

    return max(1, min(4, usable_cores(), n_frames // FRAMES_PER_WORKER))


FRAMES_PER_WORKER = 90  # below this a fork and a join cost more than the frames they save


def frame_runs(n_frames: int, workers: int) -> list[range]:
    """Frames 0 .. ``n_frames`` - 1 cut into ``workers`` runs of nearly equal length, in order."""
    cuts = np.linspace(0, n_frames, max(1, min(workers, n_frames)) + 1).round().astype(int)
    return [range(a, b) for a, b in zip(cuts[:-1], cuts[1:])]


def _write_run(scene, tmp: Path, fps: float, frames: range) -> None:
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(  # fps as a short rational: Bandai's 30.00003 -> 30
        str(tmp), scene.size, pix_fmt_in="rgba", fps=Fraction(fps).limit_denominator(1001),
        codec="libx264", quality=None, macro_block_size=1, ffmpeg_log_level="error",
        output_params=["-preset", "veryfast", "-crf", "20", "-movflags", "+faststart"])
    try:
        writer.send(None)
        for i in frames:
            writer.send(scene.frame(i))
    except OSError as e:
        raise EmsError(f"ffmpeg could not write {tmp}: {str(e).splitlines()[0]}") from None
    finally:
        writer.close()
    if tmp.stat().st_size == 0:
        raise EmsError(f"ffmpeg wrote nothing to {tmp}; is the disk full?")


def _join_runs(parts: list[Path], tmp: Path) -> None:
    """The runs one after the other in ``tmp``, their H.264 copied as it is (ffmpeg's concat)."""
    import subprocess

    import imageio_ffmpeg

    listing = parts[0].with_name("runs.txt")  # the runs' plain names, beside them
    listing.write_text("".join(f"file '{p.name}'\n" for p in parts))
    command = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-f", "concat", "-safe", "0",
               "-i", listing.name, "-c", "copy", "-movflags", "+faststart", "-f", "mp4", str(tmp.resolve())]
    done = subprocess.run(command, cwd=listing.parent, capture_output=True, text=True)
    if done.returncode != 0 or not tmp.is_file() or tmp.stat().st_size == 0:
        raise EmsError(f"ffmpeg could not join the video's parts: {(done.stderr or '').strip()[:300]}")


GIF_MAX_FPS = 50.0  # browsers play GIF delays under 20 ms as 100 ms


def write_gif(scene, tmp: Path, fps: float) -> None:
    """The frames of ``scene`` to ``tmp`` as a GIF (at most ``GIF_MAX_FPS``, frames dropped for more)."""
    from PIL import Image

    step = max(1, int(np.ceil(fps / GIF_MAX_FPS)))  # drop frames rather than play too slowly
    fps = fps / step
    frames, palette = [], None
    for i in range(0, scene.n_frames, step):
        im = Image.frombuffer("RGBA", scene.size, scene.frame(i), "raw", "RGBA", 0, 1).convert("RGB")
        palette = palette or im.quantize(256, method=Image.Quantize.MEDIANCUT)  # one: no flicker
        frames.append(im.quantize(palette=palette, dither=Image.Dither.NONE))
    ticks = np.round(np.arange(len(frames) + 1) * 100 / fps)  # GIF delays are in 1/100 s
    frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], loop=0,
                   duration=(np.diff(ticks) * 10).astype(int).tolist())
