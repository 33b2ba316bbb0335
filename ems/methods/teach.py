"""The TEACH-like baseline (Athanasiou et al. 2022; tables 1 and 2): each action from its own and
the previous action's text plus the previous action's last P frames (read by T_enc as extra
tokens), generated one action after the other and concatenated; no connection net.

No synthetic data, natural loss or contrastive loss, and no closing text phase (its T_enc also
reads past frames, so its last ``text_steps`` are joint steps).
"""
from __future__ import annotations

import numpy as np
import torch

from ..config import EMSConfig
from ..data.batch import TrainingBatch
from ..losses import kl_between, kl_to_standard_normal, latent_match, path_l1
from ..model.paths import GenerationNoise, GenerationStream, TrainingStream as Stream
from ..text import contexts, prompt_heads
from .base import Method, training_noise, zero_terms


def past_frames(batch: TrainingBatch, P: int):
    """The previous action's last P ground-truth frames of each atom (zeros and masked for a first action)."""
    win, pads = batch.windows.values, batch.window_pads
    n = batch.n_atoms
    past = torch.zeros(n, P, win.shape[-1])
    valid = torch.zeros(n, P, dtype=torch.bool)
    for k in range(n):
        p = min(P, int(pads[k, 0]))
        if p:
            past[k, P - p:] = win[k, int(pads[k, 0]) - p:int(pads[k, 0])]
            valid[k, P - p:] = True
    return past, valid


class TeachMethod(Method):
    name = "teach"
    text_phase = False

    def networks(self, cfg: EMSConfig) -> tuple[str, ...]:
        return ("text_encoder", "motion_encoder", "decoder", "past")

    def losses(self, model, batch: TrainingBatch, cfg: EMSConfig, prior=None, state=None):
        """Text path conditioned on (W_{i-1}, W_i) and the previous action's last P frames, and
        the motion path (decoded in one batch)."""
        l1, noise, rows = path_l1(cfg.loss, model.transform, model.device, model.critic), training_noise(batch), \
            batch.rows
        x, lengths = batch.atoms.to(model.device)
        ctx = [(prev, cur, "") for prev, cur, _ in batch.contexts]
        past, past_valid = past_frames(batch, cfg.window)
        T = model.text_to_motion(ctx, lengths, noise.draw(Stream.TEXT, rows), past=past, past_valid=past_valid,
                                 decode=False)
        M = model.motion_to_motion(x, lengths, noise.draw(Stream.MOTION, rows), decode=False)
        model.decode_together(T, M)
        text, motion = T.distribution, M.distribution
        terms = zero_terms(x)
        terms |= {"rec_text": l1(T.decoded, x, T.valid), "rec_motion": l1(M.decoded, x, M.valid),
                  "emb": kl_to_standard_normal(*text) + kl_to_standard_normal(*motion) + kl_between(*text, *motion),
                  "match": latent_match(motion, text)}
        return terms

    @torch.no_grad()
    def generate(self, model, texts, durations, seed, deterministic) -> np.ndarray:
        """One action after the other, each reading the previous one's last P generated frames."""
        P = model.cfg.window
        ctx = [(prev, cur, "") for prev, cur, _ in contexts(prompt_heads(texts))]
        noise, pieces = GenerationNoise(seed, deterministic), []
        for i, (c, D) in enumerate(zip(ctx, durations)):
            past = torch.zeros(1, P, model.decoder.out.out_features, device=model.device)
            past_valid = torch.zeros(1, P, dtype=torch.bool)
            if pieces:
                tail = pieces[-1][-P:]
                past[0, P - len(tail):], past_valid[0, P - len(tail):] = tail, True
            T = model.text_to_motion([c], torch.tensor([D], device=model.device),
                                     noise.draw(GenerationStream.TEXT + i), past=past, past_valid=past_valid)
            pieces.append(T.decoded[0])
        return torch.cat(pieces).cpu().numpy()
