"""Generation (section 3.4, inference): factorized, full-description, and local editing.

Factorized EMS, given atomic actions ``[(W_1, D_1), ..., (W_m, D_m)]``:

1. prompt engineering (section 3.1) turns the texts into W_i ("The person firstly ...");
2. N_avae decodes each action from its text and its neighbours' texts:
   ``T^i = M_dec(z^t_i, D_i)`` (all actions in one batch);
3. N_cvae refines and connects each action with its neighbours' generated frames:
   ``C^i = M_dec(M_con([last P of T^{i-1} | T^i | first P of T^{i+1}]), P + D_i + P)``
   (with ``connection_keeps_root``, inside each action C^i keeps T^i's ground speed);
4. consecutive C^i overlap by 2P frames around each boundary, where they are cross-faded;
   the features are integrated once, so the motion is continuous and every segment boundary
   sits exactly at the sum of the durations before it.

The full-description mode ("Ours (full)", table 1) decodes the whole paragraph from one
latent. :func:`regenerate` replaces one action: only that action and the P frames on each
side of it change (the later actions keep their poses and are carried along rigidly by the
new path). ``deterministic=True`` decodes z = mu; otherwise z is sampled with ``seed``.
"""
from __future__ import annotations

import numpy as np
import torch

from .errors import EmsError
from .limits import (MAX_ACTION_SECONDS, MAX_ACTIONS, MAX_DESCRIPTION_CHARS, MAX_FULL_SECONDS,  # noqa: F401
                     MAX_TEXT_CHARS, MAX_TOTAL_SECONDS, MIN_ACTION_SECONDS, check_actions, check_seconds, check_text)
from .motion import Motion, Segment
from .text import atomic_text, full_description, prompt_heads


def sample_latent(model, mu, logvar, seed, deterministic, salt: int = 0):
    """The reparameterisation z = mu + sigma * eps, with eps drawn from ``seed`` and ``salt``
    (0: text latents, 1: connection latents); z = mu if ``deterministic``."""
    if deterministic:
        return mu
    g = torch.Generator(device="cpu").manual_seed(int(seed or 0) * 1_000_003 + salt)
    eps = torch.randn(mu.shape, generator=g).to(mu.device)
    return mu + eps * (0.5 * logvar).exp()


def _frames(model, seconds: float) -> int:
    return max(2, int(round(seconds * model.transform.fps)))


def _ramp(k: int) -> np.ndarray:
    return 0.5 - 0.5 * np.cos(np.pi * (np.arange(k) + 1) / (k + 1))


def _connect(model, rows, seed, deterministic, salt: int = 1):
    """N_cvae on (previous frames, T^i, next frames) triples -> C^i and its (P_prev, P_next)."""
    from .model.layers import lengths_to_valid

    joined = [torch.cat(r) for r in rows]
    pads = [(len(r[0]), len(r[2])) for r in rows]
    lengths = torch.tensor([len(j) for j in joined], device=model.device)
    x = torch.zeros(len(joined), int(lengths.max()), joined[0].shape[1], device=model.device)
    for k, j in enumerate(joined):
        x[k, :len(j)] = j
    mu, logvar = model.encode_connection(x, lengths_to_valid(lengths))
    C = model.decode(sample_latent(model, mu, logvar, seed, deterministic, salt), lengths)
    return [C[k, :int(lengths[k])] for k in range(len(joined))], pads


def keep_action_root(c: torch.Tensor, t: torch.Tensor, pp: int, P: int, mean, std) -> torch.Tensor:
    """C^i (normalised features) with the ground speed of T^i inside the action
    (``connection_keeps_root``): C^i's planar root velocity scaled so that its mean speed over
    the action is T^i's (by at most 2x either way). N_cvae keeps the direction, the stride
    pattern and the transitions it refines; the action keeps the speed its text gave it. Full
    weight from P frames after the action's start to P frames before its end, ramping to C^i's
    own over those P frames; the windows on either side stay C^i's. Not in the paper: its N_cvae
    re-decodes the whole action, and a decoded run comes back slower (README, "Generate").
    ``mean`` / ``std``: the features' normalisation (the velocities are scaled in m/s)."""
    d = len(t)
    mean = torch.as_tensor(mean, dtype=c.dtype, device=c.device)[1:3]
    std = torch.as_tensor(std, dtype=c.dtype, device=c.device)[1:3]
    vc = c[pp:pp + d, 1:3] * std + mean
    vt = t[:, 1:3] * std + mean
    scale = (vt.norm(dim=-1).mean() / vc.norm(dim=-1).mean().clamp(min=1e-3)).clamp(0.5, 2.0)
    k = torch.arange(d, device=c.device, dtype=c.dtype)
    alpha = torch.clamp(torch.minimum(k + 1, d - k) / (max(P, 1) + 1), max=1.0)[:, None]
    out = c.clone()
    out[pp:pp + d, 1:3] = (vc * (1 + alpha * (scale - 1)) - mean) / std
    return out


def assemble_windows(pieces: list[np.ndarray], pads, durations: list[int]) -> np.ndarray:
    """Cross-fade connection outputs C^i (P_prev + D_i + P_next frames each) into one sequence
    of sum(D_i) frames: around each boundary the two windows overlap by P_prev + P_next frames."""
    total = sum(durations)
    starts = np.concatenate([[0], np.cumsum(durations)[:-1]])
    out = np.zeros((total, pieces[0].shape[1]))
    weight = np.zeros(total)
    for c, (pp, pn), s, d in zip(pieces, pads, starts, durations):
        w = np.ones(len(c))
        if pp:
            w[:2 * pp] = _ramp(2 * pp)[: len(w[:2 * pp])]
        if pn:
            tail = w[max(0, len(c) - 2 * pn):]
            tail[:] = np.minimum(tail, (1 - _ramp(2 * pn))[-len(tail):])
        lo, hi = s - pp, s + d + pn
        out[lo:hi] += w[:, None] * c
        weight[lo:hi] += w
    return out / np.maximum(weight, 1e-8)[:, None]


@torch.no_grad()
def generate(model, actions, seed: int | None = 0, deterministic: bool = False, plant_feet: bool = True) -> Motion:
    """Factorized generation: one continuous :class:`Motion` with one segment per action.
    ``plant_feet``: pin planted feet (:mod:`ems.contact`); False gives the decoder's raw output."""
    actions = check_actions(actions)
    model.eval()
    texts = [atomic_text(t) or t for t, _ in actions]
    prompts = prompt_heads(texts)
    contexts = [(prompts[i - 1] if i else "", prompts[i], prompts[i + 1] if i + 1 < len(prompts) else "")
                for i in range(len(prompts))]
    # boundaries at the rounded cumulative times: each within half a frame of the exact sum
    ends = np.round(np.cumsum([s for _, s in actions]) * model.transform.fps).astype(int)
    durations = np.maximum(np.diff(np.concatenate([[0], ends])), 2).tolist()
    if model.cfg.method != "ems":  # a baseline of tables 1, 2 and 4 (ems.baselines)
        from .baselines import GENERATORS

        feats = GENERATORS[model.cfg.method](model, texts, durations, seed, deterministic, sample_latent)
        return _motion(model, feats, [t for t, _ in actions], durations, seed, deterministic, plant_feet)
    mu, logvar = model.encode_text(contexts)
    lengths = torch.tensor(durations, device=model.device)
    out = model.decode(sample_latent(model, mu, logvar, seed, deterministic), lengths)
    T = [out[k, :d] for k, d in enumerate(durations)]
    P = model.cfg.window
    none = T[0][:0]
    rows = [(T[i - 1][-P:] if i and P else none, T[i], T[i + 1][:P] if i + 1 < len(T) and P else none)
            for i in range(len(T))]
    C, pads = _connect(model, rows, seed, deterministic)
    if model.cfg.connection_keeps_root:
        C = [keep_action_root(c, t, pp, P, model.transform.mean, model.transform.std) for c, t, (pp, _) in zip(C, T, pads)]
    feats = assemble_windows([c.cpu().numpy() for c in C], pads, durations)
    return _motion(model, feats, [t for t, _ in actions], durations, seed, deterministic, plant_feet)


def _motion(model, normalized: np.ndarray, texts, durations, seed, deterministic, plant_feet: bool = True,
            raw=None, frames: slice | None = None) -> Motion:
    """The motion of decoded features, with one segment per action; ``plant_feet`` (limited to
    ``frames``) pins planted feet (:mod:`ems.contact`) and re-encodes the result as features, so
    that the returned motion is exactly the decoding of its own features."""
    if raw is None:
        raw = model.transform.denormalize(normalized)
    raw[0, 1:4] = 0.0
    if plant_feet:
        raw = _planted(model, raw, frames)
    fps = model.transform.fps
    bounds = np.concatenate([[0], np.cumsum(durations)]) / fps
    segments = [Segment(t, float(bounds[i]), float(bounds[i + 1])) for i, t in enumerate(texts)]
    m = Motion.from_features(raw, model.transform, segments=segments)
    m.generation = {"seed": seed, "deterministic": deterministic, "plant_feet": plant_feet}
    return m


def _planted(model, raw: np.ndarray, frames: slice | None = None) -> np.ndarray:
    """Raw features with the planted feet pinned, changed in ``frames`` only (default all)."""
    from .contact import LEG_JOINTS, plant_feet
    from .rotations import matrix_to_6d

    motion = Motion.from_features(raw, model.transform)
    planted = plant_feet(motion, frames=frames)
    if planted is motion:
        return raw
    out = raw.copy()
    rows = frames if frames is not None else slice(None)
    for j in LEG_JOINTS:  # only the legs' local rotations changed: every other number stays bit-exact
        out[rows, 4 + 6 * j:10 + 6 * j] = matrix_to_6d(planted.rotations[rows, j])
    return out


@torch.no_grad()
def generate_full(model, text: str, seconds: float, seed: int | None = 0, deterministic: bool = False,
                  plant_feet: bool = True) -> Motion:
    """"Ours (full)": the whole description from one latent, ``seconds`` long."""
    text = check_text(text, "the description", MAX_DESCRIPTION_CHARS)
    seconds = check_seconds(seconds, "the description", MIN_ACTION_SECONDS, MAX_FULL_SECONDS)
    model.eval()
    mu, logvar = model.encode_text([("", text, "")])
    D = _frames(model, seconds)
    out = model.decode(sample_latent(model, mu, logvar, seed, deterministic), torch.tensor([D], device=model.device))
    return _motion(model, out[0].cpu().numpy(), [text], [D], seed, deterministic, plant_feet)


@torch.no_grad()
def regenerate(model, motion: Motion, index: int, text: str | None = None, seconds: float | None = None,
               seed: int | None = 0, deterministic: bool = False, plant_feet: bool = True) -> Motion:
    """Replace atomic action ``index`` of a factorized motion (local editing).

    The new action is decoded from its text (with its neighbours' texts as context) and
    connected by N_cvae to the P frames on each side of it taken from ``motion``; it is
    cross-faded over those P frames. Every feature frame outside the action and those P frames
    on each side is identical to ``motion``'s (``plant_feet`` pins feet in the changed frames only).
    """
    if model.cfg.method != "ems":
        raise EmsError(f"local editing needs EMS's connection net; this checkpoint is the {model.cfg.method} baseline")
    if not isinstance(motion, Motion):
        raise EmsError(f"regenerate needs the ems.Motion that generate returned, got {type(motion).__name__}")
    segs = list(motion.segments)
    if not segs:
        raise EmsError("this motion has no atomic actions to edit (it has no segments)")
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < len(segs):
        raise EmsError(f"action index must be 0-{len(segs) - 1}, got {index!r}")
    fps = model.transform.fps
    if abs(motion.fps - fps) > 1e-6 * fps:
        motion = motion.resample(fps)
    old_raw = motion.features(model.transform)
    old = model.transform.normalize(old_raw)
    bounds = [int(round(s.start * fps)) for s in segs] + [motion.num_frames]
    a, b = bounds[index], bounds[index + 1]
    new_text = check_text(text, f"action {index}") if text is not None else segs[index].text
    new_seconds = check_seconds(seconds, f"action {index}") if seconds is not None else (b - a) / fps
    texts = [s.text for s in segs]
    texts[index] = new_text
    prompts = prompt_heads([atomic_text(t) or t for t in texts])
    ctx = (prompts[index - 1] if index else "", prompts[index], prompts[index + 1] if index + 1 < len(prompts) else "")
    mu, logvar = model.encode_text([ctx])
    D = _frames(model, new_seconds)
    T = model.decode(sample_latent(model, mu, logvar, seed, deterministic), torch.tensor([D], device=model.device))[0]
    P = model.cfg.window
    old_t = torch.as_tensor(old, dtype=T.dtype, device=T.device)
    prev = old_t[max(0, a - P):a]
    nxt = old_t[b:b + P]
    (c,), ((pp, pn),) = _connect(model, [(prev, T, nxt)], seed, deterministic)
    if model.cfg.connection_keeps_root:
        c = keep_action_root(c, T, pp, P, model.transform.mean, model.transform.std)
    c = c.cpu().numpy()
    middle = c[pp:pp + D]
    head = _blend(old[a - pp:a], c[:pp]) if pp else old[:0]
    tail = _blend(c[pp + D:], old[b:b + pn]) if pn else old[:0]
    changed = model.transform.denormalize(np.concatenate([head, middle, tail]))
    raw = np.concatenate([old_raw[:a - pp], changed, old_raw[b + pn:]])  # the rest: the very same numbers
    durations = [bounds[k + 1] - bounds[k] for k in range(len(segs))]
    durations[index] = D
    new = _motion(model, None, texts, durations, seed, deterministic, plant_feet, raw=raw,
                  frames=slice(a - pp, a - pp + len(changed)))  # feet are pinned in the changed frames only
    return _placed_like(new, Motion.from_features(old_raw, model.transform), motion)


def _placed_like(new: Motion, decoded: Motion, original: Motion) -> Motion:
    """Move ``new`` rigidly as ``decoded`` (the original's features, decoded) must move to
    become ``original``, so that the frames the edit left alone keep their place in the world."""
    from .rotations import heading_of, rot_y

    turn = float(heading_of(original.rotations[0, 0]) - heading_of(decoded.rotations[0, 0]))
    R = rot_y(turn)
    shift = original.root[0] - R @ decoded.root[0]
    if abs(turn) < 1e-12 and np.abs(shift).max() < 1e-12:
        return new
    rotations = new.rotations.copy()
    rotations[:, 0] = R @ rotations[:, 0]
    placed = Motion(rotations, new.root @ R.T + shift, fps=new.fps, segments=new.segments)
    placed.__dict__["_features"] = new.__dict__["_features"]  # the same motion up to where it stands
    placed.generation = new.generation
    return placed


def _blend(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross-fade from ``a`` to ``b`` (same length)."""
    w = _ramp(len(a))[:, None]
    return (1 - w) * a + w * b
