"""Does the wave's rate vary across seeds like real clips? Real, reconstructed and generated wave rates.

    python benchmarks/wave_rates.py --checkpoint checkpoints_stub/ems-small --seeds 20

For the one-handed wave labels: the dominant rate (:func:`ems.metrics.wave_frequency`, Hz) of
the waving wrist over the first 5 s of every real test clip; of the same clip encoded by M_enc
and decoded at z = mu (raw: can the decoder draw that clip's rate at all?); and of ``--seeds``
motions generated from the label's canonical text (5 s, as shipped, feet cleaned). Reported per
label: each side's rates (and the real clips of the "normal" style alone: the canonical text names
no style, and in training a text without a style phrase is a normal-style clip's), their mean and standard deviation across clips or seeds, the
correlation of the reconstructions' rates with their clips', and the goal of issue 26 ("the
spread of the dominant rate over seeds at least half the real spread"). Writes
``benchmarks/results/wave_rates.json`` (or ``--out``).
"""
from __future__ import annotations

import time

import numpy as np

from harness import Benchmark

SECONDS = 5.0
WAVES = {"wave-left-hand": "left_wrist", "wave-right-hand": "right_wrist"}


def summary(rates: list[float]) -> dict:
    r = np.asarray(rates, float)
    return {"rates_hz": [round(float(x), 3) for x in r], "mean_hz": float(r.mean()), "std_hz": float(r.std())}


def main(argv=None) -> int:
    from ems.data.bandai import BandaiNamco
    from ems.evaluate import reconstruct
    from ems.metrics import wave_frequency
    from ems.text.describe import describe

    bench = Benchmark(__doc__, "wave_rates.json", checkpoint="checkpoints_stub/ems-small", data="bandai-namco",
                      seeds=20)
    args = bench.parse(argv)
    t0 = time.perf_counter()
    model = bench.model(args)
    tf, fps = model.transform, model.transform.fps
    ds = BandaiNamco(args.data_dir)
    prepared = ds.prepared(fps=fps)
    frames = int(round(SECONDS * fps))
    labels = {}
    for label, wrist in WAVES.items():
        real, rec, normal = [], [], []
        for name in ds.names(split="test", content=label):
            clip = prepared.motion(name)
            clip = clip.crop(0, min(frames, clip.num_frames))
            real.append(wave_frequency(clip.joints, wrist, fps))
            if ds.clips[name].style == "normal":
                normal.append(real[-1])
            rec.append(wave_frequency(reconstruct(model, clip.features(tf)), wrist, fps))
        text = describe(label)
        gen = [wave_frequency(model.generate([(text, SECONDS)], seed=s).joints, wrist, fps) for s in range(args.seeds)]
        row = {"text": text, "real": summary(real), "real_normal_style": summary(normal or [0.0]),
               "reconstructed": summary(rec), "generated": summary(gen),
               "reconstruction_correlation": float(np.corrcoef(real, rec)[0, 1]) if np.std(rec) > 0 else 0.0}
        row["generated_spread_over_real"] = row["generated"]["std_hz"] / max(row["real"]["std_hz"], 1e-9)
        row["goal_met"] = row["generated_spread_over_real"] >= 0.5
        labels[label] = row
        print(f"{label}: real {row['real']['mean_hz']:.2f} +- {row['real']['std_hz']:.2f} Hz; reconstructed "
              f"{row['reconstructed']['mean_hz']:.2f} +- {row['reconstructed']['std_hz']:.2f} (r = "
              f"{row['reconstruction_correlation']:.2f}); generated {row['generated']['mean_hz']:.2f} +- "
              f"{row['generated']['std_hz']:.2f} ({row['generated_spread_over_real']:.2f} x the real spread; goal >= 0.5)")
    out = {"benchmark": "wave_rates", "checkpoint": str(args.checkpoint), "seeds": args.seeds, "seconds": SECONDS,
           "labels": labels, "wall_seconds": round(time.perf_counter() - t0, 1)}
    bench.write(args, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
