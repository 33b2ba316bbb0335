"""Evaluating a trained model on the test split: APE / AVE, controls, and fidelity.

* :func:`sequence_errors`: APE / AVE (docs/metrics.md) of factorized EMS and of the full-description
  mode of the same model against the ground-truth test sequences (deterministic z = mu, one
  sample per sequence, both at the model's frame rate).
* :func:`control_checks`: does the text control what it names? Over many seeds (sampled z):
  the named hand rises more than the other; "quickly" / "runs" covers more ground per second
  than "slowly" / "walks"; "walks backward" moves against the initial facing; "turns left /
  right" turns that way.
* :func:`fidelity`: generated motion against real test clips of the same label: foot swing and
  height range, hand-wave oscillation and distance from its moving average, foot skating, speed
  and the facing drift of "walks forward" (the gliding-feet and frozen-wave failures a
  regression-style VAE falls into, docs/data.md).
* :func:`autoencoder_fidelity`: the same measures for real test clips passed through the motion
  autoencoder alone (M_enc -> M_dec at z = mu): how much of the real motion the decoder can reach.
"""
from __future__ import annotations

import numpy as np

from .features import moving_start
from .metrics import (ape_ave, displacement_along_facing, facing_drift, foot_height_range, foot_skating, foot_swing,
                      heading_change, planar_speed, stride_frequency, wave_frequency, wave_oscillation,
                      wrist_rise, wrist_wave_distance)
from .skeleton import joint
from .text.describe import describe

LW, RW = joint("left_wrist"), joint("right_wrist")
ANKLES = ("left_ankle", "right_ankle")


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


def control_checks(model, seeds: int = 20) -> dict:
    """Fractions of seeds in which each control does what its text says."""
    out = {}
    gen = lambda text, s, seed: model.generate([(text, s)], seed=seed).joints
    for side, mine, other in (("left", LW, RW), ("right", RW, LW)):
        ok = [wrist_rise(j, mine) > wrist_rise(j, other) for j in
              (gen(f"a person waves with the {side} hand", 4.0, s) for s in range(seeds))]
        ok += [wrist_rise(j, mine) > wrist_rise(j, other) for j in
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


#: fidelity groups: key prefix -> the content label of the real clips (and of the canonical text)
FIDELITY_GROUPS = {"walk": "walk", "run": "run", "wave_left": "wave-left-hand", "wave_right": "wave-right-hand"}
#: measures summarised by the median over motions (the others by the mean): one curving walk in
#: ten should not hide that the others hold their course
MEDIAN_MEASURES = ("facing_drift_deg",)


def fidelity_measures(group: str, fps: float) -> dict:
    """The measures of one fidelity group, name -> f(joints): for waves the hand's oscillation in
    the body frame (:func:`wave_oscillation`) and as the issue measures it (:func:`wrist_wave_distance`);
    and its rate (:func:`wave_frequency`); for walks and runs the feet's forward-backward swing
    (:func:`foot_swing`) and its rate (:func:`stride_frequency`), the toes' and ankles' height range (:func:`foot_height_range`), foot skating and ground speed; for walks also the
    drift of their facing (:func:`facing_drift`)."""
    if group.startswith("wave_"):
        wrist = f"{group.split('_')[1]}_wrist"
        return {"oscillation_m": lambda j: wave_oscillation(j, wrist, fps),
                "wrist_distance_m": lambda j: wrist_wave_distance(j, wrist, fps),
                "frequency_hz": lambda j: wave_frequency(j, wrist, fps)}
    out = {"foot_swing_m": lambda j: foot_swing(j, fps),
           "stride_frequency_hz": lambda j: stride_frequency(j, fps),
           "foot_height_range_m": foot_height_range,
           "ankle_height_range_m": lambda j: foot_height_range(j, ANKLES),
           "foot_skating_m_s": lambda j: foot_skating(j, fps),
           "speed_m_s": lambda j: planar_speed(j, fps)}
    if group == "walk":
        out["facing_drift_deg"] = lambda j: facing_drift(j, fps)
    return out


def compare_to_real(generated: dict, real: dict, fps: float) -> dict:
    """``{group: [joints, ...]}`` of generated and of real motions -> ``{group_measure: {generated,
    real, ratio}}``: each side's mean over its motions (median for :data:`MEDIAN_MEASURES`) and
    generated / real."""
    out = {}
    for group, motions in generated.items():
        for name, f in fidelity_measures(group, fps).items():
            summary = np.median if name in MEDIAN_MEASURES else np.mean
            g, r = (float(summary([f(j) for j in side])) for side in (motions, real[group]))
            out[f"{group}_{name}"] = {"generated": g, "real": r, "ratio": g / r if r else None}
    return out


def real_fidelity_clips(dataset, prepared, seconds: float = 5.0) -> dict:
    """``{group: [joints, ...]}``: the first ``seconds`` of every real test clip of each group's label."""
    frames = int(round(seconds * prepared.fps))
    return {g: [j[:frames] for j in _real(dataset, prepared, label)] for g, label in FIDELITY_GROUPS.items()}


def generated_fidelity_motions(model, seeds: int = 20, seconds: float = 5.0, plant_feet: bool = True) -> dict:
    """``{group: [joints, ...]}``: ``seconds`` of each group's canonical text (:func:`describe`:
    "a person walks forward", "a person waves with the left hand", ...), seeds 0 .. seeds - 1."""
    return {g: [model.generate([(describe(label), seconds)], seed=k, plant_feet=plant_feet).joints
                for k in range(seeds)] for g, label in FIDELITY_GROUPS.items()}


def fidelity(model, dataset, prepared, seeds: int = 20, plant_feet: bool = True, seconds: float = 5.0) -> dict:
    """Generated (sampled z, ``seeds`` seeds, ``seconds`` each) versus the first ``seconds`` of the
    real test clips of the same label, all styles (model frame rate), for walking, running and waving with
    either hand (:func:`fidelity_measures`); ``plant_feet=False`` measures the decoder's raw
    output (no :mod:`ems.contact` cleanup)."""
    return compare_to_real(generated_fidelity_motions(model, seeds, seconds, plant_feet),
                           real_fidelity_clips(dataset, prepared, seconds), model.transform.fps)


def reconstructed_motion(model, features: np.ndarray, plant_feet: bool = False):
    """The motion autoencoder on one real clip: raw features (F, 136) -> M_enc -> M_dec at z = mu
    (no text) -> a :class:`ems.Motion`. Frame 0's root motion is frame 1's, as for training atoms
    (:mod:`ems.data.atoms`); ``plant_feet`` as :meth:`MotionModel.generate`."""
    import torch

    from .generate import output_motion

    raw = moving_start(np.array(features, dtype=np.float64))
    x = torch.as_tensor(model.transform.normalize(raw), dtype=torch.float32, device=model.device)[None]
    model.eval()
    with torch.no_grad():
        mu, _ = model.encode_motion(x, torch.ones(1, len(raw), dtype=torch.bool, device=model.device))
        out = model.decode(mu, torch.tensor([len(raw)], device=model.device))[0].cpu().numpy()
    return output_motion(model, out, ["reconstruction"], [len(raw)], None, True, plant_feet)


def reconstruct(model, features: np.ndarray, plant_feet: bool = False) -> np.ndarray:
    """:func:`reconstructed_motion`'s joints (F, 22, 3)."""
    return reconstructed_motion(model, features, plant_feet).joints


def autoencoder_fidelity(model, dataset, prepared, seconds: float = 5.0, plant_feet: bool = False) -> dict:
    """The decoder's own reach, independent of text: the first ``seconds`` of every real test clip of
    each fidelity group's label, encoded by M_enc and decoded at z = mu, against the same real
    clips, measure by measure as :func:`fidelity` (raw decoder output unless ``plant_feet``)."""
    frames = int(round(seconds * prepared.fps))
    names = {g: dataset.names(split="test", content=label) for g, label in FIDELITY_GROUPS.items()}
    decoded = {g: [reconstruct(model, prepared.clip_features(n)[:frames], plant_feet) for n in ns]
               for g, ns in names.items()}
    return compare_to_real(decoded, real_fidelity_clips(dataset, prepared, seconds), model.transform.fps)


def autoencoder_direction(model, dataset, prepared, content: str = "walk-back", seconds: float = 5.0,
                          splits=("train", "val")) -> dict:
    """Does the motion autoencoder keep the direction of travel? Every real clip of ``content``
    (backward walks: the test split has none, so train and val) encoded and decoded at z = mu:
    the share of clips whose decoded ground displacement along the initial facing
    (:func:`displacement_along_facing`, first ``seconds``) has the sign of the real one, and both
    displacements' means (m)."""
    frames = int(round(seconds * prepared.fps))
    names = [n for split in splits for n in dataset.names(split=split, content=content)]
    real = [displacement_along_facing(prepared.motion(n).joints[:frames]) for n in names]
    decoded = [displacement_along_facing(reconstruct(model, prepared.clip_features(n)[:frames])) for n in names]
    same = [np.sign(r) == np.sign(d) for r, d in zip(real, decoded)]
    return {"content": content, "clips": len(names), "same_direction": float(np.mean(same)) if names else None,
            "real_m": float(np.mean(real)) if names else None, "decoded_m": float(np.mean(decoded)) if names else None}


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
