"""How much motion is lost at the model's frame rate? (the choice behind ems.config.MODEL_FPS)

For each candidate rate, every sampled clip (30 fps) is resampled down (slerp) and back up to
30 fps, and compared with the original: mean / 99th-percentile joint error, the wrist error on
wave clips (the fastest motion in the data), and how much of the waving hand's oscillation
survives (std of the wrist's height after removing a 1 s moving average). Frames per second of
motion is the training cost.

    python benchmarks/frame_rate.py --data-dir ../shared/data/bandai-namco

writes benchmarks/results/frame_rate.json.
"""
from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from scipy.ndimage import uniform_filter1d

from ems.data.bandai import BandaiNamco
from ems.skeleton import joint
from harness import RESULTS, Benchmark

RATES = (10.0, 12.5, 15.0, 20.0)


def oscillation(y: np.ndarray, fps: float) -> float:
    return float(np.std(y - uniform_filter1d(y, int(fps), mode="nearest")))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data-dir")
    ap.add_argument("--clips", type=int, default=120, help="clips sampled (every n-th by name)")
    ap.add_argument("--out", default=str(RESULTS / "frame_rate.json"))
    args = ap.parse_args()
    ds = BandaiNamco(args.data_dir)
    names = ds.names()
    names = names[:: max(1, len(names) // args.clips)]
    waves = [n for n in names if "wave" in ds.clips[n].content]
    t0 = time.perf_counter()
    originals = {n: ds.motion(n) for n in names}
    wrist = {n: joint("left_wrist") if "left" in ds.clips[n].content else joint("right_wrist") for n in waves}
    results = []
    for fps in RATES:
        errs, wrist_errs, kept = [], [], []
        for n, m in originals.items():
            back = m.resample(fps).resample(30.0)
            k = min(back.num_frames, m.num_frames)
            e = np.linalg.norm(back.joints[:k] - m.joints[:k], axis=-1)
            errs.append(e.ravel())
            if n in wrist:
                w = wrist[n]
                wrist_errs.append(e[:, w])
                kept.append(oscillation(back.joints[:k, w, 1], 30) / max(oscillation(m.joints[:k, w, 1], 30), 1e-9))
        errs = np.concatenate(errs)
        results.append({
            "fps": fps, "joint_error_mean_m": float(errs.mean()), "joint_error_p99_m": float(np.percentile(errs, 99)),
            "wave_wrist_error_mean_m": float(np.concatenate(wrist_errs).mean()) if wrist_errs else None,
            "wave_oscillation_kept": float(np.mean(kept)) if kept else None,
            "frames_per_second_of_motion": fps,
        })
    out = {"clips": len(names), "wave_clips": len(waves), "seconds": round(time.perf_counter() - t0, 1),
           "machine": {"python": platform.python_version(), "cpu": platform.processor() or platform.machine()},
           "results": results}
    Benchmark.write(args, out)
    print(f"{len(names)} clips ({len(waves)} waves)")
    print("fps    mean err   p99 err   wave wrist err   wave oscillation kept")
    for r in results:
        print(f"{r['fps']:5.1f}  {r['joint_error_mean_m'] * 100:6.2f} cm  {r['joint_error_p99_m'] * 100:6.2f} cm"
              f"  {(r['wave_wrist_error_mean_m'] or 0) * 100:8.2f} cm      {(r['wave_oscillation_kept'] or 0) * 100:5.1f} %")


if __name__ == "__main__":
    main()
