"""Fast stick-figure videos and stills of motions, with a timeline of their atomic actions.

One stick scene (:mod:`ems.views.stick`: the figures, their floors and timelines, drawn by
blitting on one Agg canvas) written as a video by :mod:`ems.views.video`, or as frames and
PNG stills. The static timeline chart is :func:`ems.views.timeline_chart.plot_timeline`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import EmsError
from .stick import Panel, StickScene
from .video import atomic, write_gif, write_mp4


def render_video(panels: Sequence[Panel] | Panel, path, fps: float, *, size: int = 360,
                 title: str = "", workers: int = 1) -> Path:
    """Write the panels side by side to ``path`` (``.mp4`` H.264 or ``.gif``) at ``fps``.
    ``size`` is each panel's view in pixels. ``workers``: processes that draw an mp4's stick
    figures (:func:`ems.views.video.write_mp4`; shaded bodies, whose GL context a fork would share,
    and GIFs take one). Returns the path."""
    scene = StickScene(panels, fps, size, title)
    if Path(path).suffix.lower() != ".mp4":
        return atomic(path, (".mp4", ".gif"), lambda tmp: write_gif(scene, tmp, fps))
    workers = workers if all(p.view is None for p in scene.panels) else 1
    return atomic(path, (".mp4", ".gif"), lambda tmp: write_mp4(scene, tmp, fps, workers))


def render_frames(panels: Sequence[Panel] | Panel, frame_indices, *, size: int = 360,
                  fps: float = 30.0, title: str = "") -> np.ndarray:
    """The given frames as an (N, H, W, 3) uint8 array (``fps`` places the timeline playhead)."""
    scene = StickScene(panels, fps, size, title)
    idx = np.atleast_1d(np.asarray(frame_indices, dtype=int))
    if ((idx < 0) | (idx >= scene.n_frames)).any():
        raise EmsError(f"frame indices must lie in [0, {scene.n_frames}); got {idx.tolist()[:8]}.")
    return np.stack([np.array(scene.frame(int(i)))[:, :, :3] for i in idx])  # copies: one buffer


def save_frame_png(panels: Sequence[Panel] | Panel, frame: int, path, *, size: int = 360,
                   fps: float = 30.0, title: str = "") -> Path:
    """Save frame ``frame`` as a PNG still; returns the path."""
    from PIL import Image

    img = render_frames(panels, [frame], size=size, fps=fps, title=title)[0]
    return atomic(path, (".png",), lambda tmp: Image.fromarray(img).save(tmp, format="PNG"))
