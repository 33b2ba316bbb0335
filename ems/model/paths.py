"""The arrows of Figure 2 as values, and the noise each one draws.

A path is an encoder, a latent drawn from its distribution and the decoder (section 3.2):

* text -> motion (N_avae's text path): ``T = M_dec(z^t, D)``, ``z^t ~ T_enc(W_{i-1}, W_i, W_{i+1})``;
* motion -> motion (N_avae's motion path): ``M = M_dec(z^m, D)``, ``z^m ~ M_enc(H)``;
* the connection (N_cvae): ``C = M_dec(z^c, 2P + D)``, ``z^c ~ M_con([tail of i-1 | T^i | head of i+1])``.

:class:`PathOutput` is what each returns (``ems.model.MotionModel.text_to_motion``,
``motion_to_motion``, ``connection``). A path draws its latent with a :data:`Draw`: training's
draws come from :class:`TrainingNoise` (one stream per path and batch), generation's from
:class:`GenerationNoise` (one stream per path and seed), and the constraints' latent search
passes its own eps (:func:`draw_with`). The streams are named once, here; no two paths of one
step or one generation share a stream (``tests/test_units.py``).
"""
from __future__ import annotations

from enum import IntEnum, unique
from typing import Callable

import torch

from .layers import lengths_to_valid

Distribution = tuple[torch.Tensor, torch.Tensor]  # (mu, logvar), each (B, latent)
#: a latent drawn from a distribution: z = mu + sigma * eps
Draw = Callable[[Distribution], torch.Tensor]


class PathOutput:
    """One arrow of Figure 2 for a batch: its encoder's ``distribution`` (mu, logvar), the
    ``latent`` z drawn from it (by ``draw``, when first needed: the decoding draws it), and
    ``decoded``: M_dec(z, lengths), normalised features (B, max length, 136); None until decoded
    (paths decoded together: ``MotionModel.decode_together``). The latent is drawn when the
    decoder first reads it, where the training code drew it before the paths existed: the order in
    which autograd records the operations decides the order in which their gradients are summed,
    and so a step's gradients to the last bit (checked unchanged by the refactor that made them)."""

    def __init__(self, distribution: Distribution, lengths: torch.Tensor, draw: Draw | None = None,
                 latent: torch.Tensor | None = None):
        if (draw is None) == (latent is None):
            raise ValueError("a path needs either a draw or its latent")
        self.distribution, self.lengths, self.draw = distribution, lengths, draw
        self._latent = latent
        self.decoded: torch.Tensor | None = None

    @property
    def latent(self) -> torch.Tensor:
        if self._latent is None:
            self._latent = self.draw(self.distribution)
        return self._latent

    @latent.setter
    def latent(self, z: torch.Tensor) -> None:
        self._latent = z

    @property
    def valid(self) -> torch.Tensor:
        return lengths_to_valid(self.lengths)

    def frames(self, k: int) -> torch.Tensor:
        """Row ``k``'s decoded frames, without the padding."""
        return self.decoded[k, :int(self.lengths[k])]


@unique
class TrainingStream(IntEnum):
    """The reparameterisation noise of one training step, one stream per path (seeded by the
    step: :class:`TrainingNoise`), and the random crop of the warm-up phase."""

    TEXT = 0
    MOTION = 1
    SYNTHETIC_TEXT = 2
    SYNTHETIC_MOTION = 3
    CONNECTION = 4
    FULL_TEXT = 5
    FULL_MOTION = 6
    AUTOENCODER_CROP = 9


@unique
class GenerationStream(IntEnum):
    """The noise of one generation, one stream per path (seeded by the seed: :class:`GenerationNoise`).
    The TEACH-like baseline, which has no connection latents, draws action i's text latent from
    stream ``TEXT + i`` (one action at a time)."""

    TEXT = 0
    CONNECTION = 1


def reparameterise(dist: Distribution, eps: torch.Tensor) -> torch.Tensor:
    """z = mu + sigma * eps."""
    mu, logvar = dist
    return mu + eps * (0.5 * logvar).exp()


def draw_with(eps: torch.Tensor) -> Draw:
    """A draw with a given eps (the latent search's, :mod:`ems.constraints.search`)."""
    return lambda dist: reparameterise(dist, eps)


class TrainingNoise:
    """Reparameterisation noise fixed per row of the *global* batch (seeded by the step's batch
    seed), so that N DDP processes draw exactly the noise one process would: ``draw(stream,
    rows)`` picks each row's eps by its place in the global batch."""

    def __init__(self, batch_seed: int, global_rows: int):
        self.seed, self.global_rows = int(batch_seed), int(global_rows)

    def generator(self, stream: TrainingStream) -> torch.Generator:
        return torch.Generator().manual_seed((self.seed * 16 + int(stream)) % 2**63)

    def eps(self, stream: TrainingStream, width: int, rows) -> torch.Tensor:
        """The eps of ``stream`` for the batch's ``rows`` (``width``: the latent size)."""
        return torch.randn(self.global_rows, width, generator=self.generator(stream))[rows]

    def draw(self, stream: TrainingStream, rows) -> Draw:
        def draw(dist: Distribution) -> torch.Tensor:
            mu = dist[0]
            return reparameterise(dist, self.eps(stream, mu.shape[-1], rows).to(mu.device, mu.dtype))
        return draw


class GenerationNoise:
    """Generation's eps, drawn from ``seed`` and the path's stream; 0 if ``deterministic`` (z = mu)."""

    def __init__(self, seed: int | None, deterministic: bool = False):
        self.seed, self.deterministic = int(seed or 0), bool(deterministic)

    def eps(self, stream: int, shape, device=None) -> torch.Tensor:
        """The eps of ``stream`` (shape ``shape``), as :meth:`draw` draws it."""
        if self.deterministic:
            return torch.zeros(shape, device=device)
        g = torch.Generator(device="cpu").manual_seed((self.seed * 1_000_003 + int(stream)) % 2**63)
        return torch.randn(shape, generator=g).to(device)

    def draw(self, stream: int) -> Draw:
        def draw(dist: Distribution) -> torch.Tensor:
            mu = dist[0]
            if self.deterministic:
                return mu
            return reparameterise(dist, self.eps(stream, mu.shape, mu.device))
        return draw


__all__ = ["Distribution", "Draw", "GenerationNoise", "GenerationStream", "PathOutput", "TrainingNoise",
           "TrainingStream", "draw_with", "reparameterise"]
