"""A static chart of a timeline: its atomic actions one row each, and the tracks layered meanwhile."""
from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .actions import BLOCKS, segment_rows, track_rows
from .video import atomic


def plot_timeline(segments, path=None, *, total: float | None = None, title: str = "", tracks=()) -> Figure:
    """A static plot of atomic actions, one row each, and under a line the ``tracks`` layered
    over body parts meanwhile (hatched, each with its parts), one row each; saved (PNG, SVG or
    PDF) if ``path`` is given."""
    segs, lanes = segment_rows(segments), track_rows(tracks)
    total = max([total or 0.0] + [e for *_, e in segs] + [t[2] for t in lanes]) or 1.0
    rows = max(len(segs), 1) + len(lanes) + (0.3 if lanes else 0)
    fig = Figure(figsize=(8, 0.9 + 0.38 * rows), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    bars = [(k, text, a, b, dict(color=BLOCKS[k % len(BLOCKS)], edgecolor="#555555"))
            for k, (text, a, b) in enumerate(segs)]
    first = max(len(segs), 1) + 0.3
    bars += [(first + n, f"while: {text} [{parts}]", a, b, dict(color="#eceff3", edgecolor="#6b7280", hatch="///"))
             for n, (text, a, b, parts) in enumerate(lanes)]
    for y, text, a, b, style in bars:
        ax.barh(y, b - a, left=a, height=0.7, **style)
        label = f"{text}  ({a:.1f}-{b:.1f} s)"
        box = dict(boxstyle="square,pad=0.1", fc="#eceff3", ec="none") if "hatch" in style else None
        if a < total / 2:  # labels start at their block, or end at it in the right half
            ax.text(a + 0.01 * total, y, label, va="center", fontsize=9, bbox=box)
        else:
            ax.text(b - 0.01 * total, y, label, va="center", ha="right", fontsize=9, bbox=box)
    if lanes:
        ax.axhline(first - 0.65, color="#999999", lw=0.8, ls="--")
    bottom = first + len(lanes) - 0.4 if lanes else max(len(segs), 1) - 0.4
    ax.set_yticks([]), ax.set_ylim(bottom, -0.6), ax.set_xlim(0, total)
    what = f"{len(segs)} atomic actions" + (f", {len(lanes)} layered over body parts" if lanes else "")
    ax.set_xlabel("time (s)"), ax.set_title(title or what, fontsize=10)
    fig.tight_layout()
    if path is not None:
        fmt = Path(path).suffix.lower()[1:]
        atomic(path, (".png", ".svg", ".pdf"), lambda tmp: fig.savefig(tmp, format=fmt))
    return fig
