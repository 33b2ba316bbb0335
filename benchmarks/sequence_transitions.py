"""How natural are the joins between clips in built sequences? (ems.data.sequences)

Over the first N test sequences (upsampled to 30 fps for measurement), compares the frames
within 0.3 s of each join with the frames inside clips: the root's peak deceleration, and foot
skating (mean horizontal speed of a toe while it is planted, :func:`ems.metrics.planted_feet`, the
rule of the foot cleanup, over the floor the clip stands on). Run once with the speed-aware cross-fade (the default) and once with
the fixed 0.3 s cross-fade alone, to show what the speed-aware one buys.

    python benchmarks/sequence_transitions.py --data-dir ../shared/data/bandai-namco

writes benchmarks/results/sequence_transitions.json.
"""
from __future__ import annotations

import argparse

import numpy as np

import ems.data.sequences as sequences
from ems.data.bandai import BandaiNamco
from ems.metrics import planted_feet
from ems.skeleton import FEET, joint
from harness import RESULTS, Benchmark

TOES = [joint("left_foot"), joint("right_foot")]


def measure(builder, count: int) -> dict:
    near_skate, in_skate, near_acc, in_acc = [], [], [], []
    for i in range(count):
        m = builder.build(i).motion.resample(30.0)
        j, fps = m.joints, m.fps
        on_floor = j - [0.0, j[:, FEET, 1].min(), 0.0]  # heights above the lowest foot joint of the clip
        toes = on_floor[:, TOES]
        speed = np.linalg.norm(np.diff(toes[:, :, [0, 2]], axis=0), axis=-1) * fps  # (F-1, 2)
        grounded = planted_feet(on_floor, fps)[1:]
        root_v = np.linalg.norm(np.diff(m.root[:, [0, 2]], axis=0), axis=1) * fps
        acc = np.abs(np.diff(root_v)) * fps  # (F-2,)
        near = np.zeros(len(speed), bool)
        for s in m.segments[1:]:
            c = int(round(s.start * fps))
            near[max(0, c - 9):c + 9] = True
        near_skate.append(speed[near][grounded[near]])
        in_skate.append(speed[~near][grounded[~near]])
        near_acc.append(acc[near[:-1]].max())
        in_acc.append(np.percentile(acc[~near[:-1]], 99))
    return {"foot_skate_near_joins_m_s": float(np.concatenate(near_skate).mean()),
            "foot_skate_inside_clips_m_s": float(np.concatenate(in_skate).mean()),
            "peak_root_accel_near_joins_m_s2_median": float(np.median(near_acc)),
            "p99_root_accel_inside_clips_m_s2_median": float(np.median(in_acc))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data-dir")
    ap.add_argument("--sequences", type=int, default=50)
    ap.add_argument("--out", default=str(RESULTS / "sequence_transitions.json"))
    args = ap.parse_args()
    ds = BandaiNamco(args.data_dir)
    prepared = ds.prepared()
    results = {}
    for label, accel in (("speed-aware cross-fade (default)", sequences.MAX_TRANSITION_ACCEL),
                         ("fixed 0.3 s cross-fade", float("inf"))):
        sequences.MAX_TRANSITION_ACCEL = accel
        results[label] = measure(sequences.SequenceBuilder(ds, prepared, "test"), args.sequences)
    out = {"sequences": args.sequences, "results": results}
    Benchmark.write(args, out)
    for label, r in results.items():
        print(f"{label}: foot skating {r['foot_skate_near_joins_m_s']:.2f} m/s near joins vs "
              f"{r['foot_skate_inside_clips_m_s']:.2f} inside clips; peak root acceleration "
              f"{r['peak_root_accel_near_joins_m_s2_median']:.1f} m/s² near joins vs "
              f"{r['p99_root_accel_inside_clips_m_s2_median']:.1f} (99th percentile) inside")


if __name__ == "__main__":
    main()
