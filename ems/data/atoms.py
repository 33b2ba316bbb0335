"""Training samples for EMS (section 3.4): atomic actions with their context and synthetic twins.

Training draws atomic actions from multi-action sequences of the train split
(:mod:`ems.data.sequences`). Each sample carries

* its prompt-engineered text W_i and its neighbours' W_{i-1}, W_{i+1} (section 3.1);
* its ground-truth features H^i, and the ground-truth connection window
  ``[last P frames of i-1 | i | first P frames of i+1]`` with the neighbours' P frames;
* a synthetic twin (section 3.3), drawn fresh each time: the mirror image with "left" <->
  "right" swapped when the text names a side (with probability ``mirror_or_speed``), else a
  speed change by a ratio from [0.3, 3] with "quickly" / "fast" / "slowly" added (a jump is
  never re-timed: :data:`NO_SPEED_TWIN`); with ``mirror_one_sided``, an action the data has on
  one side only (a left-leg kick with no right-leg kick: :func:`one_sided`) always gets its
  mirror, its only other side;

and a share ``full_fraction`` of each batch are whole sequences with their full description,
so that the same model can also decode a paragraph at once ("Ours (full)").

Locomotion atoms may start at their first left heel strike (``align_gait``): a model that
regresses motion from text averages over gait phase, and the feet then glide (docs/data.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..augment import SPEED_RANGE, change_speed, mirror, random_speed_ratio
from ..features import FeatureTransform, moving_start
from ..motion import Motion
from ..skeleton import joint
from ..text import add_speed, context, full_description, names_side, prompt_heads, swap_sides
from .batch import TrainingBatch, pad
from .sequences import SequenceBuilder

LOCOMOTION = ("walk", "run", "dash")
#: actions whose synthetic twin is never re-timed: a jump slowed or sped up breaks gravity, so its
#: twin is its mirror image (the text unchanged: it names no side)
NO_SPEED_TWIN = ("jump",)


def one_sided(contents) -> set[str]:
    """The labels that name a side whose other side is not among ``contents``
    (``kick-left-leg`` without ``kick-right-leg``): their mirror twin is the only other side."""
    swap = {"left": "right", "right": "left"}
    other = lambda c: "-".join(swap.get(w, w) for w in c.split("-"))
    return {c for c in contents if other(c) != c and other(c) not in contents}


@dataclass
class TrainSequence:
    features: np.ndarray  # (F, 136) raw
    bounds: list[tuple[int, int]]  # frame range of each atomic action
    prompts: list[str]  # W_i after prompt engineering
    contents: list[str]
    gait_start: list[int]  # frame offset of each action's first left heel strike (0 if none)
    texts: list[str]  # the atomic texts, before prompt engineering


def first_left_heel_strike(joints: np.ndarray, fps: float, within: float = 1.5) -> int:
    """The first frame where the left ankle, having swung up at least 4 cm, comes down to a
    local height minimum; 0 if there is none in the first ``within`` seconds."""
    y = joints[:, joint("left_ankle"), 1]
    limit = min(len(y) - 1, int(within * fps))
    low = y[0]
    raised = False
    for t in range(1, limit):
        raised = raised or y[t] > low + 0.04
        low = min(low, y[t]) if not raised else low
        if raised and y[t] <= y[t - 1] and y[t] <= y[t + 1] and y[t] < low + 0.03:
            return t
    return 0


class AtomicSamples:
    """The training set of atomic actions: built once, drawn from with a seeded generator;
    features normalised with ``transform`` (the model's)."""

    def __init__(self, dataset, prepared, cfg, transform: FeatureTransform, split: str = "train",
                 count: int | None = None):
        self.cfg, self.transform = cfg, transform
        # single actions too, so that a lone action's prompt ("The person ...") is seen in training
        builder = SequenceBuilder(dataset, prepared, split, seed=cfg.seed, min_actions=1,
                                  label_weights=cfg.label_weights if split == "train" else None)
        self.sequences: list[TrainSequence] = []
        for s in range(count or cfg.train_sequences):
            seq = builder.build(s)
            m = seq.motion
            f = m.features(self.transform)
            joints = m.joints
            bounds = [(int(round(x.start * m.fps)), int(round(x.end * m.fps))) for x in m.segments]
            contents = [dataset.clips[c].content for c in seq.spec.clips]
            gait = [first_left_heel_strike(joints[a:b], m.fps)
                    if cfg.align_gait and any(c.startswith(l) for l in LOCOMOTION) else 0
                    for (a, b), c in zip(bounds, contents)]
            self.sequences.append(TrainSequence(f, bounds, prompt_heads(seq.texts), contents, gait,
                                                list(seq.texts)))
        self.atoms = [(s, i) for s, seq in enumerate(self.sequences) for i in range(len(seq.bounds))]
        self.max_frames = int(round(cfg.max_action_seconds * cfg.fps))
        self.one_sided = one_sided({c.content for c in dataset.clips.values()}) if cfg.mirror_one_sided else set()
        self.min_frames = max(2 * cfg.window + 1, int(round(cfg.min_action_seconds * cfg.fps)))

    def __len__(self) -> int:
        return len(self.atoms)

    # -- one batch ----------------------------------------------------------------------------------
    def _norm(self, f: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(self.transform.normalize(f), dtype=torch.float32)

    def _synthetic(self, raw: np.ndarray, text: str, rng: np.random.Generator, content: str = ""):
        """A synthetic twin (features, text) of an atom (paper 3.3)."""
        motion = Motion.from_features(raw, self.transform)
        if content in NO_SPEED_TWIN or (names_side(text) and (
                content in self.one_sided or rng.random() < self.cfg.mirror_or_speed)):
            return mirror(motion).features(self.transform), swap_sides(text)
        low = max(SPEED_RANGE[0], len(raw) / self.max_frames)  # a slowed atom must still fit
        ratio = random_speed_ratio(rng, low)
        if abs(np.log(ratio)) < np.log(1.25):  # too close to 1 to be a contrast
            ratio = 1.25 ** (1 if ratio >= 1 else -1) if low < 0.8 else 1.25
        out = change_speed(motion, ratio, relabel=False)
        return out.features(self.transform), add_speed(text, ratio, rng)

    def batch(self, size: int, rng: np.random.Generator, seed: int = 0) -> TrainingBatch:
        """``size`` atoms (plus ``full_fraction`` whole sequences) as padded tensors; ``seed``
        seeds the batch's reparameterisation noise (:class:`ems.model.paths.TrainingNoise`)."""
        P = self.cfg.window
        n_full = int(round(size * self.cfg.full_fraction))
        picks = [self.atoms[k] for k in rng.integers(len(self.atoms), size=size - n_full)]
        atoms, windows, syn, syn_texts, contexts, keys, pads, head_ok = [], [], [], [], [], [], [], []
        connection_lengths, prev_real = [], []
        for s, i in picks:
            seq = self.sequences[s]
            a, b = seq.bounds[i]
            a0 = a + seq.gait_start[i]
            if b - a0 < self.min_frames:  # too little left after the heel strike: keep the whole atom
                a0 = a
            raw = seq.features[a0:b][: self.max_frames].copy()
            atoms.append(self._norm(moving_start(raw)))  # an atom starts moving, not from rest
            contexts.append(context(seq.prompts, i))
            prev, _, nxt = contexts[-1]
            # N_cvae's window [P frames before | the atom | P frames after]; an atom that starts at
            # its heel strike keeps that start, with the P real frames before it as "before"
            # (not the cached tail of i-1, which ends at a), so the window's gait phase is aligned too
            start = a0
            lo, hi = (max(0, start - P) if i > 0 else start), (min(len(seq.features), b + P) if nxt else b)
            windows.append(self._norm(seq.features[lo:hi]))
            pads.append((start - lo, hi - b))
            keys.append((s, i))
            head_ok.append(a0 == a and b - a0 <= self.max_frames)
            prev_real.append(a0 > a)
            connection_lengths.append(b - start)
            if self.cfg.synthetic:
                f, t = self._synthetic(raw, seq.prompts[i], rng, seq.contents[i])
                syn.append(self._norm(moving_start(f)))  # as the original: no stop at frame 0
                syn_texts.append((prev, t, nxt))  # the twin keeps the neighbours' texts (section 3.4)
        full = self.full_batch(n_full, rng, seed)
        return TrainingBatch(
            seed=seed, global_rows=size, rows=list(range(len(atoms))), atoms=pad(atoms), contexts=contexts,
            windows=pad(windows), window_pads=torch.tensor(pads), keys=keys, head_ok=head_ok,
            prev_is_ground_truth=prev_real, connection_lengths=torch.tensor(connection_lengths),
            synthetic=pad(syn) if syn else None, synthetic_contexts=syn_texts,
            full_rows=full.full_rows, full=full.full, full_contexts=full.full_contexts)

    def full_batch(self, size: int, rng: np.random.Generator, seed: int = 0) -> TrainingBatch:
        """``size`` whole sequences (up to ``max_full_seconds``, ending on whole actions) with
        their full description: the "Ours (full)" share of a batch, and all of a TEMOS-like one."""
        full, full_texts = [], []
        for s in rng.integers(len(self.sequences), size=size):
            seq = self.sequences[int(s)]
            cut = int(self.cfg.max_full_seconds * self.cfg.fps)
            end = max((b for a, b in seq.bounds if b <= cut), default=seq.bounds[0][1])  # whole actions only
            full.append(self._norm(seq.features[:end]))
            covered = [t for (a, b), t in zip(seq.bounds, seq.texts) if b <= end]
            full_texts.append(("", full_description(covered), ""))
        return TrainingBatch.whole_sequences(seed, pad(full) if full else None, full_texts)
