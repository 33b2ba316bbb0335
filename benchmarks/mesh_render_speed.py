"""How fast are the shaded-body videos (ems.views.mesh)? Goal: a 12 s timeline at 30 fps in <= 15 s.

Generates a 12 s timeline with the shipped model (walk 3 s, wave 2 s, walk and turn left 3 s, walk
quickly 4 s), resamples it to 30 fps (360 frames) and measures, median of ``--repeats``:

- the renderer alone: ``MeshView.image`` for every frame at 400 x 400 (frames per second), and
  of that the floor alone (``MeshView.floor``: drawn per pixel in numpy, ``ems.views.floor``);
- the whole mp4 (``ems.views.render_motions(..., view="mesh", size=400)``: the pictures, the
  timeline under them and H.264 encoding), against the stick-figure mp4 of the same motion made in
  the same run (the ratio is what carries to another machine).

    python benchmarks/mesh_render_speed.py

writes benchmarks/results/mesh_render_speed.json and prints a summary.
"""
from __future__ import annotations

import os
import platform
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import Benchmark  # noqa: E402
from render_speed import timed  # noqa: E402  (the median-of-repeats timer of the stick-figure benchmark)

TIMELINE = [("a person walks forward", 3.0), ("waves with the left hand", 2.0), ("walks and turns left", 3.0),
            ("walks forward quickly", 4.0)]


def main() -> None:
    import torch

    from ems.views import render_motions
    from ems.views.mesh import MeshView

    # torch's own thread count unless --threads (this benchmark never set one)
    bench = Benchmark(__doc__, "mesh_render_speed.json", threads=torch.get_num_threads())
    bench.add_argument("--size", type=int, default=400)
    bench.add_argument("--fps", type=float, default=30.0)
    bench.add_argument("--repeats", type=int, default=3)
    args = bench.parse()
    motion = bench.model(args).generate(TIMELINE, seed=0).resample(args.fps)
    frames = motion.num_frames
    view = MeshView(motion)
    view.image(0, args.size)  # the GL context and shaders, once
    alone = timed(lambda: [view.image(i, args.size) for i in range(frames)], args.repeats)
    floor = timed(lambda: [view.floor(i, args.size) for i in range(frames)], args.repeats)
    view.close()
    with tempfile.TemporaryDirectory() as tmp:
        mesh = timed(lambda: render_motions([motion], Path(tmp) / "mesh.mp4", size=args.size, view="mesh"),
                     args.repeats)
        stick = timed(lambda: render_motions([motion], Path(tmp) / "stick.mp4", size=args.size), args.repeats)
    result = {
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                    "opengl": os.environ.get("PYOPENGL_PLATFORM", "egl")},
        "motion_seconds": round(motion.duration, 2), "frames": frames, "fps": args.fps, "size": args.size,
        "renderer_alone": {"seconds": round(statistics.median(alone), 3), "all": [round(t, 3) for t in alone],
                           "frames_per_second": round(frames / statistics.median(alone), 1),
                           "ms_per_frame": round(1000 * statistics.median(alone) / frames, 1)},
        "floor_alone": {"seconds": round(statistics.median(floor), 3), "all": [round(t, 3) for t in floor],
                        "ms_per_frame": round(1000 * statistics.median(floor) / frames, 1)},
        "mesh_mp4": {"seconds": round(statistics.median(mesh), 3), "all": [round(t, 3) for t in mesh]},
        "stick_mp4": {"seconds": round(statistics.median(stick), 3), "all": [round(t, 3) for t in stick]},
        "goal": "12 s at 30 fps in <= 15 s",
    }
    result["mesh_over_stick"] = round(result["mesh_mp4"]["seconds"] / result["stick_mp4"]["seconds"], 2)
    print(f"{frames} frames ({motion.duration:.1f} s at {args.fps:g} fps), {args.size} px: renderer alone "
          f"{result['renderer_alone']['seconds']:.2f} s ({result['renderer_alone']['frames_per_second']:.0f} frames/s, "
          f"the floor {result['floor_alone']['ms_per_frame']:.1f} ms a frame); "
          f"mesh mp4 {result['mesh_mp4']['seconds']:.2f} s, stick mp4 {result['stick_mp4']['seconds']:.2f} s "
          f"({result['mesh_over_stick']} x)")
    bench.write(args, result)


if __name__ == "__main__":
    main()
