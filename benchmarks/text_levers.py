"""Which text-side levers make the controls hold on words the training texts never had?

    python benchmarks/text_levers.py --checkpoint checkpoints_stub/ems-small --data-dir ../shared/data/bandai-namco
    python benchmarks/text_levers.py --checkpoint ... --variant "+ token dropout 0.2"     # one variant
    python benchmarks/text_levers.py --summary                                          # the table so far

Each variant starts from the same checkpoint and runs its closing text phase again
(:func:`ems.methods.base.text_match_terms`: T_enc alone learns to cover the motion posteriors of its
training texts, M_enc and M_dec fixed; ``text_steps`` steps at ``text_lr``, the same batches for
every variant), with one config field changed: ``text_token_dropout`` (tokens left out of T_enc's
input at random, so that a text is read from all its words) or ``text_sentence_token`` (each
text's mean token feature, the frozen encoder's sentence embedding, as an extra token). The
first row changes nothing: it says what the extra steps alone do. Then the held-out paraphrase
controls (``benchmarks/paraphrase_controls.py``, ``ems/text/heldout.py``: texts no training text
contains) and the training-phrasing controls (:func:`ems.evaluate.control_checks`) of the
result. The motion side is untouched, so the differences are the text side's alone. Results:
``benchmarks/results/text_levers/<variant>.json``; fine-tuned checkpoints in
``benchmarks/runs/text_levers/`` (not kept in git).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from paraphrase_controls import judge, measure_all, summarise  # noqa: E402

from ems.data.atoms import AtomicSamples  # noqa: E402
from ems.data.bandai import BandaiNamco  # noqa: E402
from ems.evaluate import control_checks  # noqa: E402
from ems.io import atomic_write_bytes  # noqa: E402
from ems.methods.base import text_match_terms  # noqa: E402
from ems.model.motion_model import MotionModel  # noqa: E402
from ems.objective import learning_rate  # noqa: E402

RESULTS = HERE / "results" / "text_levers"
RUNS = HERE / "runs" / "text_levers"
#: name -> config fields changed for the repeated text phase
VARIANTS = {
    "text phase again (control)": {},
    "+ token dropout 0.2": dict(text_token_dropout=0.2),
    "+ sentence token": dict(text_sentence_token=True),
    "+ sentence token, token dropout 0.2": dict(text_sentence_token=True, text_token_dropout=0.2),
}


def text_phase(model: MotionModel, samples: AtomicSamples, steps: int, seed: int) -> float:
    """``steps`` steps of the closing text phase on ``model`` (its own cfg); returns seconds."""
    cfg = model.cfg
    params = list(model.text_encoder.parameters())
    opt = torch.optim.AdamW(params, lr=cfg.text_lr or cfg.lr, weight_decay=cfg.weight_decay)
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    phase = next((p for p in model.method.phases(cfg) if p.name == "text"), None)
    if phase is None:
        raise SystemExit(f"{cfg.name}: this checkpoint's method has no closing text phase (text_steps = 0)")
    t = time.perf_counter()
    model.train()
    for k in range(steps):
        for g in opt.param_groups:  # the text phase's own schedule, stretched over ``steps``
            g["lr"] = learning_rate(cfg, phase, phase.start + int(k * phase.steps / max(steps, 1)))
        batch = samples.batch(cfg.batch_size, rng)
        loss = phase.objective.total(text_match_terms(model, batch))  # L_match alone
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip)
        opt.step()
    model.eval()
    return time.perf_counter() - t


def run_variant(name: str, args) -> dict:
    model = MotionModel.from_pretrained(args.checkpoint)
    for key, value in VARIANTS[name].items():
        setattr(model.cfg, key, value)
    model.cfg.validate()
    ds = BandaiNamco(args.data_dir)
    prepared = ds.prepared(fps=model.cfg.fps)
    samples = AtomicSamples(ds, prepared, model.cfg, model.transform, "train")
    steps = args.steps or model.cfg.text_steps
    seconds = text_phase(model, samples, steps, args.seed)
    out = RUNS / _slug(name)
    model.save_pretrained(out)
    with torch.no_grad():
        values = measure_all(model, args.seeds)
        held = summarise(values, judge(values), args.seeds)
        controls = control_checks(model, seeds=args.seeds)
    result = {"variant": name, "checkpoint": str(args.checkpoint), "config": VARIANTS[name], "steps": steps,
              "seed": args.seed, "seeds": args.seeds, "train_seconds": round(seconds, 1),
              "heldout": held["controls"], "heldout_texts": held["texts"], "training_phrasing_controls": controls}
    RESULTS.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(RESULTS / f"{_slug(name)}.json", json.dumps(result, indent=2).encode())
    return result


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name).strip("_")


SHOWN = ("side", "locomotion", "speed", "backwards", "turn")


def summary() -> str:
    head = ("| variant | steps | " + " | ".join(f"held-out {c}" for c in SHOWN) + " | training-phrasing controls, lowest |\n|"
            + "---|" * (len(SHOWN) + 3))
    rows = []
    for name in VARIANTS:
        f = RESULTS / f"{_slug(name)}.json"
        if f.is_file():
            r = json.loads(f.read_text())
            c = r["training_phrasing_controls"]
            ctl = f"{min(v for k, v in c.items() if isinstance(v, float) and 'degrees' not in k):.2f}"
            rows.append(f"| {name} | {r['steps']} | " + " | ".join(f"{r['heldout'][k]['fraction']:.2f}" for k in SHOWN)
                        + f" | {ctl} |")
    return head + "\n" + "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint")
    ap.add_argument("--data-dir")
    ap.add_argument("--steps", type=int, default=0, help="default: the checkpoint's text_steps")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seeds", type=int, default=10, help="generation seeds per text")
    ap.add_argument("--variant", action="append", choices=list(VARIANTS), help="default: all, in order")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--summary", action="store_true", help="only print the table of the results so far")
    args = ap.parse_args()
    if not args.summary:
        if not args.checkpoint:
            ap.error("--checkpoint is needed (or --summary)")
        torch.set_num_threads(args.threads)
        for name in args.variant or VARIANTS:
            r = run_variant(name, args)
            print(name, {k: round(r["heldout"][k]["fraction"], 2) for k in SHOWN}, f"{r['train_seconds']} s", flush=True)
    print(summary())


if __name__ == "__main__":
    main()
