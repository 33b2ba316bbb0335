"""How long does preparing every clip take, cold and warm? (goal: <= 60 s cold, <= 3 s warm)

Cold: an empty cache folder, all clips read, retargeted, resampled and featurised by a pool of
``os.cpu_count()`` processes. Warm: the same call again (hash every file, load the cache); the
median of three. Each run builds a fresh dataset index, as a new process would.

    python benchmarks/prepare_speed.py --data-dir ../shared/data/bandai-namco

writes benchmarks/results/prepare_speed.json.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from ems.data.bandai import BandaiNamco
from harness import RESULTS, Benchmark


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data-dir")
    ap.add_argument("--out", default=str(RESULTS / "prepare_speed.json"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        t = time.perf_counter()
        prepared = BandaiNamco(args.data_dir, cache_dir=cache).prepared()
        cold = time.perf_counter() - t
        warm = []
        for _ in range(3):
            t = time.perf_counter()
            BandaiNamco(args.data_dir, cache_dir=cache).prepared()
            warm.append(time.perf_counter() - t)
        size = sum(f.stat().st_size for f in Path(cache).iterdir())
    out = {"clips": len(prepared), "frames": int(len(prepared.features)), "fps": prepared.fps,
           "cold_seconds": round(cold, 2), "warm_seconds_median": round(statistics.median(warm), 2),
           "warm_seconds": [round(w, 2) for w in warm], "cache_mb": round(size / 2**20, 1),
           "cpus": os.cpu_count(), "python": platform.python_version()}
    Benchmark.write(args, out)
    print(f"{out['clips']} clips ({out['frames']} frames at {out['fps']:g} fps) on {out['cpus']} CPUs: "
          f"cold {out['cold_seconds']} s, warm {out['warm_seconds_median']} s (median of 3); cache {out['cache_mb']} MB")


if __name__ == "__main__":
    main()
