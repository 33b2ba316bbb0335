"""Fast stick-figure videos of motions, with a timeline of their atomic actions.

How it is fast: one :class:`matplotlib.figure.Figure` on the Agg canvas is built once per video
(no pyplot, no 3D axes). The 3D joints are projected to 2D in numpy by an orthographic oblique
camera (yaw 35 deg, elevation 20 deg); each frame only updates the data of existing artists
(bone, shadow and floor-grid ``LineCollection``s, the head marker, the playhead and the
current-action text) before one ``canvas.draw()``, and the RGBA buffer is piped straight to
ffmpeg (``imageio_ffmpeg.write_frames``, H.264) or quantized for a GIF (Pillow).

Each panel: caption above, the figure on a floor grid in the middle (camera follows the body
when it travels, else frames its whole trajectory; the scale is fixed over time and shared by
all panels), and below a strip of coloured action blocks with a playhead and the current
action's text. Shorter panels hold their last frame. A static dummy root (as Bandai-Namco's
``joint_Root`` at the origin) is detected and not drawn. Files are written atomically.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle

from ..errors import EmsError

YAW, ELEVATION = np.radians(35.0), np.radians(20.0)
LEFT, RIGHT, MIDDLE = "#1f5fbf", "#c8302c", "#3a3a3a"
BLOCKS = ["#8dd3c7", "#fdb462", "#bebada", "#fb8072", "#80b1d3", "#b3de69", "#fccde5", "#d9d9d9"]
GRID = 0.5  # floor grid spacing, metres
HEAD = 0.085  # head radius, metres; the circle sits this far beyond the head joint
_yaw, _el = YAW, ELEVATION
_CAM = np.array([[np.cos(_yaw), 0.0, -np.sin(_yaw)],  # screen right
                 [-np.sin(_el) * np.sin(_yaw), np.cos(_el), -np.sin(_el) * np.cos(_yaw)],  # up
                 [np.cos(_el) * np.sin(_yaw), np.sin(_el), np.cos(_el) * np.cos(_yaw)]])  # to camera


@dataclass
class Panel:
    """One motion to show: joints (F, J, 3) in metres with y up, and its atomic actions."""

    joints: np.ndarray
    parents: np.ndarray
    caption: str = ""
    segments: Sequence = ()
    left: Sequence[int] = ()
    right: Sequence[int] = ()


def _segments(segments) -> list[tuple[str, float, float]]:
    out = []
    for s in segments:
        text, start, end = (s.text, s.start, s.end) if hasattr(s, "text") else s
        out.append((str(text), float(start), float(end)))
    return out


def current_segment(segments, t: float) -> int:
    """Index of the action playing at ``t`` seconds (the latest started if they overlap), or -1.

    The action that ends last stays current at its end time, so the final frame shows it."""
    segs = _segments(segments)
    hits = [k for k, (_, a, b) in enumerate(segs) if a <= t < b]
    if not hits:
        hits = [k for k, (_, a, b) in enumerate(segs) if a <= t <= b + 1e-6 and b >= max(e for *_, e in segs)]
    return max(hits, key=lambda k: segs[k][1]) if hits else -1


def _check(panels) -> list[Panel]:
    panels = [panels] if isinstance(panels, Panel) else list(panels)
    if not panels:
        raise EmsError("nothing to render: give at least one Panel.")
    for k, p in enumerate(panels):
        name = f"panel {k}" + (f" ({p.caption!r})" if p.caption else "")
        j = np.asarray(p.joints, dtype=float)
        if j.ndim != 3 or j.shape[2] != 3 or j.shape[0] == 0 or j.shape[1] == 0:
            raise EmsError(f"{name}: joints must have shape (frames, joints, 3) with at least one "
                           f"frame and one joint; got {j.shape}.")
        if not np.isfinite(j).all():
            bad = np.flatnonzero(~np.isfinite(j).all(axis=(1, 2)))
            raise EmsError(f"{name}: joints contain NaN or infinite values (first at frame {bad[0]}).")
        par = np.asarray(p.parents).astype(int).ravel()
        if len(par) != j.shape[1] or (par >= len(par)).any() or (par < -1).any() \
                or (par == np.arange(len(par))).any():
            raise EmsError(f"{name}: parents must give, for each of the {j.shape[1]} joints, the "
                           f"index of its parent or -1; got {len(par)} entries {par.tolist()[:8]}...")
        panels[k] = Panel(j, par, p.caption, _segments(p.segments), list(p.left), list(p.right))
    return panels


class _PanelView:
    """One panel: its geometry (bones, floor, camera track) and the artists updated per frame."""

    def __init__(self, p: Panel, fps: float):
        self.p, self.fps = p, fps
        j, par = p.joints, p.parents
        moving = np.ptp(j, axis=0).max(axis=1) > 1e-4
        dist = np.linalg.norm(j - j[:, np.clip(par, 0, None)], axis=2)  # (F, J) joint to parent
        dummy = [r for r in np.flatnonzero(par < 0) if not moving[r] and len(par) > 1 and all(
            dist[:, c].mean() > 0.4 or np.ptp(dist[:, c]) > 0.02 for c in np.flatnonzero(par == r))]
        self.bones = np.array([(q, c) for c, q in enumerate(par) if q >= 0 and q not in dummy],
                              int).reshape(-1, 2)
        self.colors = np.array([LEFT if c in p.left else RIGHT if c in p.right else MIDDLE
                                for _, c in self.bones], dtype=object)
        keep = np.setdiff1d(np.arange(len(par)), dummy)
        leaves = np.setdiff1d(keep, par)
        self.head = _head(par, leaves, j) if len(leaves) else keep[0]
        up = j[:, self.head] - j[:, max(par[self.head], 0)]
        up = up / np.maximum(np.linalg.norm(up, axis=1, keepdims=True), 1e-9)
        self.skull = j[:, self.head] + HEAD * 0.8 * up  # (F, 3) head circle centre
        self.floor, self.center = _framing(j[:, keep], fps)
        self.total = max([j.shape[0] / fps] + [e for _, _, e in p.segments])
        origin = np.concatenate([self.center[:, :1], np.full_like(self.center[:, :1], self.floor),
                                 self.center[:, 1:]], 1)[:, None]
        scr = (j[:, keep] - origin) @ _CAM.T
        scr = np.concatenate([scr, (self.skull[:, None] - origin) @ _CAM.T], 1)
        self.extent = (np.abs(scr[..., 0]).max(), scr[..., 1].min(), scr[..., 1].max())

    def build(self, fig, x0, y0, s, W, H, lay, span, ylo, fs):
        """Create the artists; (x0, y0) is the panel's lower-left corner in pixels."""
        p, (cap, tl, cur) = self.p, lay
        ax = fig.add_axes([x0 / W, (y0 + tl + cur) / H, s / W, s / H])
        ax.set_xlim(-span / 2, span / 2), ax.set_ylim(ylo, ylo + span), ax.set_axis_off()
        lw = 3.2 * fs
        self.floor_poly = ax.add_patch(Polygon(np.zeros((4, 2)), closed=True, fc="#eef0f3", ec="none"))
        self.grid = ax.add_collection(LineCollection([], colors="#c3c8d0", linewidths=0.8 * fs))
        self.shadow = ax.add_collection(LineCollection([], colors="#d0d4db", linewidths=lw,
                                                       capstyle="round"))
        self.lines = ax.add_collection(LineCollection([], linewidths=lw, capstyle="round"))
        (self.head_dot,) = ax.plot([], [], "o", color=MIDDLE, ms=2 * HEAD / span * s * 0.72)
        fig.text((x0 + s / 2) / W, (y0 + tl + cur + s + cap / 2) / H, _clip(p.caption, int(s / (6.6 * fs))),
                 ha="center", va="center", fontsize=10 * fs, weight="bold")
        tax = fig.add_axes([(x0 + 6 * fs) / W, (y0 + cur) / H, (s - 12 * fs) / W, (tl - 3 * fs) / H])
        tax.set_xlim(0, self.total), tax.set_ylim(0, 1), tax.set_xticks([]), tax.set_yticks([])
        for spine in tax.spines.values():
            spine.set_color("#999999")
        px_per_s = (s - 12 * fs) / self.total
        for k, (text, a, b) in enumerate(p.segments):
            tax.add_patch(Rectangle((a, 0), b - a, 1, fc=BLOCKS[k % len(BLOCKS)], ec="white", lw=1))
            n = int((b - a) * px_per_s / (5.0 * fs))
            if n >= 3:
                tax.text((a + b) / 2, 0.5, _clip(text, n), ha="center", va="center",
                         fontsize=7.5 * fs, clip_on=True)
        self.hi = tax.add_patch(Rectangle((0, 0.02), 0, 0.96, fill=False, ec="black", lw=2 * fs))
        self.playhead = tax.axvline(0, color="black", lw=1.5 * fs)
        self.now = fig.text((x0 + 8 * fs) / W, (y0 + cur / 2) / H, "", ha="left", va="center",
                            fontsize=9 * fs, bbox=dict(boxstyle="round,pad=0.25", fc="white", ec="none"))
        self.clock = fig.text((x0 + s - 8 * fs) / W, (y0 + cur / 2) / H, "", ha="right", va="center",
                              fontsize=8 * fs, color="#555555")
        self.maxchars = int((s - 75 * fs) / (5.8 * fs))
        self.dynamic = [self.floor_poly, self.grid, self.shadow, self.lines, self.head_dot,
                        self.hi, self.playhead, self.now, self.clock]

    def update(self, i: int) -> None:
        f = min(i, self.p.joints.shape[0] - 1)
        t = min(i / self.fps, self.total)
        cx, cz = self.center[f]
        origin = np.array([cx, self.floor, cz])
        pts = (self.p.joints[f] - origin) @ _CAM.T  # (J, 3): screen x, screen y, depth
        seg = pts[self.bones][:, :, :2]
        order = np.argsort(pts[self.bones][:, :, 2].mean(1))
        self.lines.set_segments(seg[order])
        self.lines.set_color(self.colors[order].tolist())
        flat = self.p.joints[f] - origin
        flat[:, 1] = 0
        self.shadow.set_segments((flat @ _CAM.T)[self.bones][:, :, :2])
        hx, hy, _ = (self.skull[f] - origin) @ _CAM.T
        self.head_dot.set_data([hx], [hy])
        # floor: a square around the camera centre, grid lines on world multiples of GRID
        r = 3.0
        ks = np.arange(np.ceil((min(cx, cz) - r) / GRID), np.floor((max(cx, cz) + r) / GRID) + 1) * GRID
        gx, gz = ks[np.abs(ks - cx) <= r] - cx, ks[np.abs(ks - cz) <= r] - cz
        lines = [[(x, 0, -r), (x, 0, r)] for x in gx] + [[(-r, 0, z), (r, 0, z)] for z in gz]
        self.grid.set_segments((np.array(lines) @ _CAM.T)[:, :, :2])
        corners = np.array([(-r, 0, -r), (r, 0, -r), (r, 0, r), (-r, 0, r)]) @ _CAM.T
        self.floor_poly.set_xy(corners[:, :2])
        # timeline
        k = current_segment(self.p.segments, t)
        self.playhead.set_xdata([t, t])
        self.hi.set_visible(k >= 0)
        if k >= 0:
            text, a, b = self.p.segments[k]
            self.hi.set_x(a), self.hi.set_width(b - a)
            self.now.set_text(_clip(text, self.maxchars))
            self.now.get_bbox_patch().set_facecolor(BLOCKS[k % len(BLOCKS)])
        self.now.set_visible(k >= 0)
        self.clock.set_text(f"{t:4.1f} / {self.total:.1f} s")


def _framing(j: np.ndarray, fps: float) -> tuple[float, np.ndarray]:
    """Floor height and per-frame horizontal camera centre (F, 2) for joints (F, J, 3)."""
    floor = float(j[..., 1].min())
    track = np.median(j[:, :, [0, 2]], axis=1)  # robust body centre per frame
    height = max(float(np.ptp(j[..., 1])), 0.5)
    if np.ptp(track, axis=0).max() < 1.0 * height:  # stays put: frame the whole trajectory
        return floor, np.broadcast_to((track.min(0) + track.max(0)) / 2, track.shape)
    w = max(1, int(fps * 0.5))  # travels: follow a smoothed track
    padded = np.pad(track, ((w, w), (0, 0)), mode="edge")
    kernel = np.ones(2 * w + 1) / (2 * w + 1)
    return floor, np.stack([np.convolve(padded[:, d], kernel, "valid") for d in (0, 1)], 1)


def _head(par: np.ndarray, leaves: np.ndarray, j: np.ndarray) -> int:
    """The head: the leaf on the shortest chain from a branching joint (neck-head vs. 4-joint
    limbs); ties go to the highest leaf in the first frame."""
    kids = np.bincount(par[par >= 0], minlength=len(par))

    def chain(c):
        n = 1
        while par[c] >= 0 and kids[par[c]] == 1:
            c, n = par[c], n + 1
        return n
    return min(leaves, key=lambda c: (chain(c), -j[0, c, 1]))


def _clip(text: str, n: int) -> str:
    return text if len(text) <= n else text[: max(n - 1, 0)] + "…"


class _Scene:
    """All panels in one Agg figure; ``frame(i)`` draws frame i and returns the RGBA buffer."""

    def __init__(self, panels, fps: float, size: int, title: str = ""):
        if not (np.isfinite(fps) and fps > 0):
            raise EmsError(f"fps must be a positive number; got {fps}.")
        size = int(size)
        if size < 64:
            raise EmsError(f"size must be at least 64 pixels; got {size}.")
        self.views = [_PanelView(p, fps) for p in _check(panels)]
        self.n_frames = max(v.p.joints.shape[0] for v in self.views)
        fs = size / 360
        lay = cap, tl, cur = round(30 * fs), round(40 * fs), round(30 * fs)
        top = round(30 * fs) if title else 0
        W = len(self.views) * size + (len(self.views) * size) % 2
        H = size + cap + tl + cur + top
        H += H % 2
        half = max(max(v.extent[0] for v in self.views) * 2.2, 0.5)
        lo, hi = min(v.extent[1] for v in self.views), max(v.extent[2] for v in self.views)
        span = max(half, (hi - lo) * 1.3, 1.0)
        ylo = min(-0.15 * span, lo - 0.05 * span)
        span = max(span, (hi - ylo) * 1.08)
        self.fig = Figure(figsize=(W / 100, H / 100), dpi=100, facecolor="white")
        self.canvas = FigureCanvasAgg(self.fig)
        for k, v in enumerate(self.views):
            v.build(self.fig, k * size, 0, size, W, H, lay, span, ylo, fs)
        if title:
            self.fig.text(0.5, 1 - top / 2 / H, title, ha="center", va="center", fontsize=12 * fs,
                          weight="bold")
        self.size = (W, H)
        self.dynamic = [a for v in self.views for a in v.dynamic]
        for a in self.dynamic:  # blitting: draw the static parts (text, blocks) once
            a.set_animated(True)
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    def frame(self, i: int) -> memoryview:
        """Draw frame i (panels past their end hold their last frame); returns the RGBA buffer."""
        self.canvas.restore_region(self.background)
        for v in self.views:
            v.update(i)
        for a in self.dynamic:
            self.fig.draw_artist(a)
        return self.canvas.buffer_rgba()

    def rgb(self, i: int) -> np.ndarray:
        return np.asarray(self.frame(i))[:, :, :3].copy()
