"""The README's picture: a contact sheet of one timeline, factorized EMS against the full description.

    python benchmarks/readme_picture.py                       # writes docs/images/factorized-vs-full.png
    python benchmarks/readme_picture.py --checkpoint checkpoints_stub/ems-base --out other.png

Top row: the timeline generated the EMS way, one atomic action at a time, each refined and
connected to its neighbours ("walks forward" 3 s, "waves with the right hand" 2.5 s, "turns left"
2 s). Bottom row: what the same model makes of the same actions written as one paragraph for the
total duration (the paper's "Ours (full)", ``MotionModel.generate_full``). Both from the shipped default
checkpoint with seed 0. Each frame is a stick-figure still from ``ems.views.render_frames``
(left limbs blue, right limbs red, the timeline strip below with the playhead and the action
playing); the frames are taken at the same times in both rows.
"""
from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

ACTIONS = [("walks forward", 3.0), ("waves with the right hand", 2.5), ("turns left", 2.0)]
TIMES = (0.8, 2.2, 3.6, 4.8, 6.0, 7.2)  # seconds: two frames per action
SEED = 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", help="a checkpoint folder (default: the shipped default model)")
    ap.add_argument("--out", default=str(HERE.parent / "docs" / "images" / "factorized-vs-full.png"))
    ap.add_argument("--size", type=int, default=300, help="pixels of each frame's panel")
    args = ap.parse_args(argv)

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ems.io import atomic_write_bytes
    from ems.shipped import default_checkpoint
    from ems.skeleton import LEFT, RIGHT
    from ems.text import full_description
    from ems.views import Panel, render_frames
    from harness import Benchmark

    model = Benchmark.model(args)
    name = Path(args.checkpoint or default_checkpoint()).name
    total = sum(s for _, s in ACTIONS)
    factorized = model.generate(ACTIONS, seed=SEED)
    description = full_description([t for t, _ in ACTIONS])
    full = model.generate_full(description, total, seed=SEED)
    full = full.with_segments([(description, 0.0, full.duration)])

    rows = [("Factorized EMS: three atomic actions,\neach with its own duration", factorized),
            (f"Full description, one paragraph\nfor {total:g} s (\"Ours (full)\")", full)]
    stills = []
    for _, motion in rows:
        panel = Panel(motion.joints, motion.skeleton.parents, segments=motion.segments, left=LEFT, right=RIGHT)
        idx = [min(int(round(t * motion.fps)), motion.num_frames - 1) for t in TIMES]
        stills.append(render_frames(panel, idx, size=args.size, fps=motion.fps))

    h, w = stills[0].shape[1:3]
    n = len(TIMES)
    label_w, title_h, pad = 300, 70, 8
    W, H = label_w + n * (w + pad), title_h + 2 * (h + 34 + pad)
    fig = Figure(figsize=(W / 100, H / 100), dpi=100, facecolor="white")
    FigureCanvasAgg(fig)
    timeline = ", ".join(f'"{t}" {s:g} s' for t, s in ACTIONS)
    fig.text(0.5, 1 - 22 / H, f"One timeline, two ways: {timeline}", ha="center", va="center", fontsize=15,
             weight="bold")
    fig.text(0.5, 1 - 50 / H, f"checkpoint {name}, seed {SEED}; frames at the same instants in both rows; "
             "left limbs blue, right limbs red",
             ha="center", va="center", fontsize=10.5, color="#444444")
    for r, ((label, _), frames) in enumerate(zip(rows, stills)):
        top = title_h + r * (h + 34 + pad)
        fig.text(12 / W, 1 - (top + 34 + h / 2) / H, label, ha="left", va="center", fontsize=12.5, weight="bold")
        for c, (t, img) in enumerate(zip(TIMES, frames)):
            x0 = label_w + c * (w + pad)
            ax = fig.add_axes([x0 / W, 1 - (top + 34 + h) / H, w / W, h / H])
            ax.imshow(img, interpolation="nearest")
            ax.set_xticks([]), ax.set_yticks([])
            for s in ax.spines.values():
                s.set_color("#bbbbbb")
            fig.text((x0 + w / 2) / W, 1 - (top + 18) / H, f"t = {t:.1f} s", ha="center", va="center", fontsize=11)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", facecolor="white")
    atomic_write_bytes(out, buf.getvalue())
    print(f"wrote {out} ({W}x{H} px): {description!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
