"""Render :class:`ems.Motion` objects: panels with captions and atomic-action timelines."""
from __future__ import annotations

from typing import Sequence

from ..skeleton import LEFT, RIGHT
from .render import Panel, render_video, save_frame_png


def motion_panel(motion, caption: str = "") -> Panel:
    return Panel(motion.joints, motion.skeleton.parents, caption=caption or motion.name,
                 segments=motion.segments, left=LEFT, right=RIGHT)


def render_motions(motions: Sequence, path, *, captions: Sequence[str] = (), fps: float | None = None,
                   size: int = 360, title: str = ""):
    """Video (.mp4 / .gif) of motions side by side, at ``fps`` (default: the first's rate)."""
    fps = fps or motions[0].fps
    motions = [m.resample(fps) for m in motions]
    captions = list(captions) + [""] * (len(motions) - len(captions))
    return render_video([motion_panel(m, c) for m, c in zip(motions, captions)], path, fps, size=size, title=title)


def still_of_motions(motions: Sequence, frame: int, path, *, captions: Sequence[str] = (), size: int = 360):
    """PNG still of frame ``frame`` of motions side by side."""
    captions = list(captions) + [""] * (len(motions) - len(captions))
    fps = motions[0].fps
    return save_frame_png([motion_panel(m.resample(fps), c) for m, c in zip(motions, captions)], frame, path,
                          size=size, fps=fps)
