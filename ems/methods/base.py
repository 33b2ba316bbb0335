"""What every method of tables 1, 2 and 4 provides, and the training phases they share.

A :class:`Method` says which networks of Figure 2 it builds (:meth:`Method.networks`), what a
training batch is (:meth:`Method.batch`), which terms of the objective it computes
(:meth:`Method.losses`, named as in :data:`ems.objective.TERMS`) and how it turns a timeline into
features (:meth:`Method.generate`). The motion-autoencoder warm-up (:func:`autoencoder_terms`)
and the closing text phase (:func:`text_match_terms`) are the same for all of them.
"""
from __future__ import annotations

import numpy as np
import torch

from ..config import EMSConfig
from ..data.batch import Padded, TrainingBatch
from ..features import VELOCITIES
from ..losses import kl_to_standard_normal, latent_match, path_l1
from ..model.layers import lengths_to_valid
from ..objective import TERMS, Phase, phases


def zero_terms(like: torch.Tensor) -> dict:
    """Every term of the objective, 0 (a method fills in those it computes)."""
    zero = like.new_zeros(())
    return {k: zero for k in TERMS}


def noise_sampler(batch: TrainingBatch):
    """Reparameterisation noise fixed per row of the *global* batch (seeded by the step), so that
    N DDP processes draw exactly the noise one process would. ``sample(dist, salt, rows)``: one
    stream per path (``salt``), picked by each row's place in the global batch."""
    seed = int(batch.seed)

    def sample(dist, salt: int, rows):
        mu, logvar = dist
        g = torch.Generator().manual_seed(seed * 16 + salt)
        eps = torch.randn(batch.global_rows, mu.shape[-1], generator=g)[rows]
        return mu + eps.to(mu.device, mu.dtype) * (0.5 * logvar).exp()

    return sample


def latent_noise(shape, seed, deterministic: bool, salt: int = 0, device=None) -> torch.Tensor:
    """The eps of :func:`sample_latent` (0 if ``deterministic``): drawn from ``seed`` and ``salt``."""
    if deterministic:
        return torch.zeros(shape, device=device)
    g = torch.Generator(device="cpu").manual_seed(int(seed or 0) * 1_000_003 + salt)
    return torch.randn(shape, generator=g).to(device)


def sample_latent(mu, logvar, seed, deterministic: bool, salt: int = 0):
    """Generation's reparameterisation z = mu + sigma * eps, with eps drawn from ``seed`` and
    ``salt`` (0: text latents, 1: connection latents); z = mu if ``deterministic``."""
    if deterministic:
        return mu
    return mu + latent_noise(mu.shape, seed, False, salt, mu.device) * (0.5 * logvar).exp()


class Method:
    """The interface of EMS and its baselines (see :mod:`ems.methods`)."""

    name = ""
    #: trains on whole sequences with their full description instead of atomic actions
    whole_sequences = False
    #: ends with the text phase (T_enc alone, by L_match)
    text_phase = True

    def networks(self, cfg: EMSConfig) -> tuple[str, ...]:
        """The networks of :data:`ems.objective.NETWORKS` this method builds."""
        raise NotImplementedError

    def phases(self, cfg: EMSConfig) -> list[Phase]:
        return phases(cfg, self.text_phase)

    def uses_prior(self, cfg: EMSConfig) -> bool:
        """Does training need the frozen transition prior (the natural loss)?"""
        return False

    def batch(self, samples, size: int, rng: np.random.Generator, seed: int) -> TrainingBatch:
        """One global training batch from :class:`ems.data.atoms.AtomicSamples`."""
        return samples.batch(size, rng, seed)

    def losses(self, model, batch: TrainingBatch, cfg: EMSConfig, prior=None, cache=None):
        """The method's terms of eq. 3: (terms, the text path's output for the motion cache or None)."""
        raise NotImplementedError

    def phase_terms(self, phase: Phase, model, batch: TrainingBatch, cfg: EMSConfig, prior=None, cache=None):
        """The terms ``phase`` computes: (terms, text-path output or None)."""
        compute = {"autoencoder": lambda: (autoencoder_terms(model, batch, cfg), None),
                   "text": lambda: (text_match_terms(model, batch), None),
                   "method": lambda: self.losses(model, batch, cfg, prior, cache)}[phase.losses]
        return compute()

    def generate(self, model, texts: list[str], durations: list[int], seed, deterministic: bool) -> np.ndarray:
        """Normalised features (sum(durations), 136) of atomic ``texts`` lasting ``durations`` frames."""
        raise NotImplementedError


# ----------------------------------------------------------------------------- the shared phases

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
        out[k, 0, VELOCITIES] = out[k, min(1, len(piece) - 1), VELOCITIES]  # a cut start is already moving
    return out, lengths.clamp(max=crop)


def autoencoder_terms(model, batch: TrainingBatch, cfg: EMSConfig) -> dict:
    """The warm-up phase (``autoencoder_steps``): M_enc -> M_dec on ``autoencoder_crop_seconds``
    of the atoms (of the whole sequences in a whole-sequence batch), from their start or, with
    ``autoencoder_random_crop``, from a random one (:func:`crop_sequences`), no text. A decoder
    learns to step only after several hundred such steps; a text path trained before that pulls
    it to the average pose and the feet glide (docs/training.md). Where the model has its own
    M_con, M_con -> M_dec learns the same on the connection windows (whose gait phase is aligned
    as the atoms'). Cheap steps: no text, no synthetic twins."""
    dev = model.device
    l1 = path_l1(cfg.loss, model.transform, dev, model.critic)
    crop = max(1, int(round(cfg.autoencoder_crop_seconds * cfg.fps)))
    on_atoms = batch.atoms is not None
    source, rows = (batch.atoms, batch.rows) if on_atoms else (batch.full, batch.full_rows)
    seed = batch.seed if cfg.autoencoder_random_crop else None
    x, lengths = crop_sequences(*source, crop, seed, batch.global_rows, rows)
    x, lengths = x.to(dev), lengths.to(dev)
    valid = lengths_to_valid(lengths)
    sample = noise_sampler(batch)
    motion = model.encode_motion(x, valid)
    terms = zero_terms(x)
    terms["emb"] = kl_to_standard_normal(*motion)
    if on_atoms and model.has_own_connection_encoder:  # M_con learns to step too
        wx, wlen = batch.windows.values[:, :crop].to(dev), batch.windows.lengths.clamp(max=crop).to(dev)
        wvalid = lengths_to_valid(wlen)
        conn = model.encode_connection(wx, wvalid)
        out = model.decode(torch.cat([sample(motion, 1, rows), sample(conn, 4, rows)]), torch.cat([lengths, wlen]))
        terms["rec_connection"] = l1(out[len(x):], wx, wvalid)
        terms["emb"] = terms["emb"] + kl_to_standard_normal(*conn)
        out = out[:len(x)]
    else:
        out = model.decode(sample(motion, 1, rows), lengths)
    terms["rec_motion"] = l1(out, x, valid)
    return terms


def text_match_terms(model, batch: TrainingBatch) -> dict:
    """The closing phase (``text_steps``): T_enc alone learns to cover the motion posteriors of
    its texts (:func:`ems.losses.latent_match`) for the atoms, their synthetic twins and the whole
    sequences, with M_enc fixed (docs/training.md has why and what it measured)."""
    dev = model.device
    terms = zero_terms(torch.zeros((), device=dev))
    match = terms["match"]
    for motions, texts in ((batch.atoms, batch.contexts), (batch.synthetic, batch.synthetic_contexts),
                           (batch.full, batch.full_contexts)):
        if motions is None or not len(texts):
            continue
        x, lengths = motions.to(dev)
        with torch.no_grad():
            motion = model.encode_motion(x, lengths_to_valid(lengths))
        match = match + latent_match(motion, model.encode_text(texts))
    terms["match"] = match
    return terms


__all__ = ["Method", "Padded", "autoencoder_terms", "crop_sequences", "noise_sampler", "sample_latent",
           "text_match_terms", "zero_terms"]
