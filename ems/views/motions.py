"""Render :class:`ems.Motion` objects: panels with captions and atomic-action timelines, as stick
figures (fast, the default) or shaded bodies (``view="mesh"``, :mod:`ems.views.mesh`)."""
from __future__ import annotations

from typing import Sequence

from ..config import VIEWS
from ..errors import EmsError
from ..skeleton import LEFT, RIGHT
from .render import render_video, save_frame_png
from .stick import Panel



def check_view(view: str, out) -> None:
    """A shaded ``view`` only for a video file ``out``, and only where it can render: said before
    any work (the command line's ``--view``)."""
    if view not in VIEWS:
        raise EmsError(f"unknown view {view!r}: choose one of {', '.join(VIEWS)}")
    if view == "stick":
        return
    if not str(out).lower().endswith((".mp4", ".gif")):
        raise EmsError(f"the {view} view (--view {view}) makes a video; {out} is not one (use .mp4 or .gif)")
    from .mesh import unavailable

    reason = unavailable()
    if reason:
        raise EmsError(f"the {view} view (--view {view}) cannot render here: {reason}")


def motion_panel(motion, caption: str = "", view: str = "stick", body=None) -> Panel:
    """A panel of ``motion``: a stick figure, or with ``view="mesh"`` its shaded ``body``
    (default: the mannequin, or the SMPL body of ``$EMS_SMPL_MODEL``)."""
    if view not in VIEWS:
        raise EmsError(f"unknown view {view!r}: choose one of {', '.join(VIEWS)}")
    image = None
    if view == "mesh":
        from .mesh import MeshView

        image = MeshView(motion, body)
    return Panel(motion.joints, motion.skeleton.parents, caption=caption or motion.name,
                 segments=motion.segments, left=LEFT, right=RIGHT, view=image, tracks=getattr(motion, "tracks", ()))


def render_motions(motions: Sequence, path, *, captions: Sequence[str] = (), fps: float | None = None,
                   size: int = 360, title: str = "", view: str = "stick", body=None, workers: int = 1):
    """Video (.mp4 / .gif) of motions side by side, at ``fps`` (default: the first's rate);
    ``view``: ``"stick"`` figures or shaded ``"mesh"`` bodies; ``workers``: processes drawing
    the stick figures (:func:`ems.views.render.render_video`)."""
    fps = fps or motions[0].fps
    motions = [m.resample(fps) for m in motions]
    captions = list(captions) + [""] * (len(motions) - len(captions))
    panels = [motion_panel(m, c, view, body) for m, c in zip(motions, captions)]
    return render_video(panels, path, fps, size=size, title=title, workers=workers)


def still_of_motions(motions: Sequence, frame: int, path, *, captions: Sequence[str] = (), size: int = 360,
                     view: str = "stick", body=None):
    """PNG still of frame ``frame`` of motions side by side."""
    captions = list(captions) + [""] * (len(motions) - len(captions))
    fps = motions[0].fps
    panels = [motion_panel(m.resample(fps), c, view, body) for m, c in zip(motions, captions)]
    return save_frame_png(panels, frame, path, size=size, fps=fps)
