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
from ..model.paths import GenerationNoise, GenerationStream, TrainingStream as Stream
from ..text import full_description
from .base import Method, training_noise, zero_terms


class TemosMethod(Method):
    name = "temos"
    whole_sequences = True

    def networks(self, cfg: EMSConfig) -> tuple[str, ...]:
        return ("text_encoder", "motion_encoder", "decoder")

    def batch(self, samples, size: int, rng: np.random.Generator, seed: int) -> TrainingBatch:
        return samples.full_batch(size, rng, seed)

    def losses(self, model, batch: TrainingBatch, cfg: EMSConfig, prior=None, state=None):
        """Text and motion paths on whole sequences with their full description (decoded in one batch)."""
        l1, noise, rows = path_l1(cfg.loss, model.transform, model.device, model.critic), training_noise(batch), \
            batch.full_rows
        fx, flen = batch.full.to(model.device)
        T = model.text_to_motion(batch.full_contexts, flen, noise.draw(Stream.FULL_TEXT, rows), decode=False)
        M = model.motion_to_motion(fx, flen, noise.draw(Stream.FULL_MOTION, rows), decode=False)
        model.decode_together(T, M)
        terms = zero_terms(fx)
        terms |= {"rec_text": l1(T.decoded, fx, T.valid), "rec_motion": l1(M.decoded, fx, M.valid),
                  "emb": embedding_loss(T.distribution, M.distribution),
                  "match": latent_match(M.distribution, T.distribution)}
        return terms

    @torch.no_grad()
    def generate(self, model, texts, durations, seed, deterministic) -> np.ndarray:
        """One latent for the joined description, decoded over the whole duration."""
        total = torch.tensor([int(sum(durations))], device=model.device)
        draw = GenerationNoise(seed, deterministic).draw(GenerationStream.TEXT)
        return model.text_to_motion([("", full_description(texts), "")], total, draw).decoded[0].cpu().numpy()
