"""Training a model (section 3.4): one visible loop.

    ems train --config small --data-dir DATA --out runs/small       # or: python -m ems.train ...
    ems train --resume runs/small                                   # continue a killed run
    torchrun --nproc_per_node 2 -m ems.train --config tiny --data-dir DATA --out runs/ddp

Each step draws a global batch (:class:`ems.data.batch.TrainingBatch`) for the configured method
(:mod:`ems.methods`), computes the terms of the current phase (:mod:`ems.objective`: the motion
autoencoder first, then all of eq. 3, then T_enc alone) and minimises their weighted total.
EMS's natural loss needs the frozen transition prior (:mod:`ems.prior_training`; trained first
if no ``--prior`` is given). Checkpoints (every ``checkpoint_every`` steps and at the end) are
written atomically: ``OUT/checkpoint/`` (the model, loadable with ``MotionModel.from_pretrained``) and
the training state for ``--resume`` (:mod:`ems.checkpoint`). With ``torchrun``, PyTorch DDP
averages gradients (gloo on CPU, NCCL on GPUs); rank r takes the r-th share of each global batch
(:func:`ems.data.batch.shard`), so N processes train like one with the same global batch.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

from .checkpoint import load_training_state, read_training_meta, save_training_state
from .config import EMSConfig, add_arguments, config_from_args
from .data.batch import TrainingBatch, shard
from .errors import EmsError
from .losses import masked_smooth_l1
from .methods import method_of
from .model.motion_model import MotionModel
from .model.layers import lengths_to_valid
from .objective import learning_rate, phase_at
from .prior_training import load_prior, train_prior


class TrainingStep(torch.nn.Module):
    """The model with the current phase's terms as ``forward``, so that PyTorch DDP can wrap it."""

    def __init__(self, model: MotionModel, cfg: EMSConfig, prior):
        super().__init__()
        self.model, self.cfg, self.prior = model, cfg, prior

    def forward(self, batch: TrainingBatch, phase, state=None):
        return self.model.method.phase_terms(phase, self.model, batch, self.cfg, self.prior, state)


def train(cfg: EMSConfig, data_dir=None, out="runs/ems", *, resume: bool = False, prior_dir=None,
          cache_dir=None, progress: bool = True, device: str | None = None, stop_after: int | None = None,
          labels=None, joint_map=None, init=None) -> MotionModel:
    """Train (or resume) a model of ``cfg.method``; returns it. ``stop_after`` ends early (for tests).

    ``init`` (a checkpoint folder) fine-tunes: the run starts from that model's weights and keeps its
    feature transform, so a model trained on one dataset can learn a second one in fewer steps
    (``docs/training.md``); its architecture must match ``cfg``'s."""
    from tqdm import tqdm

    from .data.atoms import AtomicSamples
    from .data.sources import data_dirs, open_motion_data, source_keys

    world, rank = _ddp()
    out = Path(out)
    if resume:
        meta = read_training_meta(out)
        cfg = EMSConfig.from_dict(meta["config"])
        data_dir = data_dir or meta.get("data_dir")
        labels, joint_map = labels or meta.get("labels"), joint_map or meta.get("joint_map")
    cfg.validate()
    if cfg.num_threads:
        torch.set_num_threads(cfg.num_threads)
    elif world > 1:  # processes share the machine's cores
        torch.set_num_threads(max(1, (os.cpu_count() or 1) // world))
    device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    if device.type == "cuda" and world > 1:
        device = torch.device("cuda", rank % torch.cuda.device_count())
    torch.manual_seed(cfg.seed)
    started = time.perf_counter()

    dataset = open_motion_data(data_dir, cache_dir=cache_dir, labels=labels, joint_map=joint_map,
                               shares=cfg.data_shares)
    prepared = dataset.prepared(fps=cfg.fps, progress=progress and rank == 0)
    train_names = dataset.names(split="train")
    start, started_from = None, ({"init": str(init)} if init is not None else {})
    if init is not None and not resume:
        start = MotionModel.from_pretrained(init)
        _check_init(start.cfg, cfg, init)
        transform = start.transform  # the start model's normalisation, so its weights keep their meaning
    else:
        transform = prepared.fit_transform(train_names)
    samples = AtomicSamples(dataset, prepared, cfg, transform, "train")
    # a small capture folder has no val split (ems.data.capture): validate on training clips then
    val_split = "val" if len(dataset.names(split="val")) >= 2 else "train"
    val = AtomicSamples(dataset, prepared, cfg, transform, val_split, count=max(8, cfg.train_sequences // 20))

    method = method_of(cfg)
    prior = None
    if method.uses_prior(cfg):
        if prior_dir is None and (out / "prior" / "prior.json").is_file():
            prior_dir = out / "prior"
        if prior_dir is None:
            if rank == 0:
                train_prior(cfg, prepared, transform, train_names, out / "prior", progress)
            if world > 1:
                torch.distributed.barrier()
            prior_dir = out / "prior"
        prior = load_prior(prior_dir).to(device)

    torch.manual_seed(cfg.seed)  # the initial weights depend on the seed alone
    model = MotionModel(cfg, transform).to(device)
    if start is not None:  # a critic (loss.critic) may be new to the run: it starts from its own weights
        missing, unexpected = model.load_state_dict(start.state_dict(), strict=False)
        if unexpected or any(not k.startswith("critic.") for k in missing):
            raise EmsError(f"the --init checkpoint {init} does not fit this model: missing "
                           f"{[k for k in missing if not k.startswith('critic.')][:5]}, unexpected {unexpected[:5]}")
    model.text_features.persistent = False  # the synthetic texts of training stay out of the disk cache
    optimizer = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    # the critic of short windows (loss.critic) learns by its own loss, after each step of the model's
    critic_optimizer = torch.optim.AdamW(model.critic.parameters(), lr=cfg.critic_lr) \
        if model.critic is not None else None
    step, rng = 0, np.random.default_rng(cfg.seed)
    if resume:
        model.load_state_dict(MotionModel.from_pretrained(out / "checkpoint", device).state_dict())
        step, meta = load_training_state(out, optimizer, rng)
    net = TrainingStep(model, cfg, prior)
    if world > 1:  # gradients are averaged across processes during backward
        net = torch.nn.parallel.DistributedDataParallel(net, find_unused_parameters=True)
    schedule = method.phases(cfg)
    state = method.training_state(cfg)  # what the method keeps between steps (EMS: the motion cache)
    log_path = out / "train_log.jsonl"
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    val_batch = val.batch(min(64, 4 * cfg.batch_size), np.random.default_rng(1234))

    def checkpoint(at_step: int):
        if rank != 0:
            return
        wall = round(time.perf_counter() - started + (meta.get("wall_seconds", 0) if resume else 0), 1)
        extra = {"training": {"step": at_step, "data_dir": data_dirs(dataset), "wall_seconds": wall,
                              **started_from,
                              "actions": sorted({dataset.clips[n].content for n in train_names}),
                              "sources": source_keys(dataset)}}
        model.save_pretrained(out / "checkpoint", extra=extra)
        save_training_state(out, optimizer, at_step, rng, {
            "config": cfg.to_dict(), "data_dir": data_dirs(dataset), "wall_seconds": wall,
            **started_from,
            **({"labels": str(dataset.labels_file) if dataset.labels_file else None, "joint_map": dataset.joint_map}
               if dataset.source == "humanoid" else {})})

    bar = tqdm(total=cfg.steps, initial=step, desc=f"train {cfg.name}", disable=not progress or rank or None,
               mininterval=1.0)
    while step < cfg.steps:
        model.train()
        phase = phase_at(schedule, step)
        lr = learning_rate(cfg, phase, step)
        for g in optimizer.param_groups:
            g["lr"] = lr
        batch = method.batch(samples, cfg.batch_size, rng, seed=cfg.seed * 1_000_003 + step)
        if world > 1:
            batch = shard(batch, rank, world)
        terms = net(batch, phase, state)
        total = phase.objective.total(terms)
        optimizer.zero_grad(set_to_none=True)
        total.backward()
        for name in model.networks:  # only the phase's networks learn (the others got no gradient anyway)
            if name not in phase.trains:
                for p in getattr(model, name).parameters():
                    p.grad = None
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        optimizer.step()
        critic_value = critic_step(model.critic, critic_optimizer, world) if model.critic is not None else None
        method.after_step(state, batch, cfg)
        step += 1
        record = {"step": step, "phase": phase.name, "loss": float(total.detach()),
                  **{k: float(v.detach()) for k, v in terms.items()}, "lr": lr,
                  **method.training_log(state),
                  **({"critic": critic_value} if critic_value is not None else {})}
        if step % cfg.eval_every == 0 or step == cfg.steps:
            record["val_rec_text"] = validate(model, val_batch)
        if rank == 0:
            with open(log_path, "a") as f:
                f.write(json.dumps(record) + "\n")
            bar.set_postfix(loss=f"{record['loss']:.3f}", text=f"{record['rec_text']:.3f}",
                            conn=f"{record['rec_connection']:.3f}", nat=f"{record['nat']:.3f}")
            bar.update(1)
        if step % cfg.checkpoint_every == 0 or step == cfg.steps:
            checkpoint(step)
        if stop_after is not None and step >= stop_after:
            break
    bar.close()
    if world > 1:
        torch.distributed.barrier()
    return model.eval()


def critic_step(critic, optimizer, world: int = 1) -> float | None:
    """One update of the short-window critic on the (ground truth, decoded) pairs the step's
    reconstruction paths offered (:mod:`ems.model.critic`); its gradients averaged across DDP
    processes. Its loss, or None when no path offered a pair (the text phase)."""
    from .model.critic import critic_loss

    pairs = critic.take()
    if not pairs:
        return None
    loss = critic_loss(critic, pairs)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    if world > 1:
        for p in critic.parameters():
            if p.grad is not None:
                torch.distributed.all_reduce(p.grad)
                p.grad /= world
    optimizer.step()
    return float(loss.detach())


# the config fields that shape the networks' weights: a fine-tuning start must agree on them
ARCHITECTURE = ("method", "width", "layers", "heads", "ffn", "latent", "decoder_tokens", "decoder_oscillators",
                "text_encoder", "text_context", "text_sentence_token", "separate_connection_encoder", "window", "fps")


def _check_init(have: EMSConfig, want: EMSConfig, folder) -> None:
    """One clear message when the start checkpoint's networks differ from the config's."""
    have_d, want_d = have.to_dict(), want.to_dict()
    diff = [k for k in ARCHITECTURE if k in want_d and have_d.get(k) != want_d[k]]
    if diff:
        raise EmsError(f"--init {folder}: its model differs from config '{want.name}' in "
                       + ", ".join(f"{k} ({have_d.get(k)!r} vs {want_d[k]!r})" for k in diff)
                       + "; start from a checkpoint of the same preset or set those fields to match")


def _ddp() -> tuple[int, int]:
    """(world size, rank), joining the process group when started by ``torchrun``."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not torch.distributed.is_initialized():
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        torch.distributed.init_process_group(backend)
    rank = torch.distributed.get_rank() if world > 1 else 0
    return world, rank


@torch.no_grad()
def validate(model: MotionModel, batch: TrainingBatch) -> float:
    """Text-path reconstruction on a fixed validation batch, decoding z = mu."""
    model.eval()
    x, lengths = batch.atoms
    T = model.text_to_motion(batch.contexts, lengths.to(model.device), lambda dist: dist[0])  # z = mu
    model.train()
    return float(masked_smooth_l1(T.decoded.cpu(), x, lengths_to_valid(lengths)))


# ----------------------------------------------------------------------------- command line

def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m ems.train", description="Train EMS or a baseline.")
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        run(args)
    except EmsError as e:
        print(f"ems: error: {e}", file=sys.stderr)
        return 2
    return 0


def run(args) -> MotionModel:
    data = {"labels": getattr(args, "labels", None), "joint_map": getattr(args, "joint_map", None)}
    if args.resume:
        return train(None, args.data_dir, args.resume, resume=True, prior_dir=args.prior, cache_dir=args.cache_dir,
                     **data)
    cfg = config_from_args(args)
    return train(cfg, args.data_dir, args.out or f"runs/{cfg.name}", prior_dir=args.prior, cache_dir=args.cache_dir,
                 init=getattr(args, "init", None), **data)


if __name__ == "__main__":
    sys.exit(main())
