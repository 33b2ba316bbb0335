"""Which reconstruction levers let the motion autoencoder draw a wave and a full stride?

    python benchmarks/autoencoder_levers.py --data-dir ../shared/data/bandai-namco --steps 1500
    python benchmarks/autoencoder_levers.py --variant "+ energy" --steps 1500     # one variant
    python benchmarks/autoencoder_levers.py --summary                           # the table so far

Each variant trains a fresh ``small``-sized M_enc -> M_dec alone (no text), from the same seed,
by the preset's own autoencoder phase (:func:`ems.methods.base.autoencoder_terms` and
:func:`ems.objective.learning_rate`: 6 s crops, batch 32, peak lr 1e-3) on the real training clips
(each clip one sequence; M_con is not trained here), then encodes every real *test* clip of the walk, run and wave labels and
decodes it at z = mu (:func:`ems.evaluate.autoencoder_fidelity`): the ratios generated / real
of wrist-wave distance, foot height range, foot swing and ground speed say how much of the
real motion the decoder can reach before any text is involved; and how many real backward
walks it decodes moving backward (:func:`ems.evaluate.autoencoder_direction`). The variants add, one at a
time, the levers that the ``small`` preset uses: crops at random starts
(``autoencoder_random_crop``), the terms of :func:`ems.losses.motion_l1` (``loss.velocity``,
``loss.joints``, ``loss.energy``, ``loss.trajectory``) and :class:`ems.model.layers.MotionDecoder`'s oscillators
(``decoder_oscillators``). Results: ``benchmarks/results/autoencoder_levers/<variant>.json``.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from ems.config import MODEL_FPS, preset
from ems.data.bandai import BandaiNamco
from ems.data.batch import TrainingBatch, pad
from ems.evaluate import autoencoder_direction, autoencoder_fidelity
from ems.features import FeatureTransform
from ems.io import atomic_write_bytes
from ems.methods.base import autoencoder_terms
from ems.model.motion_model import MotionModel
from ems.objective import learning_rate, phase_at

RESULTS = Path(__file__).parent / "results" / "autoencoder_levers"
PAPER_LOSS = dict(root=5.0, match=0.01, rec_text=0.0)
#: name -> overrides of the small preset; each adds one lever to the one before
VARIANTS = {
    "first 6 s, features only": dict(autoencoder_random_crop=False, decoder_oscillators=0, loss=PAPER_LOSS),
    "+ random crops": dict(decoder_oscillators=0, loss=PAPER_LOSS),
    "+ velocity": dict(decoder_oscillators=0, loss=PAPER_LOSS | dict(velocity=1.0)),
    "+ oscillators": dict(loss=PAPER_LOSS | dict(velocity=1.0)),
    "+ joints": dict(loss=PAPER_LOSS | dict(velocity=1.0, joints=1.0)),
    "+ energy": dict(loss=PAPER_LOSS | dict(velocity=1.0, joints=1.0, energy=2.0)),
    "+ trajectory (small)": dict(),
    "trajectory weight 3 (not kept)": dict(loss=PAPER_LOSS | dict(velocity=1.0, joints=1.0, energy=2.0, trajectory=3.0)),
}
SHOWN = ("wave_left_wrist_distance_m", "wave_right_wrist_distance_m", "walk_foot_height_range_m",
         "run_foot_height_range_m", "walk_foot_swing_m", "run_foot_swing_m", "walk_speed_m_s", "run_speed_m_s")


def train_autoencoder(cfg, clips: list[np.ndarray], transform) -> MotionModel:
    """``cfg.steps`` steps of the preset's autoencoder phase on ``clips`` (normalised features)."""
    torch.manual_seed(cfg.seed)
    model = MotionModel(cfg, transform, text_dim=384)  # the text side is built but neither read nor trained
    params = list(model.motion_encoder.parameters()) + list(model.decoder.parameters())
    opt = torch.optim.AdamW(params, lr=cfg.autoencoder_lr, weight_decay=cfg.weight_decay)
    rng = np.random.default_rng(cfg.seed)
    phase = phase_at(model.method.phases(cfg), 0)  # the whole run is the autoencoder phase
    model.train()
    for step in range(cfg.steps):
        for g in opt.param_groups:
            g["lr"] = learning_rate(cfg, phase, step)
        picked = [torch.as_tensor(clips[k]) for k in rng.integers(len(clips), size=cfg.batch_size)]
        # whole clips, no text: the autoencoder terms crop them (at random starts with autoencoder_random_crop)
        batch = TrainingBatch.whole_sequences(step, pad(picked), [("", "", "")] * len(picked))
        loss = phase.objective.total(autoencoder_terms(model, batch, cfg))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip)
        opt.step()
    return model.eval()


def run_variant(name: str, args) -> dict:
    ds = BandaiNamco(args.data_dir)
    prepared = ds.prepared(fps=MODEL_FPS)
    names = ds.names(split="train")
    transform = FeatureTransform(fps=MODEL_FPS).fit([prepared.clip_features(n) for n in names])
    clips = [transform.normalize(prepared.clip_features(n)).astype(np.float32) for n in names]
    clips = [c for c in clips if len(c) >= 10]
    cfg = preset("small", seed=args.seed, steps=args.steps, autoencoder_steps=args.steps, text_steps=0, **VARIANTS[name])
    t = time.perf_counter()
    model = train_autoencoder(cfg, clips, transform)
    seconds = time.perf_counter() - t
    fid = autoencoder_fidelity(model, ds, prepared)
    direction = autoencoder_direction(model, ds, prepared)
    result = {"variant": name, "steps": args.steps, "seed": args.seed, "train_seconds": round(seconds, 1),
              "config": VARIANTS[name], "ratios": {k: v["ratio"] for k, v in fid.items()}, "fidelity": fid,
              "direction": direction}
    RESULTS.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(RESULTS / f"{_slug(name)}.json", json.dumps(result, indent=2).encode())
    return result


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name).strip("_")


def summary() -> str:
    rows = []
    for name in VARIANTS:
        f = RESULTS / f"{_slug(name)}.json"
        if f.is_file():
            r = json.loads(f.read_text())
            d = r.get("direction")
            back = "—" if not d else f"{round(d['same_direction'] * d['clips'])}/{d['clips']}"
            rows.append(f"| {name} | {r['steps']} | " + " | ".join(
                "—" if r["ratios"][k] is None else f"{r['ratios'][k]:.2f}" for k in SHOWN) + f" | {back} |")
    head = "| variant | steps | " + " | ".join(SHOWN) + " | walk-back kept |\n|" + "---|" * (len(SHOWN) + 3)
    return head + "\n" + "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data-dir")
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variant", action="append", choices=list(VARIANTS), help="default: all, in order")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--summary", action="store_true", help="only print the table of the results so far")
    args = ap.parse_args()
    if not args.summary:
        torch.set_num_threads(args.threads)
        for name in args.variant or VARIANTS:
            r = run_variant(name, args)
            print(name, {k: r["ratios"][k] for k in SHOWN}, f"{r['train_seconds']} s", flush=True)
    print(summary())


if __name__ == "__main__":
    main()
