"""Tables 2 and 4 of the paper, reproduced on the Bandai-Namco sequences: one command trains and
evaluates EMS, its baselines and its ablations with the same code, data, budget and seeds.

    python benchmarks/paper_tables.py --budget small        # 30 runs; 2 CPU cores: about 8 hours; resumes if interrupted
    python benchmarks/paper_tables.py --budget paper        # section 4.3 sizes, for a GPU
    python benchmarks/paper_tables.py --budget tiny         # a minute: checks the pipeline

Rows (``ems.methods`` for the methods, config switches for the ablations): MotionModel, TEMOS-like,
TEACH-like, text-context only (no N_cvae), motion-context only (no neighbour texts), P = 1 / 5,
without synthetic data, without L_nat, shared M_con. The headline rows are trained with
``--seeds`` seeds (default 3), the ablations with ``--ablation-seeds`` (default 3), and reported
as mean +- 95 % interval (Student t). Each run lives in ``benchmarks/runs/paper_tables/BUDGET/ROW-sSEED`` and is
skipped when finished, resumed when interrupted (and refused when it was trained with another
recipe: a changed preset means moving the old runs aside). The action recogniser (FID, Acc) is trained
once per budget. Results: ``benchmarks/results/paper_tables_BUDGET.json`` and ``.md``; with
``--readme`` the markdown table also replaces the block between the markers of ``docs/evaluation.md``. The small
record of every finished run (its evaluation and training state, no weights) and the recogniser
and prior are also kept in ``benchmarks/results/paper_tables_BUDGET_runs/``, which the repository
tracks: on a fresh clone they are put back first, so that a table begun on one machine is finished
on another with the same recogniser, without training the finished runs again.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import torch

from ems.config import preset
from ems.data.bandai import BandaiNamco
from ems.evaluate import evaluate_sequences
from ems.io import atomic_write_bytes
from ems.model.motion_model import MotionModel
from ems.recognition import ActionRecognizer, train_recognizer
from ems.train import train

HERE = Path(__file__).resolve().parent
ROWS = {  # name -> config overrides
    "EMS": {},
    "TEMOS-like": {"method": "temos"},
    "TEACH-like": {"method": "teach"},
    "text-context only": {"method": "text-context"},
    "motion-context only": {"text_context": "none"},
    "P = 1": {"window": 1},
    "P = 5": {"window": 5},
    "w/o synthetic data": {"synthetic": False},
    "w/o L_nat": {"loss": {"nat": 0.0}},
    "shared M_con": {"separate_connection_encoder": False},
}
HEADLINE = ("EMS", "TEMOS-like", "TEACH-like", "text-context only")
BUDGETS = {  # the same for every row: config preset and its overrides, sequences evaluated
    "tiny": dict(preset="tiny", overrides=dict(steps=7, autoencoder_steps=2, text_steps=1), sequences=6, recognizer_steps=30),
    "small": dict(preset="small", overrides=dict(steps=450, autoencoder_steps=250, text_steps=50, train_sequences=500,
                                                 prior_steps=600, checkpoint_every=50, eval_every=100),
                  sequences=30, recognizer_steps=800),
    "paper": dict(preset="paper", overrides=dict(steps=110_000, autoencoder_steps=10_000, text_steps=10_000), sequences=200,
                  recognizer_steps=5000),
}
COLUMNS = ("APE root", "APE traj", "APE local", "APE global", "AVE root", "AVE traj", "AVE local", "AVE global")


def config_for(budget: dict, row: str, seed: int):
    over = dict(budget["overrides"]) | {"seed": seed}
    row_over = dict(ROWS[row])
    loss = row_over.pop("loss", None)
    cfg = preset(budget["preset"], **over, **row_over)
    if loss:
        for k, v in loss.items():
            setattr(cfg.loss, k, v)
    return cfg.validate()


def run_row(row: str, seed: int, budget_name: str, data_dir, cache_dir, prior_dir) -> Path:
    """Train one row (or resume / skip it); returns its checkpoint folder."""
    budget = BUDGETS[budget_name]
    out = HERE / "runs" / "paper_tables" / budget_name / f"{row.replace(' ', '_').replace('/', '')}-s{seed}"
    cfg = config_for(budget, row, seed)
    state = out / "training_state.json"
    if state.is_file():
        saved = json.loads(state.read_text())
        if json.dumps(saved["config"], sort_keys=True) != json.dumps(json.loads(json.dumps(cfg.to_dict())), sort_keys=True):
            raise SystemExit(f"{out} was trained with another recipe than today's {budget_name} budget of {row!r}: "
                             f"move that folder and its record in {records_dir(budget_name)} (or both folders "
                             "whole) aside and run again")
        if saved["step"] >= cfg.steps:
            return out / "checkpoint"
    t = time.perf_counter()
    prior = prior_dir if cfg.method == "ems" and cfg.loss.nat > 0 else None
    train(cfg, data_dir, out, resume=state.is_file(), prior_dir=prior, cache_dir=cache_dir, progress=False)
    print(f"  trained {row} seed {seed} in {time.perf_counter() - t:.0f} s", flush=True)
    return out / "checkpoint"


def records_dir(budget_name: str) -> Path:
    """Where the tracked records of a budget's finished runs live."""
    return HERE / "results" / f"paper_tables_{budget_name}_runs"


def restore_records(root: Path, records: Path) -> int:
    """Put back the recogniser, the prior and the finished runs' records missing from ``root``."""
    restored = 0
    for folder in sorted(records.iterdir()) if records.is_dir() else ():
        target = root / folder.name
        marker = "training_state.json" if (folder / "training_state.json").is_file() else None
        if folder.is_dir() and not (target / marker if marker else target).exists():
            target.mkdir(parents=True, exist_ok=True)
            for f in folder.iterdir():
                shutil.copyfile(f, target / f.name)
            restored += 1
    return restored


def keep_record(folder: Path, records: Path, names=("evaluation.json", "training_state.json")) -> None:
    """Copy a finished run's small files (or every file of the recogniser / prior) into the records."""
    dest = records / folder.name
    dest.mkdir(parents=True, exist_ok=True)
    for f in folder.iterdir():
        if f.is_file() and (names is None or f.name in names):
            atomic_write_bytes(dest / f.name, f.read_bytes())


def _write_seconds(folder: Path, seconds: float) -> None:
    atomic_write_bytes(folder / "seconds.json", json.dumps({"seconds": round(seconds, 1)}).encode())


def _read_seconds(folder: Path) -> float:
    f = folder / "seconds.json"
    return json.loads(f.read_text())["seconds"] if f.is_file() else 0.0


def interval(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % interval (Student t; 0 for one value)."""
    from scipy import stats

    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return float(v.mean()), 0.0
    return float(v.mean()), float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))


def markdown(results: dict, budget_name: str, wall: float, command: str) -> str:
    fmt = lambda m, h: f"{m:.3f} ± {h:.3f}" if h else f"{m:.3f}"
    head = ["method", *COLUMNS, "per-action APE root", "FID test", "Acc top-1", "Acc top-5", "peak jerk", "AUJ",
            "long APE root"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row, runs in results["rows"].items():
        cells = [row + (f" ({len(runs)} seeds)" if len(runs) > 1 else "")]
        get = lambda f: interval([f(r) for r in runs])
        cells += [fmt(*get(lambda r, c=c: r["test"]["factorized"][c])) for c in COLUMNS]
        cells.append(fmt(*get(lambda r: r["test"]["per_action"]["APE root"])))
        cells += [fmt(*get(lambda r, k=k: r["test"][k])) for k in ("fid_test", "acc_top1", "acc_top5", "peak_jerk",
                                                                      "area_under_jerk")]
        cells.append(fmt(*get(lambda r: r["long"]["factorized"]["APE root"])))
        lines.append("| " + " | ".join(cells) + " |")
    rec = results["recognizer"]
    lines.append("")
    lines.append(f"Budget `{budget_name}`; `{command}`; wall time {wall / 60:.0f} min on {results['machine']} (training and evaluation of every row, summed). "
                 f"Test: {results['sequences']} sequences; long: {max(2, results['sequences'] // 5)}. "
                 f"Ground-truth peak jerk {results['ground_truth']['peak_jerk']:.1f}, AUJ "
                 f"{results['ground_truth']['area_under_jerk']:.1f}. The recogniser names real test clips "
                 f"top-1 {rec['test_top1']:.3f}, top-5 {rec['test_top5']:.3f}.")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--budget", default="small", choices=tuple(BUDGETS))
    ap.add_argument("--data-dir", default=str(HERE.parent.parent / "shared" / "data" / "bandai-namco"))
    ap.add_argument("--cache-dir")
    ap.add_argument("--seeds", type=int, default=3, help="seeds of the headline rows (default 3)")
    ap.add_argument("--ablation-seeds", type=int, default=3, help="seeds of the ablation rows (default 3)")
    ap.add_argument("--first-seed", type=int, default=0,
                    help="seeds start here (default 0); a repeat with fresh seeds checks the intervals")
    ap.add_argument("--rows", nargs="*", default=list(ROWS), help="a subset of the rows")
    ap.add_argument("--readme", action="store_true",
                    help="also write the table into docs/evaluation.md, between its paper-tables markers")
    args = ap.parse_args(argv)
    unknown = [r for r in args.rows if r not in ROWS]
    if unknown:
        print(f"unknown rows {unknown}; choose from {list(ROWS)}", file=sys.stderr)
        return 2
    budget = BUDGETS[args.budget]
    started = time.perf_counter()
    torch.manual_seed(0)
    ds = BandaiNamco(args.data_dir, cache_dir=args.cache_dir)
    root = HERE / "runs" / "paper_tables" / args.budget
    records = records_dir(args.budget)
    if (n := restore_records(root, records)):
        print(f"put back {n} records from {records}", flush=True)
    rec_dir = root / "recognizer"
    if not (rec_dir / "recognizer.json").is_file():
        t = time.perf_counter()
        train_recognizer(ds, ds.prepared(), steps=budget["recognizer_steps"], out=rec_dir, progress=False)
        _write_seconds(rec_dir, time.perf_counter() - t)
        keep_record(rec_dir, records, names=None)
    recognizer = ActionRecognizer.load(rec_dir)
    prior_dir = root / "prior"
    if not (prior_dir / "prior.json").is_file():
        from ems.features import FeatureTransform
        from ems.prior_training import train_prior

        cfg = config_for(budget, "EMS", 0)
        prepared = ds.prepared(fps=cfg.fps)
        names = ds.names(split="train")
        tr = FeatureTransform(fps=cfg.fps).fit([prepared.clip_features(n) for n in names])
        t = time.perf_counter()
        train_prior(cfg, prepared, tr, names, prior_dir, progress=False)
        _write_seconds(prior_dir, time.perf_counter() - t)
        keep_record(prior_dir, records, names=None)
    results = {"budget": args.budget, "sequences": budget["sequences"], "rows": {},
               "recognizer": recognizer.meta}
    real_train = None
    for row in args.rows:
        s0 = args.first_seed
        seeds = range(s0, s0 + (args.seeds if row in HEADLINE else args.ablation_seeds))
        for seed in seeds:
            ckpt = run_row(row, seed, args.budget, args.data_dir, args.cache_dir, prior_dir)
            done = ckpt.parent / "evaluation.json"
            if done.is_file():
                ev = json.loads(done.read_text())
            else:
                t = time.perf_counter()
                model = MotionModel.from_pretrained(ckpt)
                prepared = ds.prepared(fps=model.transform.fps)
                if real_train is None:
                    real_train = recognizer.features([prepared.clip_features(n) for n in ds.names(split="train")])
                ev = {k: evaluate_sequences(model, ds, prepared, recognizer, k, n, seed=seed, real_train=real_train)
                      for k, n in (("test", budget["sequences"]), ("long", max(2, budget["sequences"] // 5)))}
                ev["seconds"] = round(time.perf_counter() - t, 1)
                atomic_write_bytes(done, json.dumps(ev).encode())
            keep_record(ckpt.parent, records)
            ev["train_seconds"] = json.loads((ckpt.parent / "training_state.json").read_text())["wall_seconds"]
            results["rows"].setdefault(row, []).append(ev)
            print(f"{row} seed {seed}: APE root {ev['test']['factorized']['APE root']:.3f}, "
                  f"Acc {ev['test']['acc_top1']:.3f}, peak jerk {ev['test']['peak_jerk']:.1f}", flush=True)
    first = next(iter(results["rows"].values()))[0]["test"]
    results["ground_truth"] = {"peak_jerk": first["peak_jerk_ground_truth"],
                               "area_under_jerk": first["area_under_jerk_ground_truth"]}
    # the benchmark's cost, summed over its pieces (so that a resumed benchmark counts every part once)
    wall = _read_seconds(rec_dir) + _read_seconds(prior_dir) + sum(
        ev.get("seconds", 0) + ev["train_seconds"] for runs in results["rows"].values() for ev in runs)
    results["wall_seconds"] = round(wall, 1)
    results["machine"] = torch.cuda.get_device_name() if torch.cuda.is_available() else f"{os.cpu_count()} CPU cores"
    results["this_invocation_seconds"] = round(time.perf_counter() - started, 1)
    command = f"python benchmarks/paper_tables.py --budget {args.budget}"
    if args.first_seed:
        command += f" --first-seed {args.first_seed}"
    results["seeds"] = [args.first_seed, args.first_seed + args.seeds - 1]
    table = markdown(results, args.budget, wall, command)
    suffix = f"_from_seed{args.first_seed}" if args.first_seed else ""
    out = HERE / "results" / f"paper_tables_{args.budget}{suffix}"
    atomic_write_bytes(out.with_suffix(".json"), json.dumps(results, indent=2).encode())
    atomic_write_bytes(out.with_suffix(".md"), (table + "\n").encode())
    print(table)
    if args.readme:  # the flag's old name: the table lives in the docs now
        page = HERE.parent / "docs" / "evaluation.md"
        text = page.read_text()
        start, end = "<!-- paper-tables:start -->", "<!-- paper-tables:end -->"
        if start in text and end in text:
            text = text[:text.index(start) + len(start)] + "\n" + table + "\n" + text[text.index(end):]
            atomic_write_bytes(page, text.encode())
            print(f"wrote the table into {page}")
        else:
            print(f"{page} has no {start} ... {end} markers: the table was not written there", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
