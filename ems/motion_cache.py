"""The motion cache of section 3.2: neighbour windows for N_cvae, from ground truth to generated.

N_cvae refines action i from ``[last P frames of i-1 | T^i | first P frames of i+1]``. At
inference the neighbours are *generated*, so training must show N_cvae generated neighbours
too. The cache holds, for every atomic action of the training sequences, its first P and last
P frames. It starts as ground truth. After each step, an action's freshly generated head and
tail replace the cached ones when

1. their similarity to the ground truth is above ``threshold`` (Theta), and
2. it is higher than the cached entry's similarity (this test is skipped while the entry is
   still ground truth, whose similarity is 1 by definition).

Similarity is the cosine similarity of the flattened (normalised-feature) frames. Counts of
each branch are kept for the training log.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch.nn import functional as F


@dataclass
class CacheEntry:
    frames: torch.Tensor  # (P, features)
    similarity: float  # to the ground truth; 1.0 while it is the ground truth
    is_ground_truth: bool = True


@dataclass
class MotionCache:
    threshold: float = 0.8
    entries: dict = field(default_factory=dict)  # (action key, "head" | "tail") -> CacheEntry
    counts: dict = field(default_factory=lambda: {"replaced_ground_truth": 0, "improved": 0,
                                                  "below_threshold": 0, "not_better": 0})

    @staticmethod
    def similarity(a: torch.Tensor, b: torch.Tensor) -> float:
        return float(F.cosine_similarity(a.reshape(1, -1).float(), b.reshape(1, -1).float()).clamp(-1, 1))

    def get(self, key, part: str, ground_truth: torch.Tensor) -> torch.Tensor:
        """The cached head/tail of an action, initialised with its ground truth on first use."""
        entry = self.entries.get((key, part))
        if entry is None:
            entry = self.entries[(key, part)] = CacheEntry(ground_truth.detach().clone(), 1.0, True)
        return entry.frames

    def offer(self, key, part: str, generated: torch.Tensor, ground_truth: torch.Tensor) -> bool:
        """Offer a generated head/tail; returns whether it replaced the cached one."""
        entry = self.entries.get((key, part))
        if entry is None:
            entry = self.entries[(key, part)] = CacheEntry(ground_truth.detach().clone(), 1.0, True)
        sim = self.similarity(generated, ground_truth)
        if sim <= self.threshold:
            self.counts["below_threshold"] += 1
            return False
        if not entry.is_ground_truth and sim <= entry.similarity:
            self.counts["not_better"] += 1
            return False
        self.counts["replaced_ground_truth" if entry.is_ground_truth else "improved"] += 1
        self.entries[(key, part)] = CacheEntry(generated.detach().clone(), sim, False)
        return True

    def generated_fraction(self) -> float:
        if not self.entries:
            return 0.0
        return sum(not e.is_ground_truth for e in self.entries.values()) / len(self.entries)
