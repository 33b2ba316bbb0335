"""Generation (section 3.4, inference): factorized, full-description, and local editing.

:func:`generate` checks a timeline ``[(W_1, D_1), ..., (W_m, D_m)]`` (:mod:`ems.limits`), turns
the durations into frames (each boundary within half a frame of the sum of the durations before
it) and hands the texts to the checkpoint's method (:mod:`ems.methods`): for EMS, N_avae decodes
each action from its text and its neighbours' texts and N_cvae refines and connects them
(:mod:`ems.methods.factorized`). The features are integrated once, so the motion is continuous.

The full-description mode ("Ours (full)", table 1) decodes the whole paragraph from one
latent. :func:`regenerate` replaces one action: only that action and the P frames on each
side of it change (the later actions keep their poses and are carried along rigidly by the
new path). ``deterministic=True`` decodes z = mu; otherwise z is sampled with ``seed``.
"""
from __future__ import annotations

import numpy as np
import torch

from .errors import EmsError
from .features import VELOCITIES, joint_rotation, ramp
from .limits import (MAX_DESCRIPTION_CHARS, MAX_FULL_SECONDS, MIN_ACTION_SECONDS, check_actions, check_seconds,
                     check_seed, check_text)
from .methods import method_of
from .model.paths import GenerationNoise, GenerationStream, draw_with
from .motion import Motion, Segment
from .text import atomic_text, context, contexts, prompt_heads
from .tracks import check_tracks, frame_span, layer, overlapping, track_seed
from .constraints import check_constraints


def _frames(model, seconds: float) -> int:
    return max(2, int(round(seconds * model.transform.fps)))


@torch.no_grad()
def generate(model, actions, seed: int | None = 0, deterministic: bool = False, plant_feet: bool = True,
             tracks=(), constraints=()) -> Motion:
    """Factorized generation: one continuous :class:`Motion` with one segment per action.
    ``plant_feet``: pin planted feet (:mod:`ems.contact`); False gives the decoder's raw output.
    ``tracks``: actions layered over body parts while the timeline plays (:mod:`ems.tracks`;
    :class:`ems.motion.Track`, dicts or (text, start, end, parts) tuples): each generated alone
    from its own text and duration (seeded by :func:`ems.tracks.track_seed`), its parts' local
    rotations eased in over the main motion before the feet are planted. ``constraints``:
    waypoints, paths, key poses, reach targets and loops on the timeline (:mod:`ems.constraints`),
    met by a search of the latents and an exact correction; what is left is reported in
    ``motion.generation["constraints"]``."""
    actions, seed = check_actions(actions), check_seed(seed)
    total = sum(s for _, s in actions)
    tracks = check_tracks(tracks, total)
    constraints = check_constraints(constraints, total)
    model.eval()
    method = method_of(model.cfg)
    texts = [atomic_text(t) or t for t, _ in actions]
    # boundaries at the rounded cumulative times: each within half a frame of the exact sum
    fps = model.transform.fps
    ends = np.round(np.cumsum([s for _, s in actions]) * fps).astype(int)
    durations = np.maximum(np.diff(np.concatenate([[0], ends])), 2).tolist()
    found = None
    if constraints and method.connects:  # the search optimises the texts' and the connections' latents
        found = _search_factorized(model, method, texts, durations, seed, deterministic, constraints)
        feats = method.generate(model, texts, durations, seed, deterministic,
                                draws=tuple(draw_with(eps) for eps in found.noise))
    else:
        feats = method.generate(model, texts, durations, seed, deterministic)
    raw = None
    if tracks:
        layers = []
        for k, track in enumerate(tracks):
            a, b = frame_span(track, fps, len(feats))
            own = method.generate(model, [atomic_text(track.text) or track.text], [b - a], track_seed(seed, k),
                                  deterministic)
            layers.append((track, model.transform.denormalize(own)))
        raw = layer(model.transform.denormalize(feats), layers, fps)
    return output_motion(model, feats, [t for t, _ in actions], durations, seed, deterministic, plant_feet, raw=raw,
                   tracks=tracks, constraints=constraints, found=found)


def _search_factorized(model, method, texts, durations, seed, deterministic, constraints):
    """The latent search (:mod:`ems.constraints.search`) over the actions' and connections' eps."""
    from .constraints.search import search
    from .methods.factorized import assemble_windows

    text = model.encode_text(contexts(prompt_heads(texts)))
    noise = GenerationNoise(seed, deterministic)
    eps = tuple(noise.eps(s, text[0].shape, model.device) for s in (GenerationStream.TEXT, GenerationStream.CONNECTION))

    def decode(n):
        return assemble_windows(*method.connected_actions(model, text, durations, tuple(map(draw_with, n))),
                                durations)

    return search(model, decode, eps, constraints)


def output_motion(model, normalized: np.ndarray, texts, durations, seed, deterministic, plant_feet: bool = True,
                  raw=None, frames: slice | None = None, tracks=(), constraints=(), found=None) -> Motion:
    """The motion of decoded features, with one segment per action; ``plant_feet`` (limited to
    ``frames``) pins planted feet (:mod:`ems.contact`) and re-encodes the result as features, so
    that the returned motion is exactly the decoding of its own features. ``constraints``: met
    exactly (:mod:`ems.constraints.exact`) before the feet are planted; ``found``: the latent
    search that came before, for the report."""
    if raw is None:
        raw = model.transform.denormalize(normalized)
    raw[0, VELOCITIES] = 0.0
    fps = model.transform.fps
    bounds = np.concatenate([[0], np.cumsum(durations)]) / fps
    segments = [Segment(t, float(bounds[i]), float(bounds[i + 1])) for i, t in enumerate(texts)]
    generation = {"seed": seed, "deterministic": deterministic, "plant_feet": plant_feet}
    if constraints:
        motion, generation["constraints"] = constrained_motion(model, raw, constraints, plant_feet, found)
        return Motion(motion.rotations, motion.root, fps=fps, segments=segments, tracks=tracks, generation=generation)
    if plant_feet:
        raw = _planted(model, raw, frames)
    return Motion.from_features(raw, model.transform, segments=segments, tracks=tracks, generation=generation)


def constrained_motion(model, raw: np.ndarray, constraints, plant_feet: bool, found=None) -> tuple[Motion, dict]:
    """Raw features (frame 0's velocities 0) -> the motion meeting ``constraints`` exactly, feet
    planted after, and the report: the constraints (JSON), what was left of each
    after the search and after the correction (:func:`ems.constraints.exact.errors`), the search's
    steps and seconds, and warnings where a constraint could not be met as asked."""
    from .constraints import has_loop, to_json
    from .constraints.exact import close_loop, correct, errors, hold_key_poses, reach_targets
    from .tuning import MAX_CORRECTION_SPEED

    fps = model.transform.fps
    loop = has_loop(constraints)
    if loop:
        raw = close_loop(raw, fps)
    searched = Motion.from_features(raw, model.transform)
    motion, speed = correct(searched, constraints)
    if loop and motion is not searched:  # a key pose or a target moved the end: close the pose's seam again
        pose = np.r_[0, np.arange(VELOCITIES.stop, raw.shape[1])]  # not the velocities: the root stays on its targets
        motion = _same_place(Motion.from_features(close_loop(motion.features(model.transform), fps, columns=pose),
                                                  model.transform), motion)
    if plant_feet:  # the cleanup moves the legs: key poses and reach targets are set once more after it
        motion = _plant_looped(model, motion) if loop else _plant(model, motion)
        motion = reach_targets(hold_key_poses(motion, constraints), constraints)
    after = errors(motion, constraints)
    warnings = [w for w in (_warning(k, c, e) for k, (c, e) in enumerate(zip(constraints, after), 1)) if w]
    if speed > MAX_CORRECTION_SPEED:
        warnings.insert(0, f"the constraints ask the body to go where its actions do not take it: the pelvis is carried "
                           f"up to {speed:.1f} m/s beside its own steps, so the feet may slide; give the actions more "
                           "time, or a faster action (runs instead of walks), or bring the targets nearer")
    report = {"constraints": to_json(constraints), "after_search": errors(searched, constraints), "after": after,
              "correction_speed": speed, "warnings": warnings}
    if found is not None:
        report["search"] = {"steps": found.steps, "seconds": found.seconds, "loss_before": found.loss_before,
                            "loss_after": found.loss_after}
    return motion, report


def _warning(k: int, c, e: dict) -> str | None:
    """What to tell a user of a constraint left unmet by more than it should be."""
    if e["kind"] == "reach" and e["error"] > 0.02:
        return (f"constraint {k}: the {c.joint.replace('_', ' ')} misses its target at {c.time:g} s by "
                f"{100 * e['error']:.0f} cm: it is beyond the limb's reach from where the body is then; add a waypoint "
                "nearer to it")
    if e["kind"] == "key_pose" and e["error"] > 0.05:
        return (f"constraint {k}: the key pose at {c.time:g} s is met to {100 * e['error']:.0f} cm a joint (the pose's "
                "bones are longer or shorter than the model's skeleton, or the foot cleanup moved the legs)")
    return None


def _plant(model, motion: Motion, frames: slice | None = None) -> Motion:
    """:func:`ems.contact.plant_feet` with the rule the checkpoint was made for."""
    from .contact import plant_feet
    from .tuning import MAX_VERTICAL_SPEED

    return plant_feet(motion, frames=frames,
                      max_vertical_speed=MAX_VERTICAL_SPEED if model.cfg.cleanup_skips_moving_toes else None)


def _plant_looped(model, motion: Motion) -> Motion:
    """The foot cleanup of a loop: run on the loop played three times, the middle repeat's legs
    kept (the cleanup is local, so the middle repeat nearly meets itself where it repeats)."""
    from .constraints.exact import repeated
    from .contact import LEG_JOINTS

    from .constraints.exact import close_loop
    from .rotations import matrix_to_6d

    F = motion.num_frames
    thrice = _plant(model, repeated(motion, 3))
    f = motion.features(model.transform).copy()
    before = np.repeat(f[:1], 2, 0)  # what leads into the middle repeat: the first repeat's last two frames
    legs = np.concatenate([np.arange(joint_rotation(j).start, joint_rotation(j).stop) for j in LEG_JOINTS])
    for j in LEG_JOINTS:
        f[:, joint_rotation(j)] = matrix_to_6d(thrice.rotations[F:2 * F, j])
        before[:, joint_rotation(j)] = matrix_to_6d(thrice.rotations[F - 2:F, j])
    # the pins follow the body's drift from repeat to repeat: the legs' seam is closed on what leads in
    return _same_place(Motion.from_features(close_loop(f, motion.fps, columns=legs, before=before), model.transform),
                       motion)


def _same_place(new: Motion, old: Motion) -> Motion:
    """``new`` (decoded from features: it starts at the origin facing +z) moved to start where ``old`` does."""
    return new.placed(old.root[0, [0, 2]], float(old.heading[0]))


def _planted(model, raw: np.ndarray, frames: slice | None = None) -> np.ndarray:
    """Raw features with the planted feet pinned, changed in ``frames`` only (default all)."""
    from .contact import LEG_JOINTS
    from .rotations import matrix_to_6d

    motion = Motion.from_features(raw, model.transform)
    planted = _plant(model, motion, frames)
    if planted is motion:
        return raw
    out = raw.copy()
    rows = frames if frames is not None else slice(None)
    for j in LEG_JOINTS:  # only the legs' local rotations changed: every other number stays bit-exact
        out[rows, joint_rotation(j)] = matrix_to_6d(planted.rotations[rows, j])
    return out


@torch.no_grad()
def generate_full(model, text: str, seconds: float, seed: int | None = 0, deterministic: bool = False,
                  plant_feet: bool = True, constraints=()) -> Motion:
    """"Ours (full)": the whole description from one latent, ``seconds`` long; ``constraints`` as
    in :func:`generate` (the search optimises that one latent)."""
    text, seed = check_text(text, "the description", MAX_DESCRIPTION_CHARS), check_seed(seed)
    seconds = check_seconds(seconds, "the description", MIN_ACTION_SECONDS, MAX_FULL_SECONDS)
    constraints = check_constraints(constraints, seconds)
    model.eval()
    dist = model.encode_text([("", text, "")])
    D = _frames(model, seconds)
    lengths = torch.tensor([D], device=model.device)
    noise, found = GenerationNoise(seed, deterministic), None
    draw = noise.draw(GenerationStream.TEXT)
    if constraints:
        from .constraints.search import search

        found = search(model, lambda n: model.path(dist, draw_with(n[0]), lengths).decoded[0],
                       (noise.eps(GenerationStream.TEXT, dist[0].shape, model.device),), constraints)
        draw = draw_with(found.noise[0])
    T = model.path(dist, draw, lengths)
    return output_motion(model, T.decoded[0].cpu().numpy(), [text], [D], seed, deterministic, plant_feet,
                         constraints=constraints, found=found)


@torch.no_grad()
def regenerate(model, motion: Motion, index: int, text: str | None = None, seconds: float | None = None,
               seed: int | None = 0, deterministic: bool = False, plant_feet: bool = True) -> Motion:
    """Replace atomic action ``index`` of a factorized motion (local editing).

    The new action is decoded from its text (with its neighbours' texts as context) and
    connected by N_cvae to the P frames on each side of it taken from ``motion``; it is
    cross-faded over those P frames. Every feature frame outside the action and those P frames
    on each side is identical to ``motion``'s (``plant_feet`` pins feet in the changed frames only).
    """
    method = method_of(model.cfg)
    method.require_editing()
    seed = check_seed(seed)
    if not isinstance(motion, Motion):
        raise EmsError(f"regenerate needs the ems.Motion that generate returned, got {type(motion).__name__}")
    segs = list(motion.segments)
    if not segs:
        raise EmsError("this motion has no atomic actions to edit (it has no segments)")
    if (motion.generation or {}).get("constraints"):
        raise EmsError("this motion meets constraints (waypoints, key poses, a loop), which editing one action alone "
                       "would not keep: generate the whole timeline again with the changed action and its constraints")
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
    for k in tracks_an_edit_drops(model, motion, index):
        t = motion.tracks[k]
        raise EmsError(f"action {index} overlaps track {k + 1} ('{t.text}', {t.start:g}-{t.end:g} s), which an edit "
                       "would not keep: generate the whole timeline again with the changed action and its tracks")
    P = model.cfg.window
    texts = [s.text for s in segs]
    texts[index] = new_text
    D = _frames(model, new_seconds)
    old_t = torch.as_tensor(old, dtype=torch.float32)
    c, pp, pn = method.edit(model, context(prompt_heads([atomic_text(t) or t for t in texts]), index), D,
                            old_t[max(0, a - P):a], old_t[b:b + P], seed, deterministic)
    c = c.cpu().numpy()
    middle = c[pp:pp + D]
    head = _blend(old[a - pp:a], c[:pp]) if pp else old[:0]
    tail = _blend(c[pp + D:], old[b:b + pn]) if pn else old[:0]
    changed = model.transform.denormalize(np.concatenate([head, middle, tail]))
    raw = np.concatenate([old_raw[:a - pp], changed, old_raw[b + pn:]])  # the rest: the very same numbers
    durations = [bounds[k + 1] - bounds[k] for k in range(len(segs))]
    durations[index] = D
    shift = (D - (b - a)) / fps  # the tracks after the action move with the actions after it
    tracks = [t if t.end <= a / fps else t.shifted(shift) for t in motion.tracks]
    new = output_motion(model, None, texts, durations, seed, deterministic, plant_feet, raw=raw,
                  frames=slice(a - pp, a - pp + len(changed)), tracks=tracks)  # feet pinned in the changed frames only
    return _placed_like(new, Motion.from_features(old_raw, model.transform), motion)


def tracks_an_edit_drops(model, motion: Motion, index: int) -> list[int]:
    """Indices of ``motion``'s tracks that play over action ``index`` or the P frames on each side
    of it, which :func:`regenerate` decodes anew (and so would lose the tracks' motion there)."""
    fps = model.transform.fps
    segs, P = motion.segments, model.cfg.window
    a = int(round(segs[index].start * fps))
    b = int(round(segs[index + 1].start * fps)) if index + 1 < len(segs) else int(round(motion.duration * fps))
    return overlapping(motion.tracks, (a - P) / fps, (b + P) / fps)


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
    # the same motion up to where it stands: its features are the new motion's, exactly
    return Motion(rotations, new.root @ R.T + shift, fps=new.fps, segments=new.segments, tracks=new.tracks,
                  known_features=new.known_features, generation=new.generation)


def _blend(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross-fade from ``a`` to ``b`` (same length)."""
    w = ramp(len(a))[:, None]
    return (1 - w) * a + w * b
