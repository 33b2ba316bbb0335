"""How a view shows the atomic actions: their colours, which one plays when, and labels cut to fit."""
from __future__ import annotations

from matplotlib.backends.backend_agg import FigureCanvasAgg

#: one colour per action, in order (repeating)
BLOCKS = ["#8dd3c7", "#fdb462", "#bebada", "#fb8072", "#80b1d3", "#b3de69", "#fccde5", "#d9d9d9"]


def segment_rows(segments) -> list[tuple[str, float, float]]:
    """(text, start, end) of each action (segments or tuples)."""
    from ..motion import as_segments

    return [(s.text, s.start, s.end) for s in as_segments(segments)]


def track_rows(tracks) -> list[tuple[str, float, float, str]]:
    """(text, start, end, parts as words) of each track."""
    return [(str(t.text), float(t.start), float(t.end), " + ".join(p.replace("_", " ") for p in t.parts))
            for t in tracks]


def current_segment(segments, t: float) -> int:
    """Index of the action playing at ``t`` seconds (the latest started if several), or -1.
    The action that ends last stays current at its end, so a final frame shows it."""
    segs = segment_rows(segments)
    last = max((b for *_, b in segs), default=0.0)
    hits = [k for k, (_, a, b) in enumerate(segs) if a <= t < b or (a <= t <= b + 1e-6 and b == last)]
    return max(hits, key=lambda k: segs[k][1]) if hits else -1


def clip_text(text: str, n: int) -> str:
    """``text`` cut to at most ``n`` characters, ending in an ellipsis when cut."""
    return text if len(text) <= n else text[: max(n - 1, 0)] + "…"


def fit_text(artist, text: str, width_px: float) -> str:
    """The longest prefix of ``text`` (with an ellipsis) that ``artist`` draws within ``width_px``."""
    from matplotlib.backends.backend_agg import RendererAgg

    renderer = artist.figure.canvas.get_renderer() if artist.figure.canvas else None
    if not isinstance(renderer, RendererAgg):
        FigureCanvasAgg(artist.figure)
        renderer = artist.figure.canvas.get_renderer()

    def fits(t: str) -> bool:
        artist.set_text(t)
        return artist.get_window_extent(renderer).width <= width_px

    if fits(text):
        return text
    lo, hi = 0, len(text)
    while lo < hi:  # binary search on the prefix length
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if fits(clip_text(text, mid)) else (lo, mid - 1)
    return clip_text(text, lo)
