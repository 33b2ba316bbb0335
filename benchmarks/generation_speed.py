"""Warm generation latency on this machine, against the number of atomic actions (~3 s each).

Factorized EMS and the full-description mode of the same checkpoint; median of repeats after
a warm-up (text features cached, as in a running demo), plus the time with text encoding of
new, never-seen texts, and the peak resident memory. Goal: <= 50 ms for 4 actions / 12 s;
factorized cost linear in the number of actions (t(128) / t(16) <= 9).

    python benchmarks/generation_speed.py --checkpoint checkpoints_stub/ems-small

writes benchmarks/results/generation_speed.json.
"""
from __future__ import annotations

import os
import platform
import resource
import statistics
import time

import torch

from harness import Benchmark

TEXTS = ["a person walks forward", "waves with the left hand", "turns left while walking", "runs forward quickly",
         "raises both hands", "walks backward slowly", "waves the right hand happily", "walks and turns right"]


def timed(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    bench = Benchmark(__doc__, "generation_speed.json", checkpoint="checkpoints_stub/ems-small",
                      threads=os.cpu_count() or 1)
    bench.add_argument("--repeats", type=int, default=7)
    args = bench.parse()
    model = bench.model(args)
    rows = []
    for n in (1, 4, 16, 64, 128):
        actions = [(TEXTS[k % len(TEXTS)], 3.0) for k in range(n)]
        model.generate(actions)  # warm-up: text features cached
        fact = timed(lambda: model.generate(actions, seed=0), args.repeats if n <= 16 else 3)
        paragraph = ", then ".join(TEXTS[k % len(TEXTS)] for k in range(min(n, 8)))
        seconds = min(3.0 * n, 60.0)
        model.generate_full(paragraph, seconds)
        full = timed(lambda: model.generate_full(paragraph, seconds, seed=0), args.repeats if n <= 16 else 3)
        fresh = [(f"{TEXTS[k % len(TEXTS)]} number {k} {time.time_ns()}", 3.0) for k in range(n)]
        t = time.perf_counter()
        model.generate(fresh, seed=0)
        cold_text = time.perf_counter() - t
        rows.append({"actions": n, "seconds_of_motion": 3.0 * n, "factorized_ms": round(fact * 1000, 1),
                     "factorized_new_texts_ms": round(cold_text * 1000, 1),
                     "full_description_ms": round(full * 1000, 1), "full_seconds_of_motion": seconds})
        print(rows[-1])
    by = {r["actions"]: r["factorized_ms"] for r in rows}
    out = {"checkpoint": args.checkpoint, "rows": rows, "t128_over_t16": round(by[128] / by[16], 2),
           "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
           "cpus": os.cpu_count(), "torch": torch.__version__, "python": platform.python_version()}
    bench.write(args, out)
    print(f"t(128)/t(16) = {out['t128_over_t16']}, peak memory {out['peak_rss_mb']} MB")


if __name__ == "__main__":
    main()
