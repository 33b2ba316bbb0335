"""The four losses of section 3.4: L = l_rec L_rec + l_emb L_emb + l_nat L_nat + l_con L_con (eq. 3).

Each term is a small function of tensors; :func:`ems.train.compute_losses` wires them to the
model's outputs.
"""
from __future__ import annotations

import torch
from torch.nn import functional as F


def masked_smooth_l1(prediction: torch.Tensor, target: torch.Tensor, valid: torch.Tensor,
                     feature_weights: torch.Tensor | None = None) -> torch.Tensor:
    """l_1 of eq. 4: smooth-L1 averaged over the real frames (valid (B, T)) and features
    (a weighted mean over features when ``feature_weights`` (D,) is given)."""
    T = min(prediction.shape[1], target.shape[1], valid.shape[1])
    err = F.smooth_l1_loss(prediction[:, :T], target[:, :T], reduction="none")
    err = err.mean(-1) if feature_weights is None else (err * feature_weights).sum(-1) / feature_weights.sum()
    m = valid[:, :T].float()
    return (err * m).sum() / m.sum().clamp(min=1)


def feature_weights(root: float, size: int = 136) -> torch.Tensor:
    """Per-feature weights of l_1: ``root`` on the 4 root numbers (height, planar and heading
    velocity), 1 on the 132 rotation numbers. The root is what makes speed, direction and turns;
    with equal weights it is 3 % of the loss and the text's "quickly" or "backward" is ignored."""
    w = torch.ones(size)
    w[:4] = root
    return w


def reconstruction_loss(pairs, weights) -> torch.Tensor:
    """L_rec (eq. 4): weighted sum of l_1(ground truth, generated) over the paths: text, motion,
    synthetic text, synthetic motion, connection window. ``pairs``: name -> (pred, target, valid)."""
    return sum(weights[name] * masked_smooth_l1(*pairs[name]) for name in pairs)


def kl_to_standard_normal(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, sigma^2) || N(0, I)), summed over latent dims, averaged over the batch."""
    return (0.5 * (mu ** 2 + logvar.exp() - 1 - logvar)).sum(-1).mean()


def kl_between(mu_q, logvar_q, mu_p, logvar_p) -> torch.Tensor:
    """KL(N(mu_q, sigma_q^2) || N(mu_p, sigma_p^2)), summed over latent dims, batch mean."""
    return (0.5 * (logvar_p - logvar_q + (logvar_q.exp() + (mu_q - mu_p) ** 2) / logvar_p.exp() - 1)).sum(-1).mean()


def embedding_loss(text, motion, connection=None) -> torch.Tensor:
    """L_emb (eq. 5): KL of the connection, text and motion distributions to N(0, I), plus
    KL(text || motion). Each argument is a (mu, logvar) pair."""
    loss = kl_to_standard_normal(*text) + kl_to_standard_normal(*motion) + kl_between(*text, *motion)
    if connection is not None:
        loss = loss + kl_to_standard_normal(*connection)
    return loss


def latent_match(motion, text) -> torch.Tensor:
    """KL(motion posterior || text distribution), the motion side detached: trains T_enc to
    cover the latents of its text's motions (mean and spread) rather than to regress their
    average through the decoder. A strong-weight, reversed, stop-gradient form of eq. 5's
    KL(text || motion) term; weight ``loss.match`` (0 = the paper)."""
    return kl_between(motion[0].detach(), motion[1].detach(), *text)


def contrastive_loss(mlp, original_text, synthetic_text, original_motion, synthetic_motion) -> torch.Tensor:
    """L_con (eq. 9-10): the mean dot product of normalised N_mlp features of original and
    synthetic samples, for text (L_tcon) and motion (L_mcon); minimising it pushes "left"
    away from "right" and "fast" from "slow"."""
    def similarity(a, b):
        return (F.normalize(mlp(a), dim=-1) * F.normalize(mlp(b), dim=-1)).sum(-1).mean()

    return 0.5 * (similarity(original_motion, synthetic_motion) + similarity(original_text, synthetic_text))


def natural_loss(prior, window: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """L_nat (eq. 6-8): the frozen motion prior's one-step prediction against the connected window."""
    return prior.natural_loss(window, valid)
