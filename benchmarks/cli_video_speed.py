"""How long does a video take from the command line, and where does the start-up go?

For the README's 12 s timeline (walk 3 s, wave 3 s, turn 2 s, walk quickly 4 s) this measures, in
one run on one machine:

- the whole mp4 in a warm process (``ems.views.render_motions`` of the generated motion at 30 fps,
  360 px as ``ems generate`` draws it: the pictures, the timeline, H.264), stick figure and shaded
  body: the renderer's own time in one process (the renderer benchmark's figure), and for the
  stick figure also with the processes ``ems generate`` draws with (``frame_workers``);
- cold ``ems generate ... --out x.mp4`` (and ``--view mesh``) in a fresh process, median of
  ``--repeats``, and its ratio to the warm mp4 in one process (goal: within 1.5 x each) and, for
  the stick figure, to the warm mp4 drawn as the command draws it;
- where a cold command's time goes: a fresh process timing its phases in turn (importing the
  command line, torch, loading the checkpoint, generating, writing the video).

    python benchmarks/cli_video_speed.py [--repeats 3]

writes benchmarks/results/cli_video_speed.json.
"""
from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness import Benchmark

ACTIONS = [("walks forward", 3.0), ("waves with the left hand", 3.0), ("turns left", 2.0),
           ("walks forward quickly", 4.0)]
PHASES = r"""
import json, sys, time
t = [time.perf_counter()]
import ems.cli; t.append(time.perf_counter())
import torch; t.append(time.perf_counter())
from ems.checkpoint import load_model
model = load_model(None); t.append(time.perf_counter())
motion = model.generate(ACTIONS, seed=0); t.append(time.perf_counter())
from ems.export import save
from ems.views.video import frame_workers
save(motion, sys.argv[1], 30.0, "EMS", view=sys.argv[2], workers=frame_workers(motion.num_frames))
t.append(time.perf_counter())
names = ["import ems.cli", "import torch", "load the checkpoint", "generate", "write the video"]
print(json.dumps({n: round(b - a, 3) for n, a, b in zip(names, t, t[1:])}))
""".replace("ACTIONS", repr(ACTIONS))


def cold(argv: list[str], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return round(statistics.median(times), 3)


def main(argv=None) -> int:
    bench = Benchmark(__doc__, "cli_video_speed.json", threads=2)
    bench.add_argument("--repeats", type=int, default=3)
    args = bench.parse(argv)
    from ems.views import render_motions
    from ems.views.mesh import unavailable
    from ems.views.video import frame_workers

    model = bench.model(args)
    motion = model.generate(ACTIONS, seed=0).resample(30.0)
    views = ["stick"] + ([] if unavailable() else ["mesh"])
    ems = str(Path(sys.executable).with_name("ems"))
    result = {"timeline_seconds": sum(s for _, s in ACTIONS), "frames": motion.num_frames, "views": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for view in views:
            workers = frame_workers(motion.num_frames) if view == "stick" else 1
            warm, warm_as_command = [], []
            for _ in range(args.repeats):
                for n, times in ((1, warm), (workers, warm_as_command)):
                    t = time.perf_counter()
                    render_motions([motion], Path(tmp) / f"warm-{view}.mp4", captions=["EMS"], view=view, workers=n)
                    times.append(time.perf_counter() - t)
            command = [ems, "generate", *[a for t, s in ACTIONS for a in ("--action", f"{t}:{s:g}")],
                       "--out", str(Path(tmp) / f"cold-{view}.mp4"), "--view", view]
            cold_s = cold(command, args.repeats)
            phases = json.loads(subprocess.run([sys.executable, "-c", PHASES, str(Path(tmp) / f"p-{view}.mp4"), view],
                                               check=True, capture_output=True, text=True).stdout.splitlines()[-1])
            warm_s, as_command = round(statistics.median(warm), 3), round(statistics.median(warm_as_command), 3)
            result["views"][view] = {"warm_mp4_seconds": warm_s, "cold_command_seconds": cold_s,
                                     "cold_over_warm": round(cold_s / warm_s, 2), "goal": "<= 1.5",
                                     "frame_workers": workers, "warm_mp4_seconds_as_the_command_draws": as_command,
                                     "cold_over_warm_as_the_command_draws": round(cold_s / as_command, 2),
                                     "cold_phases_seconds": phases}
            print(f"{view}: warm mp4 {warm_s:.2f} s ({as_command:.2f} s with {workers} processes), cold "
                  f"`ems generate` {cold_s:.2f} s ({cold_s / warm_s:.2f} x, {cold_s / as_command:.2f} x); "
                  "phases " + ", ".join(f"{k} {v:.2f} s" for k, v in phases.items()))
    bench.write(args, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
