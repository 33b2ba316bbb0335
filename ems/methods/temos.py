"""The TEMOS-like baseline (Petrovich et al. 2022; tables 1 and 2): the whole description -> one
latent -> the whole sequence.

Trained on whole training sequences with their full description (text and motion paths, L_rec
and the KL terms of L_emb, and L_match); a timeline is generated as its joined description over
its total duration (cut into segments only for the evaluation). No synthetic data, natural loss
or contrastive loss: those belong to EMS.
"""
from __future__ import annotations

import numpy as np
import torch

from ..config import EMSConfig
from ..data.batch import TrainingBatch
from ..losses import embedding_loss, latent_match, path_l1
from ..model.layers import lengths_to_valid
from ..text import full_description
from .base import Method, noise_sampler, sample_latent, zero_terms


class TemosMethod(Method):
    name = "temos"
    whole_sequences = True

    def networks(self, cfg: EMSConfig) -> tuple[str, ...]:
        return ("text_encoder", "motion_encoder", "decoder")

    def batch(self, samples, size: int, rng: np.random.Generator, seed: int) -> TrainingBatch:
        return samples.full_batch(size, rng, seed)

    def losses(self, model, batch: TrainingBatch, cfg: EMSConfig, prior=None, cache=None):
        """Text and motion paths on whole sequences with their full description."""
        dev = model.device
        l1 = path_l1(cfg.loss, model.transform, dev, model.critic)
        sample = noise_sampler(batch)
        fx, flen = batch.full.to(dev)
        fvalid = lengths_to_valid(flen)
        rows = batch.full_rows
        text, motion = model.encode_text(batch.full_contexts), model.encode_motion(fx, fvalid)
        out = model.decode(torch.cat([sample(text, 5, rows), sample(motion, 6, rows)]), torch.cat([flen, flen]))
        B = len(fx)
        terms = zero_terms(fx)
        terms |= {"rec_text": l1(out[:B], fx, fvalid), "rec_motion": l1(out[B:], fx, fvalid),
                  "emb": embedding_loss(text, motion), "match": latent_match(motion, text)}
        return terms, None

    @torch.no_grad()
    def generate(self, model, texts, durations, seed, deterministic) -> np.ndarray:
        """One latent for the joined description, decoded over the whole duration."""
        mu, logvar = model.encode_text([("", full_description(texts), "")])
        total = int(sum(durations))
        out = model.decode(sample_latent(mu, logvar, seed, deterministic), torch.tensor([total], device=model.device))
        return out[0].cpu().numpy()
