"""Viewing motions: fast stick-figure videos and stills with an atomic-action timeline, shaded-body
videos (``view="mesh"``, :mod:`ems.views.mesh`), the paper-figure trail of a timeline
(:mod:`ems.views.trail`), and traces of generated against real motion over time."""
from .motions import check_view, motion_panel, render_motions, still_of_motions
from .actions import current_segment
from .render import render_frames, render_video, save_frame_png
from .stick import Panel
from .timeline_chart import plot_timeline
from .traces import TracePanel, plot_traces
from .trail import save_trail_png, trail_image

__all__ = ["Panel", "current_segment", "plot_timeline", "render_frames", "render_video", "save_frame_png",
           "check_view", "motion_panel", "render_motions", "still_of_motions", "TracePanel", "plot_traces", "save_trail_png", "trail_image"]
