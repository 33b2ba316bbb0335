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

from ..config import EMSConfig
from ..data.batch import TrainingBatch, pad
from ..features import PLANAR_VELOCITY, ramp
from ..losses import contrastive_loss, embedding_loss, latent_match, natural_loss, path_l1
from ..model.layers import frozen, lengths_to_valid
from ..motion_cache import MotionCache
from ..text import contexts, prompt_heads
from .base import Method, noise_sampler, sample_latent, zero_terms


class EMSMethod(Method):
    """Factorized EMS: N_avae + N_cvae, the motion cache, synthetic twins, all four losses."""

    name = "ems"
    #: N_cvae refines and connects the atoms (off: table 4's "text-context only")
    connects = True

    def networks(self, cfg: EMSConfig) -> tuple[str, ...]:
        return ("text_encoder", "motion_encoder", "connection_encoder", "decoder") + (
            ("contrast",) if cfg.synthetic else ())

    def uses_prior(self, cfg: EMSConfig) -> bool:
        return cfg.loss.nat > 0  # only N_cvae's output meets the natural loss

    # -- training ---------------------------------------------------------------------------
    def losses(self, model, batch: TrainingBatch, cfg: EMSConfig, prior=None, cache: MotionCache | None = None):
        """Every term of eq. 3 for one batch; returns (terms, the text path's output T, detached)."""
        dev = model.device
        sample = noise_sampler(batch)
        l1 = path_l1(cfg.loss, model.transform, dev, model.critic)
        rows = batch.rows
        twins, twin_texts = (batch.synthetic, batch.synthetic_contexts) if batch.synthetic is not None else \
            (batch.atoms, batch.contexts)  # table 4's "w/o synthetic data": the atoms stand in, unused
        x, lengths = batch.atoms.to(dev)
        sx, slen = twins.to(dev)
        n = batch.n_atoms
        valid, svalid = lengths_to_valid(lengths), lengths_to_valid(slen)
        text = model.encode_text(batch.contexts)
        motion = model.encode_motion(x, valid)
        stext = model.encode_text(twin_texts)
        smotion = model.encode_motion(sx, svalid)
        z = {k: sample(d, salt, rows) for salt, (k, d) in
             enumerate((("t", text), ("m", motion), ("st", stext), ("sm", smotion)))}
        if cfg.loss.rec_text == 0:  # T_enc learns from loss.match (and L_con) only, not by reconstruction
            z["t"], z["st"] = z["t"].detach(), z["st"].detach()

        def decode_text(z_text, lens):  # the text paths update M_dec unless text_trains_decoder is off
            if cfg.text_trains_decoder:
                return model.decode(z_text, lens)
            with frozen(model.decoder):
                return model.decode(z_text, lens)

        dec_m = model.decode(torch.cat([z["m"], z["sm"]]), torch.cat([lengths, slen]))
        dec_t = decode_text(torch.cat([z["t"], z["st"]]), torch.cat([lengths, slen]))
        B = len(x)
        M, M_syn = dec_m[:B], dec_m[B:]
        T, T_syn = dec_t[:B], dec_t[B:]
        terms = zero_terms(x)
        terms["rec_text"] = l1(T, x, valid)
        terms["rec_motion"] = l1(M, x, valid)
        terms["rec_synthetic"] = 0.5 * (l1(T_syn, sx, svalid) + l1(M_syn, sx, svalid))
        if not cfg.synthetic:
            terms["rec_synthetic"] = terms["rec_synthetic"] * 0
        terms["emb"] = embedding_loss(stext, smotion)
        if self.connects:  # N_cvae: refine and connect the text-path atoms with their (cached) neighbours
            # an atom that starts at its heel strike is decoded again at its whole length for N_cvae
            full_len = batch.connection_lengths.to(dev)
            T_conn = decode_text(z["t"], full_len) if bool((full_len != lengths).any()) else T
            if not cfg.connection_trains_text:
                T_conn = T_conn.detach()
            cin, clen = connection_inputs(batch, T_conn, cache, full_len)
            conn = model.encode_connection(cin, lengths_to_valid(clen))
            gt_win, gt_len = batch.windows.to(dev)
            C = model.decode(sample(conn, 4, rows), gt_len)
            terms["rec_connection"] = l1(C, gt_win, lengths_to_valid(gt_len))
            terms["emb"] = embedding_loss(text, motion, conn) + terms["emb"]
            if prior is not None:
                terms["nat"] = natural_loss(prior, C, lengths_to_valid(gt_len))
        else:  # table 4's "text-context only": no N_cvae, only the atoms' own KL terms join L_emb
            terms["emb"] = embedding_loss(text, motion) + terms["emb"]
        terms["match"] = latent_match(motion, text) + (latent_match(smotion, stext) if cfg.synthetic else 0)
        if batch.full is not None:  # whole sequences with their full description ("Ours (full)")
            fx, flen = batch.full.to(dev)
            fvalid = lengths_to_valid(flen)
            ftext, fmotion = model.encode_text(batch.full_contexts), model.encode_motion(fx, fvalid)
            frows = batch.full_rows
            M_full = model.decode(sample(fmotion, 6, frows), flen)
            zf = sample(ftext, 5, frows)
            T_full = decode_text(zf.detach() if cfg.loss.rec_text == 0 else zf, flen)
            terms["full"] = l1(T_full, fx, fvalid) + l1(M_full, fx, fvalid)
            terms["emb"] = terms["emb"] + embedding_loss(ftext, fmotion)
            terms["match"] = terms["match"] + latent_match(fmotion, ftext)
        if cfg.synthetic:
            terms["con"] = contrastive_loss(model.contrast, text[0][:n], stext[0], motion[0][:n], smotion[0])
        return terms, (T.detach() if self.connects else None)  # the motion cache serves N_cvae only

    # -- generation -------------------------------------------------------------------------
    def generate(self, model, texts, durations, seed, deterministic, noise=None) -> np.ndarray:
        """Normalised features (sum(durations), 136) of the timeline; ``noise``: (eps of the texts'
        latents, eps of the connections'), each (actions, latent), instead of drawing them from
        ``seed`` (what the constraints' latent search found, :mod:`ems.constraints.search`)."""
        mu, logvar = model.encode_text(contexts(prompt_heads(texts)))
        C, pads = self.decode_latents(model, mu, logvar, durations, seed, deterministic, noise)
        return assemble_windows([c.cpu().numpy() for c in C], pads, durations)

    def decode_latents(self, model, mu, logvar, durations, seed, deterministic, noise=None):
        """Steps 1-2 from the texts' distributions (mu, logvar): each C^i and its (P_prev, P_next),
        differentiable in ``noise`` (see :meth:`generate`)."""
        lengths = torch.tensor(durations, device=model.device)
        z = sample_latent(mu, logvar, seed, deterministic) if noise is None else mu + noise[0] * (0.5 * logvar).exp()
        out = model.decode(z, lengths)
        T = [out[k, :d] for k, d in enumerate(durations)]
        P = model.cfg.window
        none = T[0][:0]
        rows = [(T[i - 1][-P:] if i and P else none, T[i], T[i + 1][:P] if i + 1 < len(T) and P else none)
                for i in range(len(T))]
        C, pads = connect(model, rows, seed, deterministic, noise=None if noise is None else noise[1])
        if model.cfg.connection_keeps_root:
            C = [keep_action_root(c, t, pp, P, model.transform.mean, model.transform.std)
                 for c, t, (pp, _) in zip(C, T, pads)]
        return C, pads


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


def connect(model, rows, seed, deterministic, salt: int = 1, noise=None):
    """N_cvae on (previous frames, T^i, next frames) triples -> C^i and its (P_prev, P_next);
    ``noise``: the eps of the connection latents, instead of drawing them from ``seed``."""
    pads = [(len(r[0]), len(r[2])) for r in rows]
    x, lengths = pad([torch.cat(r) for r in rows], model.device)
    mu, logvar = model.encode_connection(x, lengths_to_valid(lengths))
    z = sample_latent(mu, logvar, seed, deterministic, salt) if noise is None else mu + noise * (0.5 * logvar).exp()
    C = model.decode(z, lengths)
    return [C[k, :int(lengths[k])] for k in range(len(rows))], pads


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
