"""The Bandai-Namco Research Motion datasets 1 and 2: clip index, labels, splits, loading.

Real motion capture (30 fps BVH) from Bandai Namco Research, CC BY-NC 4.0: non-commercial use
with attribution (Kobayashi et al., arXiv:2306.08861). Anything trained on it inherits those
terms. ``ems`` never ships or downloads the data: point it at a copy with ``--data-dir`` or
``EMS_DATA_DIR``. The data folder is only read, never written.

Splits are by clip (no clip is in two splits) and depend on nothing but the clip's name (a
SHA-256 of it), so they are the same on every machine and for every copy of the data.
"""
from __future__ import annotations

import difflib
import hashlib
import json
import os
from collections import Counter
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import DataNotFound, EmsError
from ..motion import Motion
from .bvh import Bvh, read_bvh, read_bvh_header

UPSTREAM = "https://github.com/BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset"
LICENSE_NOTE = ("Bandai-Namco Research Motion datasets: CC BY-NC 4.0 (non-commercial, attribution; "
                "Kobayashi et al., arXiv:2306.08861). Models trained on them inherit these terms.")
SPLITS = ("train", "val", "test")
TEST_FRACTION, VAL_FRACTION = 0.1, 0.1


def split_of(name: str) -> str:
    """The split of a clip, from its name alone: test 10%, val 10%, train 80%."""
    u = int.from_bytes(hashlib.sha256(name.encode("utf-8")).digest()[:8], "big") / 2.0 ** 64
    return "test" if u < TEST_FRACTION else "val" if u < TEST_FRACTION + VAL_FRACTION else "train"


def resolve_data_dir(data_dir: str | os.PathLike | None = None) -> Path:
    """The data folder from the argument, else ``EMS_DATA_DIR``; a clear error if neither works."""
    how = "--data-dir"
    if data_dir is None or str(data_dir) == "":
        data_dir, how = os.environ.get("EMS_DATA_DIR") or None, "EMS_DATA_DIR"
    hint = (f"Get the Bandai-Namco Research Motion datasets from {UPSTREAM} (CC BY-NC 4.0), "
            "unzip each dataset's data.zip, and pass the folder holding them with --data-dir PATH "
            "or set EMS_DATA_DIR=PATH.")
    if data_dir is None:
        raise DataNotFound(f"No motion data folder given. {hint}")
    path = Path(data_dir).expanduser()
    if path.exists() and not path.is_dir():
        raise DataNotFound(f"The data folder {path} (from {how}) is a file, not a folder. {hint}")
    if not path.is_dir():
        raise DataNotFound(f"The data folder {path} (from {how}) does not exist. {hint}")
    return path


@dataclass(frozen=True)
class ClipInfo:
    """One clip: its name (the file name without ``.bvh[.gz]``), labels and file."""

    name: str
    dataset: str  # "dataset-1" or "dataset-2"
    content: str  # e.g. "wave-left-hand"
    style: str  # e.g. "normal"
    path: Path

    @property
    def split(self) -> str:
        return split_of(self.name)


def _labels(cfg: Path, kind: str) -> list[str] | None:
    f = cfg / f"{kind}_label.txt"
    if not f.is_file():
        return None
    return [line.strip().split("_", 1)[-1] for line in f.read_text().splitlines() if line.strip()]


def _clip_name(path: Path) -> str:
    n = path.name
    return n[:-len(".bvh.gz")] if n.endswith(".bvh.gz") else n[:-len(".bvh")]


class ClipIndex:
    """Lookup over ``self.clips`` (name -> :class:`ClipInfo`), shared by every clip collection
    (:class:`BandaiNamco`, :class:`ems.data.capture.CaptureFolder`)."""

    clips: dict
    root: Path
    #: the shortest clip that sequences use (ems.data.sequences.MIN_CLIP_SECONDS; HDM05 allows its 0.5 s jumps)
    min_clip_seconds: float = 1.0

    def min_seconds(self, name: str) -> float:
        """The shortest a clip of this source may be to enter a sequence."""
        return self.min_clip_seconds

    def __len__(self) -> int:
        return len(self.clips)

    def __contains__(self, name: str) -> bool:
        return name in self.clips

    def info(self, name: str) -> ClipInfo:
        try:
            return self.clips[name]
        except KeyError:
            close = difflib.get_close_matches(name, list(self.clips), n=3, cutoff=0.6)
            hint = f" Did you mean {', '.join(close)}?" if close else \
                " Run `ems data info` to see what the data folder holds."
            raise DataNotFound(f"No clip named '{name}' in {self.root}.{hint}") from None

    def names(self, split: str | None = None, content: str | None = None,
              dataset: str | None = None) -> list[str]:
        """Clip names, sorted, optionally restricted to a split, content label or dataset."""
        if split is not None and split not in SPLITS:
            raise EmsError(f"unknown split '{split}': choose one of {', '.join(SPLITS)}")
        return [n for n, c in self.clips.items()
                if (split is None or c.split == split) and (content is None or c.content == content)
                and (dataset is None or c.dataset == dataset)]

    @cached_property
    def contents(self) -> list[str]:
        return sorted({c.content for c in self.clips.values()})

    @cached_property
    def styles(self) -> list[str]:
        return sorted({c.style for c in self.clips.values()})


class BandaiNamco(ClipIndex):
    """Index of the Bandai-Namco clips under a data folder (both datasets, or either one)."""

    def __init__(self, data_dir: str | os.PathLike | None = None, cache_dir: str | os.PathLike | None = None):
        self.root = resolve_data_dir(data_dir)
        self.cache_dir = cache_dir
        files = sorted([*self.root.rglob("*.bvh.gz"), *self.root.rglob("*.bvh")])
        if not files:
            zips = sorted(self.root.rglob("data.zip"))
            if zips:
                raise DataNotFound(f"{self.root} holds {zips[0]} but no .bvh files: unzip it "
                                   f"(e.g. `unzip {zips[0]} -d {zips[0].parent}`) and try again.")
            raise DataNotFound(f"No .bvh or .bvh.gz files under {self.root}. Point --data-dir or "
                               f"EMS_DATA_DIR at the folder holding the datasets from {UPSTREAM}.")
        cfg_cache: dict[Path, tuple] = {}
        self.clips: dict[str, ClipInfo] = {}
        for f in files:
            name = _clip_name(f)
            parts = name.split("_")
            if len(parts) < 3:
                continue  # not a dataset clip
            dataset, content, style = parts[0], parts[1], parts[2]
            meta = f.parent / f"{name}.json"
            cfg = f.parent.parent / "cfg"
            if cfg not in cfg_cache:
                cfg_cache[cfg] = (_labels(cfg, "content"), _labels(cfg, "style"))
            contents, styles = cfg_cache[cfg]
            if meta.is_file() and contents and styles:
                try:
                    d = json.loads(meta.read_text())
                    content, style = contents[int(d["content"])], styles[int(d["style"])]
                except (ValueError, KeyError, IndexError, TypeError):
                    pass  # keep the labels from the file name
            if name in self.clips:
                continue  # the same clip as .bvh and .bvh.gz: keep the first
            self.clips[name] = ClipInfo(name, dataset, content, style, f)

    def describe(self, name: str, rng=None) -> str:
        """A description of the clip from its content and style labels (a paraphrase drawn with
        ``rng``; :func:`ems.text.describe`), as a bare verb phrase."""
        from ..text import describe

        c = self.clips[name]
        return describe(c.content, c.style, rng, subject="")

    # -- loading ---------------------------------------------------------------------------
    source = "bandai-namco"

    def prepare_job(self, name: str) -> dict:
        """What :mod:`ems.data.prepare` needs to prepare the clip (:func:`ems.data.files.clip_motion`'s
        arguments): its file."""
        return {"path": str(self.clips[name].path)}

    def bvh(self, name: str) -> Bvh:
        return read_bvh(self.info(name).path)

    def motion(self, name: str, fps: float | None = None) -> Motion:
        """The clip retargeted onto the SMPL-22 skeleton, at 30 fps or resampled to ``fps``."""
        from .files import clip_motion

        m = clip_motion(**self.prepare_job(self.info(name).name), name=name)
        return m if fps is None else m.resample(fps)

    def prepared(self, fps: float | None = None, workers: int | None = None, progress: bool = False):
        """Every clip in the model's representation, through the on-disk cache
        (:mod:`ems.data.prepare`)."""
        from .prepare import prepare

        return prepare(self, fps=fps, workers=workers, cache_dir=self.cache_dir, progress=progress)

    # -- summary ---------------------------------------------------------------------------
    def skeletons(self) -> dict[str, list[dict]]:
        """Per folder: the skeleton as :mod:`ems.data.humanoid` reads its first clip (every clip of
        the datasets shares it), with the folder's frame rates from the file headers."""
        from .humanoid import smpl_joints

        folders: dict[Path, list[ClipInfo]] = {}
        for c in self.clips.values():
            folders.setdefault(c.path.parent, []).append(c)
        out = {}
        for folder, clips in sorted(folders.items()):
            try:
                _, r = smpl_joints(read_bvh(clips[0].path), source=str(clips[0].path))
                rates = Counter(round(1.0 / read_bvh_header(c.path)[1], 3) for c in clips)
            except EmsError:
                continue
            out[folder.relative_to(self.root).as_posix()] = [
                {"convention": r.convention, "up": r.up, "units": r.unit, "fps": fps, "files": n}
                for fps, n in rates.most_common()]
        return out

    def summary(self) -> dict:
        """Counts per dataset / content / style / split and durations (from the BVH headers)."""
        durations, unreadable = {}, []
        for name, c in self.clips.items():
            try:
                frames, frame_time = read_bvh_header(c.path)
            except EmsError as e:
                unreadable.append(str(e))
                continue
            durations[name] = frames * frame_time
        if not durations:
            raise DataNotFound(f"none of the {len(self.clips)} clips under {self.root} can be read: {unreadable[0]}")
        d = np.array(list(durations.values()))
        readable = [c for n, c in self.clips.items() if n in durations]
        by = lambda key: dict(sorted(Counter(key(c) for c in readable).items()))
        seconds = lambda key: {k: round(sum(durations[c.name] for c in readable if key(c) == k), 1)
                               for k in by(key)}
        return {
            "data_dir": str(self.root), "clips": len(readable), "skeletons": self.skeletons(),
            "hours": round(d.sum() / 3600, 3),
            "clip_seconds": {"min": round(d.min(), 2), "mean": round(d.mean(), 2), "max": round(d.max(), 2)},
            "datasets": by(lambda c: c.dataset), "splits": by(lambda c: c.split),
            "split_seconds": seconds(lambda c: c.split),
            "contents": by(lambda c: f"{c.dataset}/{c.content}"),
            "content_seconds": seconds(lambda c: f"{c.dataset}/{c.content}"),
            "styles": by(lambda c: f"{c.dataset}/{c.style}"),
            "style_seconds": seconds(lambda c: f"{c.dataset}/{c.style}"),
            "unreadable": unreadable,
            "license": LICENSE_NOTE,
        }
