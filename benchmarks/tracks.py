"""Do simultaneous actions hold as body-part tracks (ems.tracks), where one text fails?

For each pair (a main action and a gesture at once) and each seed, three motions of 4 s:

- **tracks**: ``MotionModel.generate([(main, 4)], tracks=[(gesture, 0.5, 3.5, parts)])``;
- **one text**: the pair said in one atomic action, as the paper's prompts would ("a person
  walks forward while waving the left hand"), ``MotionModel.generate([(text, 4)])``;
- **main alone**: ``MotionModel.generate([(main, 4)])``, the reference for the jerk.

Both controls of a pair must hold in one motion: the main's (ground speed > 0.5 m/s for a walk,
> 1.5 m/s for a run, heading change > 45 degrees for a left turn) and the gesture's (the named
wrist, or both, rising > 0.3 m above where it starts). The target is >= 90 % of seeds as tracks.
The transitions: peak jerk and area under the jerk curve (``ems.metrics.transition_jerk``, 0.5 s
either side) at the track's start and end frames, tracks against the main alone at the same
frames and seed (a ratio near 1: the layering adds no jolt), and against EMS's own connection of
the two as consecutive actions, ``[(main, 0.5), (gesture, 3), (main, 0.5)]``, at its boundaries
(the fair reference where the track changes what the body does, as a walk on the legs of a
standing wave); and foot skating
(``ems.metrics.foot_skating``) of each, which matters where a track owns the legs. In the last
pair the roles turn: the main action is the wave and the walk is the track, on the legs; its
controls are the same two (it walks, the left hand rises).

    python benchmarks/tracks.py --seeds 10

writes benchmarks/results/tracks.json and prints a table. Torch runs on one thread unless ``--threads``.
"""
from __future__ import annotations

import sys

import numpy as np

from ems.metrics import foot_skating, heading_change, planar_speed, transition_jerk, wrist_rise
from ems.skeleton import joint
from ems.tracks import frame_span
from ems.motion import Track
from harness import Benchmark

LW, RW = joint("left_wrist"), joint("right_wrist")
SECONDS, SPAN = 4.0, (0.5, 3.5)
TARGET = 0.9

#: (name, main text, main control, gesture text, its parts, wrists that must rise, the one-text phrasings)
PAIRS = [
    ("walk + wave left", "a person walks forward", "walk", "waves with the left hand", ("left_arm",), (LW,),
     ["a person walks forward while waving the left hand",
      "walks forward and waves with the left hand at the same time"]),
    ("walk + raise left", "a person walks forward", "walk", "raises the left hand", ("left_arm",), (LW,),
     ["a person raises the left hand while walking"]),
    ("walk + raise both hands", "a person walks forward", "walk", "raises both hands", ("both_arms",), (LW, RW),
     ["a person walks forward while raising both hands"]),
    ("run + wave right", "a person runs forward", "run", "waves with the right hand", ("right_arm",), (RW,),
     ["a person runs forward while waving the right hand"]),
    ("turn left + raise right", "a person turns left", "turn", "raises the right hand", ("right_arm",), (RW,),
     ["a person turns left while raising the right hand"]),
    # the other way round: the legs (and the root) take a walk under a standing wave
    ("wave left + walk on the legs", "a person waves with the left hand", "walk", "walks forward", ("legs",), (LW,),
     ["a person waves with the left hand while walking forward"]),
]


def main_holds(control: str, joints: np.ndarray, fps: float) -> tuple[bool, float]:
    if control == "turn":
        value = heading_change(joints)
        return value > 45.0, value
    value = planar_speed(joints, fps)
    return value > (1.5 if control == "run" else 0.5), value


def judge(control, wrists, joints, fps) -> dict:
    ok_main, value = main_holds(control, joints, fps)
    rises = [wrist_rise(joints, w) for w in wrists]
    return {"main": value, "rise": min(rises), "both": bool(ok_main and min(rises) > 0.3)}


def summary(records) -> dict:
    return {"both_hold": float(np.mean([r["both"] for r in records])),
            "main_mean": float(np.mean([r["main"] for r in records])),
            "rise_mean": float(np.mean([r["rise"] for r in records]))}


def run(model, seeds: int) -> dict:
    fps = model.transform.fps
    out = []
    for name, main, control, gesture, parts, wrists, phrasings in PAIRS:
        track = Track(gesture, *SPAN, parts)
        layered, single, skating = [], {p: [] for p in phrasings}, {"tracks": [], "main_alone": [], "in_turn": []}
        jerk = {"tracks": [], "main_alone": [], "in_turn": []}
        in_turn = [(main, SPAN[0]), (gesture, SPAN[1] - SPAN[0]), (main, SECONDS - SPAN[1])]
        for seed in range(seeds):
            alone = model.generate([(main, SECONDS)], seed=seed).joints
            with_track = model.generate([(main, SECONDS)], seed=seed, tracks=[track]).joints
            layered.append(judge(control, wrists, with_track, fps))
            for p in phrasings:
                single[p].append(judge(control, wrists, model.generate([(p, SECONDS)], seed=seed).joints, fps))
            edges = list(frame_span(track, fps, len(alone)))
            jerk["tracks"].append(transition_jerk(with_track, edges, fps))
            jerk["main_alone"].append(transition_jerk(alone, edges, fps))
            consecutive = model.generate(in_turn, seed=seed)
            bounds = [int(round(s.start * fps)) for s in consecutive.segments[1:]]
            jerk["in_turn"].append(transition_jerk(consecutive.joints, bounds, fps))
            for key, joints in (("tracks", with_track), ("main_alone", alone), ("in_turn", consecutive.joints)):
                skating[key].append(foot_skating(joints, fps))
        pj = {k: float(np.mean([j["peak_jerk"] for j in v])) for k, v in jerk.items()}
        auj = {k: float(np.mean([j["area_under_jerk"] for j in v])) for k, v in jerk.items()}
        out.append({"pair": name, "main": main, "gesture": gesture, "parts": list(parts), "control": control,
                    "tracks": summary(layered), "one_text": {p: summary(r) for p, r in single.items()},
                    "edge_peak_jerk": pj, "edge_area_under_jerk": auj,
                    "foot_skating": {k: float(np.mean(v)) for k, v in skating.items()},
                    "peak_jerk_ratio_in_turn": pj["tracks"] / pj["in_turn"],
                    "area_under_jerk_ratio_in_turn": auj["tracks"] / auj["in_turn"],
                    "peak_jerk_ratio": pj["tracks"] / pj["main_alone"],
                    "area_under_jerk_ratio": auj["tracks"] / auj["main_alone"]})
    return {"seeds": seeds, "seconds": SECONDS, "track_span": list(SPAN), "target": TARGET, "pairs": out,
            "all_pairs_meet_target": all(p["tracks"]["both_hold"] >= TARGET for p in out)}


def main(argv=None) -> int:
    bench = Benchmark(__doc__, "tracks.json", checkpoint=True, seeds=10)
    args = bench.parse(argv)
    model = bench.model(args)
    result = run(model, args.seeds)
    result["checkpoint"] = args.checkpoint or "shipped default"
    bench.write(args, result)
    print(f"{'pair':30s} {'as tracks':>9s} {'one text':>9s}  main / rise (tracks)  edge PJ, AUJ: / main alone,"
          " / in turn   skating: tracks, main alone, in turn (m/s)")
    for p in result["pairs"]:
        one = max(s["both_hold"] for s in p["one_text"].values())
        t = p["tracks"]
        fs = p["foot_skating"]
        print(f"{p['pair']:30s} {t['both_hold']:9.0%} {one:9.0%}  {t['main_mean']:6.2f} / {t['rise_mean']:.2f} m"
              f"      {p['peak_jerk_ratio']:.2f}, {p['area_under_jerk_ratio']:.2f} / "
              f"{p['peak_jerk_ratio_in_turn']:.2f}, {p['area_under_jerk_ratio_in_turn']:.2f}"
              f"         {fs['tracks']:.3f}, {fs['main_alone']:.3f}, {fs['in_turn']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
