"""How fast is ems.views.render_video? (goal: 120 frames, two 360 px panels, mp4, <= 3 s on 2 cores)

Renders the first 120 frames of real Bandai-Namco clips (a walk; a walk beside a wave) at 360 px
per panel to .mp4 and .gif, median of 3 repeats each, plus the drawing alone (render_frames,
no encoding) for comparison.

    python benchmarks/render_speed.py --data-dir ../shared/data/bandai-namco

writes benchmarks/results/render_speed.json and prints a short summary.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import matplotlib
import numpy as np

from ems.data.bandai import resolve_data_dir
from ems.data.bvh import read_bvh
from ems.views import Panel, render_frames, render_video
from harness import RESULTS, Benchmark

CLIPS = {"walk": ("walk_normal_001", [("walk forward", 0.0, 2.0), ("keep walking", 2.0, 4.0)]),
         "wave": ("wave-left-hand_normal_001", [("raise the left hand", 0.0, 1.5), ("wave", 1.5, 4.0)])}


def load(data_dir: Path, key: str, frames: int) -> tuple[Panel, float]:
    name, segments = CLIPS[key]
    folder = data_dir / "Bandai-Namco-Research-Motiondataset-2" / "data"
    bvh = read_bvh(folder / f"dataset-2_{name}.bvh.gz")
    _, pos = bvh.global_transforms()
    left = [i for i, n in enumerate(bvh.names) if n.endswith("_L")]
    right = [i for i, n in enumerate(bvh.names) if n.endswith("_R")]
    return Panel(pos[:frames] / 100.0, bvh.parents, name, segments, left, right), bvh.fps


def timed(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data-dir", help="the Bandai-Namco folder (default: $EMS_DATA_DIR)")
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--size", type=int, default=360)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(RESULTS / "render_speed.json"))
    args = ap.parse_args()
    args.data_dir = resolve_data_dir(args.data_dir)
    walk, fps = load(Path(args.data_dir), "walk", args.frames)
    wave, _ = load(Path(args.data_dir), "wave", args.frames)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for panels in ([walk], [walk, wave]):
            for ext in (".mp4", ".gif", "frames only"):
                path = Path(tmp) / f"bench{ext}"
                if ext == "frames only":
                    fn = lambda: render_frames(panels, np.arange(args.frames), size=args.size, fps=fps)
                else:
                    fn = lambda: render_video(panels, path, fps, size=args.size)
                times = timed(fn, args.repeats)
                runs.append({"format": ext.lstrip("."), "panels": len(panels), "frames": args.frames,
                             "size": args.size, "seconds": round(statistics.median(times), 3),
                             "all_seconds": [round(t, 3) for t in times],
                             "bytes": path.stat().st_size if path.exists() else None})
                r = runs[-1]
                print(f"{r['panels']} panel(s) {r['format']:>11}: {r['seconds']:.2f} s median "
                      f"({r['frames'] / r['seconds']:.0f} frames/s)")
    result = {"benchmark": "render_speed", "runs": runs,
              "machine": {"cpu_count": os.cpu_count(), "python": sys.version.split()[0],
                          "matplotlib": matplotlib.__version__, "numpy": np.__version__,
                          "platform": platform.platform(), "processor": platform.processor()}}
    goal = next(r for r in runs if r["format"] == "mp4" and r["panels"] == 2)["seconds"]
    print(f"goal (2 panels, mp4, <= 3 s): {goal:.2f} s, {'met' if goal <= 3 else 'NOT met'}")
    Benchmark.write(args, result)


if __name__ == "__main__":
    main()
