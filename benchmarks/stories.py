"""Stories across both datasets: timelines mixing Bandai-Namco and HDM05 actions, factorized and full.

    python benchmarks/stories.py --seeds 10 [--checkpoint DIR] [--videos]

For each story (:data:`STORIES`), over seeds 0 .. seeds-1, the factorized motion
(``MotionModel.generate``) and the same model given the whole paragraph (``MotionModel.generate_full``) are
measured:

- per HDM05 action of the story, its physical measure (:mod:`ems.action_measures`) on its own
  segment, judged against the real test-actor clips' median (the rule of
  ``benchmarks/action_measures.py``); for the full description, on the same time span;
- at the joins: peak jerk and area under the jerk curve within 0.5 s of each boundary
  (:func:`ems.metrics.transition_jerk`, FlowMDM's PJ / AUJ) and foot skating within 0.5 s of each
  boundary (:func:`ems.metrics.foot_skating`);
- the same join measures on real sequences of the mixed data's test split (clips of both
  datasets joined by :mod:`ems.data.sequences`), as the reference a natural join is held to.

``--videos`` also writes a two-panel video (factorized above, full description below) and a
trail still of seed 0 of each story to ``docs/images/story-N.mp4`` / ``story-N.png``.
Writes ``benchmarks/results/stories.json`` (or ``--out``).
"""
from __future__ import annotations

import sys
import time

import numpy as np

from ems.config import MODEL_FPS

from harness import REPO, SHARED_DATA, Benchmark

#: (a name, the timeline: text and seconds, the content label of each action)
STORIES = [
    ("walk, put down, squat, jump, lie down",
     [("walks forward", 3.0), ("puts the box on the floor", 3.0), ("squats", 2.0), ("jumps", 1.5),
      ("lies down", 5.0)],
     ["walk", "put-down-right-hand", "squat", "jump", "lie-down"]),
    ("run, throw, wave",
     [("runs", 3.0), ("throws a ball", 3.0), ("waves with the right hand", 3.0)],
     ["run", "throw-ball", "wave-right-hand"]),
]
JOIN_SECONDS = 0.5


def join_measures(joints: np.ndarray, bounds: list[int], fps: float) -> dict:
    """Peak jerk, area under jerk, and foot skating within JOIN_SECONDS of each boundary frame."""
    from ems.metrics import foot_skating, transition_jerk

    jerk = transition_jerk(joints, bounds, fps, JOIN_SECONDS)
    w = int(round(JOIN_SECONDS * fps))
    skate = [foot_skating(joints[max(0, b - w):b + w], fps) for b in bounds]
    return {"peak_jerk": jerk["peak_jerk"], "area_under_jerk": jerk["area_under_jerk"],
            "foot_skating": float(np.mean(skate)) if skate else float("nan")}


def frames_of(motion) -> list[tuple[int, int]]:
    return [(int(round(s.start * motion.fps)), int(round(s.end * motion.fps))) for s in motion.segments]


def real_references(count: int) -> dict:
    """Join measures over real test sequences of both datasets (the reference)."""
    from ems.data.sequences import SequenceBuilder
    from ems.data.sources import open_motion_data

    ds = open_motion_data([SHARED_DATA / "bandai-namco", SHARED_DATA / "hdm05-subset"])
    builder = SequenceBuilder(ds, ds.prepared(), "test")
    rows = []
    for i in range(count):
        m = builder.build(i).motion
        rows.append(join_measures(m.joints, [a for a, _ in frames_of(m)[1:]], m.fps))
    return {k: float(np.median([r[k] for r in rows])) for k in rows[0]} | {"sequences": count}


def real_medians() -> dict:
    """Per HDM05 label, the median of each of its measures over the real test-actor clips."""
    from ems.action_measures import MEASURES, measure, real_label
    from ems.data.hdm05 import HDM05

    ds = HDM05(SHARED_DATA / "hdm05-subset")
    out = {}
    for label in MEASURES:
        names = ds.names(split="test", content=real_label(label))
        values = [measure(real_label(label), ds.motion(n, fps=MODEL_FPS).joints, MODEL_FPS) for n in names]
        if values:
            out[label] = [float(v) for v in np.median(np.array(values), axis=0)]
    return out


def judge_actions(motion, labels, spans, medians) -> dict:
    """Each HDM05 action's measures on its own frames, and whether all of them pass."""
    from ems.action_measures import MEASURES, measure, passes

    out = {}
    for label, (a, b) in zip(labels, spans):
        if label in MEASURES and label in medians:
            values = measure(label, motion.joints[a:b], motion.fps)
            ok = all(passes(v, r, m.small_is_goal) for v, r, m in zip(values, medians[label], MEASURES[label]))
            out[label] = {"values": [float(v) for v in values], "passes": bool(ok)}
    return out


def main(argv=None) -> int:
    bench = Benchmark(__doc__, "stories.json", checkpoint=True, seeds=10)
    bench.add_argument("--reference-sequences", type=int, default=50)
    bench.add_argument("--videos", action="store_true")
    args = bench.parse(argv)

    from ems.text import full_description

    started = time.perf_counter()
    model = bench.model(args)
    medians = real_medians()
    result = {"benchmark": "stories", "checkpoint": str(args.checkpoint or "shipped default"), "seeds": args.seeds,
              "real_joins": real_references(args.reference_sequences), "real_medians": medians, "stories": []}
    for k, (name, timeline, labels) in enumerate(STORIES, 1):
        paragraph = full_description([t for t, _ in timeline])
        total = sum(s for _, s in timeline)
        rows = {"factorized": [], "full": []}
        for seed in range(args.seeds):
            fact = model.generate(timeline, seed=seed)
            spans = frames_of(fact)
            full = model.generate_full(paragraph, total, seed=seed)
            for kind, motion in (("factorized", fact), ("full", full)):
                rows[kind].append({"joins": join_measures(motion.joints, [a for a, _ in spans[1:]], motion.fps),
                                   "actions": judge_actions(motion, labels, spans, medians)})
            if args.videos and seed == 0:
                from ems.views import render_motions, save_trail_png

                shown = full.with_segments([(paragraph, 0.0, full.duration)])
                images = REPO / "docs" / "images"
                render_motions([fact, shown], images / f"story-{k}.mp4",
                               captions=["EMS, factorized", "the same model given the whole paragraph"])
                save_trail_png([fact, shown], images / f"story-{k}.png",
                               captions=["EMS, factorized", "the whole paragraph at once"], width=640, height=340)
        story = {"name": name, "timeline": timeline, "paragraph": paragraph}
        for kind, rs in rows.items():
            story[kind] = {
                "joins": {m: float(np.median([r["joins"][m] for r in rs])) for m in rs[0]["joins"]},
                "actions": {label: {"pass_share": float(np.mean([r["actions"][label]["passes"] for r in rs])),
                                    "median": [float(v) for v in np.median([r["actions"][label]["values"] for r in rs], axis=0)],
                                    "real_median": medians[label]}
                            for label in rs[0]["actions"]}}
        result["stories"].append(story)
    result["wall_seconds"] = round(time.perf_counter() - started, 1)
    bench.write(args, result)
    ref = result["real_joins"]
    print(f"real joins (median of {ref['sequences']} test sequences): peak jerk {ref['peak_jerk']:.0f} m/s^3, "
          f"AUJ {ref['area_under_jerk']:.1f} m/s^2, foot skating {ref['foot_skating']:.3f} m/s")
    print("| story | mode | peak jerk | AUJ | foot skating | actions performed (share of seeds) |")
    print("|---|---|---|---|---|---|")
    for s in result["stories"]:
        for kind in ("factorized", "full"):
            j, acts = s[kind]["joins"], s[kind]["actions"]
            said = ", ".join(f"{label} {a['pass_share']:.0%}" for label, a in acts.items())
            print(f"| {s['name']} | {kind} | {j['peak_jerk']:.0f} | {j['area_under_jerk']:.1f} | "
                  f"{j['foot_skating']:.3f} | {said} |")
    print(f"-> {args.out} ({result['wall_seconds']} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
