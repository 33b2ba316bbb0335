"""Passes for capture? A simple classifier tells windows of generated motion from real test clips.

    python benchmarks/capture_test.py --checkpoint checkpoints_stub/ems-small --seeds 10 \
        --out benchmarks/results/capture_test.json

For each label: one window of up to 4 s from every real test clip of the label (at a random,
seeded offset; a clip shorter than 4 s is one whole window) and one from each of ``--seeds``
generated motions of the label's canonical text (``ems.text.describe``; 4-6 s, cut to a 4 s window
at a random offset, or, matched to a real clip shorter than 4 s, that clip's duration whole). Each
window becomes statistics of its motion (:func:`window_features`): per joint, the mean, std and
10th / 50th / 90th percentiles of speed and of acceleration in the body frame, and of the
pelvis's ground speed. A standardised logistic regression is trained and scored by
stratified k-fold cross-validation on equal numbers of windows per side (the larger side
subsampled, ``--repeats`` times with fresh subsamples; chance is 50 %). One window per clip or
seed keeps every motion in one fold. Control: real test windows against real val windows of
the same labels, by the same procedure (near 50 % when the classifier finds no artefact). Goal:
accuracy <= 75 % for every label. And per feature group (:data:`GROUPS`: mean speed, mean
acceleration, the acceleration's spread over the window, the pelvis's ground speed), pooled over
labels: the accuracy of the classifier on that group alone and generated / real.

``--reconstruct`` puts the motion autoencoder's own reconstruction of each real test window in
place of generated motion (:func:`reconstructed_windows`): if the classifier tells even those
apart, the difference is made by the decoder, not by what the text asks for.
"""
from __future__ import annotations

import time

import numpy as np

from ems.data.bandai import BandaiNamco
from ems.text.describe import describe
from harness import Benchmark

LABELS = ("walk", "run", "walk-turn-left", "walk-turn-right", "wave-left-hand", "wave-right-hand",
          "wave-both-hands", "raise-up-left-hand", "raise-up-right-hand", "raise-up-both-hands")
WINDOW_SECONDS, MIN_SECONDS = 4.0, 1.0
GENERATED_SECONDS = (4.0, 6.0)  # a generated motion's duration, drawn uniformly, when matched to a long clip
GOAL = 0.75
PERCENTILES = (10, 50, 90)


def statistics(x: np.ndarray) -> np.ndarray:
    """(frames, columns) -> mean, std and :data:`PERCENTILES` of each column over the frames."""
    return np.concatenate([x.mean(0), x.std(0), *np.percentile(x, PERCENTILES, axis=0)])


def window_features(local_joints: np.ndarray, root: np.ndarray, fps: float) -> np.ndarray:
    """Statistics of one window: per-joint speed (m/s) and acceleration (m/s^2) of the body-frame
    joints (:attr:`ems.Motion.local_joints`, F x 22 x 3) and the ground speed of the pelvis
    (``root``: its global positions, F x 3)."""
    speed = np.linalg.norm(np.diff(local_joints, axis=0), axis=-1) * fps
    acceleration = np.linalg.norm(np.diff(local_joints, 2, axis=0), axis=-1) * fps ** 2
    ground = np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=-1)[:, None] * fps
    return np.concatenate([statistics(speed), statistics(acceleration), statistics(ground)])


#: the columns of :func:`window_features` that each feature group reads (22 joints; statistics()
#: lays out mean, std, p10, p50, p90 of each column in turn): the classifier is also run on each
#: group alone, so that a reader sees where generated and real differ
J, STATS = 22, 1 + 1 + len(PERCENTILES)
GROUPS = {"per-joint speed (mean)": slice(0, J),
          "per-joint acceleration (mean)": slice(STATS * J, STATS * J + J),
          "per-joint acceleration (spread over the window)": slice(STATS * J + J, STATS * J + 2 * J),
          "pelvis ground speed (all statistics)": slice(2 * STATS * J, 2 * STATS * J + STATS)}


def group_rows(gen: dict, real: dict, folds: int, repeats: int, C: float) -> dict:
    """Per feature group, pooled over labels: the classifier's accuracy on that group's columns
    alone, and generated / real (the median over labels of the ratio of the group's mean value)."""
    out = {}
    for name, cols in GROUPS.items():
        per = {label: cross_validated(gen[label][:, cols], real[label][:, cols], folds, repeats, 0, C)
               for label in gen}
        ratio = [float(gen[label][:, cols].mean() / max(real[label][:, cols].mean(), 1e-12)) for label in gen
                 if len(real[label])]
        out[name] = {"accuracy": overall(per)["accuracy"], "generated_over_real": float(np.median(ratio))}
    return out


def window(motion, frames: int, rng: np.random.Generator) -> np.ndarray:
    """The features of a ``frames``-long window of a motion at a random offset (all of it if shorter)."""
    start = int(rng.integers(0, max(0, motion.num_frames - frames) + 1))
    part = slice(start, start + frames)
    return window_features(motion.local_joints[part], motion.root[part], motion.fps)


def real_windows(dataset, prepared, label: str, split: str, frames: int, rng) -> tuple[np.ndarray, list[int]]:
    """One window per real clip of ``label`` in ``split`` at least :data:`MIN_SECONDS` long; and
    the clips' lengths (frames)."""
    motions = [prepared.motion(n) for n in dataset.names(split=split, content=label)]
    motions = [m for m in motions if m.duration >= MIN_SECONDS]
    return np.array([window(m, frames, rng) for m in motions]), [m.num_frames for m in motions]


def generated_windows(model, text: str, seeds: int, real_lengths: list[int], frames: int, rng,
                      plant_feet: bool = True) -> np.ndarray:
    """One window per seed of ``text``: generated 4-6 s and windowed at a random offset, or, when
    the real clip it is matched to (in a seeded shuffled order) is shorter than the window,
    generated at that clip's duration and taken whole."""
    fps = model.transform.fps
    matched = rng.permutation(np.resize(real_lengths, seeds))
    out = []
    for seed, length in enumerate(matched):
        seconds = length / fps if length < frames else float(rng.uniform(*GENERATED_SECONDS))
        out.append(window(model.generate([(text, seconds)], seed=seed, plant_feet=plant_feet), frames, rng))
    return np.array(out)


def reconstructed_windows(model, dataset, prepared, label: str, frames: int, rng) -> np.ndarray:
    """One window per real test clip of ``label`` (as :func:`real_windows`, at a fresh random
    offset) passed through the motion autoencoder: M_enc's mean z decoded by M_dec, the decoder's
    raw output. Told apart from capture, it is what the decoder alone costs, whatever the text does."""
    from ems.evaluate import reconstructed_motion

    out = []
    for name in dataset.names(split="test", content=label):
        m = prepared.motion(name)
        if m.duration < MIN_SECONDS:
            continue
        start = int(rng.integers(0, max(0, m.num_frames - frames) + 1))
        r = reconstructed_motion(model, m.crop(start, min(start + frames, m.num_frames)).features(model.transform))
        out.append(window_features(r.local_joints, r.root, r.fps))
    return np.array(out)


def cross_validated(a: np.ndarray, b: np.ndarray, folds: int, repeats: int, seed: int, C: float = 1.0) -> dict:
    """Accuracy of a standardised logistic regression telling the rows of ``a`` from those of ``b``,
    by stratified k-fold cross-validation on ``n = min(len(a), len(b))`` rows of each (the larger
    side subsampled afresh for each of ``repeats``): the share of held-out windows named right."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import StratifiedKFold
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    n = min(len(a), len(b))
    k = min(folds, n)
    if k < 2:
        return {"accuracy": None, "accuracy_std": None, "windows_per_side": n, "folds": k, "correct": 0}
    rng = np.random.default_rng(seed)
    scores, correct = [], 0
    for r in range(repeats):
        x = np.concatenate([a[rng.choice(len(a), n, replace=False)], b[rng.choice(len(b), n, replace=False)]])
        y = np.repeat([0, 1], n)
        hits = 0
        for train, test in StratifiedKFold(k, shuffle=True, random_state=seed + r).split(x, y):
            clf = make_pipeline(StandardScaler(), LogisticRegression(C=C, max_iter=5000))
            clf.fit(x[train], y[train])
            hits += int((clf.predict(x[test]) == y[test]).sum())
        scores.append(hits / (2 * n))
        correct += hits
    return {"accuracy": float(np.mean(scores)), "accuracy_std": float(np.std(scores)), "windows_per_side": n,
            "folds": k, "correct": correct / repeats}


def overall(per_label: dict) -> dict:
    """Pooled over labels: held-out windows named right over all windows (mean over repeats)."""
    rows = [r for r in per_label.values() if r["accuracy"] is not None]
    windows = sum(2 * r["windows_per_side"] for r in rows)
    return {"accuracy": sum(r["correct"] for r in rows) / windows if windows else None, "windows": windows}


def fmt(accuracy) -> str:
    return "—" if accuracy is None else f"{accuracy:.2f}"


def main() -> None:
    bench = Benchmark(__doc__, "capture_test.json", checkpoint="required", data="bandai-namco", seeds=20)
    bench.add_argument("--labels", nargs="+", default=list(LABELS))
    bench.add_argument("--folds", type=int, default=5)
    bench.add_argument("--repeats", type=int, default=10, help="fresh balanced subsamples, each cross-validated")
    bench.add_argument("--C", type=float, default=1.0, help="inverse L2 strength of the logistic regression")
    bench.add_argument("--no-plant-feet", action="store_true", help="the decoder's raw output (no foot cleanup)")
    bench.add_argument("--reconstruct", action="store_true",
                       help="instead of generating from text, the motion autoencoder's raw reconstruction of each real "
                            "test window: what the decoder alone costs")
    args = bench.parse()
    t = time.perf_counter()
    model = bench.model(args)
    ds = BandaiNamco(args.data_dir)
    prepared = ds.prepared(fps=model.transform.fps)
    frames = int(round(WINDOW_SECONDS * model.transform.fps))
    rng = np.random.default_rng(0)
    labels, control, gen_windows, real_windows_of = {}, {}, {}, {}
    for label in args.labels:
        text = describe(label)
        real, lengths = real_windows(ds, prepared, label, "test", frames, rng)
        val, _ = real_windows(ds, prepared, label, "val", frames, rng)
        gen = (reconstructed_windows(model, ds, prepared, label, frames, rng) if args.reconstruct else
               generated_windows(model, text, args.seeds, lengths, frames, rng, not args.no_plant_feet))
        gen_windows[label], real_windows_of[label] = gen, real
        labels[label] = {"text": text, "real_windows": len(real), "generated_windows": len(gen),
                         **cross_validated(gen, real, args.folds, args.repeats, 0, args.C)}
        control[label] = {"test_windows": len(real), "val_windows": len(val),
                          **cross_validated(real, val, args.folds, args.repeats, 0, args.C)}
        print(f"{label:22s} generated vs real {fmt(labels[label]['accuracy'])} ({labels[label]['windows_per_side']} "
              f"a side); real test vs val {fmt(control[label]['accuracy'])} ({control[label]['windows_per_side']} a side)")
    result = {"checkpoint": str(args.checkpoint), "seeds": args.seeds, "window_seconds": WINDOW_SECONDS,
              "min_clip_seconds": MIN_SECONDS, "generated_seconds": GENERATED_SECONDS, "folds": args.folds,
              "repeats": args.repeats, "C": args.C, "plant_feet": not (args.no_plant_feet or args.reconstruct),
              "source": "reconstruction" if args.reconstruct else "text", "goal_accuracy": GOAL,
              "features": "per joint (body frame) and for the pelvis's ground speed: mean, std, p10, p50, p90 "
                          "of speed and of acceleration",
              "labels": labels, "overall": overall(labels),
              "groups": group_rows(gen_windows, real_windows_of, args.folds, args.repeats, args.C),
              "real_vs_real": {"labels": control, "overall": overall(control)}}
    result["goal_met"] = all(r["accuracy"] is not None and r["accuracy"] <= GOAL for r in labels.values())
    result["seconds"] = round(time.perf_counter() - t, 1)
    bench.write(args, result)
    print(f"all labels: generated vs real {result['overall']['accuracy']:.2f} ({result['overall']['windows']} windows); "
          f"real test vs val {result['real_vs_real']['overall']['accuracy']:.2f}; goal (<= {GOAL}) met: "
          f"{result['goal_met']}; {result['seconds']} s")


if __name__ == "__main__":
    main()
