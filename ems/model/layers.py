"""Transformer pieces of Figure 2: distribution-token encoders and the duration-aware decoder.

* :class:`DistributionEncoder` (T_enc, M_enc, M_con): inputs are projected to the model width,
  two learnable *distribution tokens* are prepended (as in TEMOS / ACTOR), a transformer
  encoder reads everything with sinusoidal positions and a padding mask, and the two tokens'
  outputs become mu and log sigma^2 of the latent Gaussian.
* :class:`MotionDecoder` (M_dec, eq. 1-2): ``M_dec(z, D)``: one query per output frame made of
  sinusoidal encodings of the frame index and of its phase t / D within the duration, plus z;
  a transformer encoder with a padding mask turns them into per-frame features.
"""
from __future__ import annotations

import math
from contextlib import contextmanager

import torch
from torch import nn

from ..config import MODEL_FPS


def sinusoidal(positions: torch.Tensor, width: int) -> torch.Tensor:
    """Sinusoidal encodings (..., width) of (fractional) positions (...)."""
    half = width // 2
    freq = torch.exp(-math.log(10_000.0) * torch.arange(half, device=positions.device) / half)
    angle = positions[..., None].float() * freq
    return torch.cat([torch.sin(angle), torch.cos(angle)], -1)


def lengths_to_valid(lengths: torch.Tensor, T: int | None = None) -> torch.Tensor:
    """(B,) lengths -> (B, T) bool, True on real frames."""
    T = int(lengths.max()) if T is None else T
    return torch.arange(T, device=lengths.device)[None] < lengths[:, None]


@contextmanager
def frozen(module: nn.Module):
    """Run ``module`` without updating its weights (gradients still reach its inputs)."""
    flags = [p.requires_grad for p in module.parameters()]
    for p in module.parameters():
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p, f in zip(module.parameters(), flags):
            p.requires_grad_(f)


def _encoder(width, layers, heads, ffn, dropout) -> nn.TransformerEncoder:
    layer = nn.TransformerEncoderLayer(width, heads, ffn, dropout, activation="gelu",
                                       batch_first=True, norm_first=True)
    return nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)


class DistributionEncoder(nn.Module):
    """Sequence (B, T, in_dim) with a padding mask -> (mu, logvar), each (B, latent)."""

    def __init__(self, in_dim: int, width: int, layers: int, heads: int, ffn: int, dropout: float,
                 latent: int, segments: int = 1):
        super().__init__()
        self.proj = nn.Linear(in_dim, width)
        self.tokens = nn.Parameter(torch.randn(2, width) * 0.02)
        self.segment = nn.Embedding(segments, width) if segments > 1 else None
        self.encoder = _encoder(width, layers, heads, ffn, dropout)
        self.norm = nn.LayerNorm(width)
        self.mu, self.logvar = nn.Linear(width, latent), nn.Linear(width, latent)
        self.width = width

    def forward(self, x: torch.Tensor, valid: torch.Tensor, segment: torch.Tensor | None = None,
                extra: torch.Tensor | None = None, extra_valid: torch.Tensor | None = None):
        """``extra``: tokens already at the model width (B, E, width) read after the inputs
        (the TEACH-like baseline's past frames), with their own positions and mask."""
        B, T, _ = x.shape
        h = self.proj(x) + sinusoidal(torch.arange(T, device=x.device), self.width)
        if self.segment is not None and segment is not None:
            h = h + self.segment(segment)
        keep = valid
        if extra is not None:
            h = torch.cat([h, extra + sinusoidal(torch.arange(extra.shape[1], device=x.device), self.width)], 1)
            keep = torch.cat([valid, extra_valid], 1)
        h = torch.cat([self.tokens.expand(B, 2, self.width), h], 1)
        keep = torch.cat([torch.ones(B, 2, dtype=torch.bool, device=x.device), keep], 1)
        h = self.norm(self.encoder(h, src_key_padding_mask=~keep))
        return self.mu(h[:, 0]), self.logvar(h[:, 1]).clamp(-12.0, 6.0)


class MotionDecoder(nn.Module):
    """``M_dec(z, D)``: latent (B, latent) and durations (B,) in frames -> (B, max D, out_dim).

    ``memory_tokens`` K: z becomes K tokens that every frame query attends to (the first is
    also added to each query); K = 1 is TEMOS's single latent token.

    ``oscillators`` N (not in the paper): N sine / cosine pairs of the time in seconds, at
    frequencies spaced evenly in log from 0.25 to 4 Hz (``fps`` converts frames to seconds),
    each pair scaled by two numbers computed from z and its frequency tuned by z within
    ``tuning`` in log (0.1: +-10 %; with N = 16 neighbouring oscillators are 20 % apart), are added to the queries. A wave swings at
    1-2.5 Hz and a stride at 1-1.5 Hz: with these, z sets the amplitude and phase of a swing
    directly (a sin + b cos), where the frame index's encodings alone (1 rad / frame at most,
    2 Hz at 12.5 fps) make the decoder build it out of nonlinearities, and it learns a smooth
    average instead."""

    def __init__(self, out_dim: int, width: int, layers: int, heads: int, ffn: int, dropout: float,
                 latent: int, memory_tokens: int = 1, oscillators: int = 0, fps: float = MODEL_FPS,
                 tuning: float = 0.1):
        super().__init__()
        self.tuning = tuning
        if oscillators:
            hz = torch.logspace(math.log10(0.25), math.log10(4.0), oscillators)
            self.register_buffer("omega", 2 * math.pi * hz / fps, persistent=False)  # rad / frame
            self.oscillator_gain = nn.Linear(latent, 2 * oscillators)
            self.oscillator_tune = nn.Linear(latent, oscillators)
            self.oscillator_out = nn.Linear(2 * oscillators, width)
        else:
            self.omega = None
        self.z_in = nn.Linear(latent, width)
        self.z_memory = nn.Linear(latent, (memory_tokens - 1) * width) if memory_tokens > 1 else None
        self.phase = nn.Linear(16, width)
        self.encoder = _encoder(width, layers, heads, ffn, dropout)
        self.norm = nn.LayerNorm(width)
        self.out = nn.Linear(width, out_dim)
        self.width = width

    def forward(self, z: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        T = int(lengths.max())
        valid = lengths_to_valid(lengths, T)
        t = torch.arange(T, device=z.device)
        phase = (t[None].float() / lengths[:, None].clamp(min=1).float()).clamp(max=1.0)  # t / D
        zq = self.z_in(z)
        q = sinusoidal(t, self.width)[None] + self.phase(sinusoidal(phase * 50.0, 16)) + zq[:, None]
        if self.omega is not None:
            omega = self.omega * torch.exp(self.tuning * torch.tanh(self.oscillator_tune(z)))  # (B, N)
            angle = t[None, :, None].float() * omega[:, None]
            basis = torch.cat([torch.sin(angle), torch.cos(angle)], -1)  # (B, T, 2N)
            q = q + self.oscillator_out(basis * self.oscillator_gain(z)[:, None])
        memory = zq[:, None]
        if self.z_memory is not None:
            memory = torch.cat([memory, self.z_memory(z).view(len(z), -1, self.width)], 1)
        K = memory.shape[1]
        h = torch.cat([memory, q], 1)
        keep = torch.cat([torch.ones(len(z), K, dtype=torch.bool, device=z.device), valid], 1)
        h = self.norm(self.encoder(h, src_key_padding_mask=~keep))
        return self.out(h[:, K:]) * valid[..., None]
