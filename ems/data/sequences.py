"""BABEL-like multi-action sequences built from atomic clips (deterministic, seeded).

BABEL gives long motions with frame-level action labels; Bandai-Namco gives one action per
clip. A sequence here is 2-8 clips of one split played one after another: each clip starts
where the previous one ended (position and heading), with a short cross-fade of
``blend_seconds`` so that the joins are motion a person could make rather than a jump cut
(the connection net learns its transitions from these). Every atomic action gets a seeded
description of its clip's labels, and the sequence's segments carry texts and durations.

Concatenation happens in feature space (:mod:`ems.features`): root velocities and heading
velocity are in the body frame, so integrating the joined features re-anchors every clip at
the end of the previous one by construction. The cross-fade blends features linearly and the
6D rotations are re-orthonormalised (Gram-Schmidt) when decoded.

Sequence ``i`` of a split depends only on (split, i, seed) and the split's clip names, so
``test:0`` is the same sequence on every machine.
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from ..errors import EmsError
from ..motion import Motion, Segment
from .bandai import SPLITS

MIN_CLIP_SECONDS, MAX_CLIP_SECONDS = 1.0, 10.0
LONG_SECONDS = 20.0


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
    if kind not in (*SPLITS, "long") or not index.isdigit():
        raise EmsError(f"a sequence is named SPLIT:INDEX with SPLIT one of {', '.join((*SPLITS, 'long'))}, "
                       f"e.g. test:0; got '{text}'")
    return kind, int(index)


class SequenceBuilder:
    """Builds the sequences of one split (or the long test set) from prepared clips."""

    def __init__(self, dataset, prepared, kind: str = "test", *, seed: int = 0, min_actions: int = 2,
                 max_actions: int = 8, blend_seconds: float = 0.3):
        if kind not in (*SPLITS, "long"):
            raise EmsError(f"unknown sequence set '{kind}'")
        if not 1 <= min_actions <= max_actions:
            raise EmsError(f"need 1 <= min_actions <= max_actions, got {min_actions}, {max_actions}")
        self.dataset, self.prepared, self.kind, self.seed = dataset, prepared, kind, seed
        self.min_actions, self.max_actions, self.blend_seconds = min_actions, max_actions, blend_seconds
        split = "test" if kind == "long" else kind
        fps = prepared.fps
        lengths = dict(zip(prepared.names, prepared.lengths))
        self.pool = [n for n in dataset.names(split=split)
                     if n in lengths and MIN_CLIP_SECONDS <= lengths[n] / fps <= MAX_CLIP_SECONDS]
        if len(self.pool) < 2:
            raise EmsError(f"the {split} split has too few clips ({len(self.pool)}) to build sequences")
        self._seconds = {n: lengths[n] / fps for n in self.pool}

    def spec(self, index: int) -> SequenceSpec:
        from ..text import describe

        if index < 0:
            raise EmsError(f"sequence index must be >= 0, got {index}")
        rng = np.random.default_rng([self.seed, zlib.crc32(self.kind.encode()), index])
        if self.kind == "long":
            for _ in range(1000):
                count = int(rng.integers(max(self.min_actions, 4), self.max_actions + 1))
                clips = [self.pool[i] for i in rng.choice(len(self.pool), count, replace=False)]
                total = sum(self._seconds[c] for c in clips) - self.blend_seconds * (count - 1)
                if total > LONG_SECONDS:
                    break
        else:
            count = int(rng.integers(self.min_actions, self.max_actions + 1))
            clips = [self.pool[i] for i in rng.choice(len(self.pool), count, replace=False)]
        texts = [describe(self.dataset.clips[c].content, self.dataset.clips[c].style, rng, subject="")
                 for c in clips]
        return SequenceSpec(f"{self.kind}:{index}", tuple(clips), tuple(texts))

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


def join_features(features: list[np.ndarray], texts, fps: float, blend_seconds: float):
    """Concatenate per-clip features with smooth cross-fades; returns (features, segments).

    Consecutive clips overlap by ``k = round(blend_seconds * fps)`` frames, where their weights
    ramp (raised cosine) from one to the other; the segment boundary sits mid-overlap.
    """
    lengths = [len(f) for f in features]
    k = max(0, min([int(round(blend_seconds * fps))] + [n // 2 for n in lengths]))
    starts = np.concatenate([[0], np.cumsum([n - k for n in lengths[:-1]])]).astype(int)
    total = int(starts[-1] + lengths[-1])
    ramp = 0.5 - 0.5 * np.cos(np.pi * (np.arange(k) + 1) / (k + 1))  # 0 -> 1, excluding both ends
    out = np.zeros((total, features[0].shape[1]))
    for i, (f, s) in enumerate(zip(features, starts)):
        f = f.copy()
        if len(f) > 1:
            f[0, 1:4] = f[1, 1:4]  # frame 0's velocities are 0 by definition: no stop mid-sequence
        w = np.ones(len(f))
        if i > 0 and k:
            w[:k] = ramp
        if i < len(features) - 1 and k:
            w[-k:] = 1 - ramp
        out[s:s + len(f)] += w[:, None] * f
    out[0, 1:4] = 0.0
    bounds = [0.0] + [(s + k / 2) / fps for s in starts[1:]] + [total / fps]
    return out, [Segment(t, float(bounds[i]), float(bounds[i + 1])) for i, t in enumerate(texts)]
