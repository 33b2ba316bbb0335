"""Two generations at a time, or one? The demo's latency under 20 users, both ways, in one run.

For each ``--generations`` setting (default 1 and 2) a fresh ``ems demo --generations N`` serves
``--users`` concurrent ``gradio_client`` users (benchmarks/reliability.py's), each asking
``--requests`` times for the same 5 s timeline (walks forward 2.5 s, waves with the right hand
2.5 s) with its own seeds; every answer is checked (two GLBs that parse, the texts asked for).
Latency is from a request's submission to its answer, queue included: p50 / p95 / max, the wall
time for all, and the server's own time per request (the model and the files, from the answer). The server is warmed by two requests first. Settings run in turn, the order
alternating over ``--rounds``, so that a noisy minute on a shared machine hits both.

    python benchmarks/demo_concurrency.py [--users 20] [--requests 3] [--rounds 2]

writes benchmarks/results/demo_concurrency.json.
"""
from __future__ import annotations

import json
import statistics
import sys
import tempfile
from pathlib import Path

from harness import Benchmark
from reliability import concurrent_users, request, start_demo

ROWS = [("walks forward", 2.5), ("waves with the right hand", 2.5)]


def five_seconds(rng):
    from ems.demo.timeline import Row, check_rows, timeline_json

    rows = [Row(text, seconds) for text, seconds in ROWS]
    return timeline_json(rows), [t for t, _ in check_rows(rows)]


def serve_users(generations: int, users: int, requests: int, checkpoint) -> dict:
    from gradio_client import Client

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        proc, url = start_demo(tmp, checkpoint, ("--generations", str(generations)))
        try:
            warm = Client(url, verbose=False, download_files=str(tmp / "warm"))
            timeline, texts = five_seconds(None)
            for seed in (1, 2):
                request(warm, timeline, seed, texts)
            return concurrent_users(url, users, requests, tmp / "clients", timeline_of=five_seconds)
        finally:
            proc.terminate()
            proc.wait(30)


def main(argv=None) -> int:
    bench = Benchmark(__doc__, "demo_concurrency.json", checkpoint=True)
    bench.add_argument("--users", type=int, default=20)
    bench.add_argument("--requests", type=int, default=3)
    bench.add_argument("--rounds", type=int, default=2)
    bench.add_argument("--generations", type=int, nargs="+", default=[1, 2])
    args = bench.parse(argv)
    runs: dict[int, list[dict]] = {g: [] for g in args.generations}
    for r in range(args.rounds):
        for g in (args.generations if r % 2 == 0 else args.generations[::-1]):
            out = serve_users(g, args.users, args.requests, args.checkpoint)
            runs[g].append(out)
            print(f"round {r + 1}, {g} at a time: " + json.dumps({k: v for k, v in out.items() if k != "errors"}),
                  flush=True)
    from ems.limits import usable_cores

    result = {"timeline": ROWS, "users": args.users, "requests_each": args.requests, "rounds": args.rounds,
              "cores": usable_cores(), "settings": {}}
    for g, outs in runs.items():
        result["settings"][str(g)] = {
            "p50_seconds": round(statistics.median(o["p50_seconds"] for o in outs), 2),
            "p95_seconds": round(statistics.median(o["p95_seconds"] for o in outs), 2),
            "max_seconds": max(o["max_seconds"] for o in outs),
            "server_seconds_p50": round(statistics.median(o["server_seconds_p50"] for o in outs), 3),
            "answered": sum(o["answered"] for o in outs), "errors": sum(len(o["errors"]) for o in outs),
            "rounds": outs}
    base = result["settings"][str(args.generations[0])]["p95_seconds"]
    for g in args.generations[1:]:
        result["settings"][str(g)]["p95_over_first"] = round(result["settings"][str(g)]["p95_seconds"] / base, 3)
    for g, s in result["settings"].items():
        print(f"{g} at a time: p50 {s['p50_seconds']} s, p95 {s['p95_seconds']} s, max {s['max_seconds']} s, "
              f"the server's own time {s['server_seconds_p50']} s, {s['answered']} answered, {s['errors']} errors")
    bench.write(args, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
