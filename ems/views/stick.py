"""The stick-figure scene: every panel's figure, floor and timeline of actions, one frame at a time.

Why it is fast: one :class:`matplotlib.figure.Figure` on the Agg canvas is built per video (no
pyplot, no 3D axes). Joints are projected to 2D in numpy, all frames at once, by an orthographic
oblique camera (yaw 35 deg, elevation 20 deg). The static parts (captions, action blocks and
their labels, the floor tile) are drawn once and kept as a background; each frame restores it,
updates the data of the few moving artists (bones and shadow ``LineCollection``s, grid, head,
playhead, current-action text) and blits them. The RGBA buffer goes to the encoders of :mod:`ems.views.video`.

Each panel: its caption above; the figure on a floor grid (the camera follows the body when it
travels, else frames its whole trajectory; the scale is fixed over time and shared by all
panels); below, its actions as coloured blocks with a playhead and the current action's text.
Shorter panels hold their last frame. A static dummy root (like Bandai-Namco's ``joint_Root`` at
the origin) is recognized and not drawn. User errors raise :class:`~ems.errors.EmsError`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from matplotlib.transforms import Bbox

from ..errors import EmsError
from .actions import BLOCKS, clip_text, current_segment, fit_text, segment_rows, track_rows
from .camera import CAMERA, camera_track

LEFT, RIGHT, MIDDLE = "#1f5fbf", "#c8302c", "#3a3a3a"
GRID, FLOOR, HEAD = 0.5, 3.0, 0.085  # grid spacing, floor tile half-size, head radius (metres)


@dataclass
class Panel:
    """One motion: joints (F, J, 3) in metres, y up; parents (J,) with -1 for the root;
    segments are its atomic actions (``.text/.start/.end`` in seconds, or tuples); joints in
    ``left``/``right`` are drawn blue/red."""

    joints: np.ndarray
    parents: np.ndarray
    caption: str = ""
    segments: Sequence = ()
    left: Sequence[int] = ()
    right: Sequence[int] = ()
    #: an image source drawn instead of the stick figure: ``view.image(frame, size)`` -> (size,
    #: size, 3) uint8 (the shaded body of :class:`ems.views.mesh.MeshView`)
    view: object = None
    #: actions layered over body parts (``.text/.start/.end/.parts``, :class:`ems.motion.Track`):
    #: a second, hatched lane under the timeline's blocks
    tracks: Sequence = ()


def check_panels(panels) -> list[Panel]:
    panels = [panels] if isinstance(panels, Panel) else list(panels)
    if not panels or not all(isinstance(p, Panel) for p in panels):
        raise EmsError("nothing to render: give a Panel or a non-empty list of Panels.")
    out = []
    for k, p in enumerate(panels):
        name = f"panel {k}" + (f" ({p.caption!r})" if p.caption else "")
        j = np.asarray(p.joints, dtype=float)
        if j.ndim != 3 or j.shape[2] != 3 or 0 in j.shape:
            raise EmsError(f"{name}: joints must have shape (frames, joints, 3) with at least one "
                           f"frame and one joint; got shape {j.shape}.")
        if not np.isfinite(j).all():
            bad = np.flatnonzero(~np.isfinite(j).all(axis=(1, 2)))
            raise EmsError(f"{name}: joints contain NaN or infinite values ({len(bad)} frames, "
                           f"first frame {bad[0]}).")
        par = np.asarray(p.parents).astype(int).ravel()
        if len(par) != j.shape[1] or (par >= len(par)).any() or (par < -1).any() or \
                (par == np.arange(len(par))).any() or not (par < 0).any():
            raise EmsError(f"{name}: parents must give, for each of the {j.shape[1]} joints, its "
                           f"parent's index or -1 for a root; got {len(par)}: {par.tolist()[:24]}.")
        out.append(Panel(j, par, str(p.caption), segment_rows(p.segments), list(p.left), list(p.right), p.view,
                         track_rows(p.tracks)))
    return out


def _head(par: np.ndarray, leaves: np.ndarray, j: np.ndarray) -> int:
    """The head: the leaf on the shortest unbranched chain (neck-head vs. 4-joint limbs);
    ties go to the highest leaf in the first frame."""
    kids = np.bincount(par[par >= 0], minlength=len(par))

    def chain(c, n=1):
        while par[c] >= 0 and kids[par[c]] == 1:
            c, n = par[c], n + 1
        return n
    return min(leaves, key=lambda c: (chain(c), -j[0, c, 1]))


def _dummy_roots(j: np.ndarray, par: np.ndarray) -> list[int]:
    """Roots that never move and sit far from (or not rigidly attached to) their children,
    like Bandai-Namco's ``joint_Root`` at the origin: not a body part, so not drawn."""
    dist = np.linalg.norm(j - j[:, np.maximum(par, 0)], axis=2)  # (F, J) joint to parent
    return [r for r in np.flatnonzero(par < 0) if len(par) > 1 and np.ptp(j[:, r], 0).max() < 1e-4
            and all(dist[:, c].mean() > 0.4 or np.ptp(dist[:, c]) > 0.02
                    for c in np.flatnonzero(par == r))]


class _PanelView:
    """One panel: its projected geometry (all frames) and the artists updated per frame."""

    def __init__(self, p: Panel, fps: float):
        self.p, self.fps, j, par = p, fps, p.joints, p.parents
        dummy = _dummy_roots(j, par)
        bones = [(q, c) for c, q in enumerate(par) if q >= 0 and q not in dummy]
        self.bones = np.array(bones, int).reshape(-1, 2)
        self.colors = np.array([LEFT if c in p.left else RIGHT if c in p.right else MIDDLE
                                for _, c in self.bones], dtype=object)
        keep = np.setdiff1d(np.arange(len(par)), dummy)
        leaves = np.setdiff1d(keep, par)
        head = _head(par, leaves, j) if len(leaves) else keep[0]
        up = j[:, head] - j[:, max(par[head], 0)]
        up /= np.maximum(np.linalg.norm(up, axis=1, keepdims=True), 1e-9)
        skull = j[:, head] + 0.8 * HEAD * up  # centre of the head circle
        self.track = track = camera_track(j[:, keep], fps)
        floor = np.full(len(j), j[:, keep, 1].min())
        origin = np.stack([track[:, 0], floor, track[:, 1]], 1)[:, None]
        self.pts = (np.concatenate([j, skull[:, None]], 1) - origin) @ CAMERA.T  # (F, J+1, 3)
        flat = j - origin
        flat[..., 1] = 0
        self.shadow_pts = (flat @ CAMERA.T)[..., :2]
        vis = self.pts[:, list(keep) + [-1]]
        self.extent = (np.abs(vis[..., 0]).max(), vis[..., 1].min(), vis[..., 1].max())
        self.total = max([len(j) / fps] + [e for _, _, e in p.segments])

    def build(self, fig, x0, s, W, H, cap, tl, cur, span, ylo, fs):
        """Create the artists; the panel's lower-left corner is at pixel (x0, 0)."""
        ax = fig.add_axes([x0 / W, (tl + cur) / H, s / W, s / H])
        ax.set_xlim(-span / 2, span / 2), ax.set_ylim(ylo, ylo + span), ax.set_axis_off()
        tile = np.array([(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)]) * FLOOR @ CAMERA.T
        ax.add_patch(Polygon(tile[:, :2], closed=True, fc="#eef0f3", ec="none"))
        self.size, self.picture = s, None
        # a rendered picture fills the panel's view: pasted into the canvas's pixels per frame
        # (rows counted from the top of the figure)
        self.rect = (H - (tl + cur + s), H - (tl + cur), x0, x0 + s)
        self.grid = ax.add_collection(LineCollection([], colors="#c3c8d0", linewidths=0.8 * fs))
        self.shadow, self.lines = (ax.add_collection(LineCollection(
            [], colors=c, linewidths=3.2 * fs, capstyle="round")) for c in ("#d0d4db", None))
        (self.head,) = ax.plot([], [], "o", color=MIDDLE, ms=2 * HEAD / span * s * 0.72)
        caption = fig.text((x0 + s / 2) / W, (tl + cur + s + cap / 2) / H, "",
                           ha="center", va="center", fontsize=10 * fs, weight="bold")
        caption.set_text(fit_text(caption, self.p.caption, s - 10 * fs))
        tax = fig.add_axes([(x0 + 6 * fs) / W, cur / H, (s - 12 * fs) / W, (tl - 3 * fs) / H])
        tax.set_xlim(0, self.total), tax.set_ylim(0, 1), tax.set_xticks([]), tax.set_yticks([])
        [sp.set_color("#999999") for sp in tax.spines.values()]
        low = 0.42 if self.p.tracks else 0.0  # with tracks: the main blocks above, the tracks' lane below
        for k, (text, a, b) in enumerate(self.p.segments):
            tax.add_patch(Rectangle((a, low), b - a, 1 - low, fc=BLOCKS[k % len(BLOCKS)], ec="white", lw=1))
            n = int((b - a) / self.total * (s - 12 * fs) / 5.0 / fs)  # characters that fit the block
            if n >= 3:
                tax.text((a + b) / 2, (1 + low) / 2, clip_text(text, n), ha="center", va="center",
                         fontsize=(7.5 if not low else 6.5) * fs, clip_on=True)
        for k, (text, a, b, parts) in enumerate(self.p.tracks):
            tax.add_patch(Rectangle((a, 0.03), b - a, 0.36, fc="#eceff3", ec="#6b7280", lw=0.8, hatch="///"))
            n = int((b - a) / self.total * (s - 12 * fs) / 4.6 / fs)
            if n >= 3:
                tax.text((a + b) / 2, 0.21, clip_text(f"{text} ({parts})", n), ha="center", va="center",
                         fontsize=6 * fs, clip_on=True, bbox=dict(boxstyle="square,pad=0.1", fc="#eceff3", ec="none"))
        self.hi = tax.add_patch(Rectangle((0, low + 0.02), 0, 0.96 - low, fill=False, ec="black", lw=2 * fs))
        self.playhead = tax.axvline(0, color="black", lw=1.5 * fs)
        self.text_box = (x0, 0, x0 + s, cur)  # the row of the label and the clock, in pixels (origin lower left)
        self.now = fig.text((x0 + 8 * fs) / W, cur / 2 / H, "", ha="left", va="center",
                            fontsize=9 * fs, bbox=dict(boxstyle="round,pad=0.25", ec="none"))
        self.clock = fig.text((x0 + s - 8 * fs) / W, cur / 2 / H, "", ha="right", va="center",
                              fontsize=8 * fs, color="#555555")
        # each action's label, shortened once to leave room for the clock on the right; with the
        # tracks playing meanwhile ("+ waves with the left hand") where they do
        self.room = s - 100 * fs
        self.labels = [fit_text(self.now, text, self.room) for text, *_ in self.p.segments]
        self.layered: dict[tuple, str] = {}
        self.now.set_text("")
        moving = [self.hi, self.playhead, self.now, self.clock]
        if self.p.view is not None:
            return moving
        return [self.grid, self.shadow, self.lines, self.head, *moving]

    def update(self, i: int) -> None:
        f, t = min(i, len(self.pts) - 1), min(i / self.fps, self.total)
        if self.p.view is not None:
            self.picture = self.p.view.image(f, self.size)
        else:
            self._update_figure(f)
        self._update_timeline(t)

    def _update_figure(self, f: int) -> None:
        seg = self.pts[f][self.bones]  # (B, 2, 3)
        order = np.argsort(seg[:, :, 2].mean(1))  # far bones first
        self.lines.set_segments(seg[order, :, :2])
        self.lines.set_color(self.colors[order].tolist())
        self.shadow.set_segments(self.shadow_pts[f][self.bones])
        self.head.set_data(self.pts[f, -1:, 0], self.pts[f, -1:, 1])
        cx, cz = self.track[f]  # grid lines at world multiples of GRID, slide as the camera moves
        gx = np.arange(np.ceil((cx - FLOOR) / GRID), (cx + FLOOR) / GRID + 1e-9) * GRID - cx
        gz = np.arange(np.ceil((cz - FLOOR) / GRID), (cz + FLOOR) / GRID + 1e-9) * GRID - cz
        grid = [[(x, 0, -FLOOR), (x, 0, FLOOR)] for x in gx] + \
               [[(-FLOOR, 0, z), (FLOOR, 0, z)] for z in gz]
        self.grid.set_segments((np.array(grid) @ CAMERA.T)[:, :, :2])

    def _update_timeline(self, t: float) -> None:
        k = current_segment(self.p.segments, t)
        self.playhead.set_xdata([t, t])
        self.hi.set_visible(k >= 0), self.now.set_visible(k >= 0)
        if k >= 0:
            text, a, b = self.p.segments[k]
            self.hi.set_x(a), self.hi.set_width(b - a)
            playing = tuple(n for n, (_, ta, tb, _) in enumerate(self.p.tracks) if ta <= t < tb)
            if playing and (k, playing) not in self.layered:
                joined = " + ".join([text] + [self.p.tracks[n][0] for n in playing])
                self.layered[(k, playing)] = fit_text(self.now, joined, self.room)
            self.now.set_text(self.layered[(k, playing)] if playing else self.labels[k])
            self.now.get_bbox_patch().set_facecolor(BLOCKS[k % len(BLOCKS)])
        self.clock.set_text(f"{t:4.1f} / {self.total:.1f} s")


class StickScene:
    """All panels side by side in one Agg figure; ``frame(i)`` returns frame i as RGBA."""

    def __init__(self, panels, fps: float, size: int, title: str = ""):
        if not (np.isfinite(fps) and fps > 0):
            raise EmsError(f"fps must be a positive number; got {fps}.")
        if int(size) < 64:
            raise EmsError(f"size must be at least 64 pixels; got {size}.")
        s, fs = int(size), int(size) / 360
        self.panels = check_panels(panels)
        self.views = [_PanelView(p, fps) for p in self.panels]
        self.n_frames = max(len(v.pts) for v in self.views)
        cap, tl, cur = round(30 * fs), round(40 * fs), round(30 * fs)  # caption, timeline, text rows
        top = round(30 * fs) if title else 0
        W, H = len(self.views) * s, s + cap + tl + cur + top
        W, H = W + W % 2, H + H % 2  # even, for yuv420p
        half = max(v.extent[0] for v in self.views)  # one scale for all panels and frames
        lo, hi = min(v.extent[1] for v in self.views), max(v.extent[2] for v in self.views)
        span = max(2.2 * half, 1.3 * (hi - lo), 1.0)
        ylo = min(-0.15 * span, lo - 0.05 * span)
        span = max(span, 1.08 * (hi - ylo))
        self.fig = Figure(figsize=(W / 100, H / 100), dpi=100, facecolor="white")
        self.canvas = FigureCanvasAgg(self.fig)
        self.dynamic = [a for k, v in enumerate(self.views)
                        for a in v.build(self.fig, k * s, s, W, H, cap, tl, cur, span, ylo, fs)]
        for k in range(1, len(self.views)):  # thin lines between panels
            self.fig.add_artist(Rectangle((k * s / W, 0), 1 / W, 1 - top / H, color="#c8c8c8",
                                          transform=self.fig.transFigure))
        if title:
            self.fig.text(0.5, 1 - top / 2 / H, title, ha="center", va="center", fontsize=12 * fs,
                          weight="bold")
        self.size = (W, H)
        for a in self.dynamic:  # blitting: the static parts are drawn once
            a.set_animated(True)
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.texts = KeptTexts(self.fig, self.canvas, {t: v.text_box for v in self.views for t in (v.now, v.clock)})

    def frame(self, i: int) -> memoryview:
        self.canvas.restore_region(self.background)
        for v in self.views:
            v.update(i)
        for a in self.dynamic:
            if a in self.texts:
                self.texts.draw(a)
            else:
                self.fig.draw_artist(a)
        buffer = self.canvas.buffer_rgba()
        for v in self.views:
            if v.picture is not None:
                r0, r1, c0, c1 = v.rect
                np.asarray(buffer)[r0:r1, c0:c1, :3] = v.picture
        return buffer


class KeptTexts:
    """Texts that change rarely (the action's label per action, the clock per 0.1 s): each one's
    pixels are kept from the frame that last drew it and put back while its text, visibility and
    colour stay the same. ``boxes``: each text's row, in pixels (origin lower left), outside of
    which it never draws."""

    def __init__(self, fig, canvas, boxes: dict):
        self.fig, self.canvas = fig, canvas
        self.boxes = {id(t): box for t, box in boxes.items()}
        self.drawn: dict[int, tuple] = {}

    def __contains__(self, artist) -> bool:
        return id(artist) in self.boxes

    def draw(self, text) -> None:
        patch = text.get_bbox_patch()
        key = (text.get_text(), text.get_visible(), None if patch is None else tuple(patch.get_facecolor()))
        kept = self.drawn.get(id(text))
        if kept is not None and kept[0] == key:
            self.canvas.restore_region(kept[1])
            return
        self.fig.draw_artist(text)
        renderer = self.canvas.get_renderer()
        box = text.get_window_extent(renderer)
        if patch is not None and text.get_visible():
            box = Bbox.union([box, patch.get_window_extent(renderer)])
        x0, y0, x1, y1 = self.boxes[id(text)]
        box = Bbox.from_extents(max(box.x0 - 2, x0), max(box.y0 - 2, y0), min(box.x1 + 2, x1), min(box.y1 + 2, y1))
        if box.width >= 1 and box.height >= 1:
            self.drawn[id(text)] = (key, self.canvas.copy_from_bbox(box))
        else:
            self.drawn.pop(id(text), None)
