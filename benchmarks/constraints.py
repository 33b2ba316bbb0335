"""Constraints on the timeline, measured: how close the latent search gets, what the exact
correction leaves, and what meeting them costs the motion.

    python benchmarks/constraints.py --seeds 5 --out benchmarks/results/constraints.json

Cases (each over ``--seeds`` seeds, with and without its constraints, same seed):

* ``line``: three "walks forward" (12 s) held to a straight dense path 14 m up +z;
* ``corner``: the same walks through waypoints turning a 90 degree corner to the right at 4 s;
* ``circle``: the same walks around a dense circle of radius 2 m;
* ``run_10m``: "runs" for 4 s to a waypoint 10 m ahead;
* ``reach``: "waves with the right hand" with the right wrist at a point in front of the shoulder at 2 s;
* ``key_pose``: "walks forward", "raises both hands" holding a real capture frame (the middle of a
  Bandai-Namco test clip of raise-up-both-hands) at 4.5 s;
* ``loop``: "walks forward" for 4 s as a loop, its seam against a real walk's frame-to-frame change;
* ``impossible``: a waypoint 30 m away 2 s in, which must be refused with a message.

For each search setting (``--steps``: 0 = the exact correction alone) it reports the errors
after the search alone and after the correction (cm, median and 95th percentile over seeds and
constraints); and the price: the capture test (:mod:`capture_test`: a logistic regression
telling 4 s windows of the walks from real test walks, walk turns included) with constraints
against without, foot skating (:func:`ems.metrics.foot_skating`) and peak jerk (the jerk curve's
maximum, :func:`ems.metrics.jerk_curve`) against the unconstrained motions, the share of
actions the shipped recogniser gives their label, and the time of a constrained 12 s timeline
on this machine against the unconstrained generation measured in the same run.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from capture_test import cross_validated, real_windows, window_features  # noqa: E402
from harness import Benchmark  # noqa: E402

from ems.constraints import MAX_JOINT_SPEED, Loop, Reach, RootPath, Waypoint, key_pose_from_motion  # noqa: E402
from ems.constraints import search as search_module  # noqa: E402
from ems.constraints.exact import seam  # noqa: E402
from ems.data.bandai import BandaiNamco  # noqa: E402
from ems.errors import EmsError  # noqa: E402
from ems.metrics import foot_skating, jerk_curve  # noqa: E402
from ems.recognition import ActionRecognizer  # noqa: E402
from ems.shipped import default_recognizer  # noqa: E402

WALKS = [("walks forward", 4.0)] * 3


def circle(radius: float = 2.0, seconds: float = 12.0, points: int = 49) -> RootPath:
    t = np.linspace(0, seconds, points)
    a = 2 * np.pi * t / seconds
    return RootPath(tuple((float(s), float(radius - radius * np.cos(x)), float(radius * np.sin(x)))
                          for s, x in zip(t, a)))


def line(length: float = 14.0, seconds: float = 12.0, points: int = 25) -> RootPath:
    t = np.linspace(0, seconds, points)
    return RootPath(tuple((float(s), 0.0, float(length * s / seconds)) for s in t))


def cases(key_pose) -> dict:
    """name -> (actions, constraints, labels of the actions, walks for the capture test?)."""
    return {
        "line": (WALKS, [line()], ["walk"] * 3, True),
        "corner": (WALKS, [Waypoint(4, 0, 4.8), Waypoint(8, -4.8, 4.8, -90.0), Waypoint(12, -9.6, 4.8)], ["walk"] * 3,
                   True),
        "circle": (WALKS, [circle()], ["walk"] * 3, True),
        "run_10m": ([("runs", 4.0)], [Waypoint(4, 0, 10.0)], ["run"], False),
        "reach": ([("waves with the right hand", 4.0)], [Reach(2.0, "right_wrist", (-0.25, 1.45, 0.45))],
                  ["wave-right-hand"], False),
        "key_pose": ([("walks forward", 3.0), ("raises both hands", 3.0)], [key_pose], ["walk", "raise-up-both-hands"],
                     False),
        "loop": ([("walks forward", 4.0)], [Loop()], ["walk"], True),
    }


def percentiles(values) -> dict:
    v = np.asarray(values, dtype=np.float64) * 100
    return {"median_cm": round(float(np.median(v)), 2), "p95_cm": round(float(np.percentile(v, 95)), 2),
            "n": int(len(v))} if len(v) else {}


def errors_of(report: dict, key: str) -> list[float]:
    out = []
    for e in report[key]:
        if e["kind"] == "path":
            out += [e["error"], e["p95"]]
        elif e["kind"] != "loop":
            out.append(e["error"])
    return out


def windows(motion, frames: int) -> list[np.ndarray]:
    """Non-overlapping windows of ``frames`` (the capture test's features)."""
    return [window_features(motion.local_joints[a:a + frames], motion.root[a:a + frames], motion.fps)
            for a in range(0, motion.num_frames - frames + 1, frames)]


def recognised(recognizer, motion, labels) -> list[bool]:
    fps = recognizer.transform.fps
    m = motion.resample(fps) if abs(motion.fps - fps) > 1e-6 else motion
    parts = [m.crop(int(round(s.start * fps)), int(round(s.end * fps))) for s in motion.segments]
    logits = recognizer.logits(parts)
    return [recognizer.labels[int(i)] == want for i, want in zip(logits.argmax(1), labels)]


def fastest_joint(ds, prepared) -> dict:
    """The fastest any joint moves relative to the pelvis (m/s) in the real punches, kicks and
    slashes (every split), at the model's frame rate: what ``MAX_JOINT_SPEED`` is set above."""
    best = {"m_s": 0.0}
    for label in ("punch", "kick", "slash"):
        for name in ds.names(content=label):
            m = prepared.motion(name)
            j = m.joints - m.joints[:, :1]
            v = np.linalg.norm(np.diff(j, axis=0), axis=-1) * m.fps
            if v.max() > best["m_s"]:
                best = {"m_s": round(float(v.max()), 2), "clip": name, "joint": int(v.max(0).argmax())}
    return best


def main() -> None:
    bench = Benchmark(__doc__, "constraints.json", checkpoint=True, data="bandai-namco", seeds=5, threads=2)
    default_steps = search_module.SEARCH_STEPS
    bench.add_argument("--steps", type=int, nargs="+", default=[0, default_steps, 100],
                       help="search settings compared (0: the exact correction alone)")
    args = bench.parse()
    t_start = time.perf_counter()
    model = bench.model(args)
    recognizer = ActionRecognizer.load(default_recognizer())
    ds = BandaiNamco(args.data_dir)
    prepared = ds.prepared(fps=model.transform.fps)
    fps = model.transform.fps
    frames = int(round(4.0 * fps))
    rng = np.random.default_rng(0)
    real = np.concatenate([real_windows(ds, prepared, label, "test", frames, rng)[0]
                           for label in ("walk", "walk-turn-left", "walk-turn-right")])
    raise_clip = ds.names(split="test", content="raise-up-both-hands")[0]
    source = prepared.motion(raise_clip)
    key = key_pose_from_motion(source, source.num_frames // 2, 4.5, f"{raise_clip}#{source.num_frames // 2}")
    walk = prepared.motion(ds.names(split="test", content="walk")[0])
    j = walk.local_joints
    step = np.linalg.norm(np.diff(j, axis=0), axis=-1).mean(-1)
    dv = np.linalg.norm(np.diff(j, 2, axis=0), axis=-1).mean(-1) * fps
    real_walk = {"clip": walk.name, "step_median_cm": round(100 * float(np.median(step)), 2),
                 "step_p95_cm": round(100 * float(np.percentile(step, 95)), 2),
                 "velocity_change_median": round(float(np.median(dv)), 3),
                 "velocity_change_p95": round(float(np.percentile(dv, 95)), 3)}
    all_cases = cases(key)
    free = {}  # (case, seed) -> the unconstrained motion and its time
    for name, (actions, _, _, _) in all_cases.items():
        for seed in range(args.seeds):
            t = time.perf_counter()
            free[name, seed] = (model.generate(actions, seed=seed), time.perf_counter() - t)
    settings = {}
    for steps in args.steps:
        search_module.SEARCH_STEPS = steps
        per_case, gen_windows, free_windows = {}, [], []
        after_search, after, skate, skate_free, jerk, jerk_free, rec, rec_free = ([] for _ in range(8))
        timed, timed_free, speeds = [], [], []
        for name, (actions, constraints, labels, walks) in all_cases.items():
            rows, mark = [], (len(skate), len(rec))
            for seed in range(args.seeds):
                t = time.perf_counter()
                m = model.generate(actions, seed=seed, constraints=constraints)
                seconds = time.perf_counter() - t
                f, f_seconds = free[name, seed]
                report = m.generation["constraints"]
                if sum(s for _, s in actions) == 12.0:
                    timed.append(seconds)
                    timed_free.append(f_seconds)
                speeds.append(report["correction_speed"])
                row = {"seed": seed, "after_search": errors_of(report, "after_search"), "after": errors_of(report, "after"),
                       "warnings": len(report["warnings"]), "seconds": round(seconds, 3)}
                if name == "loop":
                    row["seam"] = {k: round(v, 4) for k, v in report["after"][0].items() if k != "kind"}
                    row["seam_search"] = {k: round(v, 4) for k, v in report["after_search"][0].items() if k != "kind"}
                    row["seam_free"] = {k: round(v, 4) for k, v in seam(f).items()}
                rows.append(row)
                after_search += row["after_search"]
                after += row["after"]
                skate.append(foot_skating(m.joints, fps))
                skate_free.append(foot_skating(f.joints, fps))
                jerk.append(float(jerk_curve(m.joints, fps).max()))
                jerk_free.append(float(jerk_curve(f.joints, fps).max()))
                rec += recognised(recognizer, m, labels)
                rec_free += recognised(recognizer, f, labels)
                if walks:
                    gen_windows += windows(m, frames)
                    free_windows += windows(f, frames)
            per_case[name] = {"after_search": percentiles([e for r in rows for e in r["after_search"]]),
                              "after": percentiles([e for r in rows for e in r["after"]]),
                              "warned": sum(r["warnings"] > 0 for r in rows),
                              "foot_skating": {"constrained": round(statistics.mean(skate[mark[0]:]), 4),
                                               "unconstrained": round(statistics.mean(skate_free[mark[0]:]), 4)},
                              "peak_jerk": {"constrained": round(statistics.mean(jerk[mark[0]:]), 1),
                                            "unconstrained": round(statistics.mean(jerk_free[mark[0]:]), 1)},
                              "recognised": {"constrained": round(float(np.mean(rec[mark[1]:])), 3),
                                             "unconstrained": round(float(np.mean(rec_free[mark[1]:])), 3)},
                              "seeds": rows}
            c = per_case[name]
            print(f"steps {steps:3d} {name:9s} search {c['after_search'].get('median_cm')} / {c['after_search'].get('p95_cm')} "
                  f"exact {c['after'].get('median_cm')} / {c['after'].get('p95_cm')} cm, warned {c['warned']}, skating "
                  f"{c['foot_skating']}, jerk {c['peak_jerk']}, recognised {c['recognised']}", flush=True)
        capture = cross_validated(np.array(gen_windows), real, 5, 10, 0)
        capture_free = cross_validated(np.array(free_windows), real, 5, 10, 0)
        settings[str(steps)] = {
            "steps": steps, "cases": per_case,
            "errors_after_search": percentiles(after_search), "errors_after_correction": percentiles(after),
            "capture_test": {"constrained": round(capture["accuracy"], 3), "unconstrained": round(capture_free["accuracy"], 3),
                             "windows_per_side": capture["windows_per_side"]},
            "foot_skating": {"constrained": round(statistics.mean(skate), 4), "unconstrained": round(statistics.mean(skate_free), 4)},
            "peak_jerk": {"constrained": round(statistics.mean(jerk), 1), "unconstrained": round(statistics.mean(jerk_free), 1)},
            "recognised": {"constrained": round(float(np.mean(rec)), 3), "unconstrained": round(float(np.mean(rec_free)), 3)},
            "correction_speed": {"median": round(float(np.median(speeds)), 3), "max": round(float(np.max(speeds)), 3)},
            "seconds_12s_timeline": {"constrained_median": round(statistics.median(timed), 3),
                                     "unconstrained_median": round(statistics.median(timed_free), 3),
                                     "ratio": round(statistics.median(timed) / statistics.median(timed_free), 2)},
        }
        seams = [r for r in per_case["loop"]["seeds"]]
        settings[str(steps)]["loop_seam"] = {
            key: {k: round(float(np.median([r[key][k] for r in seams])), 4) for k in seams[0][key]}
            for key in ("seam", "seam_search", "seam_free")}
        s = settings[str(steps)]
        print(f"steps {steps:3d}: search {s['errors_after_search']} exact {s['errors_after_correction']} capture "
              f"{s['capture_test']} skating {s['foot_skating']} jerk {s['peak_jerk']} recognised {s['recognised']} "
              f"time {s['seconds_12s_timeline']} loop seam {s['loop_seam']['seam']}", flush=True)
    try:
        model.generate([("runs", 2.0)], constraints=[Waypoint(2.0, 0.0, 30.0)])
        refused = None
    except EmsError as e:
        refused = str(e)
    result = {"checkpoint": str(args.checkpoint or "default"), "seeds": args.seeds, "default_steps": default_steps,
              "real_walk": real_walk, "key_pose_source": key.source, "settings": settings,
              "fastest_joint_in_capture": fastest_joint(ds, prepared), "max_joint_speed": MAX_JOINT_SPEED,
              "impossible": {"asked": "a waypoint 30 m ahead at 2 s of 'runs'", "refused": refused},
              "torch_threads": torch.get_num_threads(), "seconds": round(time.perf_counter() - t_start, 1)}
    print(f"impossible: {refused}\nran in {result['seconds']} s")
    bench.write(args, result)


if __name__ == "__main__":
    main()
