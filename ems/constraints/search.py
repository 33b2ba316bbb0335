"""The latent search: the motion that meets the constraints, found within the model.

Generation samples each latent as z = mu + sigma * eps, eps ~ N(0, I) (section 3.4), for the
atomic actions (from their texts, T_enc) and for the connections (M_con). With constraints,
the eps are not kept as drawn but optimised: a few dozen Adam steps on

    sum over constraints of its squared error (m^2; a facing as 2 (1 - cos), a loop as the
    squared seam of the normalised features)
    + SEARCH_SKATE_WEIGHT * the feet's sliding           (only with root targets: :func:`skating`)
    + SEARCH_PRIOR_WEIGHT * 1/2 |eps|^2 / size   (the negative log-likelihood of z under the
                                                   action's own distribution N(mu, sigma^2))

differentiating through M_dec, M_con and the cross-fade of the windows to the pelvis's path
(the features' velocities integrated) and the joints (forward kinematics), the model's weights
frozen. The search starts from the seed's eps (or 0 for ``deterministic``), so without
constraints nothing changes, and the prior keeps each z where its text's distribution puts
motion: the actions still do what their texts say. What it leaves is closed by
:mod:`ems.constraints.exact`; benchmarks/constraints.py measures both (docs/constraints.md).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import torch

from ..features import VELOCITIES
from ..losses import ground_path
from ..skeleton import DEFAULT_SKELETON, NUM_JOINTS, forward_kinematics, joint
from . import KeyPose, Loop, Reach, RootPath, facing_targets, root_targets
from ..tuning import (SEARCH_FACING_WEIGHT, SEARCH_LEARNING_RATE, SEARCH_LOOP_WEIGHT, SEARCH_PRIOR_WEIGHT,
                      SEARCH_SKATE_WEIGHT, SEARCH_STEPS)
from .exact import at_time, frame_of



@dataclass
class Search:
    """What a search did: the eps found (a tuple as ``decode`` takes them), the constraint loss
    before and after (m^2), the steps and the seconds it took."""

    noise: tuple
    loss_before: float
    loss_after: float
    steps: int
    seconds: float


def world_parts(raw: torch.Tensor, fps: float):
    """Heading (F,), root ground path (F, 2) and body-frame joints (F, 22, 3) of raw features
    (F, 136) as :meth:`ems.features.FeatureTransform.motion_parts` integrates them (frame 0's
    velocities are 0: the motion starts at the origin facing +z)."""
    from ..rotations import sixd_to_matrix

    raw = torch.cat([raw[:1].index_fill(1, torch.arange(VELOCITIES.start, VELOCITIES.stop), 0.0), raw[1:]])
    heading, xz = ground_path(raw, fps)
    rots = sixd_to_matrix(raw[:, 4:].reshape(-1, NUM_JOINTS, 6))
    h = raw[:, 0:1]
    body = forward_kinematics(rots, torch.cat([torch.zeros_like(h), h, torch.zeros_like(h)], -1), DEFAULT_SKELETON)
    return heading, xz, body


def constraint_loss(raw: torch.Tensor, normalized: torch.Tensor, constraints, fps: float) -> torch.Tensor:
    """The constraints' squared errors (see the module text) of one motion's features."""
    heading, xz, body = world_parts(raw, fps)
    terms = []
    targets = root_targets([c for c in constraints if not isinstance(c, RootPath)])
    for t, x, z in targets:
        terms.append(((at_time(xz, t, fps) - torch.tensor([x, z], dtype=xz.dtype)) ** 2).sum())
    for c in constraints:
        if isinstance(c, RootPath):
            p = torch.tensor([[x, z] for _, x, z in c.points], dtype=xz.dtype)
            got = torch.stack([at_time(xz, t, fps) for t, _, _ in c.points])
            terms.append(((got - p) ** 2).sum(-1).mean())
        elif isinstance(c, KeyPose):
            k = frame_of(c.time, fps, raw.shape[0])
            want = torch.as_tensor(c.joints, dtype=body.dtype)
            terms.append(((body[k] - want) ** 2).sum(-1).mean())
        elif isinstance(c, Reach):
            k = frame_of(c.time, fps, raw.shape[0])
            a = heading[k]
            p = body[k, joint(c.joint)]
            world = torch.stack([torch.cos(a) * p[0] + torch.sin(a) * p[2] + xz[k, 0], p[1],
                                 -torch.sin(a) * p[0] + torch.cos(a) * p[2] + xz[k, 1]])
            terms.append(((world - torch.tensor(c.position, dtype=world.dtype)) ** 2).sum())
        elif isinstance(c, Loop):
            x = normalized
            start = torch.cat([x[0, :VELOCITIES.start], x[1, VELOCITIES], x[0, VELOCITIES.stop:]])
            step = x[1] - start
            terms.append(SEARCH_LOOP_WEIGHT * (((x[-1] - (start - step)) ** 2).mean()
                                        + ((x[-1] - x[-2] - step) ** 2).mean()))
    for t, want in facing_targets(constraints):
        terms.append(SEARCH_FACING_WEIGHT * 2 * (1 - torch.cos(at_time(heading, t, fps) - want)))
    if not terms:
        return raw.sum() * 0
    return torch.stack(terms).sum()


def skating(heading: torch.Tensor, xz: torch.Tensor, body: torch.Tensor, fps: float) -> torch.Tensor:
    """The feet's sliding (m^2/s^2): each toe's squared ground speed, weighted by how near the
    floor it is (exp(-height / 3 cm)), averaged over the weighted frames."""
    toes = body[:, [joint("left_foot"), joint("right_foot")]]
    c, s = torch.cos(heading)[:, None], torch.sin(heading)[:, None]
    ground = torch.stack([c * toes[..., 0] + s * toes[..., 2] + xz[:, None, 0],
                          -s * toes[..., 0] + c * toes[..., 2] + xz[:, None, 1]], -1)
    v2 = ((ground[1:] - ground[:-1]) * fps).pow(2).sum(-1)
    w = torch.exp(-0.5 * (toes[1:, :, 1] + toes[:-1, :, 1]).clamp(min=0) / 0.03)
    return (w * v2).sum() / w.sum().clamp(min=1e-6)


def search(model, decode, noise: tuple, constraints, steps: int | None = None, lr: float | None = None,
           prior_weight: float | None = None, skate_weight: float | None = None) -> Search:
    """Optimise ``noise`` (a tuple of eps tensors) so that ``decode(noise)`` (normalised
    features (F, 136)) meets ``constraints``; the model's weights stay as they are. ``steps``,
    ``lr``, ``prior_weight``: default :data:`ems.tuning.SEARCH_STEPS`, ``SEARCH_LEARNING_RATE``, ``SEARCH_PRIOR_WEIGHT``."""
    from ..model.layers import frozen

    steps = SEARCH_STEPS if steps is None else steps
    lr = SEARCH_LEARNING_RATE if lr is None else lr
    prior_weight = SEARCH_PRIOR_WEIGHT if prior_weight is None else prior_weight
    skate_weight = SEARCH_SKATE_WEIGHT if skate_weight is None else skate_weight
    moves = bool(root_targets(constraints))  # only a search that moves the root can glide it

    t0 = time.perf_counter()
    fps = model.transform.fps
    mean = torch.as_tensor(model.transform.mean, dtype=torch.float32, device=model.device)
    std = torch.as_tensor(model.transform.std, dtype=torch.float32, device=model.device)
    eps = [n.detach().clone().requires_grad_(True) for n in noise]
    opt = torch.optim.Adam(eps, lr=lr)
    best, before, best_loss = [e.detach().clone() for e in eps], None, math.inf
    with torch.enable_grad(), frozen(model):
        for step in range(steps + 1):
            x = decode(tuple(eps))
            raw = x * std + mean
            fit = constraint_loss(raw, x, constraints, fps)
            if skate_weight and moves:
                fit = fit + skate_weight * skating(*world_parts(raw, fps), fps)
            prior = sum(0.5 * (e ** 2).sum() / e.shape[-1] for e in eps)
            loss = fit + prior_weight * prior
            value = float(fit.detach())
            if before is None:
                before = value
            if float(loss.detach()) < best_loss:
                best_loss, best = float(loss.detach()), [e.detach().clone() for e in eps]
                best_fit = value
            if step == steps:
                break
            opt.zero_grad()
            loss.backward()
            opt.step()
    return Search(tuple(best), before, best_fit, steps, time.perf_counter() - t0)
