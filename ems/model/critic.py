"""A critic of short windows (not in the paper): what tells decoded motion from capture, learnt.

The capture test (``benchmarks/capture_test.py``) finds decoded motion in 97 % of 4 s windows,
even the motion autoencoder's reconstruction of the very window it is scored against, by many
small differences in how each joint's speed and acceleration are distributed (docs/evaluation.md).
:class:`WindowCritic` is a small 1-D convolutional network over the body-frame joints'
velocities and accelerations that learns, during training, to tell the ground truth from the
decoder's output (:func:`critic_loss`, logistic); the decoder learns to make the critic's
features of its output match those of its target (:func:`ems.losses.feature_matching`, Salimans et al.
2016: a stable alternative to fooling the critic). The features are averaged over each window's
frames, so like ``loss.energy`` the match does not depend on phase. Weight ``loss.critic``
(0 = the paper and the presets); the critic learns at ``critic_lr`` from the pairs that the
reconstruction paths offer it during a step (:meth:`WindowCritic.offer`), after the model's own
update (:func:`ems.train.train`).
"""
from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F


from ..losses import DISTRIBUTION_FLOORS as FLOORS  # the log magnitudes' floors (dm / frame, dm / frame^2)

CHANNELS_PER_JOINT = 8


def motion_channels(j: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Body-frame joints (B, T, J, 3) -> per joint its velocity (3), acceleration (3) and the
    logarithms of their magnitudes (2: a joint held still and one trembling differ there by a
    factor, where their signed values average alike), as channels (B, 8J, T-2); and the frames
    where all are defined (B, T-2)."""
    v = j[:, 1:] - j[:, :-1]
    a = v[:, 1:] - v[:, :-1]
    v = v[:, 1:]
    logs = [torch.log(((x ** 2).sum(-1, keepdim=True) + 1e-16).sqrt() + f) for x, f in ((v, FLOORS[0]), (a, FLOORS[1]))]
    x = torch.cat([v, a, *logs], -1).flatten(2)  # (B, T-2, 8J)
    return x.transpose(1, 2), valid[:, 2:] & valid[:, 1:-1] & valid[:, :-2]


class WindowCritic(nn.Module):
    """Convolutions over time (kernel ``kernel``, ``layers`` deep, ``width`` channels; about 0.5 s
    of receptive field at 12.5 fps with the defaults) of :func:`motion_channels` (decimetres per
    frame, as :func:`ems.losses.motion_l1` passes them), and one logit per window."""

    def __init__(self, joints: int = 22, width: int = 64, layers: int = 3, kernel: int = 3):
        super().__init__()
        dims = [CHANNELS_PER_JOINT * joints] + [width] * layers
        self.convs = nn.ModuleList(nn.Conv1d(a, b, kernel, padding=kernel // 2) for a, b in zip(dims, dims[1:]))
        self.head = nn.Linear(width, 1)
        self.offered: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = []

    def features(self, j: torch.Tensor, valid: torch.Tensor) -> list[torch.Tensor]:
        """Each layer's activations averaged over the window's valid frames: a list of (B, width)."""
        x, m = motion_channels(j, valid)
        w = m.float()[:, None]
        n = w.sum(-1).clamp(min=1)
        out = []
        for conv in self.convs:
            x = F.leaky_relu(conv(x * w), 0.2)
            out.append((x * w).sum(-1) / n)
        return out

    def forward(self, j: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """One logit per window (B,): high for capture, low for decoded motion."""
        return self.head(self.features(j, valid)[-1]).squeeze(-1)

    def offer(self, target: torch.Tensor, prediction: torch.Tensor, valid: torch.Tensor) -> None:
        """Keep a (ground truth, decoded) pair of a reconstruction path for this step's critic update."""
        self.offered.append((target.detach(), prediction.detach(), valid.detach()))

    def take(self) -> list:
        pairs, self.offered = self.offered, []
        return pairs


def critic_loss(critic: WindowCritic, pairs) -> torch.Tensor:
    """Logistic loss of the critic on the offered pairs: ground truth 1, decoded 0."""
    total = 0.0
    for target, prediction, valid in pairs:
        real, fake = critic(target, valid), critic(prediction, valid)
        total = total + F.softplus(-real).mean() + F.softplus(fake).mean()
    return total / max(1, len(pairs))
