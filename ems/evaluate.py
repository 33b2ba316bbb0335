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


def fidelity(model, dataset, prepared, seeds: int = 20) -> dict:
    """Generated versus real (test split, model frame rate) for walking, running and waving."""
    fps = model.transform.fps
    gen = lambda text, s: [model.generate([(text, s)], seed=k).joints for k in range(seeds)]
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
