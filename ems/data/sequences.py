"""BABEL-like multi-action sequences built from atomic clips (deterministic, seeded).

BABEL gives long motions with frame-level action labels; Bandai-Namco gives one action per
clip. A sequence here is 2-8 clips of one split played one after another: each clip starts
where the previous one ended (position and heading), with a cross-fade of ``blend_seconds``
plus the time needed to change speed at a plausible rate (a run slows down rather than
stopping dead), so that the joins are motion a person could make rather than a jump cut (the
connection net learns its transitions from these). The long set draws clips until it passes
20 s. Every atomic action gets a seeded
description of its clip's labels, and the sequence's segments carry texts and durations.

Concatenation happens in feature space (:mod:`ems.features`): root velocities and heading
velocity are in the body frame, so integrating the joined features re-anchors every clip at
the end of the previous one by construction. The cross-fade blends features linearly and the
6D rotations are re-orthonormalised (Gram-Schmidt) when decoded.

Sequence ``i`` of a split depends only on (split, i, seed) and the split's clip names, so
``test:0`` is the same sequence on every machine.

A clip that ends on the floor (:data:`ENDS_DOWN`: a lie-down) closes its sequence: no clip of the
data gets up again, and a 0.3 s cross-fade into the next clip's standing start would teach the
model that lying down ends by springing back up.
"""
from __future__ import annotations

import re
import zlib
from dataclasses import dataclass

import numpy as np

from ..errors import EmsError
from ..features import PLANAR_VELOCITY, VELOCITIES, ramp
from ..motion import Motion, Segment
from .bandai import SPLITS

MIN_CLIP_SECONDS, MAX_CLIP_SECONDS = 1.0, 10.0  # a source may allow shorter clips (its min_seconds: HDM05 0.4 s)
LONG_SECONDS = 20.0
MAX_TRANSITION_ACCEL = 3.0  # m/s^2: how fast a cross-fade may change the body's speed
#: actions that end on the floor: drawn only as a sequence's last clip (module text)
ENDS_DOWN = ("lie-down",)


@dataclass(frozen=True)
class SequenceSpec:
    """The recipe of a sequence: which clips, in which order, with which texts."""

    name: str  # e.g. "test:0" or "long:3"
    clips: tuple[str, ...]
    texts: tuple[str, ...]


@dataclass
class Sequence:
    spec: SequenceSpec
    motion: Motion  # with one segment per atomic action

    @property
    def texts(self) -> list[str]:
        return [s.text for s in self.motion.segments]

    @property
    def durations(self) -> list[float]:
        return [s.duration for s in self.motion.segments]

    @property
    def full_description(self) -> str:
        from ..text import full_description

        return full_description(self.texts)


def parse_sequence_id(text: str) -> tuple[str, int]:
    """``"test:0"`` -> ("test", 0); the kinds are the splits and "long"."""
    kind, _, index = str(text).partition(":")
    if kind not in (*SPLITS, "long") or not re.fullmatch(r"[0-9]+", index):
        raise EmsError(f"a sequence is named SPLIT:INDEX with SPLIT one of {', '.join((*SPLITS, 'long'))}, "
                       f"e.g. test:0; got '{text}'")
    return kind, int(index)


class SequenceBuilder:
    """Builds the sequences of one split (or the long test set, or ``all`` clips) from prepared clips."""

    def __init__(self, dataset, prepared, kind: str = "test", *, seed: int = 0, min_actions: int = 2,
                 max_actions: int = 8, blend_seconds: float = 0.3, label_weights: dict | None = None):
        if kind not in (*SPLITS, "long", "all"):
            raise EmsError(f"unknown sequence set '{kind}': choose train, val, test, long or all")
        if not 1 <= min_actions <= max_actions:
            raise EmsError(f"need 1 <= min_actions <= max_actions, got {min_actions}, {max_actions}")
        self.dataset, self.prepared, self.kind, self.seed = dataset, prepared, kind, seed
        self.min_actions, self.max_actions, self.blend_seconds = min_actions, max_actions, blend_seconds
        split = "test" if kind == "long" else None if kind == "all" else kind  # all: every clip of the data
        fps = prepared.fps
        lengths = dict(zip(prepared.names, prepared.lengths))
        shortest = getattr(dataset, "min_seconds", lambda name: MIN_CLIP_SECONDS)
        self.pool = [n for n in dataset.names(split=split)
                     if n in lengths and shortest(n) <= lengths[n] / fps <= MAX_CLIP_SECONDS]
        if len(self.pool) < 2:
            raise EmsError(f"the {split} split has too few clips ({len(self.pool)}) to build sequences")
        # a mix of sources draws each by its share (ems.data.sources); one source draws uniformly
        weights = getattr(dataset, "sampling_weights", None)
        self.weights = weights(self.pool) if weights is not None else None
        # training may draw some labels more often than their clip count would (config.label_weights)
        boost = np.array([float((label_weights or {}).get(dataset.clips[n].content, 1.0)) for n in self.pool])
        if np.any(boost != 1.0):
            w = (self.weights if self.weights is not None else np.full(len(self.pool), 1.0 / len(self.pool))) * boost
            self.weights = w / w.sum()
        self._pool_index = {n: i for i, n in enumerate(self.pool)}

    def spec(self, index: int) -> SequenceSpec:
        """The recipe of sequence ``index``: clips drawn without repeats, never the same content
        twice in a row (where the pool allows); the long set draws until it passes 20 s."""
        if index < 0:
            raise EmsError(f"sequence index must be >= 0, got {index}")
        rng = np.random.default_rng([self.seed, zlib.crc32(self.kind.encode()), index])
        low = max(self.min_actions, 4) if self.kind == "long" else self.min_actions
        count = min(int(rng.integers(low, max(low, self.max_actions) + 1)), len(self.pool))
        clips: list[str] = []
        while len(clips) < len(self.pool):
            if len(clips) >= count and (self.kind != "long" or self.seconds(clips) > LONG_SECONDS):
                break
            last = self.dataset.clips[clips[-1]].content if clips else None
            fresh = [n for n in self.pool if n not in clips]
            varied = [n for n in fresh if self.dataset.clips[n].content != last] or fresh
            if last in ENDS_DOWN:  # a lie-down closes the sequence (module text)
                break
            if self.kind == "long" or len(clips) < count - 1:  # not the last clip: nothing that ends down
                varied = [n for n in varied if self.dataset.clips[n].content not in ENDS_DOWN] or varied
            if self.weights is None:
                clips.append(varied[int(rng.integers(len(varied)))])
            else:
                w = self.weights[[self._pool_index[n] for n in varied]]
                clips.append(varied[int(rng.choice(len(varied), p=w / w.sum()))])
        texts = [self.dataset.describe(c, rng) for c in clips]
        return SequenceSpec(f"{self.kind}:{index}", tuple(clips), tuple(texts))

    def seconds(self, clips) -> float:
        """The duration of the sequence these clips make (cross-fades included)."""
        f = [self.prepared.clip_features(c) for c in clips]
        frames = sum(map(len, f)) - sum(blend_frames(a, b, self.prepared.fps, self.blend_seconds)
                                        for a, b in zip(f[:-1], f[1:]))
        return frames / self.prepared.fps

    def build(self, index_or_spec) -> Sequence:
        spec = index_or_spec if isinstance(index_or_spec, SequenceSpec) else self.spec(index_or_spec)
        feats = [self.prepared.clip_features(c).astype(np.float64) for c in spec.clips]
        features, segments = join_features(feats, spec.texts, self.prepared.fps, self.blend_seconds)
        motion = Motion.from_features(features, self.prepared.transform, segments=segments, name=spec.name)
        return Sequence(spec, motion)

    def __iter__(self):
        raise TypeError("a SequenceBuilder is unbounded: use build(i) or specs(n)")

    def specs(self, count: int) -> list[SequenceSpec]:
        return [self.spec(i) for i in range(count)]


def blend_frames(a: np.ndarray, b: np.ndarray, fps: float, blend_seconds: float) -> int:
    """Frames of cross-fade between clip features ``a`` then ``b``: ``blend_seconds``, plus the
    time to change speed at no more than ``MAX_TRANSITION_ACCEL`` (a run does not stop dead)."""
    speed = lambda f: float(np.linalg.norm(f[:, PLANAR_VELOCITY], axis=1).mean())
    n = max(1, int(round(0.2 * fps)))
    dv = abs(speed(a[-n:]) - speed(b[1:n + 1]))
    k = int(round(fps * (blend_seconds + dv / MAX_TRANSITION_ACCEL)))
    return max(0, min(k, len(a) // 2, len(b) // 2))


def join_features(features: list[np.ndarray], texts, fps: float, blend_seconds: float):
    """Concatenate per-clip features with smooth cross-fades; returns (features, segments).

    Consecutive clips overlap by :func:`blend_frames` frames, where their weights ramp (raised
    cosine) from one to the other; the segment boundary sits mid-overlap.
    """
    features = [f.copy() for f in features]
    for f in features:
        if len(f) > 1:
            f[0, VELOCITIES] = f[1, VELOCITIES]  # frame 0's velocities are 0 by definition: no stop mid-sequence
    ks = [blend_frames(a, b, fps, blend_seconds) for a, b in zip(features[:-1], features[1:])]
    starts = np.concatenate([[0], np.cumsum([len(f) - k for f, k in zip(features[:-1], ks)])]).astype(int)
    total = int(starts[-1] + len(features[-1]))
    out = np.zeros((total, features[0].shape[1]))
    for i, (f, s) in enumerate(zip(features, starts)):
        w = np.ones(len(f))
        if i > 0 and ks[i - 1]:
            w[:ks[i - 1]] = ramp(ks[i - 1])
        if i < len(ks) and ks[i]:
            w[len(f) - ks[i]:] = 1 - ramp(ks[i])
        out[s:s + len(f)] += w[:, None] * f
    out[0, VELOCITIES] = 0.0
    bounds = [0.0] + [(s + k / 2) / fps for s, k in zip(starts[1:], ks)] + [total / fps]
    return out, [Segment(t, float(bounds[i]), float(bounds[i + 1])) for i, t in enumerate(texts)]
