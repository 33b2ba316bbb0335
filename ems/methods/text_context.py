"""Table 4's "text-context only": N_avae with W_{i-1}, W_i, W_{i+1} and no N_cvae.

Trained as EMS without the connection net (no ``rec_connection``, no natural loss); consecutive
atoms are joined by a moving average over the P frames on each side of each boundary.
"""
from __future__ import annotations

import numpy as np
import torch
from scipy.ndimage import uniform_filter1d

from ..config import EMSConfig
from ..model.paths import GenerationNoise, GenerationStream
from ..text import contexts, prompt_heads
from .factorized import EMSMethod


class TextContextMethod(EMSMethod):
    name = "text-context"
    connects = False

    def networks(self, cfg: EMSConfig) -> tuple[str, ...]:
        return ("text_encoder", "motion_encoder", "decoder") + (("contrast",) if cfg.synthetic else ())

    def uses_prior(self, cfg: EMSConfig) -> bool:
        return False

    @torch.no_grad()
    def generate(self, model, texts, durations, seed, deterministic) -> np.ndarray:
        """N_avae's atoms, concatenated, then averaged over the P frames on each side of each boundary."""
        draw = GenerationNoise(seed, deterministic).draw(GenerationStream.TEXT)
        T = model.text_to_motion(contexts(prompt_heads(texts)), torch.tensor(durations, device=model.device), draw)
        feats = np.concatenate([T.frames(k).cpu().numpy() for k in range(len(durations))])
        P = max(1, model.cfg.window)
        smooth = uniform_filter1d(feats, size=2 * P + 1, axis=0, mode="nearest")
        for b in np.cumsum(durations)[:-1]:
            feats[max(0, b - P):b + P] = smooth[max(0, b - P):b + P]
        return feats
