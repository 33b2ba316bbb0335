"""How fast the command line answers, from a cold process, against ``import torch`` on the same
machine in the same run (a ratio, so that the machine's speed cancels out).

    python benchmarks/cli_speed.py [--repeats 5]

Measured, each as the median wall time of fresh processes, interleaved round by round:
``python -c "import torch"`` (the baseline), ``ems --help``, ``ems data info`` (with the data),
and ``ems generate`` of the README example's four actions to an .npz (the shipped model; its texts
come from the shipped feature pack, so no language model is loaded). Goal: generate <= 2 x the
``import torch`` time. Writes ``benchmarks/results/cli_speed.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE.parent.parent / "shared" / "data" / "bandai-namco"
README_ACTIONS = ["a person walks forward:3", "the person waves with the left hand:2", "turns around:2",
                  "walks back quickly:4"]


def wall(cmd, cwd, env) -> float:
    t = time.perf_counter()
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - t
    if done.returncode:
        raise SystemExit(f"{cmd} failed: {done.stderr[-2000:]}")
    return seconds


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--data-dir", default=str(DATA))
    args = ap.parse_args(argv)
    ems = shutil.which("ems") or str(Path(sys.executable).with_name("ems"))
    work = Path(tempfile.mkdtemp(prefix="ems-cli-speed-"))
    env = {k: v for k, v in os.environ.items() if k != "EMS_CHECKPOINT"} | {"EMS_CACHE_DIR": str(work / "cache")}
    generate = [ems, "generate", *[a for x in README_ACTIONS for a in ("--action", x)], "--out", "walk.npz"]
    commands = {"import torch": [sys.executable, "-c", "import torch"], "ems --help": [ems, "--help"],
                "ems data info": [ems, "data", "info", "--data-dir", args.data_dir],
                "ems generate (README's 4 actions, .npz)": generate}
    wall(generate, work, env)  # fills the data-independent caches once (file digests of the encoder)
    times = {k: [] for k in commands}
    for _ in range(args.repeats):
        for name, cmd in commands.items():
            times[name].append(wall(cmd, work, env))
    shutil.rmtree(work, ignore_errors=True)
    med = {k: round(statistics.median(v), 3) for k, v in times.items()}
    base = med["import torch"]
    result = {"benchmark": "cli_speed", "machine": f"{os.cpu_count()} CPU cores", "repeats": args.repeats,
              "median_seconds": med, "ratio_to_import_torch": {k: round(v / base, 2) for k, v in med.items()},
              "goal": "ems generate <= 2 x import torch", "runs": times}
    from ems.io import atomic_write_bytes

    atomic_write_bytes(HERE / "results" / "cli_speed.json", json.dumps(result, indent=2).encode())
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
