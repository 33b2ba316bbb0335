"""What every method of tables 1, 2 and 4 provides, and the training phases they share.

A :class:`Method` says which networks of Figure 2 it builds (:meth:`Method.networks`), what a
training batch is (:meth:`Method.batch`), which terms of the objective it computes
(:meth:`Method.losses`, named as in :data:`ems.objective.TERMS`, on the model's paths), what it
keeps between training steps (:meth:`Method.training_state`, :meth:`Method.after_step`: EMS's
motion cache), how it turns a timeline into features (:meth:`Method.generate`) and whether it
can replace one action of a motion (:meth:`Method.edit`). The motion-autoencoder warm-up
(:func:`autoencoder_terms`) and the closing text phase (:func:`text_match_terms`) are the same
for all of them.
"""
from __future__ import annotations

import numpy as np
import torch

from ..config import EMSConfig
from ..data.batch import Padded, TrainingBatch
from ..features import VELOCITIES
from ..losses import kl_to_standard_normal, latent_match, path_l1
from ..errors import EmsError
from ..model.layers import lengths_to_valid
from ..model.paths import TrainingNoise, TrainingStream as Stream
from ..objective import TERMS, Phase, phases


def zero_terms(like: torch.Tensor) -> dict:
    """Every term of the objective, 0 (a method fills in those it computes)."""
    zero = like.new_zeros(())
    return {k: zero for k in TERMS}


def training_noise(batch: TrainingBatch) -> TrainingNoise:
    """The batch's reparameterisation noise (:class:`ems.model.paths.TrainingNoise`)."""
    return TrainingNoise(batch.seed, batch.global_rows)


class Method:
    """The interface of EMS and its baselines (see :mod:`ems.methods`)."""

    name = ""
    #: trains on whole sequences with their full description instead of atomic actions
    whole_sequences = False
    #: ends with the text phase (T_enc alone, by L_match)
    text_phase = True
    #: N_cvae refines and connects the atoms (EMS; the constraints' latent search optimises its latents too)
    connects = False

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

    def training_state(self, cfg: EMSConfig):
        """What the method keeps from one training step to the next (None: nothing)."""
        return None

    def losses(self, model, batch: TrainingBatch, cfg: EMSConfig, prior=None, state=None) -> dict:
        """The method's terms of eq. 3 for one batch (``state``: its :meth:`training_state`)."""
        raise NotImplementedError

    def phase_terms(self, phase: Phase, model, batch: TrainingBatch, cfg: EMSConfig, prior=None, state=None) -> dict:
        """The terms ``phase`` computes."""
        compute = {"autoencoder": lambda: autoencoder_terms(model, batch, cfg),
                   "text": lambda: text_match_terms(model, batch),
                   "method": lambda: self.losses(model, batch, cfg, prior, state)}[phase.losses]
        return compute()

    def after_step(self, state, batch: TrainingBatch, cfg: EMSConfig) -> None:
        """After the optimiser's step: update ``state`` from what the step's :meth:`losses` left in it."""

    def training_log(self, state) -> dict:
        """What the training log records of ``state`` each step."""
        return {}

    def generate(self, model, texts: list[str], durations: list[int], seed, deterministic: bool) -> np.ndarray:
        """Normalised features (sum(durations), 136) of atomic ``texts`` lasting ``durations`` frames."""
        raise NotImplementedError

    #: can replace one action of a generated motion, leaving the rest (:meth:`edit`)
    edits = False

    def edit(self, model, context: tuple[str, str, str], frames: int, before: torch.Tensor, after: torch.Tensor,
             seed, deterministic: bool):
        """Local editing (:func:`ems.generate.regenerate`): the new action of ``frames`` frames
        from its ``context`` (W_{i-1}, W_i, W_{i+1}), connected to the normalised frames ``before``
        and ``after`` it. Returns (its window of normalised features P_prev + frames + P_next,
        P_prev, P_next)."""
        self.require_editing()
        raise NotImplementedError

    def require_editing(self) -> None:
        """Raise the user's message if this method cannot edit (:attr:`edits`)."""
        if not self.edits:
            raise EmsError(f"local editing needs EMS's connection net; this checkpoint is the {self.name} baseline")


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
    g = TrainingNoise(seed, global_rows or len(x)).generator(Stream.AUTOENCODER_CROP)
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
    noise = training_noise(batch)
    M = model.motion_to_motion(x, lengths, noise.draw(Stream.MOTION, rows), decode=False)
    terms = zero_terms(x)
    terms["emb"] = kl_to_standard_normal(*M.distribution)
    if on_atoms and model.has_own_connection_encoder:  # M_con learns to step too
        wx, wlen = batch.windows.values[:, :crop].to(dev), batch.windows.lengths.clamp(max=crop).to(dev)
        C = model.connection(wx, wlen, noise.draw(Stream.CONNECTION, rows), decode=False)
        model.decode_together(M, C)
        terms["rec_connection"] = l1(C.decoded, wx, C.valid)
        terms["emb"] = terms["emb"] + kl_to_standard_normal(*C.distribution)
    else:
        model.decode_together(M)
    terms["rec_motion"] = l1(M.decoded, x, M.valid)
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


__all__ = ["Method", "Padded", "autoencoder_terms", "crop_sequences", "text_match_terms", "training_noise",
           "zero_terms"]
