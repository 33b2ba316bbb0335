"""The pictures of docs/constraints.md, from the shipped default model.

    python benchmarks/constraint_pictures.py --out docs/images

* ``constraints-paths.png``: three "walks forward" (12 s) from above, free and held to a straight
  path, a 90 degree corner through waypoints and a circle: the pelvis's path, the footprints, the
  facing every second and the asked path in red (:mod:`ems.views.plan`);
* ``constraints-loop.png``: a 4 s walk looped, played twice in a row as shaded bodies every
  0.4 s (:mod:`ems.views.trail`), and beside it the left ankle's height and the left wrist's
  forward swing over the two repeats with the seam marked, free against looped;
* ``constraints-key-pose.png``: a real capture frame (the middle of a Bandai-Namco test clip of
  raise-up-both-hands), and the frame at 4.5 s of "walks forward", "raises both hands", free and
  holding that pose at 4.5 s.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from constraints import WALKS, circle, line  # noqa: E402

from ems.constraints import Loop, Waypoint, key_pose_from_motion  # noqa: E402
from ems.constraints.exact import repeated  # noqa: E402
from ems.model.motion_model import MotionModel  # noqa: E402
from ems.skeleton import joint  # noqa: E402


def paths(model, out: Path, seed: int) -> None:
    import matplotlib.pyplot as plt

    corner = [Waypoint(4, 0, 4.8), Waypoint(8, -4.8, 4.8, -90.0), Waypoint(12, -9.6, 4.8)]
    cases = [("free (no constraints)", []), ("a straight path", [line()]), ("a corner, 3 waypoints", corner),
             ("a circle", [circle()])]
    motions = [model.generate(WALKS, seed=seed, constraints=c) for _, c in cases]
    fig, axes = plt.subplots(1, 4, figsize=(17, 4.6), dpi=100)
    for ax, (title, c), m in zip(axes, cases, motions):
        _draw(ax, m, c, title)
    fig.suptitle(f'"walks forward" x 3 (12 s), seed {seed}, from above: pelvis path (grey), footprints (left blue, '
                 "right orange), the asked path (red)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "constraints-paths.png")
    plt.close(fig)


def _draw(ax, motion, constraints, title) -> None:
    """One panel of :func:`ems.views.plan.plan_figure` drawn into ``ax`` (its own extent)."""
    from ems.views.plan import LEFT_COLOUR, PATH_COLOUR, RIGHT_COLOUR, draw_constraints, footprints, plan_extent

    x0, x1, z0, z1 = plan_extent([motion], constraints)
    ax.set_facecolor("#f4f4f0")
    ax.grid(True, color="#ddddd5", lw=0.8)
    ax.set_xlim(x1, x0)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x (m) ←", fontsize=8)
    xz = motion.root[:, [0, 2]]
    ax.plot(xz[:, 0], xz[:, 1], "-", color=PATH_COLOUR, lw=1.5)
    for side, p in footprints(motion):
        ax.plot([p[0]], [p[1]], "s", ms=4, color=LEFT_COLOUR if side == "left" else RIGHT_COLOUR)
    draw_constraints(ax, motion, constraints)


def loop(model, out: Path, seed: int) -> None:
    import matplotlib.pyplot as plt

    from ems.views.mesh import unavailable
    from ems.views.trail import trail_image

    text = [("walks forward", 4.0)]
    free = model.generate(text, seed=seed)
    looped = model.generate(text, seed=seed, constraints=[Loop()])
    fig = plt.figure(figsize=(15, 4.4), dpi=100)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.5, 1])
    if unavailable() is None:
        ax = fig.add_subplot(grid[:, 0])
        ax.imshow(trail_image(repeated(looped), width=900, height=380, every=0.4))
        ax.set_axis_off()
        ax.set_title("the loop played twice (the second repeat carries on from where the first ended)", fontsize=10)
    F, fps = looped.num_frames, looped.fps
    for row, (name, j, axis) in enumerate([("left ankle height (m)", "left_ankle", 1),
                                           ("left wrist forward of the pelvis (m)", "left_wrist", 2)]):
        ax = fig.add_subplot(grid[row, 1])
        for m, label, colour in ((free, "free", "#999999"), (looped, "looped", "#1f77b4")):
            twice = repeated(m)
            y = twice.local_joints[:, joint(j), axis]
            ax.plot(np.arange(len(y)) / fps, y, color=colour, lw=1.6, label=label)
        ax.axvline(F / fps - 0.5 / fps, color="#d62728", lw=1, ls="--")
        ax.set_ylabel(name, fontsize=8)
        ax.tick_params(labelsize=7)
        if row == 0:
            ax.legend(fontsize=8, loc="upper left")
            ax.set_title("two repeats; the seam (red): free jumps, looped carries on", fontsize=9)
        else:
            ax.set_xlabel("seconds", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "constraints-loop.png")
    plt.close(fig)


def key_pose(model, out: Path, seed: int, data_dir=None) -> None:
    from ems.data.bandai import BandaiNamco
    from ems.views.mesh import unavailable
    from ems.views.motions import still_of_motions

    ds = BandaiNamco(data_dir)
    prepared = ds.prepared(fps=model.transform.fps)
    name = ds.names(split="test", content="raise-up-both-hands")[0]
    source = prepared.motion(name)
    key = key_pose_from_motion(source, source.num_frames // 2, 4.5, f"{name}#{source.num_frames // 2}")
    actions = [("walks forward", 3.0), ("raises both hands", 3.0)]
    free = model.generate(actions, seed=seed)
    held = model.generate(actions, seed=seed, constraints=[key])
    k = int(round(4.5 * model.transform.fps))
    f = source.num_frames // 2
    view = "mesh" if unavailable() is None else "stick"
    still_of_motions([source.crop(f, f + 1), free.crop(k, k + 1), held.crop(k, k + 1)], 0,
                     out / "constraints-key-pose.png", captions=["the key pose (a capture frame)",
                                                                 "free, at 4.5 s", "held, at 4.5 s"], view=view)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "docs" / "images"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data-dir")
    args = ap.parse_args()
    torch.set_num_threads(2)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = MotionModel.from_pretrained()
    paths(model, out, args.seed)
    loop(model, out, args.seed)
    key_pose(model, out, args.seed, args.data_dir)
    print(f"wrote {out / 'constraints-paths.png'}, {out / 'constraints-loop.png'}, {out / 'constraints-key-pose.png'}")


if __name__ == "__main__":
    main()
