"""Do the text controls hold for words training never saw? (the held-out paraphrase set)

Every text of :mod:`ems.text.heldout` is generated alone, ``MotionModel.generate([(text, seconds)],
seed=k)`` for k = 0 .. seeds-1, and judged as :func:`ems.evaluate.control_checks` judges the
training phrasings, with the same measures:

- side: the named hand's wrist rises more than the other's;
- speed: the i-th fast text covers more ground per second than the i-th slow text, same seed;
- backwards: displacement along the initial facing < 0;
- turn: heading change > 0 for left, < 0 for right;
- locomotion: the i-th run text faster than the i-th walk text, same seed.

The target is every control holding in >= 90 % of (text, seed) judgements. Writes per-control
and per-value success fractions, and per text its fraction and mean measure, to JSON, and
prints a table.

    python benchmarks/paraphrase_controls.py --checkpoint checkpoints/ems --seeds 10

writes benchmarks/results/paraphrase_controls.json. Torch runs on one thread unless ``--threads``.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from ems.errors import EmsError
from ems.evaluate import LW, RW
from ems.metrics import wrist_rise
from ems.metrics import displacement_along_facing, heading_change, planar_speed
from ems.text.heldout import CONTROLS, HELDOUT, PAIRED_CONTROLS, HeldOutText, heldout_texts, pairs
from harness import Benchmark

SECONDS = {"side": 4.0, "speed": 5.0, "backwards": 5.0, "turn": 5.0, "locomotion": 5.0}
TARGET = 0.9
#: the controls judged here; the "action" records (held-out phrasings of the HDM05 actions) are
#: judged by each action's physical measure against real clips, in benchmarks/action_measures.py
JUDGED = {c: v for c, v in CONTROLS.items() if c in SECONDS}
RECORDS = [r for r in HELDOUT if r.control in JUDGED]


def measure(record: HeldOutText, joints: np.ndarray, fps: float) -> float:
    """The number a judgement of this record compares: > 0 passes for side and turn left,
    < 0 for backwards and turn right; speeds (m/s) are compared within a pair."""
    if record.control == "side":
        mine, other = (LW, RW) if record.expected == "left" else (RW, LW)
        return wrist_rise(joints, mine) - wrist_rise(joints, other)
    if record.control == "backwards":
        return displacement_along_facing(joints)
    if record.control == "turn":
        return heading_change(joints)
    return planar_speed(joints, fps)


def passes(record: HeldOutText, value: float) -> bool:
    """Whether a lone (unpaired) record's measure does what its text says."""
    if record.control == "side":
        return value > 0
    if record.control == "backwards":
        return value < 0
    if record.control == "turn":
        return value > 0 if record.expected == "left" else value < 0
    raise EmsError(f"control {record.control!r} is judged in pairs, not alone.")


def measure_all(model, seeds: int) -> dict[HeldOutText, list[float]]:
    """Each held-out record's measure for seeds 0 .. seeds-1."""
    fps = model.transform.fps
    out = {}
    for record in RECORDS:
        seconds = SECONDS[record.control]
        out[record] = [measure(record, model.generate([(record.text, seconds)], seed=k).joints, fps)
                       for k in range(seeds)]
    return out


def judge(values: dict[HeldOutText, list[float]]) -> dict[HeldOutText, list[bool]]:
    """Per record and seed: did the control hold? A pair's outcome counts for both its texts."""
    ok = {}
    for control in JUDGED:
        if control in PAIRED_CONTROLS:
            for first, second in pairs(control):
                won = [a > b for a, b in zip(values[first], values[second])]
                ok[first] = ok[second] = won
        else:
            for record in heldout_texts(control):
                ok[record] = [passes(record, v) for v in values[record]]
    return ok


def summarise(values, ok, seeds: int) -> dict:
    """Per control (and value) success fractions over (text or pair, seed) judgements."""
    controls = {}
    for control, expected_values in JUDGED.items():
        if control in PAIRED_CONTROLS:
            outcomes = [ok[first] for first, _ in pairs(control)]
            controls[control] = {"fraction": float(np.mean(outcomes)), "judgements": seeds * len(outcomes)}
            continue
        per_value = {v: [ok[r] for r in heldout_texts(control, v)] for v in expected_values}
        every = [o for outcomes in per_value.values() for o in outcomes]
        controls[control] = {"fraction": float(np.mean(every)), "judgements": seeds * len(every)}
        if len(per_value) > 1:
            controls[control].update({v: float(np.mean(o)) for v, o in per_value.items()})
    for c in controls.values():
        c["holds"] = c["fraction"] >= TARGET
    texts = [{"text": r.text, "control": r.control, "expected": r.expected,
              "fraction": float(np.mean(ok[r])), "mean_measure": float(np.mean(values[r]))} for r in RECORDS]
    return {"controls": controls, "texts": texts}


def table(result: dict) -> str:
    lines = [f"{'control':<12} {'fraction':>8}  {'judgements':>10}  by value", "-" * 60]
    for name, c in result["controls"].items():
        by_value = "  ".join(f"{v} {c[v]:.2f}" for v in CONTROLS[name] if v in c)
        lines.append(f"{name:<12} {c['fraction']:>8.2f}  {c['judgements']:>10}  {by_value}"
                     + ("" if c["holds"] else f"   < {TARGET:.0%}"))
    worst = sorted(result["texts"], key=lambda t: t["fraction"])[:8]
    lines += ["", "weakest texts:"] + [f"  {t['fraction']:.2f}  {t['control']}/{t['expected']}: {t['text']}"
                                       for t in worst]
    return "\n".join(lines)


def main() -> None:
    bench = Benchmark(__doc__, "paraphrase_controls.json", checkpoint="required", seeds=10)
    args = bench.parse()
    try:
        if args.seeds < 1:
            raise EmsError(f"--seeds must be >= 1, got {args.seeds}.")
        model = bench.model(args)
        start = time.perf_counter()
        values = measure_all(model, args.seeds)
        result = {"checkpoint": str(args.checkpoint), "seeds": args.seeds, "seconds": SECONDS,
                  "target": TARGET, **summarise(values, judge(values), args.seeds)}
        result["wall_seconds"] = round(time.perf_counter() - start, 1)
    except EmsError as e:
        sys.exit(f"error: {e}")
    out = bench.write(args, result)
    print(table(result))
    print(f"\n{len(RECORDS)} texts x {args.seeds} seeds in {result['wall_seconds']} s -> {out}")


if __name__ == "__main__":
    main()
