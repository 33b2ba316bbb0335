"""The action recogniser behind FID and recognition accuracy (table 3; docs/metrics.md).

No pretrained motion evaluator can be downloaded here, so the project trains its own: a
one-layer bidirectional GRU over the model's per-frame features (:mod:`ems.features`, with
the recogniser's own normalisation) that names the *content* label of a clip (``walk``,
``wave-left-hand``, ...; 24 labels in this copy of Bandai-Namco 1 + 2). It trains on random 2-6 s crops of
real train clips and reports
its own accuracy on real test clips, the ceiling that generated motion is measured against.
Its penultimate layer (mean-pooled GRU states through one linear layer, ``FEATURE_DIM``
numbers) defines the features of FID, diversity and multimodality.

    ems train-recognizer --data-dir DATA --out checkpoints_stub/recognizer

Checkpoints are ``recognizer.safetensors`` + ``recognizer.json`` (labels, transform); no pickles.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .errors import EmsError
from .features import FEATURE_SIZE, FeatureTransform
from .motion import Motion

FEATURE_DIM = 128


class ActionRecognizer(nn.Module):
    """Features (B, T, 136) with lengths -> label logits; :meth:`features` gives the FID features."""

    def __init__(self, labels: list[str], transform: FeatureTransform, hidden: int = 128):
        super().__init__()
        self.labels, self.transform = list(labels), transform
        self.meta: dict = {}  # how it was trained and its accuracy on real test clips (saved with it)
        self.gru = nn.GRU(FEATURE_SIZE, hidden, num_layers=1, batch_first=True, bidirectional=True)
        self.embed = nn.Sequential(nn.Linear(2 * hidden, FEATURE_DIM), nn.GELU())
        self.classify = nn.Linear(FEATURE_DIM, len(self.labels))
        self.hidden = hidden

    def _embed(self, x: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        packed = nn.utils.rnn.pack_padded_sequence(x, lengths.cpu(), batch_first=True, enforce_sorted=False)
        h, _ = self.gru(packed)
        h, _ = nn.utils.rnn.pad_packed_sequence(h, batch_first=True)
        valid = (torch.arange(h.shape[1])[None] < lengths[:, None]).float()[..., None]
        return self.embed((h * valid).sum(1) / lengths[:, None].float())

    def forward(self, x: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        return self.classify(self._embed(x, lengths))

    # -- on motions -------------------------------------------------------------------------------
    def _batch(self, motions: list):
        """Motions, or raw feature arrays (F, 136) at the recogniser's frame rate (prepared clips)."""
        fps = self.transform.fps
        feats = [self.transform.normalize(m if isinstance(m, np.ndarray) else
                                          (m if abs(m.fps - fps) < 1e-6 else m.resample(fps)).features(self.transform))
                 for m in motions]
        from .data.batch import pad

        return pad([torch.as_tensor(f, dtype=torch.float32) for f in feats])

    @torch.no_grad()
    def features(self, motions: list[Motion], batch: int = 64) -> np.ndarray:
        """(N, FEATURE_DIM) penultimate features of motions (any frame rate)."""
        self.eval()
        out = [self._embed(*self._batch(motions[k:k + batch])) for k in range(0, len(motions), batch)]
        return torch.cat(out).numpy() if out else np.zeros((0, FEATURE_DIM))

    @torch.no_grad()
    def logits(self, motions: list[Motion], batch: int = 64) -> np.ndarray:
        self.eval()
        out = [self(*self._batch(motions[k:k + batch])) for k in range(0, len(motions), batch)]
        return torch.cat(out).numpy() if out else np.zeros((0, len(self.labels)))

    def label_index(self, labels: list[str]) -> np.ndarray:
        index = {l: k for k, l in enumerate(self.labels)}
        unknown = sorted({l for l in labels if l not in index})
        if unknown:
            raise EmsError(f"the recogniser does not know the labels {unknown}; it knows {self.labels}")
        return np.array([index[l] for l in labels])

    # -- checkpoints ------------------------------------------------------------------------------
    def save(self, folder, extra: dict | None = None) -> Path:
        from safetensors.torch import save

        from .io import atomic_write_bytes

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(folder / "recognizer.safetensors",
                           save({k: v.detach().cpu().contiguous() for k, v in self.state_dict().items()}))
        meta = {"model": "ems-action-recognizer", "labels": self.labels, "hidden": self.hidden,
                "transform": self.transform.to_dict(), **(extra or {})}
        atomic_write_bytes(folder / "recognizer.json", json.dumps(meta, indent=2).encode())
        return folder

    @classmethod
    def load(cls, folder) -> "ActionRecognizer":
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        folder = Path(folder)
        if not (folder / "recognizer.json").is_file() or not (folder / "recognizer.safetensors").is_file():
            raise EmsError(f"{folder} is not a recogniser: it needs recognizer.json and recognizer.safetensors "
                           "(train one with `ems train-recognizer`)")
        try:
            meta = json.loads((folder / "recognizer.json").read_text())
            model = cls(meta["labels"], FeatureTransform.from_dict(meta["transform"]), meta["hidden"])
            model.load_state_dict(load_file(str(folder / "recognizer.safetensors")))
        except (ValueError, KeyError, RuntimeError, OSError, SafetensorError) as e:
            raise EmsError(f"{folder} holds a corrupt recogniser ({e})") from None
        model.meta = meta
        return model.eval()


def train_recognizer(dataset, prepared, steps: int = 1500, seed: int = 0, progress: bool = True,
                     out=None) -> ActionRecognizer:
    """Train on random 2-6 s crops of real train clips (of several sources: drawn by their shares,
    :mod:`ems.data.sources`); returns the recogniser with its accuracy on real test clips in ``.meta``."""
    from tqdm import tqdm

    from .metrics import top_k_accuracy

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    fps = prepared.fps
    train_names = dataset.names(split="train")
    raw = {n: prepared.clip_features(n) for n in train_names}
    transform = FeatureTransform(fps=fps).fit(list(raw.values()))
    model = ActionRecognizer(dataset.contents, transform)
    clips = [transform.normalize(f) for f in raw.values()]
    y_all = model.label_index([dataset.clips[n].content for n in train_names])
    weights = getattr(dataset, "sampling_weights", None)  # a mix of sources: each by its share
    p = weights(train_names) if weights is not None else None
    opt = torch.optim.AdamW(model.parameters(), lr=2e-3, weight_decay=0.01)
    started = time.perf_counter()
    bar = tqdm(range(steps), desc="recogniser", disable=not progress or None, mininterval=1.0)
    for step in bar:
        xs, ys = [], []
        for k in (rng.integers(len(clips), size=64) if p is None else rng.choice(len(clips), size=64, p=p)):
            f = clips[k]
            L = int(min(len(f), rng.integers(int(2 * fps), int(6 * fps) + 1)))
            s = int(rng.integers(0, len(f) - L + 1))
            xs.append(torch.as_tensor(f[s:s + L], dtype=torch.float32))
            ys.append(y_all[k])
        lengths = torch.tensor([len(x) for x in xs])
        x = nn.utils.rnn.pad_sequence(xs, batch_first=True)
        loss = nn.functional.cross_entropy(model(x, lengths), torch.as_tensor(np.array(ys)))
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % 50 == 0:
            bar.set_postfix(loss=f"{loss.item():.3f}")
    model.eval()
    test = dataset.names(split="test")
    top1 = top5 = None  # a folder too small for a test split: nothing to measure on
    if test:
        logits = model.logits([prepared.clip_features(n) for n in test])
        truth = model.label_index([dataset.clips[n].content for n in test])
        top1, top5 = top_k_accuracy(logits, truth, 1), top_k_accuracy(logits, truth, 5)
    from .data.sources import source_keys

    model.meta = {"steps": steps, "seed": seed, "train_clips": len(train_names), "test_clips": len(test),
                  "sources": source_keys(dataset),
                  "test_top1": top1, "test_top5": top5, "train_seconds": round(time.perf_counter() - started, 1)}
    if out is not None:
        model.save(out, model.meta)
    return model
