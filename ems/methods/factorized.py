"""EMS itself (section 3): N_avae on each atomic action, N_cvae refining and connecting it.

Training (section 3.4, eq. 3): the four paths of Figure 2 (text and motion, for each atom and its
synthetic twin), N_cvae on ``[cached tail of i-1 | T^i | cached head of i+1]`` (the motion cache
of section 3.2, :func:`connection_inputs`), the natural loss on N_cvae's output (eq. 6-8),
L_con between each sample and its twin (eq. 9-10), and the whole sequences of the batch with
their full description ("Ours (full)").

Generation (section 3.4, inference), given atomic actions ``[(W_1, D_1), ..., (W_m, D_m)]``:

1. N_avae decodes each action from its text and its neighbours' texts,
   ``T^i = M_dec(z^t_i, D_i)`` (all actions in one batch);
2. N_cvae refines and connects each action with its neighbours' generated frames,
   ``C^i = M_dec(M_con([last P of T^{i-1} | T^i | first P of T^{i+1}]), P + D_i + P)``
   (with ``connection_keeps_root``, inside each action C^i keeps T^i's ground speed);
3. consecutive C^i overlap by 2P frames around each boundary, where they are cross-faded
   (:func:`assemble_windows`).
"""
from __future__ import annotations

import numpy as np
import torch

from dataclasses import dataclass

from ..config import EMSConfig
from ..data.batch import TrainingBatch, pad
from ..features import PLANAR_VELOCITY, ramp
from ..losses import contrastive_loss, embedding_loss, latent_match, natural_loss, path_l1
from ..model.paths import Draw, GenerationNoise, GenerationStream, PathOutput, TrainingStream as Stream
from ..motion_cache import MotionCache
from ..text import contexts, prompt_heads
from .base import Method, training_noise, zero_terms


@dataclass
class CacheState:
    """EMS's training state: the motion cache (section 3.2), and the text path's output of the
    step that is offered to it after the step (:meth:`EMSMethod.after_step`)."""

    cache: MotionCache
    offered: torch.Tensor | None = None


class EMSMethod(Method):
    """Factorized EMS: N_avae + N_cvae, the motion cache, synthetic twins, all four losses."""

    name = "ems"
    #: N_cvae refines and connects the atoms (off: table 4's "text-context only")
    connects = True

    @property
    def edits(self) -> bool:
        return self.connects

    def networks(self, cfg: EMSConfig) -> tuple[str, ...]:
        return ("text_encoder", "motion_encoder", "connection_encoder", "decoder") + (
            ("contrast",) if cfg.synthetic else ())

    def uses_prior(self, cfg: EMSConfig) -> bool:
        return cfg.loss.nat > 0  # only N_cvae's output meets the natural loss

    # -- training ---------------------------------------------------------------------------
    def training_state(self, cfg: EMSConfig) -> CacheState | None:
        return CacheState(MotionCache(cfg.cache_threshold)) if self.connects else None

    def losses(self, model, batch: TrainingBatch, cfg: EMSConfig, prior=None, state: CacheState | None = None):
        """Every term of eq. 3 for one batch, on the paths of Figure 2."""
        l1, noise, rows, n = path_l1(cfg.loss, model.transform, model.device, model.critic), training_noise(batch), \
            batch.rows, batch.n_atoms
        (x, lengths), (sx, slen), twin_texts = atoms_and_twins(batch, model.device)
        T, M, T_syn, M_syn = avae_paths(model, noise, rows, (batch.contexts, x, lengths), (twin_texts, sx, slen),
                                        cfg.loss.rec_text > 0, cfg.text_trains_decoder)
        terms = zero_terms(x)
        terms["rec_text"], terms["rec_motion"] = l1(T.decoded, x, T.valid), l1(M.decoded, x, M.valid)
        terms["rec_synthetic"] = 0.5 * (l1(T_syn.decoded, sx, T_syn.valid) + l1(M_syn.decoded, sx, M_syn.valid))
        if not cfg.synthetic:
            terms["rec_synthetic"] = terms["rec_synthetic"] * 0
        terms["emb"] = embedding_loss(T_syn.distribution, M_syn.distribution)
        if self.connects:  # N_cvae refines and connects the text path's atoms with their (cached) neighbours
            C, windows = self.connection_path(model, batch, cfg, T, noise.draw(Stream.CONNECTION, rows), state)
            terms["rec_connection"] = l1(C.decoded, windows, C.valid)
            terms["emb"] = embedding_loss(T.distribution, M.distribution, C.distribution) + terms["emb"]
            if prior is not None:
                terms["nat"] = natural_loss(prior, C.decoded, C.valid)
        else:  # table 4's "text-context only": no N_cvae, only the atoms' own KL terms join L_emb
            terms["emb"] = embedding_loss(T.distribution, M.distribution) + terms["emb"]
        terms["match"] = latent_match(M.distribution, T.distribution) + (
            latent_match(M_syn.distribution, T_syn.distribution) if cfg.synthetic else 0)
        if batch.full is not None:  # whole sequences with their full description ("Ours (full)")
            terms = add_full_sequence_terms(terms, model, batch, cfg, l1, noise)
        if cfg.synthetic:
            terms["con"] = contrastive_loss(model.contrast, T.distribution[0][:n], T_syn.distribution[0],
                                            M.distribution[0][:n], M_syn.distribution[0])
        return terms

    def connection_path(self, model, batch: TrainingBatch, cfg: EMSConfig, T: PathOutput, draw: Draw,
                        state: CacheState | None) -> tuple[PathOutput, torch.Tensor]:
        """N_cvae on ``[cached tail of i-1 | T^i | cached head of i+1]``, decoded over the
        ground-truth windows' lengths: (C, the ground-truth windows). An atom that starts at its
        heel strike is decoded again at its whole length for N_cvae. Leaves T in ``state`` for the
        motion cache (:meth:`after_step`)."""
        dev = model.device
        full_len = batch.connection_lengths.to(dev)
        T_conn = T
        if bool((full_len != T.lengths).any()):
            T_conn = PathOutput(T.distribution, full_len, latent=T.latent)
            model.decode_together(T_conn, decoder_learns=cfg.text_trains_decoder)
        T_conn = T_conn.decoded if cfg.connection_trains_text else T_conn.decoded.detach()
        cin, clen = connection_inputs(batch, T_conn, None if state is None else state.cache, full_len)
        gt_win, gt_len = batch.windows.to(dev)
        if state is not None:
            state.offered = T.decoded.detach()
        return model.connection(cin, clen, draw, decoded_lengths=gt_len), gt_win

    def after_step(self, state: CacheState | None, batch: TrainingBatch, cfg: EMSConfig) -> None:
        """Offer each atom's generated head and tail to the motion cache (section 3.2)."""
        if state is not None and state.offered is not None:
            update_cache(state.cache, batch, state.offered, cfg.window)
            state.offered = None

    def training_log(self, state: CacheState | None) -> dict:
        if state is None:
            return {}
        return {"cache_generated": round(state.cache.generated_fraction(), 3),
                **{f"cache_{k}": v for k, v in state.cache.counts.items()}}

    # -- generation -------------------------------------------------------------------------
    @staticmethod
    def draws(seed, deterministic: bool) -> tuple[Draw, Draw]:
        """Generation's draws of the text latents and of the connection latents."""
        noise = GenerationNoise(seed, deterministic)
        return noise.draw(GenerationStream.TEXT), noise.draw(GenerationStream.CONNECTION)

    def generate(self, model, texts, durations, seed, deterministic, draws: tuple[Draw, Draw] | None = None):
        """Normalised features (sum(durations), 136) of the timeline; ``draws``: the text and
        connection latents' draws instead of :meth:`draws` from ``seed`` (what the constraints'
        latent search found, :mod:`ems.constraints.search`)."""
        text = model.encode_text(contexts(prompt_heads(texts)))
        C, pads = self.connected_actions(model, text, durations, draws or self.draws(seed, deterministic))
        return assemble_windows([c.cpu().numpy() for c in C], pads, durations)

    def connected_actions(self, model, text, durations, draws: tuple[Draw, Draw]):
        """Steps 1-2 from the texts' distribution ``text`` (mu, logvar): each C^i and its
        (P_prev, P_next), differentiable in the draws' eps (see :meth:`generate`)."""
        T = model.path(text, draws[0], torch.tensor(durations, device=model.device))
        T = [T.frames(k) for k in range(len(durations))]
        P = model.cfg.window
        none = T[0][:0]
        rows = [(T[i - 1][-P:] if i and P else none, T[i], T[i + 1][:P] if i + 1 < len(T) and P else none)
                for i in range(len(T))]
        C, pads = connect(model, rows, draws[1])
        if model.cfg.connection_keeps_root:
            C = [keep_action_root(c, t, pp, P, model.transform.mean, model.transform.std)
                 for c, t, (pp, _) in zip(C, T, pads)]
        return C, pads

    # -- local editing ----------------------------------------------------------------------
    def edit(self, model, context, frames, before, after, seed, deterministic):
        """The new action from its text path, connected by N_cvae to the frames around it."""
        self.require_editing()
        text, connection = self.draws(seed, deterministic)
        T = model.text_to_motion([context], torch.tensor([frames], device=model.device), text).frames(0)
        dev = dict(dtype=T.dtype, device=T.device)
        (c,), ((pp, pn),) = connect(model, [(before.to(**dev), T, after.to(**dev))], connection)
        if model.cfg.connection_keeps_root:
            c = keep_action_root(c, T, pp, model.cfg.window, model.transform.mean, model.transform.std)
        return c, pp, pn


def atoms_and_twins(batch: TrainingBatch, device):
    """The atoms (features, lengths), their synthetic twins and the twins' texts; without synthetic
    data (table 4's "w/o synthetic data") the atoms stand in for the twins, unused."""
    twins, twin_texts = (batch.synthetic, batch.synthetic_contexts) if batch.synthetic is not None else \
        (batch.atoms, batch.contexts)
    return batch.atoms.to(device), twins.to(device), twin_texts


def avae_paths(model, noise, rows, atoms, twins, text_reconstructs: bool, text_trains_decoder: bool):
    """N_avae's four paths (Fig. 2, left): text and motion, for each atom and its synthetic twin,
    each given as (texts, features, lengths). The motion paths are decoded in one batch, the text
    paths in another; without ``text_reconstructs`` (``loss.rec_text`` 0) T_enc learns from
    ``loss.match`` and L_con only (its latents are detached), without ``text_trains_decoder`` the
    text paths do not update M_dec."""
    (texts, x, lengths), (twin_texts, sx, slen) = atoms, twins
    T = model.text_to_motion(texts, lengths, noise.draw(Stream.TEXT, rows), decode=False)
    M = model.motion_to_motion(x, lengths, noise.draw(Stream.MOTION, rows), decode=False)
    T_syn = model.text_to_motion(twin_texts, slen, noise.draw(Stream.SYNTHETIC_TEXT, rows), decode=False)
    M_syn = model.motion_to_motion(sx, slen, noise.draw(Stream.SYNTHETIC_MOTION, rows), decode=False)
    if not text_reconstructs:
        T.latent, T_syn.latent = T.latent.detach(), T_syn.latent.detach()
    model.decode_together(M, M_syn)
    model.decode_together(T, T_syn, decoder_learns=text_trains_decoder)
    return T, M, T_syn, M_syn


def add_full_sequence_terms(terms: dict, model, batch: TrainingBatch, cfg: EMSConfig, l1, noise) -> dict:
    """The whole sequences of the batch with their full description ("Ours (full)"): both paths'
    reconstruction (``full``), their KL terms (L_emb) and L_match."""
    fx, flen = batch.full.to(model.device)
    frows = batch.full_rows
    T = model.text_to_motion(batch.full_contexts, flen, noise.draw(Stream.FULL_TEXT, frows), decode=False)
    M = model.motion_to_motion(fx, flen, noise.draw(Stream.FULL_MOTION, frows))
    if cfg.loss.rec_text == 0:
        T.latent = T.latent.detach()
    model.decode_together(T, decoder_learns=cfg.text_trains_decoder)
    terms["full"] = l1(T.decoded, fx, T.valid) + l1(M.decoded, fx, M.valid)
    terms["emb"] = terms["emb"] + embedding_loss(T.distribution, M.distribution)
    terms["match"] = terms["match"] + latent_match(M.distribution, T.distribution)
    return terms


def connection_inputs(batch: TrainingBatch, text_out: torch.Tensor, cache: MotionCache | None, atom_len):
    """N_cvae inputs [tail of i-1 | T^i | head of i+1] (neighbours from the motion cache, or the
    ground truth where the cache has none yet or the window's "before" is real frames) and
    their lengths, for the atoms of a batch (``atom_len``: frames of T^i to use)."""
    win, win_len = batch.windows
    rows = []
    for k in range(batch.n_atoms):
        p_prev, p_next = int(batch.window_pads[k, 0]), int(batch.window_pads[k, 1])
        gt = win[k, :win_len[k]]
        s, i = batch.keys[k]
        real_prev = cache is None or not p_prev or batch.prev_is_ground_truth[k]
        prev = gt[:p_prev] if real_prev else cache.get((s, i - 1), "tail", gt[:p_prev])
        nxt = gt[len(gt) - p_next:] if cache is None or not p_next else cache.get((s, i + 1), "head", gt[len(gt) - p_next:])
        rows.append(torch.cat([prev.to(text_out.device), text_out[k, :atom_len[k]], nxt.to(text_out.device)]))
    return pad(rows, text_out.device)


def update_cache(cache: MotionCache, batch: TrainingBatch, text_out: torch.Tensor, P: int) -> None:
    """Offer each atom's generated first / last P frames to the motion cache (section 3.2)."""
    x, lengths = batch.atoms
    for k in range(batch.n_atoms):
        D = int(lengths[k])
        if D < P or P == 0:
            continue
        key = batch.keys[k]
        cache.offer(key, "tail", text_out[k, D - P:D].cpu(), x[k, D - P:D])
        if batch.head_ok[k]:
            cache.offer(key, "head", text_out[k, :P].cpu(), x[k, :P])


def connect(model, rows, draw: Draw):
    """N_cvae on (previous frames, T^i, next frames) triples -> C^i and its (P_prev, P_next)."""
    pads = [(len(r[0]), len(r[2])) for r in rows]
    x, lengths = pad([torch.cat(r) for r in rows], model.device)
    C = model.connection(x, lengths, draw)
    return [C.frames(k) for k in range(len(rows))], pads


def keep_action_root(c: torch.Tensor, t: torch.Tensor, pp: int, P: int, mean, std) -> torch.Tensor:
    """C^i (normalised features) with the ground speed of T^i inside the action
    (``connection_keeps_root``): C^i's planar root velocity scaled so that its mean speed over
    the action is T^i's (by at most 2x either way). N_cvae keeps the direction, the stride
    pattern and the transitions it refines; the action keeps the speed its text gave it. Full
    weight from P frames after the action's start to P frames before its end, ramping to C^i's
    own over those P frames; the windows on either side stay C^i's. Not in the paper: its N_cvae
    re-decodes the whole action, and a decoded run comes back slower (docs/model.md).
    ``mean`` / ``std``: the features' normalisation (the velocities are scaled in m/s)."""
    d, v = len(t), PLANAR_VELOCITY
    mean = torch.as_tensor(mean, dtype=c.dtype, device=c.device)[v]
    std = torch.as_tensor(std, dtype=c.dtype, device=c.device)[v]
    vc = c[pp:pp + d, v] * std + mean
    vt = t[:, v] * std + mean
    scale = (vt.norm(dim=-1).mean() / vc.norm(dim=-1).mean().clamp(min=1e-3)).clamp(0.5, 2.0)
    k = torch.arange(d, device=c.device, dtype=c.dtype)
    alpha = torch.clamp(torch.minimum(k + 1, d - k) / (max(P, 1) + 1), max=1.0)[:, None]
    out = c.clone()
    out[pp:pp + d, v] = (vc * (1 + alpha * (scale - 1)) - mean) / std
    return out


def window_weights(pads, durations: list[int]) -> list[np.ndarray]:
    """Each C^i's cross-fade weight per frame (:func:`assemble_windows`)."""
    out = []
    for (pp, pn), d in zip(pads, durations):
        w = np.ones(pp + d + pn)
        if pp:
            w[:2 * pp] = ramp(2 * pp)[: len(w[:2 * pp])]
        if pn:
            tail = w[max(0, len(w) - 2 * pn):]
            tail[:] = np.minimum(tail, (1 - ramp(2 * pn))[-len(tail):])
        out.append(w)
    return out


def assemble_windows(pieces: list[np.ndarray], pads, durations: list[int]) -> np.ndarray:
    """Cross-fade connection outputs C^i (P_prev + D_i + P_next frames each) into one sequence
    of sum(D_i) frames: around each boundary the two windows overlap by P_prev + P_next frames.
    ``pieces`` may be torch tensors (the latent search differentiates through this)."""
    total = sum(durations)
    starts = np.concatenate([[0], np.cumsum(durations)[:-1]])
    weights = window_weights(pads, durations)
    if isinstance(pieces[0], torch.Tensor):
        full = torch.zeros(total, dtype=pieces[0].dtype, device=pieces[0].device)
        rows = []
        for c, w, (pp, _), s in zip(pieces, weights, pads, starts):
            wt = torch.as_tensor(w, dtype=c.dtype, device=c.device)
            lo = int(s) - pp
            rows.append(torch.nn.functional.pad(wt[:, None] * c, (0, 0, lo, total - lo - len(c))))
            full = full + torch.nn.functional.pad(wt, (lo, total - lo - len(c)))
        return torch.stack(rows).sum(0) / full.clamp(min=1e-8)[:, None]
    out = np.zeros((total, pieces[0].shape[1]))
    weight = np.zeros(total)
    for c, w, (pp, pn), s, d in zip(pieces, weights, pads, starts, durations):
        lo, hi = s - pp, s + d + pn
        out[lo:hi] += w[:, None] * c
        weight[lo:hi] += w
    return out / np.maximum(weight, 1e-8)[:, None]
