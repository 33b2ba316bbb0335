"""Training EMS (section 3.4): one visible loop.

    ems train --config small --data-dir DATA --out runs/small       # or: python -m ems.train ...
    ems train --resume runs/small                                   # continue a killed run
    torchrun --nproc_per_node 2 -m ems.train --config tiny --data-dir DATA --out runs/ddp

Each step draws a batch of atomic actions (:mod:`ems.data.atoms`), runs the four paths of
Figure 2 (text and motion, for the sample and its synthetic twin) and the connection net on
``[cached tail of i-1 | T^i | cached head of i+1]`` (:mod:`ems.motion_cache`), and minimises
eq. 3. The natural loss needs the frozen transition prior (``ems train-prior``; trained first
if no ``--prior`` is given). Checkpoints (every ``checkpoint_every`` steps and at the end) are
written atomically: ``OUT/checkpoint/`` (model, loadable with ``EMS.from_pretrained``) and
``OUT/training_state.*`` (optimiser, step, random state) for ``--resume``. With ``torchrun``,
PyTorch DDP averages gradients (gloo on CPU, NCCL on GPUs); rank r takes the r-th share of
each global batch, so N processes train like one with the same global batch.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import torch

from .config import EMSConfig, add_arguments, config_from_args, preset  # noqa: F401 (the command line's)
from .errors import EmsError
from .features import FeatureTransform
from .losses import (contrastive_loss, embedding_loss, kl_to_standard_normal, latent_match, masked_smooth_l1,
                     natural_loss, path_l1)
from .model.ems import EMS
from .model.layers import lengths_to_valid
from .model.prior import TransitionPrior
from .motion_cache import MotionCache


# ----------------------------------------------------------------------------- the loss of eq. 3

@contextmanager
def frozen(module: torch.nn.Module):
    """Run ``module`` without updating its weights (gradients still reach its inputs)."""
    flags = [p.requires_grad for p in module.parameters()]
    for p in module.parameters():
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p, f in zip(module.parameters(), flags):
            p.requires_grad_(f)


def connection_inputs(batch, text_out, cache: MotionCache | None, atom_len=None):
    """N_cvae inputs [tail of i-1 | T^i | head of i+1] (neighbours from the motion cache) and
    the ground-truth windows, for the atoms of a batch."""
    (win, win_len), pads = batch["windows"], batch["window_pads"]
    n = batch["n_atoms"]
    atom_len = batch["atoms"][1][:n] if atom_len is None else atom_len
    rows = []
    for k in range(n):
        p_prev, p_next = int(pads[k, 0]), int(pads[k, 1])
        gt = win[k, :win_len[k]]
        s, i = batch["keys"][k]
        real_prev = cache is None or not p_prev or batch.get("prev_is_ground_truth", [False] * n)[k]
        prev = gt[:p_prev] if real_prev else cache.get((s, i - 1), "tail", gt[:p_prev])
        nxt = gt[len(gt) - p_next:] if cache is None or not p_next else cache.get((s, i + 1), "head", gt[len(gt) - p_next:])
        rows.append(torch.cat([prev.to(text_out.device), text_out[k, :atom_len[k]], nxt.to(text_out.device)]))
    lengths = torch.tensor([len(r) for r in rows], device=text_out.device)
    x = torch.zeros(n, int(lengths.max()), text_out.shape[-1], device=text_out.device)
    for k, r in enumerate(rows):
        x[k, :len(r)] = r
    return x, lengths


def noise_sampler(batch):
    """Reparameterisation noise fixed per sample of the *global* batch (seeded by the step), so
    that N DDP processes draw exactly the noise one process would."""
    seed = int(batch.get("seed", 0))

    def sample(dist, salt: int, rows):
        mu, logvar = dist
        g = torch.Generator().manual_seed(seed * 16 + salt)
        eps = torch.randn(batch.get("global_rows", len(mu)), mu.shape[-1], generator=g)[rows]
        return mu + eps.to(mu.device, mu.dtype) * (0.5 * logvar).exp()

    return sample


def compute_losses(model: EMS, batch, cfg: EMSConfig, prior: TransitionPrior | None = None,
                   cache: MotionCache | None = None):
    """All loss terms for one batch; returns (total, terms, text-path output)."""
    dev = model.device
    sample = noise_sampler(batch)
    l1 = path_l1(cfg.loss, model.transform, model.device)
    rows = batch.get("rows", list(range(batch["n_atoms"])))
    if batch.get("synthetic") is None:  # table 4's "w/o synthetic data": the atoms stand in, unused
        batch = {**batch, "synthetic": batch["atoms"], "synthetic_contexts": batch["contexts"]}
    x, lengths = (t.to(dev) for t in batch["atoms"])
    sx, slen = (t.to(dev) for t in batch["synthetic"])
    n = batch["n_atoms"]
    valid, svalid = lengths_to_valid(lengths), lengths_to_valid(slen)
    text = model.encode_text(batch["contexts"])
    motion = model.encode_motion(x, valid)
    stext = model.encode_text(batch["synthetic_contexts"])
    smotion = model.encode_motion(sx, svalid)
    z = {k: sample(d, salt, rows) for salt, (k, d) in
         enumerate((("t", text), ("m", motion), ("st", stext), ("sm", smotion)))}
    if cfg.loss.rec_text == 0:  # T_enc learns from loss.match (and L_con) only, not by reconstruction
        z["t"], z["st"] = z["t"].detach(), z["st"].detach()
    # motion paths update the decoder; the text paths do too unless text_trains_decoder is off
    def decode_text(z_text, lens):
        if cfg.text_trains_decoder:
            return model.decode(z_text, lens)
        with frozen(model.decoder):
            return model.decode(z_text, lens)

    dec_m = model.decode(torch.cat([z["m"], z["sm"]]), torch.cat([lengths, slen]))
    dec_t = decode_text(torch.cat([z["t"], z["st"]]), torch.cat([lengths, slen]))
    B = len(x)
    M, M_syn = dec_m[:B], dec_m[B:]
    T, T_syn = dec_t[:B], dec_t[B:]
    zero = x.new_zeros(())
    terms = {
        "rec_text": l1(T, x, valid),
        "rec_motion": l1(M, x, valid),
        "full": zero,
        "rec_synthetic": 0.5 * (l1(T_syn, sx, svalid) + l1(M_syn, sx, svalid)),
        "rec_connection": zero, "nat": zero,
    }
    if not cfg.synthetic:
        terms["rec_synthetic"] = terms["rec_synthetic"] * 0
    terms["emb"] = embedding_loss(stext, smotion)
    if cfg.method == "text-context":  # table 4's "text-context only": no N_cvae
        terms["emb"] = embedding_loss(text, motion) + terms["emb"]
    else:
        # N_cvae: refine and connect the text-path atoms with their (cached) neighbours
        # an atom that starts at its heel strike is decoded again at its whole length for N_cvae
        full_len = batch.get("connection_lengths", lengths.cpu()).to(dev)
        T_conn = decode_text(z["t"], full_len) if bool((full_len != lengths).any()) else T
        if not cfg.connection_trains_text:
            T_conn = T_conn.detach()
        cin, clen = connection_inputs(batch, T_conn, cache, full_len)
        conn = model.encode_connection(cin, lengths_to_valid(clen))
        (gt_win, gt_len) = (t.to(dev) for t in batch["windows"])
        C = model.decode(sample(conn, 4, rows), gt_len)
        terms["rec_connection"] = l1(C, gt_win, lengths_to_valid(gt_len))
        terms["emb"] = embedding_loss(text, motion, conn) + terms["emb"]
        if prior is not None:
            terms["nat"] = natural_loss(prior, C, lengths_to_valid(gt_len))
    terms["match"] = latent_match(motion, text) + (latent_match(smotion, stext) if cfg.synthetic else 0)
    if batch.get("full") is not None:  # whole sequences with their full description ("Ours (full)")
        fx, flen = (t.to(dev) for t in batch["full"])
        fvalid = lengths_to_valid(flen)
        ftext, fmotion = model.encode_text(batch["full_contexts"]), model.encode_motion(fx, fvalid)
        frows = batch.get("full_rows", list(range(len(fx))))
        M_full = model.decode(sample(fmotion, 6, frows), flen)
        zf = sample(ftext, 5, frows)
        T_full = decode_text(zf.detach() if cfg.loss.rec_text == 0 else zf, flen)
        terms["full"] = l1(T_full, fx, fvalid) + l1(M_full, fx, fvalid)
        terms["emb"] = terms["emb"] + embedding_loss(ftext, fmotion)
        terms["match"] = terms["match"] + latent_match(fmotion, ftext)
    terms["con"] = contrastive_loss(model.contrast, text[0][:n], stext[0], motion[0][:n], smotion[0]) \
        if cfg.synthetic else zero
    w = cfg.loss
    rec = (w.rec_text * terms["rec_text"] + w.rec_motion * terms["rec_motion"] + terms["full"]
           + w.rec_synthetic * terms["rec_synthetic"] + w.rec_connection * terms["rec_connection"])
    total = w.rec * rec + w.emb * terms["emb"] + w.nat * terms["nat"] + w.con * terms["con"] + w.match * terms["match"]
    return total, terms, T.detach()


def autoencoder_losses(model: EMS, batch, cfg: EMSConfig):
    """The warm-up phase (``autoencoder_steps``): M_enc -> M_dec on ``autoencoder_crop_seconds``
    of the atoms (whole sequences for the TEMOS-like baseline), from their start or, with
    ``autoencoder_random_crop``, from a random one (:func:`crop_sequences`), no text. A decoder learns to step
    only after several hundred such steps (a sudden drop of the loss); a text path trained
    before that pulls it to the average pose and the feet glide (docs/data.md). M_con -> M_dec
    learns the same on the connection windows (whose gait phase is aligned as the atoms').
    Cheap steps: no text, no synthetic twins. Returns (total, terms, None)."""
    dev = model.device
    l1 = path_l1(cfg.loss, model.transform, model.device)
    crop = max(1, int(round(cfg.autoencoder_crop_seconds * cfg.fps)))
    key, rows_key = ("atoms", "rows") if batch.get("atoms") is not None else ("full", "full_rows")
    rows = batch.get(rows_key) or list(range(len(batch[key][1])))
    seed = batch.get("seed", 0) if cfg.autoencoder_random_crop else None
    x, lengths = crop_sequences(*batch[key], crop, seed, batch.get("global_rows"), rows)
    x, lengths = x.to(dev), lengths.to(dev)
    valid = lengths_to_valid(lengths)
    sample = noise_sampler(batch)
    motion = model.encode_motion(x, valid)
    zero = x.new_zeros(())
    terms = {"rec_text": zero, "rec_motion": zero, "full": zero, "rec_synthetic": zero,
             "rec_connection": zero, "emb": kl_to_standard_normal(*motion), "nat": zero, "con": zero, "match": zero}
    if key == "atoms" and cfg.method == "ems" and cfg.separate_connection_encoder:  # M_con learns to step too
        wx, wlen = batch["windows"][0][:, :crop].to(dev), batch["windows"][1].clamp(max=crop).to(dev)
        wvalid = lengths_to_valid(wlen)
        conn = model.encode_connection(wx, wvalid)
        out = model.decode(torch.cat([sample(motion, 1, rows), sample(conn, 4, rows)]), torch.cat([lengths, wlen]))
        terms["rec_connection"] = l1(out[len(x):], wx, wvalid)
        terms["emb"] = terms["emb"] + kl_to_standard_normal(*conn)
        out = out[:len(x)]
    else:
        out = model.decode(sample(motion, 1, rows), lengths)
    terms["rec_motion"] = l1(out, x, valid)
    w = cfg.loss
    total = w.rec * (w.rec_motion * terms["rec_motion"] + w.rec_connection * terms["rec_connection"])
    return total + w.emb * terms["emb"], terms, None


def crop_sequences(x: torch.Tensor, lengths: torch.Tensor, crop: int, seed: int | None = None,
                   global_rows: int | None = None, rows=None):
    """The first ``crop`` frames of each padded sequence (B, T, D), or, given a ``seed``, a
    window of ``crop`` frames at a random start: every phase of a wave or a stride, not only the
    first one, so the motion autoencoder learns to draw a cycle wherever it falls rather than
    memorising each clip's opening (``autoencoder_random_crop``). The starts are drawn for all
    ``global_rows`` of the global batch and picked by ``rows``, so DDP shares crop as one process."""
    if seed is None:
        return x[:, :crop], lengths.clamp(max=crop)
    rows = list(range(len(x))) if rows is None else rows
    g = torch.Generator().manual_seed(int(seed) * 16 + 9)
    u = torch.rand(global_rows or len(x), generator=g)[rows]
    starts = (u * (lengths - crop).clamp(min=0).add(1).float()).long()
    out = torch.zeros(len(x), min(crop, x.shape[1]), x.shape[2], dtype=x.dtype)
    for k, (s, L) in enumerate(zip(starts.tolist(), lengths.tolist())):
        piece = x[k, s:min(L, s + crop)]
        out[k, :len(piece)] = piece
        out[k, 0, 1:4] = out[k, min(1, len(piece) - 1), 1:4]  # velocities of a cut start: as the next frame's
    return out, lengths.clamp(max=crop)


def text_match_losses(model: EMS, batch, cfg: EMSConfig):
    """The closing phase (``text_steps``): T_enc alone learns to cover the motion posteriors of
    its texts (``losses.latent_match``) for the atoms, their synthetic twins and the whole
    sequences, with M_enc fixed. Measured on ``small``: after the joint phase T_enc still
    lags behind the motion latents (walks backward in 5 % of seeds); 950 such steps (4 min) took
    that to 80 % and walking foot swing from 0.68x to 0.80x real. Returns (total, terms, None)."""
    dev = model.device
    zero = torch.zeros((), device=dev)
    terms = {k: zero for k in ("rec_text", "rec_motion", "full", "rec_synthetic", "rec_connection", "emb", "nat", "con")}
    match = zero
    for key, ctx in (("atoms", "contexts"), ("synthetic", "synthetic_contexts"), ("full", "full_contexts")):
        if batch.get(key) is None or not len(batch[ctx]):
            continue
        x, lengths = (t.to(dev) for t in batch[key])
        with torch.no_grad():
            motion = model.encode_motion(x, lengths_to_valid(lengths))
        match = match + latent_match(motion, model.encode_text(batch[ctx]))
    terms["match"] = match
    return match, terms, None


class TrainingStep(torch.nn.Module):
    """The model with its loss as ``forward``, so that PyTorch DDP can wrap it."""

    def __init__(self, model: EMS, cfg: EMSConfig, prior: TransitionPrior | None):
        super().__init__()
        self.model, self.cfg, self.prior = model, cfg, prior

    def forward(self, batch, cache=None, phase: str = "ems"):
        if phase == "autoencoder":
            return autoencoder_losses(self.model, batch, self.cfg)
        if phase == "text":
            return text_match_losses(self.model, batch, self.cfg)
        if self.cfg.method in ("temos", "teach"):
            from .baselines import teach_losses, temos_losses

            losses = temos_losses if self.cfg.method == "temos" else teach_losses
            return losses(self.model, batch, self.cfg, noise_sampler(batch))
        return compute_losses(self.model, batch, self.cfg, self.prior, cache)


def update_cache(cache: MotionCache, batch, text_out: torch.Tensor, P: int) -> None:
    """Offer each atom's generated first / last P frames to the motion cache (section 3.2)."""
    x, lengths = batch["atoms"]
    for k in range(batch["n_atoms"]):
        D = int(lengths[k])
        if D < P or P == 0:
            continue
        key = batch["keys"][k]
        cache.offer(key, "tail", text_out[k, D - P:D].cpu(), x[k, D - P:D])
        if batch["head_ok"][k]:
            cache.offer(key, "head", text_out[k, :P].cpu(), x[k, :P])


# ----------------------------------------------------------------------------- checkpoints

def save_training_state(out: Path, optimizer, step: int, rng: np.random.Generator, extra: dict) -> None:
    from safetensors.torch import save

    from .io import atomic_write_bytes

    tensors, meta = {}, {"step": step, "rng": rng.bit_generator.state, "torch_rng": None, **extra}
    opt = optimizer.state_dict()
    for pid, st in opt["state"].items():
        for name, value in st.items():
            tensors[f"{pid}.{name}"] = value.detach().cpu().reshape(-1) if value.ndim == 0 else value.detach().cpu()
    meta["param_groups"] = opt["param_groups"]
    meta["torch_rng"] = torch.get_rng_state().tolist()
    atomic_write_bytes(out / "training_state.safetensors", save(tensors) if tensors else save({"empty": torch.zeros(1)}))
    atomic_write_bytes(out / "training_state.json", json.dumps(meta).encode())


def load_training_state(out: Path, optimizer) -> tuple[int, dict]:
    from safetensors.torch import load_file

    meta = json.loads((out / "training_state.json").read_text())
    tensors = load_file(str(out / "training_state.safetensors"))
    state: dict = {}
    for key, value in tensors.items():
        if key == "empty":
            continue
        pid, name = key.split(".", 1)
        state.setdefault(int(pid), {})[name] = value.reshape(()) if name == "step" else value
    optimizer.load_state_dict({"state": state, "param_groups": meta["param_groups"]})
    torch.set_rng_state(torch.tensor(meta["torch_rng"], dtype=torch.uint8))
    return int(meta["step"]), meta


# ----------------------------------------------------------------------------- the prior

def train_prior(cfg: EMSConfig, prepared, transform: FeatureTransform, names: list[str], out: Path | None = None,
                progress: bool = True) -> TransitionPrior:
    """Pretrain the transition prior of the natural loss on real training clips (then frozen)."""
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    prior = TransitionPrior(len(transform.mean), cfg.prior_latent, cfg.prior_width)
    opt = torch.optim.AdamW(prior.parameters(), lr=1e-3)
    clips = [transform.normalize(prepared.clip_features(n)) for n in names]
    clips = [c for c in clips if len(c) >= 8]
    from tqdm import tqdm

    bar = tqdm(range(cfg.prior_steps), desc="prior", disable=not progress or None, mininterval=1.0)
    for step in bar:
        batch = []
        for k in rng.integers(len(clips), size=64):
            c = clips[k]
            s = int(rng.integers(1, max(2, len(c) - 24)))  # frame 0's velocities are 0 by definition
            batch.append(torch.as_tensor(c[s:s + 24], dtype=torch.float32))
        L = torch.tensor([len(b) for b in batch])
        xb = torch.nn.utils.rnn.pad_sequence(batch, batch_first=True)
        loss = prior.training_loss(xb, lengths_to_valid(L))
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % 50 == 0:
            bar.set_postfix(loss=f"{loss.item():.4f}")
    prior.eval()
    for p in prior.parameters():
        p.requires_grad_(False)
    if out is not None:
        save_prior(prior, out, cfg)
    return prior


def save_prior(prior: TransitionPrior, folder: Path, cfg: EMSConfig) -> None:
    from safetensors.torch import save

    from .io import atomic_write_bytes

    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(folder / "prior.safetensors", save({k: v.contiguous() for k, v in prior.state_dict().items()}))
    meta = {"model": "transition-prior", "features": prior.decoder[-1].out_features,
            "latent": prior.latent, "width": prior.prior[0].out_features}
    atomic_write_bytes(folder / "prior.json", json.dumps(meta).encode())


def load_prior(folder) -> TransitionPrior:
    from safetensors.torch import load_file

    folder = Path(folder)
    if not (folder / "prior.json").is_file():
        raise EmsError(f"{folder} has no prior.json: train a prior with `ems train-prior` first")
    meta = json.loads((folder / "prior.json").read_text())
    prior = TransitionPrior(meta["features"], meta["latent"], meta["width"])
    prior.load_state_dict(load_file(str(folder / "prior.safetensors")))
    prior.eval()
    for p in prior.parameters():
        p.requires_grad_(False)
    return prior


# ----------------------------------------------------------------------------- the loop

def _ddp():
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not torch.distributed.is_initialized():
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        torch.distributed.init_process_group(backend)
    rank = torch.distributed.get_rank() if world > 1 else 0
    return world, rank


def phase_of(cfg: EMSConfig, step: int) -> str:
    """"autoencoder" for the first ``autoencoder_steps``, "text" for the last ``text_steps``,
    "ems" (all of eq. 3) in between. The TEACH-like baseline has no text phase (its T_enc also reads past frames): its last
    ``text_steps`` are joint steps."""
    if step < cfg.autoencoder_steps:
        return "autoencoder"
    return "text" if step >= cfg.steps - _text_steps(cfg) else "ems"


def _text_steps(cfg: EMSConfig) -> int:
    return 0 if cfg.method == "teach" else cfg.text_steps


def learning_rate(cfg: EMSConfig, step: int) -> float:
    """Linear warm-up, then cosine decay to 10 % of the peak; the motion-autoencoder warm-up
    (``autoencoder_steps``), the joint phase and the closing text phase (``text_steps``) each
    get their own such schedule."""
    phase = phase_of(cfg, step)
    start, end, lr = {"autoencoder": (0, cfg.autoencoder_steps, cfg.autoencoder_lr or cfg.lr),
                      "ems": (cfg.autoencoder_steps, cfg.steps - _text_steps(cfg), cfg.lr),
                      "text": (cfg.steps - _text_steps(cfg), cfg.steps, cfg.text_lr or cfg.lr)}[phase]
    step, span = step - start, max(1, end - start)
    warm = min(cfg.warmup_steps, max(1, span // 4))
    if step < warm:
        return lr * (step + 1) / warm
    t = (step - warm) / max(1, span - warm)
    return lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(1.0, t))))


def train(cfg: EMSConfig, data_dir=None, out="runs/ems", *, resume: bool = False, prior_dir=None,
          cache_dir=None, progress: bool = True, device: str | None = None, stop_after: int | None = None) -> EMS:
    """Train (or resume) an EMS model; returns it. ``stop_after`` ends early (for tests)."""
    from tqdm import tqdm

    from .data.atoms import AtomicSamples
    from .data.bandai import BandaiNamco

    world, rank = _ddp()
    out = Path(out)
    if resume:
        if not (out / "training_state.json").is_file():
            raise EmsError(f"nothing to resume in {out}: it has no training_state.json")
        meta = json.loads((out / "training_state.json").read_text())
        cfg = EMSConfig.from_dict(meta["config"])
        data_dir = data_dir or meta.get("data_dir")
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

    dataset = BandaiNamco(data_dir, cache_dir=cache_dir)
    prepared = dataset.prepared(fps=cfg.fps, progress=progress and rank == 0)
    train_names = dataset.names(split="train")
    transform = FeatureTransform(fps=cfg.fps).fit([prepared.clip_features(n) for n in train_names])
    prepared.transform = transform
    samples = AtomicSamples(dataset, prepared, cfg, "train")
    val = AtomicSamples(dataset, prepared, cfg, "val", count=max(8, cfg.train_sequences // 20))

    prior = None
    if cfg.loss.nat > 0 and cfg.method == "ems":  # only EMS's connection output meets the natural loss
        if prior_dir is None and (out / "prior" / "prior.json").is_file():
            prior_dir = out / "prior"
        if prior_dir is not None:
            prior = load_prior(prior_dir)
        else:
            if rank == 0:
                train_prior(cfg, prepared, transform, train_names, out / "prior", progress)
            if world > 1:
                torch.distributed.barrier()
            prior = load_prior(out / "prior")
        prior.to(device)

    torch.manual_seed(cfg.seed)  # the initial weights depend on the seed alone
    model = EMS(cfg, transform).to(device)
    model.text_features.persistent = False  # the synthetic texts of training stay out of the disk cache
    optimizer = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    step, rng = 0, np.random.default_rng(cfg.seed)
    if resume:
        loaded = EMS.from_pretrained(out / "checkpoint", device)
        model.load_state_dict(loaded.state_dict())
        step, meta = load_training_state(out, optimizer)
        rng.bit_generator.state = meta["rng"]
    net = TrainingStep(model, cfg, prior)
    if world > 1:  # gradients are averaged across processes during backward
        net = torch.nn.parallel.DistributedDataParallel(net, find_unused_parameters=True)
    cache = MotionCache(cfg.cache_threshold)
    log_path = out / "train_log.jsonl"
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    val_batch = val.batch(min(64, 4 * cfg.batch_size), np.random.default_rng(1234))

    def checkpoint(at_step: int):
        if rank != 0:
            return
        extra = {"training": {"step": at_step, "data_dir": str(dataset.root), "wall_seconds": round(
            time.perf_counter() - started + (meta.get("wall_seconds", 0) if resume else 0), 1)}}
        model.save_pretrained(out / "checkpoint", extra=extra)
        save_training_state(out, optimizer, at_step, rng, {"config": cfg.to_dict(), "data_dir": str(dataset.root),
                                                          "wall_seconds": extra["training"]["wall_seconds"]})

    bar = tqdm(total=cfg.steps, initial=step, desc=f"train {cfg.name}", disable=not progress or rank or None,
               mininterval=1.0)
    while step < cfg.steps:
        model.train()
        for g in optimizer.param_groups:
            g["lr"] = learning_rate(cfg, step)
        batch = samples.full_batch(cfg.batch_size, rng) if cfg.method == "temos" else samples.batch(cfg.batch_size, rng)
        batch["seed"] = cfg.seed * 1_000_003 + step
        if world > 1:
            batch = _shard(batch, rank, world)
        phase = phase_of(cfg, step)  # motion autoencoder first, then all of eq. 3, then T_enc alone
        total, terms, text_out = net(batch, cache, phase=phase)
        optimizer.zero_grad(set_to_none=True)
        total.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        optimizer.step()
        if text_out is not None and cfg.method == "ems":
            update_cache(cache, batch, text_out, cfg.window)
        step += 1
        record = {"step": step, "phase": phase, "loss": float(total.detach()), **{k: float(v.detach()) for k, v in terms.items()},
                  "lr": learning_rate(cfg, step - 1), "cache_generated": round(cache.generated_fraction(), 3),
                  **{f"cache_{k}": v for k, v in cache.counts.items()}}
        if step % cfg.eval_every == 0 or step == cfg.steps:
            record["val_rec_text"] = validate(model, val_batch, cfg, prior)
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


def _shard(batch: dict, rank: int, world: int) -> dict:
    """Rank ``rank``'s share of a global batch (atoms and whole sequences split alike)."""
    fi = list(range(len(batch["full"][1])))[rank::world] if batch["full"] is not None else []
    if batch.get("atoms") is None:  # a TEMOS-like batch: whole sequences only
        t, lens = batch["full"][0][fi], batch["full"][1][fi]
        return {**batch, "full": (t[:, :int(lens.max())], lens), "full_rows": fi,
                "full_contexts": [batch["full_contexts"][i] for i in fi]}
    ai = list(range(batch["n_atoms"]))[rank::world]

    def cut(pair, rows):
        t, lens = pair[0][rows], pair[1][rows]
        return t[:, :int(lens.max())], lens

    at = torch.tensor(ai)
    pick = lambda key, rows: [batch[key][i] for i in rows]
    return {"atoms": cut(batch["atoms"], at), "contexts": pick("contexts", ai), "n_atoms": len(ai),
            "seed": batch["seed"], "global_rows": batch["global_rows"], "rows": ai, "full_rows": fi,
            "full": cut(batch["full"], torch.tensor(fi)) if fi else None, "full_contexts": pick("full_contexts", fi),
            "windows": cut(batch["windows"], at), "window_pads": batch["window_pads"][at],
            "keys": pick("keys", ai), "head_ok": pick("head_ok", ai),
            "prev_is_ground_truth": pick("prev_is_ground_truth", ai),
            "connection_lengths": batch["connection_lengths"][at],
            "synthetic": cut(batch["synthetic"], at) if batch["synthetic"] is not None else None,
            "synthetic_contexts": pick("synthetic_contexts", ai) if batch["synthetic"] is not None else []}


@torch.no_grad()
def validate(model: EMS, batch, cfg: EMSConfig, prior=None) -> float:
    """Text-path reconstruction on a fixed validation batch, decoding z = mu."""
    model.eval()
    x, lengths = batch["atoms"]
    mu, _ = model.encode_text(batch["contexts"])
    out = model.decode(mu, lengths.to(model.device))
    model.train()
    return float(masked_smooth_l1(out.cpu(), x, lengths_to_valid(lengths)))


# ----------------------------------------------------------------------------- command line

def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m ems.train", description="Train EMS.")
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        run(args)
    except EmsError as e:
        print(f"ems: error: {e}", file=sys.stderr)
        return 2
    return 0


def run(args) -> EMS:
    if args.resume:
        return train(None, args.data_dir, args.resume, resume=True, prior_dir=args.prior, cache_dir=args.cache_dir)
    cfg = config_from_args(args)
    return train(cfg, args.data_dir, args.out or f"runs/{cfg.name}", prior_dir=args.prior, cache_dir=args.cache_dir)


if __name__ == "__main__":
    sys.exit(main())
