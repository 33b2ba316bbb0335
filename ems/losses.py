"""The four losses of section 3.4: L = l_rec L_rec + l_emb L_emb + l_nat L_nat + l_con L_con (eq. 3).

Each term is a small function of tensors; the methods (:mod:`ems.methods`) wire them to the
model's outputs and :mod:`ems.objective` weighs and adds them.
"""
from __future__ import annotations

import torch
from torch.nn import functional as F

from .features import FEATURE_SIZE, HEADING_VELOCITY, PLANAR_VELOCITY, ROOT, ROOT_HEIGHT, ROTATIONS


def masked_smooth_l1(prediction: torch.Tensor, target: torch.Tensor, valid: torch.Tensor,
                     feature_weights: torch.Tensor | None = None) -> torch.Tensor:
    """l_1 of eq. 4: smooth-L1 averaged over the real frames (valid (B, T)) and features
    (a weighted mean over features when ``feature_weights`` (D,) is given)."""
    T = min(prediction.shape[1], target.shape[1], valid.shape[1])
    err = F.smooth_l1_loss(prediction[:, :T], target[:, :T], reduction="none")
    err = err.mean(-1) if feature_weights is None else (err * feature_weights).sum(-1) / feature_weights.sum()
    m = valid[:, :T].float()
    return (err * m).sum() / m.sum().clamp(min=1)


def feature_weights(root: float, size: int = FEATURE_SIZE) -> torch.Tensor:
    """Per-feature weights of l_1: ``root`` on the 4 root numbers (height, planar and heading
    velocity), 1 on the 132 rotation numbers. The root is what makes speed, direction and turns;
    with equal weights it is 3 % of the loss and the text's "quickly" or "backward" is ignored."""
    w = torch.ones(size)
    w[ROOT] = root
    return w


def motion_l1(prediction: torch.Tensor, target: torch.Tensor, valid: torch.Tensor,
              feature_weights: torch.Tensor | None = None, velocity: float = 0.0, joints: float = 0.0,
              energy: float = 0.0, stats: tuple[torch.Tensor, torch.Tensor] | None = None,
              target_joints: torch.Tensor | None = None, trajectory: float = 0.0,
              fps: float | None = None, spread: float = 0.0, distribution: float = 0.0,
              spectrum: float = 0.0, critic=None, critic_weight: float = 0.0) -> torch.Tensor:
    """l_1 of eq. 4 as every path uses it: :func:`masked_smooth_l1` on the features, plus
    ``velocity`` x the same on their frame-to-frame differences, plus ``joints`` x
    :func:`joint_l1` (body-frame joint positions and their differences) and ``energy`` x
    :func:`energy_l1` (how fast each joint moves, whatever the phase); the last two need the
    features' normalisation ``stats`` (mean, std). Not in the paper: a regression loss on
    features alone lets a decoder trade a hand's 2 Hz swing or a stride's lift for a smooth
    average at little cost (a wave is a few degrees of three joints' rotations, and a swing
    half a cycle off costs more than no swing at all); differences and joint positions weigh
    that motion, and the energy term rewards a swing of the right size even when its phase
    is not the ground truth's (the model card has the measurements). ``trajectory`` x
    :func:`trajectory_l1` weighs where the root goes (its ground path integrated from the
    velocities, needs ``stats`` and ``fps``): body-frame terms see a walk forward and a walk
    backward as nearly the same poses, and without this term the decoder loses the direction.
    ``spread`` x :func:`energy_l1`'s spread term weighs how much each joint's speed and
    acceleration vary over the window (a motion of the right mean energy can still be too even).
    ``distribution`` x :func:`distribution_l1` weighs the whole distribution of each joint's speed
    and acceleration over the window on a log scale, stillness as much as peaks; ``spectrum`` x
    :func:`spectrum_l1` each joint's amplitude spectrum, so that a 2 Hz wave costs a 1.5 Hz one
    whatever their phases; ``critic_weight`` x :func:`ems.model.critic.feature_matching` with a
    learnt ``critic`` of short windows, to which the pair is also offered for its own update.
    ``target_joints``: the target's body joints in decimetres, if already computed
    (:func:`path_l1` reuses them)."""
    loss = masked_smooth_l1(prediction, target, valid, feature_weights)
    if velocity:
        pair = valid[:, 1:] & valid[:, :-1]
        loss = loss + velocity * masked_smooth_l1(prediction[:, 1:] - prediction[:, :-1],
                                                  target[:, 1:] - target[:, :-1], pair, feature_weights)
    critic_weight = critic_weight if critic is not None else 0.0
    if joints or energy or spread or distribution or spectrum or critic_weight:
        T = min(prediction.shape[1], target.shape[1], valid.shape[1])
        jt = (body_joints(target, stats) * 10.0 if target_joints is None else target_joints)[:, :T]  # dm
        jp = body_joints(prediction[:, :T], stats) * 10.0
        if joints:
            loss = loss + joints * joint_l1(jp, jt, valid[:, :T])
        if energy:
            loss = loss + energy * energy_l1(jp, jt, valid[:, :T])
        if spread:
            loss = loss + spread * energy_l1(jp, jt, valid[:, :T], spread=True)
        if distribution:
            loss = loss + distribution * distribution_l1(jp, jt, valid[:, :T])
        if spectrum:
            loss = loss + spectrum * spectrum_l1(jp, jt, valid[:, :T])
        if critic_weight:
            loss = loss + critic_weight * feature_matching(critic, jp, jt, valid[:, :T])
            critic.offer(jt, jp, valid[:, :T])
    if trajectory:
        T = min(prediction.shape[1], target.shape[1], valid.shape[1])
        loss = loss + trajectory * trajectory_l1(root_path(prediction[:, :T], stats, fps),
                                                 root_path(target[:, :T], stats, fps), valid[:, :T])
    return loss


def path_l1(weights, transform=None, device=None, critic=None):
    """:func:`motion_l1` with a config's :class:`ems.config.LossWeights` (root, velocity,
    joints, energy, ...) and the model's feature transform (its normalisation, for joint positions), as
    ``f(prediction, target, valid)``: the l_1 of every path's reconstruction. ``critic``: the
    model's :class:`ems.model.critic.WindowCritic` when ``weights.critic`` is on."""
    fw = feature_weights(weights.root).to(device)
    stats = None
    trajectory = weights.trajectory
    body = any((weights.joints, weights.energy, weights.spread, weights.distribution, weights.spectrum, weights.critic))
    if (body or trajectory) and (transform is None or transform.mean is None):
        from .errors import EmsError

        raise EmsError("loss.joints, loss.energy and loss.trajectory need the feature transform's normalisation statistics")
    if body or trajectory:
        stats = tuple(torch.as_tensor(a, dtype=torch.float32, device=device) for a in (transform.mean, transform.std))
    targets: dict = {}  # ground truth -> its body joints, for the one step this l_1 serves (the text and motion paths share a target)

    def l1(p, t, v):
        jt = None
        if body:
            key = (t.data_ptr(), tuple(t.shape))
            if key not in targets:
                targets[key] = body_joints(t.detach(), stats) * 10.0
            jt = targets[key]
        return motion_l1(p, t, v, fw, weights.velocity, weights.joints, weights.energy, stats, jt, trajectory,
                         transform.fps if transform is not None else None, weights.spread, weights.distribution,
                         weights.spectrum, critic, weights.critic)

    return l1


def body_joints(normalized: torch.Tensor, stats: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
    """Joint positions (B, T, 22, 3) in metres of normalised features, in the body frame: the
    root at its height above the origin, its heading removed (the features' own frame)."""
    from .rotations import sixd_to_matrix
    from .skeleton import DEFAULT_SKELETON, NUM_JOINTS, forward_kinematics

    mean, std = stats
    f = normalized * std + mean
    rots = sixd_to_matrix(f[..., ROTATIONS].reshape(*f.shape[:-1], NUM_JOINTS, 6))
    height = f[..., ROOT_HEIGHT]
    root = torch.cat([torch.zeros_like(height), height, torch.zeros_like(height)], -1)
    return forward_kinematics(rots, root, DEFAULT_SKELETON)


def ground_path(raw: torch.Tensor, fps: float) -> tuple[torch.Tensor, torch.Tensor]:
    """The heading (..., T) and the root's ground path (..., T, 2) in metres (x, z) of raw features
    (..., T, 136), from the origin facing +z: the heading velocity integrated, the body-frame planar
    velocity turned by it and integrated (the torch twin of
    :meth:`ems.features.FeatureTransform.motion_parts`; the loss terms and the constraints' latent
    search both read it)."""
    heading = torch.cumsum(raw[..., HEADING_VELOCITY.start], -1) / fps
    c, s = torch.cos(heading), torch.sin(heading)
    vx, vz = raw[..., PLANAR_VELOCITY.start], raw[..., PLANAR_VELOCITY.start + 1]
    return heading, torch.cumsum(torch.stack([c * vx + s * vz, -s * vx + c * vz], -1), -2) / fps


def root_path(normalized: torch.Tensor, stats: tuple[torch.Tensor, torch.Tensor], fps: float) -> torch.Tensor:
    """The root's ground path (B, T, 2) of normalised features (:func:`ground_path`)."""
    mean, std = stats
    return ground_path(normalized * std + mean, fps)[1]


def trajectory_l1(pp: torch.Tensor, pt: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Smooth-L1 of two ground paths (B, T, 2) in metres, averaged over real frames: a walk in
    the wrong direction costs its whole displacement, growing with time."""
    err = F.smooth_l1_loss(pp, pt, reduction="none").mean(-1)
    m = valid.float()
    return (err * m).sum() / m.sum().clamp(min=1)


def joint_l1(jp: torch.Tensor, jt: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Smooth-L1 of joint positions (B, T, J, 3) and of their frame-to-frame differences,
    averaged over joints and real frames (:func:`motion_l1` passes decimetres)."""
    pos = F.smooth_l1_loss(jp, jt, reduction="none").mean((-1, -2))
    vel = F.smooth_l1_loss(jp[:, 1:] - jp[:, :-1], jt[:, 1:] - jt[:, :-1], reduction="none").mean((-1, -2))
    m, mv = valid.float(), (valid[:, 1:] & valid[:, :-1]).float()
    return (pos * m).sum() / m.sum().clamp(min=1) + (vel * mv).sum() / mv.sum().clamp(min=1)


def energy_l1(jp: torch.Tensor, jt: torch.Tensor, valid: torch.Tensor, spread: bool = False) -> torch.Tensor:
    """Phase-free motion energy: |mean speed - mean speed of the ground truth| and the same for
    the acceleration's magnitude, per sequence and joint (positions (B, T, J, 3)), averaged.
    A wave of the right size and rate costs nothing here whichever way its phase falls.
    ``spread``: the same for the standard deviation over the window of each magnitude instead
    of its mean (how unevenly the joint moves: the peaks a smooth average loses)."""
    total = jp.new_zeros(())
    p, t, m = jp, jt, valid
    for _ in range(2):  # speed, then acceleration
        p, t, m = p[:, 1:] - p[:, :-1], t[:, 1:] - t[:, :-1], m[:, 1:] & m[:, :-1]
        w = m.float()[..., None]
        n = w.sum(1).clamp(min=1)
        ps, ts = p.norm(dim=-1), t.norm(dim=-1)
        mp, mt = (ps * w).sum(1) / n, (ts * w).sum(1) / n  # (B, J): per sequence and joint
        if spread:  # standard deviations over the window's valid frames
            mp = (((ps - mp[:, None]) ** 2 * w).sum(1) / n + 1e-8).sqrt()
            mt = (((ts - mt[:, None]) ** 2 * w).sum(1) / n + 1e-8).sqrt()
        total = total + (mp - mt).abs().mean()
    return total


#: the floors of :func:`distribution_l1`'s logarithms, in decimetres per frame (speed) and per
#: frame squared (acceleration): about 1 mm/s and 2 mm/s^2 at 12.5 fps, below what capture
#: resolves, so that a joint held still is matched as still
DISTRIBUTION_FLOORS = (1e-3, 1e-4)


def distribution_l1(jp: torch.Tensor, jt: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Phase-free distribution of motion: per sequence and joint (positions (B, T, J, 3)), the
    speeds over the window's valid frames sorted, and the same for the acceleration's magnitude;
    L1 between the logarithms (plus :data:`DISTRIBUTION_FLOORS`) of the sorted values of
    prediction and target, averaged. Sorted values are the quantile function, so this is the 1-D
    Wasserstein distance of the log magnitudes: it matches how often a joint is still as well as
    its peaks. A decoder's output that never comes to rest (a pelvis trembling at 4x a standing
    person's acceleration, a planted foot that creeps) costs here what it costs the capture test;
    means (:func:`energy_l1`) barely see it. ``valid`` (B, T) must be the same for both."""
    total = jp.new_zeros(())
    p, t, m = jp, jt, valid
    for floor in DISTRIBUTION_FLOORS:  # speed, then acceleration
        p, t, m = p[:, 1:] - p[:, :-1], t[:, 1:] - t[:, :-1], m[:, 1:] & m[:, :-1]
        w = m.float()[..., None]
        ps = ((p ** 2).sum(-1) + 1e-16).sqrt() * w  # (B, T, J); padding 0 on both sides sorts first
        ts = ((t ** 2).sum(-1) + 1e-16).sqrt() * w
        err = (torch.log(ps.sort(1).values + floor) - torch.log(ts.sort(1).values + floor)).abs()
        T = m.shape[1]
        keep = (torch.arange(T, device=m.device)[None] >= (T - m.sum(1))[:, None]).float()[..., None]
        total = total + (err * keep).sum() / (keep.sum() * err.shape[-1]).clamp(min=1)
    return total


def feature_matching(critic, jp: torch.Tensor, jt: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean absolute difference of a critic's (:class:`ems.model.critic.WindowCritic`) window-averaged
    features of prediction and target, summed over layers: the decoder's term of ``loss.critic``
    (gradients reach the critic too; the training loop discards them)."""
    target = [f.detach() for f in critic.features(jt, valid)]
    return sum((p - t).abs().mean() for p, t in zip(critic.features(jp, valid), target))


def amplitude_spectrum(j: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Per sequence and joint of positions (B, T, J, 3): the amplitude of each frequency of the
    position over the sequence's valid frames (its mean removed, a Hann window over those frames,
    normalised so that a sinusoid of amplitude a reads about a / 2 at its bin), summed over the 3
    axes: (B, T // 2 + 1, J). Frequencies are bins of the padded length T, the same for every sequence."""
    m = valid.float()
    n = m.sum(1).clamp(min=1)  # (B,)
    mean = (j * m[..., None, None]).sum(1) / n[:, None, None, None].squeeze(-1)
    t = torch.arange(j.shape[1], device=j.device, dtype=j.dtype)[None]
    hann = (0.5 - 0.5 * torch.cos(2 * torch.pi * (t + 0.5) / n[:, None])) * m  # (B, T) over the valid frames
    x = (j - mean[:, None]) * hann[..., None, None]
    return torch.fft.rfft(x, dim=1).abs().sum(-1) / hann.sum(1).clamp(min=1)[:, None, None]


def spectrum_l1(jp: torch.Tensor, jt: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """L1 between the amplitude spectra (:func:`amplitude_spectrum`) of prediction and target,
    summed over frequencies and averaged over joints and sequences: phase-free like
    :func:`energy_l1`, but a swing at the wrong rate costs its amplitude twice (once where it is,
    once where it should be), where the mean speed of a 1.5 Hz wave of the same size is nearly a
    2 Hz wave's. ``valid`` (B, T) must be the same for both."""
    return (amplitude_spectrum(jp, valid) - amplitude_spectrum(jt, valid)).abs().sum(1).mean()


def kl_to_standard_normal(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, sigma^2) || N(0, I)), summed over latent dims, averaged over the batch."""
    return (0.5 * (mu ** 2 + logvar.exp() - 1 - logvar)).sum(-1).mean()


def kl_normal(mu_q, logvar_q, mu_p, logvar_p) -> torch.Tensor:
    """KL(N(mu_q, sigma_q^2) || N(mu_p, sigma_p^2)) of diagonal Gaussians, summed over the last axis."""
    return (0.5 * (logvar_p - logvar_q + (logvar_q.exp() + (mu_q - mu_p) ** 2) / logvar_p.exp() - 1)).sum(-1)


def kl_between(mu_q, logvar_q, mu_p, logvar_p) -> torch.Tensor:
    """:func:`kl_normal` averaged over the batch (L_emb's KL(text || motion), eq. 5)."""
    return kl_normal(mu_q, logvar_q, mu_p, logvar_p).mean()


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
