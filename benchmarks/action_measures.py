"""Does a generated HDM05 action do what the real clips do? One physical measure per action.

For each of the 11 HDM05 content labels (and the mirrors of the sided ones: ``reach-up-left-hand``,
``put-down-left-hand``, ``kick-right-leg``, ``jog-circle-right``), :mod:`ems.action_measures`
measures the real clips of the test actor (``mm``) at the model's 12.5 fps: their median, min and
max, and the clip count. Then the label's canonical text (``CONTENTS[label][0]``, mirrored by
``swap_sides`` for a mirrored label; ``--texts all``: every phrasing) is generated alone for the
median duration of those clips (at least 1.0 s, to 0.1 s), ``MotionModel.generate([(text, seconds)],
seed=k)`` for k = 0 .. seeds-1. A (text, seed) passes when every measure of its label passes
:func:`ems.action_measures.passes` against the real median (0.6-1.6 x real; where small is the
goal at most 2 x real + 0.10 m). Per row: pass share, median generated value, its ratio to real.
Then the motion autoencoder's reach on the same real clips (encoded and decoded at z = mu): what
the motion side can reproduce at all, whatever the text.

    python benchmarks/action_measures.py --seeds 10

writes benchmarks/results/action_measures.json for the default (best shipped) model, and
``action_measures_<checkpoint folder name>.json`` for another ``--checkpoint``. Torch runs on one
thread unless ``--threads``. The HDM05 subset is read from ``../shared/data/hdm05-subset`` beside
the checkout unless ``--data-dir``. ``--record`` writes the texts passing in fewer than half the
seeds into the checkpoint's ``config.json`` (``training.not_performed``): the model then warns for
them as for actions it never saw (``ems.text.vocab.not_performed``).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from ems.action_measures import MEASURES, passes, real_label
from ems.config import MODEL_FPS
from ems.data.hdm05 import CLASSES
from ems.errors import EmsError
from ems.io import atomic_write_bytes
from ems.shipped import checkpoint_folder, default_checkpoint
from ems.data.labels import CONTENTS
from ems.text.edits import swap_sides
from harness import REPO, RESULTS, Benchmark

FPS = MODEL_FPS


def real_stats(ds) -> dict[str, dict]:
    """Per HDM05 label: the test-actor clips' measures (median/min/max per measure), count, duration."""
    out = {}
    for label in dict.fromkeys(real_label(l) for l in MEASURES):
        names = ds.names(split="test", content=label)
        if not names:
            raise EmsError(f"the HDM05 folder {ds.root} has no test-actor clip of {label!r}")
        values, seconds = [], []
        for n in names:
            m = ds.motion(n)
            seconds.append(m.num_frames / m.fps)
            low = m.resample(FPS)
            values.append([ms(low.joints, low.fps) for ms in MEASURES[label]])
        v = np.array(values)
        out[label] = {"clips": len(names), "median_seconds": round(float(np.median(seconds)), 2),
                      "seconds": max(1.0, round(float(np.median(seconds)), 1)),
                      "median": np.median(v, 0).tolist(), "min": v.min(0).tolist(), "max": v.max(0).tolist()}
    return out


def texts_of(label: str, every: bool) -> list[str]:
    source = real_label(label)
    texts = CONTENTS[source] if every else CONTENTS[source][:1]
    return [swap_sides(t) if source != label else t for t in texts]


def run(model, real: dict, seeds: int, every: bool) -> list[dict]:
    rows = []
    for label, measures in MEASURES.items():
        r = real[real_label(label)]
        for i, text in enumerate(texts_of(label, every)):
            values = []
            for k in range(seeds):
                m = model.generate([(text, r["seconds"])], seed=k)
                values.append([ms(m.joints, m.fps) for ms in measures])
            v = np.array(values)
            ok = [all(passes(x, med, ms.small_is_goal) for x, med, ms in zip(row, r["median"], measures))
                  for row in v]
            gen = np.median(v, 0)
            rows.append({"label": label, "real_label": real_label(label), "mirrored": label != real_label(label),
                         "text": text, "canonical": i == 0, "seconds": r["seconds"],
                         "measures": [ms.name for ms in measures], "units": [ms.unit for ms in measures],
                         "small_is_goal": [ms.small_is_goal for ms in measures],
                         "real": {k: r[k] for k in ("median", "min", "max", "clips")},
                         "pass_share": float(np.mean(ok)), "passes": ok, "values": v.tolist(),
                         "generated_median": gen.tolist(),
                         "ratio": [float(g / m) if m else float("nan") for g, m in zip(gen, r["median"])]})
    return rows


def table(rows: list[dict]) -> str:
    lines = ["| label | text | s | measure | real median [min, max] (n) | generated median | ratio | pass |",
             "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        cells = [(f"{name} ({unit})", f"{rm:.2f} [{lo:.2f}, {hi:.2f}] ({row['real']['clips']})", f"{g:.2f}", f"{q:.2f}")
                 for name, unit, rm, lo, hi, g, q in zip(row["measures"], row["units"], row["real"]["median"],
                                                         row["real"]["min"], row["real"]["max"],
                                                         row["generated_median"], row["ratio"])]
        joined = [" / ".join(c[i] for c in cells) for i in range(4)]
        lines.append(f"| {row['label']} | {row['text']} | {row['seconds']:.1f} | {joined[0]} | {joined[1]} | "
                     f"{joined[2]} | {joined[3]} | {row['pass_share']:.2f} |")
    return "\n".join(lines)


def out_path(checkpoint: str | None) -> Path:
    """action_measures.json for the default model, action_measures_<name>.json for another."""
    path = checkpoint_folder(checkpoint)
    if path.resolve() == default_checkpoint().resolve():
        return RESULTS / "action_measures.json"
    return RESULTS / f"action_measures_{path.resolve().name}.json"


def checkpoint_name(checkpoint: str | None) -> str:
    """The checkpoint as given, or the default one's folder (relative to the repository when inside it)."""
    path = checkpoint_folder(checkpoint)
    try:
        return str(path.resolve().relative_to(REPO))
    except ValueError:
        return str(path)


def autoencoder_reach(model, ds) -> dict:
    """Per label: the real test-actor clips encoded by M_enc and decoded by M_dec at z = mu (raw
    decoder output, :func:`ems.evaluate.reconstruct`), measured as the clips are: what the motion
    side can reproduce at all, whatever the text."""
    from ems.evaluate import reconstruct

    out = {}
    for label in CLASSES.values():
        names = ds.names(split="test", content=label)
        real, decoded = [], []
        for n in names:
            motion = ds.motion(n, fps=FPS)
            real.append([m(motion.joints, FPS) for m in MEASURES[label]])
            decoded.append([m(reconstruct(model, motion.features(model.transform)), FPS) for m in MEASURES[label]])
        r, d = np.median(real, axis=0), np.median(decoded, axis=0)
        out[label] = {"real_median": r.tolist(), "decoded_median": d.tolist(),
                      "ratio": [float(x / y) if y else float("nan") for x, y in zip(d, r)],
                      "passes": [bool(passes(x, y, m.small_is_goal)) for x, y, m in zip(d, r, MEASURES[label])]}
    return out


def unperformed(rows: list[dict]) -> dict[str, str]:
    """The canonical rows passing in fewer than half the seeds, as a checkpoint records them
    (``training.not_performed``, :func:`ems.text.vocab.not_performed`): label (``LABEL:mirrored`` for
    a mirrored row) -> what was measured."""
    out = {}
    for r in rows:
        if not r["canonical"] or r["pass_share"] >= 0.5:
            continue
        key = f"{r['real_label']}:mirrored" if r["mirrored"] else r["label"]
        measured = ", ".join(f"{m} {g:.2f} {u} where the real clips have {x:.2f}" for m, u, g, x in
                             zip(r["measures"], r["units"], r["generated_median"], r["real"]["median"]))
        out[key] = f"{measured}; passes in {r['pass_share']:.0%} of seeds"
    return out


def record(checkpoint, notes: dict[str, str]) -> Path:
    """Write ``notes`` into the checkpoint's ``config.json`` as ``training.not_performed`` (atomically)."""
    cfg = checkpoint_folder(checkpoint) / "config.json"
    meta = json.loads(cfg.read_text())
    meta.setdefault("training", {})["not_performed"] = notes
    atomic_write_bytes(cfg, (json.dumps(meta, indent=2) + "\n").encode())
    return cfg


def main() -> None:
    # the results file is named after the checkpoint (out_path) unless --out names one
    bench = Benchmark(__doc__, None, checkpoint=True, data="hdm05-subset", seeds=10)  # --out: action_measures_NAME.json
    bench.add_argument("--texts", choices=("canonical", "all"), default="canonical",
                       help="each label's canonical phrasing only, or every phrasing")
    bench.add_argument("--record", action="store_true", help="also write the rows passing in fewer than half the "
                       "seeds into the checkpoint's config.json (training.not_performed), so that the model warns "
                       "for them (ems.text.vocab)")
    args = bench.parse()
    try:
        if args.seeds < 1:
            raise EmsError(f"--seeds must be >= 1, got {args.seeds}.")
        from ems.data.hdm05 import HDM05

        model = bench.model(args)
        if abs(model.transform.fps - FPS) > 1e-6:
            raise EmsError(f"the model runs at {model.transform.fps} fps; the real medians are measured at {FPS}")
        start = time.perf_counter()
        real = real_stats(HDM05(args.data_dir))
        rows = run(model, real, args.seeds, args.texts == "all")
        canonical = [r for r in rows if r["canonical"]]
        result = {"checkpoint": checkpoint_name(args.checkpoint), "seeds": args.seeds, "texts": args.texts,
                  "fps": FPS, "real_actor": "mm", "real": real,
                  "pass_share": float(np.mean([r["pass_share"] for r in canonical])),
                  "labels_passing_half": sum(r["pass_share"] >= 0.5 for r in canonical), "rows": rows,
                  "autoencoder": autoencoder_reach(model, HDM05(args.data_dir)),
                  "wall_seconds": round(time.perf_counter() - start, 1)}
    except EmsError as e:
        sys.exit(f"error: {e}")
    args.out = args.out or out_path(args.checkpoint)
    out = bench.write(args, result)
    print(table(rows))
    print("\nthe motion autoencoder on the same real clips (z = mu, raw): decoded / real median")
    for label, a in result["autoencoder"].items():
        print(f"  {label:22s} " + " / ".join(f"{d:.2f} of {r:.2f}" for d, r in zip(a["decoded_median"], a["real_median"]))
              + ("" if all(a["passes"]) else "  (fails the action's rule)"))
    if args.record:
        notes = unperformed(rows)
        print(f"recorded {len(notes)} actions not performed in {record(args.checkpoint, notes)}")
    print(f"\npass share (canonical texts) {result['pass_share']:.2f}; {result['labels_passing_half']} of "
          f"{len(canonical)} rows pass in >= half the seeds; {len(rows)} texts x {args.seeds} seeds in "
          f"{result['wall_seconds']} s -> {out}")


if __name__ == "__main__":
    main()
