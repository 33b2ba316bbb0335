"""Does the foot cleanup add acceleration spikes? Raw generated motion, the cleanup as it was, and as it is.

    python benchmarks/foot_cleanup.py --seeds 10 [--checkpoint DIR]

For each label of the capture test (``benchmarks/capture_test.py``: walks, runs, turns, waves,
raised hands), ``--seeds`` motions of its canonical text (5 s each) are generated raw
(``plant_feet=False``) and then cleaned by :func:`ems.contact.plant_feet` two ways: the earlier
rule, which pinned the lower toe whenever it was near the ground (``max_vertical_speed=None``), and
the current one, which leaves a lower toe alone while it rises or falls faster than
``ems.tuning.MAX_VERTICAL_SPEED`` (a running foot touching down or pushing off; what generation
does for a checkpoint whose ``cleanup_skips_moving_toes`` is on, as ``small`` and ``base`` set it). Both carry the
correction across each swing with a continuous velocity and bring it to rest over 0.25 s (the
linear 2-frame fade before that is in the git history of this file's results).
Per motion, on the body-frame joints (:attr:`ems.Motion.local_joints`)
as the capture test reads them:

- per-joint acceleration spread: the standard deviation over the window of each joint's
  acceleration magnitude, averaged over the joints; and its mean (the "energy");
- the peak: the largest acceleration of any joint;
- foot skating (:func:`ems.metrics.foot_skating`), against the label's real test clips;
- the share of frames in which the cleanup pins a foot, per foot (:func:`ems.metrics.planted_feet`);
- the real test clips' acceleration spread (their first 5 s), to read the raw and cleaned spread against.

Reported per label as ratios cleaned / raw (medians over the seeds), and overall. Goal (issue:
"foot cleanup without spikes"): acceleration spread within 1.1 x raw, foot skating at or below
real capture's. Writes ``benchmarks/results/foot_cleanup.json`` (or ``--out``).
"""
from __future__ import annotations

import time

import numpy as np

from harness import Benchmark

SECONDS = 5.0
WAYS = {"any lower toe (before)": {"max_vertical_speed": None}, "not rising or falling (now)": {}}


def accelerations(motion) -> np.ndarray:
    """(F-2, 22) acceleration magnitudes (m/s^2) of the body-frame joints."""
    lj = motion.local_joints
    return np.linalg.norm(np.diff(lj, 2, axis=0), axis=-1) * motion.fps ** 2


def measures(motion) -> dict:
    from ems.metrics import foot_skating

    acc = accelerations(motion)
    return {"acc_spread": float(acc.std(0).mean()), "acc_mean": float(acc.mean()), "acc_peak": float(acc.max()),
            "foot_skating": foot_skating(motion.joints, motion.fps)}


def main(argv=None) -> int:
    bench = Benchmark(__doc__, "foot_cleanup.json", checkpoint=True, data="bandai-namco", seeds=10)
    args = bench.parse(argv)

    from capture_test import LABELS
    from ems.contact import plant_feet
    from ems.metrics import planted_feet
    from ems.data.bandai import BandaiNamco
    from ems.metrics import foot_skating
    from ems.text.describe import describe

    t0 = time.perf_counter()
    model = bench.model(args)
    ds = BandaiNamco(args.data_dir)
    prepared = ds.prepared(fps=model.transform.fps)
    rows, ratios = {}, {w: [] for w in WAYS}
    for label in LABELS:
        real = [prepared.motion(n) for n in ds.names(split="test", content=label)]
        real_skate = float(np.median([foot_skating(m.joints, m.fps) for m in real]))
        frames = int(SECONDS * model.transform.fps)  # the real clips' first 5 s, as long as the generated
        real_spread = float(np.median([measures(m.crop(0, frames) if m.num_frames > frames else m)["acc_spread"]
                                       for m in real]))
        per = {w: [] for w in ("raw", *WAYS)}
        pinned = []
        for seed in range(args.seeds):
            raw = model.generate([(describe(label), SECONDS)], seed=seed, plant_feet=False)
            per["raw"].append(measures(raw))
            pinned.append(float(planted_feet(raw.joints, raw.fps).mean()))  # per foot, both feet
            for w, kw in WAYS.items():
                per[w].append(measures(plant_feet(raw, **kw)))
        row = {"real_foot_skating": real_skate, "real_acc_spread": real_spread, "pinned_share": float(np.median(pinned))}
        for w, ms in per.items():
            row[w] = {k: float(np.median([m[k] for m in ms])) for k in ms[0]}
        for w in WAYS:
            r = {k: float(np.median([c[k] / max(r0[k], 1e-9) for c, r0 in zip(per[w], per["raw"])]))
                 for k in ("acc_spread", "acc_mean", "acc_peak")}
            row[w]["ratio_to_raw"] = r
            ratios[w].append(r)
        rows[label] = row
    overall = {w: {k: float(np.median([r[k] for r in ratios[w]])) for k in ratios[w][0]} for w in WAYS}
    result = {"benchmark": "foot_cleanup", "checkpoint": str(args.checkpoint or "default"), "seeds": args.seeds,
              "seconds": SECONDS, "ways": WAYS, "labels": rows, "overall_ratio_to_raw": overall,
              "wall_seconds": round(time.perf_counter() - t0, 1)}
    out = bench.write(args, result)
    print("| label | pinned | skating raw / before / now / real (m/s) | acc spread before / now (x raw) "
          "| acc spread raw / now (x real) | acc peak before / now (x raw) |")
    print("|---|---|---|---|---|---|")
    b, n = WAYS
    for label, r in rows.items():
        print(f"| {label} | {r['pinned_share']:.0%} | {r['raw']['foot_skating']:.3f} / {r[b]['foot_skating']:.3f} / "
              f"{r[n]['foot_skating']:.3f} / {r['real_foot_skating']:.3f} | "
              f"{r[b]['ratio_to_raw']['acc_spread']:.2f} / {r[n]['ratio_to_raw']['acc_spread']:.2f} | "
              f"{r['raw']['acc_spread'] / r['real_acc_spread']:.2f} / {r[n]['acc_spread'] / r['real_acc_spread']:.2f} | "
              f"{r[b]['ratio_to_raw']['acc_peak']:.2f} / {r[n]['ratio_to_raw']['acc_peak']:.2f} |")
    print(f"overall (median of labels): acc spread {overall[b]['acc_spread']:.2f} -> {overall[n]['acc_spread']:.2f} x raw, "
          f"peak {overall[b]['acc_peak']:.2f} -> {overall[n]['acc_peak']:.2f} x raw -> {out} ({result['wall_seconds']} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
