"""Writing a scene's frames to a file: H.264 ``.mp4`` (``imageio_ffmpeg.write_frames``, yuv420p)
or a ``.gif`` quantized to one palette (Pillow), each written to a temporary file beside the target
and renamed onto it. A scene is anything with ``size`` (W, H), ``n_frames`` and ``frame(i)`` (RGBA)."""
from __future__ import annotations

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


def write_mp4(scene, tmp: Path, fps: float) -> None:
    """Every frame of ``scene`` to ``tmp`` as H.264."""
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(  # fps as a short rational: Bandai's 30.00003 -> 30
        str(tmp), scene.size, pix_fmt_in="rgba", fps=Fraction(fps).limit_denominator(1001),
        codec="libx264", quality=None, macro_block_size=1, ffmpeg_log_level="error",
        output_params=["-preset", "veryfast", "-crf", "20", "-movflags", "+faststart"])
    try:
        writer.send(None)
        for i in range(scene.n_frames):
            writer.send(scene.frame(i))
    except OSError as e:
        raise EmsError(f"ffmpeg could not write {tmp}: {str(e).splitlines()[0]}") from None
    finally:
        writer.close()
    if tmp.stat().st_size == 0:
        raise EmsError(f"ffmpeg wrote nothing to {tmp}; is the disk full?")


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
