"""Traces of a quantity over time, generated motion against real motion (a static picture).

Each panel plots a few generated series in one colour and a few real ones in another over a
shared time axis (seconds), e.g. a waving wrist's side-to-side position or a foot's height:
whether the generated motion moves as far and as often as the real one is visible at a glance.
What to plot is the caller's choice (``benchmarks/model_quality.py`` picks the series).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import EmsError
from ..io import atomic_output

GENERATED, REAL = "#d95f02", "#1b9e77"  # orange and teal (Dark2): apart for colour-blind eyes too


@dataclass
class TracePanel:
    """One panel: ``generated`` and ``real`` are lists of 1-D series (one value per frame)."""

    title: str
    ylabel: str
    generated: Sequence[np.ndarray]
    real: Sequence[np.ndarray]


def plot_traces(panels: Sequence[TracePanel], path, fps: float, *, title: str = "",
                labels: tuple[str, str] = ("generated", "real")) -> Path:
    """Write a PNG of ``panels`` stacked in one column (series at ``fps`` frames per second),
    generated in orange and real in teal, with one legend entry per side; returns the path."""
    if not panels or any(not p.generated and not p.real for p in panels):
        raise EmsError("plot_traces needs panels, each with at least one series")
    fig = Figure(figsize=(8, 0.6 + 2.1 * len(panels)), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, p in zip(axes, panels):
        for series, colour, label in ((p.real, REAL, labels[1]), (p.generated, GENERATED, labels[0])):
            for k, y in enumerate(series):
                y = np.asarray(y, dtype=np.float64)
                ax.plot(np.arange(len(y)) / fps, y, color=colour, lw=1.3, alpha=0.85,
                        label=f"{label} ({len(series)})" if k == 0 else None)
        ax.set_title(p.title, fontsize=10, loc="left")
        ax.set_ylabel(p.ylabel, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right", ncol=2)
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    with atomic_output(path, (".png",)) as tmp:
        fig.savefig(tmp, format="png")
    return Path(path)
