"""Is a mirrored left-hand clip a right-hand clip? (paper 3.3, checked on the real data)

Every dataset-2 ``*-left-hand`` clip (waves and raise-ups) is mirrored with
:func:`ems.augment.mirror` and described by its body-frame joints (mean and standard
deviation over time of every joint, :attr:`ems.Motion.local_joints`). We report how often the
mirrored clip is nearer to the centroid of the real ``*-right-hand`` clips than to that of the
real ``*-left-hand`` clips, and the mean distances. Also: the raised hand's peak height.

    python benchmarks/mirror_check.py --data-dir ../shared/data/bandai-namco

writes benchmarks/results/mirror_check.json.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from ems.augment import mirror
from ems.config import MODEL_FPS
from ems.data.bandai import BandaiNamco
from ems.skeleton import joint
from harness import RESULTS, Benchmark


def descriptor(motion) -> np.ndarray:
    j = motion.local_joints
    return np.concatenate([j.mean(0).ravel(), j.std(0).ravel()])


def check(ds: BandaiNamco, action: str, limit: int | None = None) -> dict:
    left = ds.names(content=f"{action}-left-hand")[:limit]
    right = ds.names(content=f"{action}-right-hand")[:limit]
    left_m = [ds.motion(n, fps=MODEL_FPS) for n in left]
    d_left = np.stack([descriptor(m) for m in left_m])
    d_right = np.stack([descriptor(ds.motion(n, fps=MODEL_FPS)) for n in right])
    mirrored = [mirror(m) for m in left_m]
    d_mirror = np.stack([descriptor(m) for m in mirrored])
    to_right = np.linalg.norm(d_mirror - d_right.mean(0), axis=1)
    to_left = np.linalg.norm(d_mirror - d_left.mean(0), axis=1)
    lw, rw = joint("left_wrist"), joint("right_wrist")
    return {
        "action": action, "left_clips": len(left), "right_clips": len(right),
        "mirrored_closer_to_right": float(np.mean(to_right < to_left)),
        "mean_distance_to_right_centroid": float(to_right.mean()),
        "mean_distance_to_left_centroid": float(to_left.mean()),
        "mirrored_peak_height_right_wrist_m": float(np.mean([m.local_joints[:, rw, 1].max() for m in mirrored])),
        "mirrored_peak_height_left_wrist_m": float(np.mean([m.local_joints[:, lw, 1].max() for m in mirrored])),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data-dir")
    ap.add_argument("--out", default=str(RESULTS / "mirror_check.json"))
    args = ap.parse_args()
    ds = BandaiNamco(args.data_dir)
    t = time.perf_counter()
    results = [check(ds, a) for a in ("wave", "raise-up")]
    out = {"seconds": round(time.perf_counter() - t, 1), "results": results}
    Benchmark.write(args, out)
    for r in results:
        print(f"{r['action']}: {r['left_clips']} mirrored left-hand clips; closer to real right-hand clips in "
              f"{r['mirrored_closer_to_right'] * 100:.1f}% (distance {r['mean_distance_to_right_centroid']:.3f} "
              f"vs {r['mean_distance_to_left_centroid']:.3f}); peak wrist height right "
              f"{r['mirrored_peak_height_right_wrist_m']:.2f} m, left {r['mirrored_peak_height_left_wrist_m']:.2f} m")


if __name__ == "__main__":
    main()
