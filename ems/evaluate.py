"""Evaluating a trained model on the test split: APE / AVE, controls, and fidelity.

* :func:`sequence_errors`: APE / AVE (METRICS.md) of factorized EMS and of the full-description
  mode of the same model against the ground-truth test sequences (deterministic z = mu, one
  sample per sequence, both at the model's frame rate).
* :func:`control_checks`: does the text control what it names? Over many seeds (sampled z):
  the named hand rises more than the other; "quickly" / "runs" covers more ground per second
  than "slowly" / "walks"; "walks backward" moves against the initial facing; "turns left /
  right" turns that way.
* :func:`fidelity`: generated motion against real test clips of the same label: foot swing,
  hand-wave oscillation, foot skating and speed (the gliding-feet and frozen-wave failures a
  regression-style VAE falls into, LESSONS.md).
"""
from __future__ import annotations

import numpy as np

from .metrics import (ape_ave, displacement_along_facing, foot_skating, foot_swing, heading_change,
                      planar_speed, wave_oscillation)
from .skeleton import joint

LW, RW = joint("left_wrist"), joint("right_wrist")


def sequence_errors(model, builder, count: int = 50) -> dict:
    """APE / AVE over the first ``count`` sequences of a builder (test or long)."""
    factorized, full = [], []
    for i in range(count):
        seq = builder.build(i)
        gt = seq.motion
        actions = [(s.text, s.duration) for s in gt.segments]
        fact = model.generate(actions, deterministic=True)
        whole = model.generate_full(seq.full_description, min(gt.duration, 60.0), deterministic=True)
        factorized.append((fact.joints, gt.joints))
        full.append((whole.joints, gt.joints))
    return {"sequences": count, "factorized": ape_ave(factorized), "full_description": ape_ave(full)}


def _rise(j: np.ndarray, w: int) -> float:
    return float(j[:, w, 1].max() - j[0, w, 1])


def control_checks(model, seeds: int = 20) -> dict:
    """Fractions of seeds in which each control does what its text says."""
    out = {}
    gen = lambda text, s, seed: model.generate([(text, s)], seed=seed).joints
    for side, mine, other in (("left", LW, RW), ("right", RW, LW)):
        ok = [_rise(j, mine) > _rise(j, other) for j in
              (gen(f"a person waves with the {side} hand", 4.0, s) for s in range(seeds))]
        ok += [_rise(j, mine) > _rise(j, other) for j in
               (gen(f"a person raises the {side} hand", 3.0, s) for s in range(seeds))]
        out[f"{side}_hand_rises_more"] = float(np.mean(ok))
    fps = model.transform.fps
    speed = lambda text, s: planar_speed(gen(text, 5.0, s), fps)
    quick = [speed("a person walks forward quickly", s) for s in range(seeds)]
    slow = [speed("a person walks forward slowly", s) for s in range(seeds)]
    runs = [speed("a person runs forward", s) for s in range(seeds)]
    walks = [speed("a person walks forward", s) for s in range(seeds)]
    out["quickly_faster_than_slowly"] = float(np.mean(np.array(quick) > np.array(slow)))
    out["runs_faster_than_walks"] = float(np.mean(np.array(runs) > np.array(walks)))
    out["speeds_m_s"] = {"quickly": float(np.mean(quick)), "slowly": float(np.mean(slow)),
                         "runs": float(np.mean(runs)), "walks": float(np.mean(walks))}
    back = [displacement_along_facing(gen("a person walks backward", 5.0, s)) for s in range(seeds)]
    out["walks_backward_moves_back"] = float(np.mean(np.array(back) < 0))
    for side, sign in (("left", 1), ("right", -1)):
        turns = [heading_change(gen(f"a person walks and turns {side}", 5.0, s)) for s in range(seeds)]
        out[f"turns_{side}_turns_{side}"] = float(np.mean(sign * np.array(turns) > 0))
        out[f"turn_{side}_degrees"] = float(np.mean(turns))
    return out


def _real(dataset, prepared, content: str, style: str | None = None, split: str = "test") -> list[np.ndarray]:
    names = [n for n in dataset.names(split=split, content=content)
             if style is None or dataset.clips[n].style == style]
    return [prepared.motion(n).joints for n in names]


def fidelity(model, dataset, prepared, seeds: int = 20, plant_feet: bool = True) -> dict:
    """Generated versus real (test split, model frame rate) for walking, running and waving;
    ``plant_feet=False`` measures the decoder's raw output (no :mod:`ems.contact` cleanup)."""
    fps = model.transform.fps
    gen = lambda text, s: [model.generate([(text, s)], seed=k, plant_feet=plant_feet).joints for k in range(seeds)]
    out = {}
    for label, text, content in (("walk", "a person walks forward", "walk"),
                                 ("run", "a person runs forward", "run")):
        g, r = gen(text, 6.0), _real(dataset, prepared, content)
        for name, f in (("foot_swing_m", lambda j: foot_swing(j, fps)), ("foot_skating_m_s", lambda j: foot_skating(j, fps)),
                        ("speed_m_s", lambda j: planar_speed(j, fps))):
            out[f"{label}_{name}"] = {"generated": float(np.mean([f(j) for j in g])),
                                      "real": float(np.mean([f(j) for j in r]))}
    for side in ("left", "right"):
        g = gen(f"a person waves with the {side} hand", 6.0)
        r = _real(dataset, prepared, f"wave-{side}-hand")
        w = f"{side}_wrist"
        out[f"wave_{side}_oscillation_m"] = {"generated": float(np.mean([wave_oscillation(j, w, fps) for j in g])),
                                            "real": float(np.mean([wave_oscillation(j, w, fps) for j in r]))}
    for k, v in out.items():
        v["ratio"] = v["generated"] / v["real"] if v["real"] else None
    return out


# ----------------------------------------------------------------------------- the paper's tables (issue 4)

def _segment_frames(motion, fps: float) -> list[tuple[int, int]]:
    return [(int(round(s.start * fps)), int(round(s.end * fps))) for s in motion.segments]


def evaluate_sequences(model, dataset, prepared, recognizer, kind: str = "test", count: int = 50,
                       seed: int = 0, real_train=None) -> dict:
    """Every number of the benchmark table for one model on one sequence set.

    For each of ``count`` sequences (:class:`ems.data.sequences.SequenceBuilder`, ``kind`` =
    test / long / all): factorized generation (z = mu, as TEMOS's protocol) against the
    ground truth for APE / AVE, over whole sequences (``factorized``) and, as the published EMS
    evaluation does, over each action's window [P frames before | action | P after], each
    window canonicalised on its own (``per_action``); each generated atomic action cut out and named by the
    recogniser (Acc top-1 / top-5 against the content label of the clip behind its text);
    the recogniser's features of those actions against real train and test clips (FID_train,
    FID_test); diversity and multimodality of sampled actions (``seed``); peak jerk and area
    under the jerk curve at the action boundaries (and the same for the ground truth); foot
    skating. Also "full description" APE / AVE of the same model (one latent, whole paragraph).
    """
    from .data.sequences import SequenceBuilder
    from .metrics import diversity, frechet_distance, multimodality, top_k_accuracy, transition_jerk

    fps, P = model.transform.fps, model.cfg.window
    builder = SequenceBuilder(dataset, prepared, kind)
    pairs, full_pairs, atoms, labels, sampled, sampled_labels, windows = [], [], [], [], [], [], []
    jerk_gen, jerk_gt, skate = [], [], []
    for i in range(count):
        seq = builder.build(i)
        gt = seq.motion
        actions = [(s.text, s.duration) for s in gt.segments]
        fact = model.generate(actions, deterministic=True)
        pairs.append((fact.joints, gt.joints))
        for (a, b), (ga, gb) in zip(_segment_frames(fact, fps), _segment_frames(gt, fps)):
            lo, hi = max(0, a - P), min(fact.num_frames, b + P)
            glo, ghi = max(0, ga - P), min(gt.num_frames, gb + P)
            if min(hi - lo, ghi - glo) >= 2:
                windows.append((fact.joints[lo:hi], gt.joints[glo:ghi]))
        if hasattr(model, "generate_full"):
            whole = model.generate_full(seq.full_description, min(gt.duration, 60.0), deterministic=True)
            full_pairs.append((whole.joints, gt.joints))
        contents = [dataset.clips[c].content for c in seq.spec.clips]
        for (a, b), c in zip(_segment_frames(fact, fps), contents):
            if b - a >= 4:
                atoms.append(fact.crop(a, b))
                labels.append(c)
        samp = model.generate(actions, seed=seed * 100_003 + i)
        for (a, b), c in zip(_segment_frames(samp, fps), contents):
            if b - a >= 4:
                sampled.append(samp.crop(a, b))
                sampled_labels.append(c)
        bounds = [a for a, _ in _segment_frames(fact, fps)[1:]]
        jerk_gen.append(transition_jerk(fact.joints, bounds, fps))
        jerk_gt.append(transition_jerk(gt.joints, [a for a, _ in _segment_frames(gt, fps)[1:]], fps))
        skate.append(foot_skating(fact.joints, fps))
    logits = recognizer.logits(atoms)
    truth = recognizer.label_index(labels)
    feats = recognizer.features(atoms)
    if real_train is None:
        real_train = recognizer.features([prepared.clip_features(n) for n in dataset.names(split="train")])
    real_test = recognizer.features([prepared.clip_features(n) for n in dataset.names(split="test" if kind != "all" else None)])
    sfeats = recognizer.features(sampled)
    mean = lambda rows, key: float(np.nanmean([r[key] for r in rows])) if rows else float("nan")
    out = {"sequences": count, "kind": kind, "seed": seed, "atomic_actions": len(atoms),
           "factorized": ape_ave(pairs),
           "per_action": ape_ave(windows),
           "acc_top1": top_k_accuracy(logits, truth, 1), "acc_top5": top_k_accuracy(logits, truth, 5),
           "fid_train": frechet_distance(feats, real_train), "fid_test": frechet_distance(feats, real_test),
           "diversity": diversity(sfeats, pairs=min(200, 4 * len(sfeats)), seed=seed),
           "multimodality": multimodality(sfeats, sampled_labels, pairs=20, seed=seed),
           "peak_jerk": mean(jerk_gen, "peak_jerk"), "area_under_jerk": mean(jerk_gen, "area_under_jerk"),
           "peak_jerk_ground_truth": mean(jerk_gt, "peak_jerk"),
           "area_under_jerk_ground_truth": mean(jerk_gt, "area_under_jerk"),
           "foot_skating_m_s": float(np.mean(skate))}
    if full_pairs:
        out["full_description"] = ape_ave(full_pairs)
    return out
