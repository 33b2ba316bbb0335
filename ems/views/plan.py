"""The floor seen from above: where a motion goes, and its constraints.

Each panel draws the pelvis's path over the floor, the footprints (the toes where the feet are
planted, :func:`ems.metrics.planted_feet`, left blue and right orange as everywhere in ``ems``), the
body's facing every second, and the constraints of its timeline: waypoints as rings (with an
arrow for a facing), a dense path as a dashed line, reach targets as crosses, key poses as
diamonds on the path. The view is a true top view: forward (+z) is up the page and the body's
left (+x) is to the left. :class:`PlanAxes` maps a pixel of the picture back to the floor,
which is how the demo turns a click into a waypoint.
"""
from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..skeleton import joint

LEFT_COLOUR, RIGHT_COLOUR, PATH_COLOUR, TARGET_COLOUR = "#1f77b4", "#ff7f0e", "#444444", "#d62728"


@dataclass(frozen=True)
class PlanAxes:
    """Where a panel's floor is in the picture: pixel (column, row) <-> floor (x, z)."""

    left: float  # pixel column of x = x_left
    right: float
    top: float  # pixel row of z = z_top
    bottom: float
    x_left: float
    x_right: float
    z_top: float
    z_bottom: float

    def floor(self, column: float, row: float) -> tuple[float, float]:
        """The floor point (x, z) under a pixel."""
        u = (column - self.left) / (self.right - self.left)
        v = (row - self.top) / (self.bottom - self.top)
        return (self.x_left + u * (self.x_right - self.x_left), self.z_top + v * (self.z_bottom - self.z_top))

    def inside(self, column: float, row: float) -> bool:
        return self.left <= column <= self.right and self.top <= row <= self.bottom


def footprints(motion) -> list[tuple[str, np.ndarray]]:
    """(side, toe point (x, z)) of each contact: the middle frame of each planted run."""
    from ..contact import contact_intervals

    j = motion.joints
    return [(side, j[(a + b - 1) // 2, joint(f"{side}_foot")][[0, 2]]) for side, a, b in contact_intervals(j, motion.fps)]


def target_path(constraints) -> tuple[np.ndarray, np.ndarray]:
    """The path a timeline's constraints ask for, on the floor: the polyline (N, 2) x, z from the
    start through every root target in time order, and the points (M, 2) of its waypoints and
    reach targets (what the 3D view marks)."""
    from ..constraints import Reach, Waypoint, root_targets

    line = np.array([(0.0, 0.0)] + [(x, z) for _, x, z in root_targets(constraints)])
    points = [(c.x, c.z) for c in constraints if isinstance(c, Waypoint)]
    points += [(c.position[0], c.position[2]) for c in constraints if isinstance(c, Reach)]
    return line, np.array(points, dtype=np.float64).reshape(-1, 2)


def plan_extent(motions, constraints, margin: float = 0.6) -> tuple[float, float, float, float]:
    """(x0, x1, z0, z1): a square of the floor holding the motions' paths and the constraints."""
    pts = [m.root[:, [0, 2]] for m in motions] + [np.zeros((1, 2))]
    for c in constraints:
        for p in _points(c):
            pts.append(np.asarray(p)[None])
    p = np.concatenate(pts)
    lo, hi = p.min(0) - margin, p.max(0) + margin
    span = max(hi - lo) if len(p) else 2.0
    span = max(span, 2.0)
    mid = (lo + hi) / 2
    return mid[0] - span / 2, mid[0] + span / 2, mid[1] - span / 2, mid[1] + span / 2


def _points(c) -> list:
    from ..constraints import KeyPose, Reach, RootPath, Waypoint

    if isinstance(c, Waypoint):
        return [(c.x, c.z)]
    if isinstance(c, RootPath):
        return [(x, z) for _, x, z in c.points]
    if isinstance(c, Reach):
        return [(c.position[0], c.position[2])]
    if isinstance(c, KeyPose) and c.placed is not None:
        return [c.placed[:2]]
    return []


def draw_constraints(ax, motion, constraints) -> None:
    """The constraints' marks on a panel ``ax`` (``motion``: where a key pose is drawn on its path)."""
    from ..constraints import KeyPose, Reach, RootPath, Waypoint
    from ..constraints.exact import at_time

    for c in constraints:
        if isinstance(c, RootPath):
            p = np.asarray([(x, z) for _, x, z in c.points])
            ax.plot(p[:, 0], p[:, 1], "--", color=TARGET_COLOUR, lw=1.4, zorder=2)
        elif isinstance(c, Waypoint):
            ax.plot([c.x], [c.z], "o", ms=11, mfc="none", mec=TARGET_COLOUR, mew=2, zorder=4)
            ax.annotate(f"{c.time:g} s", (c.x, c.z), xytext=(7, 7), textcoords="offset points", fontsize=8,
                        color=TARGET_COLOUR)
            if c.facing is not None:
                a = np.radians(c.facing)
                ax.annotate("", (c.x + 0.45 * np.sin(a), c.z + 0.45 * np.cos(a)), (c.x, c.z),
                            arrowprops=dict(arrowstyle="->", color=TARGET_COLOUR, lw=1.6), zorder=4)
        elif isinstance(c, Reach):
            ax.plot([c.position[0]], [c.position[2]], "x", ms=10, mew=2.2, color=TARGET_COLOUR, zorder=4)
            ax.annotate(f"{c.joint.replace('_', ' ')} {c.time:g} s", (c.position[0], c.position[2]), xytext=(7, -11),
                        textcoords="offset points", fontsize=8, color=TARGET_COLOUR)
        elif isinstance(c, KeyPose) and motion is not None:
            p = c.placed[:2] if c.placed is not None else at_time(motion.root[:, [0, 2]], c.time, motion.fps)
            ax.plot([p[0]], [p[1]], "D", ms=8, mfc="none", mec=TARGET_COLOUR, mew=1.8, zorder=4)
            ax.annotate(f"pose {c.time:g} s", p, xytext=(7, -11), textcoords="offset points", fontsize=8,
                        color=TARGET_COLOUR)


def plan_figure(motions: Sequence, constraints=(), captions: Sequence[str] = (), size: float = 4.2,
                extent=None):
    """A matplotlib figure of each motion from above (see the module text), one panel each,
    all at the same scale; returns (figure, axes)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = max(1, len(motions))
    fig, axes = plt.subplots(1, n, figsize=(size * n, size), squeeze=False, dpi=100)
    x0, x1, z0, z1 = extent or plan_extent(motions, constraints)
    for k, ax in enumerate(axes[0]):
        m = motions[k] if k < len(motions) else None
        ax.set_facecolor("#f4f4f0")
        ax.grid(True, color="#ddddd5", lw=0.8)
        ax.set_xlim(x1, x0)  # +x (the body's left at the start) to the left: a view from above
        ax.set_ylim(z0, z1)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (m), the start's left ←", fontsize=8)
        if k == 0:
            ax.set_ylabel("z (m), the start's forward ↑", fontsize=8)
        if k < len(captions):
            ax.set_title(captions[k], fontsize=9)
        if m is not None:
            xz = m.root[:, [0, 2]]
            ax.plot(xz[:, 0], xz[:, 1], "-", color=PATH_COLOUR, lw=1.6, zorder=3)
            for side, p in footprints(m):
                ax.plot([p[0]], [p[1]], "s", ms=4.5, color=LEFT_COLOUR if side == "left" else RIGHT_COLOUR,
                        alpha=0.8, zorder=3)
            step = max(1, int(round(m.fps)))
            for i in range(0, m.num_frames, step):
                a = m.heading[i]
                ax.annotate("", (xz[i, 0] + 0.25 * np.sin(a), xz[i, 1] + 0.25 * np.cos(a)), tuple(xz[i]),
                            arrowprops=dict(arrowstyle="-|>", color=PATH_COLOUR, lw=0.8, mutation_scale=8), zorder=3)
            ax.plot([xz[0, 0]], [xz[0, 1]], "o", color=PATH_COLOUR, ms=5, zorder=4)
        draw_constraints(ax, m, constraints)
    fig.tight_layout()
    return fig, axes[0]


def plan_image(motions: Sequence, constraints=(), captions: Sequence[str] = (), size: float = 4.2,
               extent=None) -> tuple[np.ndarray, list[PlanAxes]]:
    """The picture (H, W, 3 uint8) of :func:`plan_figure` and each panel's :class:`PlanAxes`."""
    import matplotlib.pyplot as plt
    from PIL import Image

    fig, axes = plan_figure(motions, constraints, captions, size, extent)
    fig.canvas.draw()
    W, H = fig.canvas.get_width_height()
    maps = []
    for ax in axes:
        (c0, r1), (c1, r0) = ax.transData.transform([(ax.get_xlim()[0], ax.get_ylim()[0]),
                                                     (ax.get_xlim()[1], ax.get_ylim()[1])])
        maps.append(PlanAxes(c0, c1, H - r0, H - r1, ax.get_xlim()[0], ax.get_xlim()[1], ax.get_ylim()[1],
                             ax.get_ylim()[0]))
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    buf.seek(0)
    return np.asarray(Image.open(buf).convert("RGB")), maps


def save_plan_png(motions: Sequence, path, constraints=(), captions: Sequence[str] = (), size: float = 4.2):
    """Write :func:`plan_image` as a PNG (atomically)."""
    from PIL import Image

    from ..io import atomic_output

    image, _ = plan_image(motions, constraints, captions, size)
    with atomic_output(path, (".png",)) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")
    return path
