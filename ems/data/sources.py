"""Every data source behind one interface, and several sources mixed into one.

A data source is a :class:`~ems.data.bandai.ClipIndex`: ``clips`` (name -> clip with its
``content`` label, ``style`` and ``split``), ``describe(name, rng)`` (a text for the clip),
``prepare_job(name)`` (how :func:`ems.data.files.clip_motion` loads it), ``motion(name)``,
``prepared(fps)`` (every clip in the model's representation, cached) and ``summary()``. The
sources are

- :class:`~ems.data.bandai.BandaiNamco`: the Bandai-Namco datasets (BVH, labels from their cfg);
- :class:`~ems.data.hdm05.HDM05`: HDM05 clips (ASF/AMC, labels from the class in the name, split by actor);
- :class:`~ems.data.capture.CaptureFolder`: any folder of humanoid BVH or ASF/AMC with a labels file;
- :class:`~ems.data.humanml3d.HumanML3D`: a HumanML3D / KIT-ML folder (joints, captions, split files).

:func:`open_motion_data` picks the source a folder is, and for several folders returns a
:class:`MixedData`: their clips side by side, each keeping its own labels, texts, frame rate,
skeleton and split. Training draws clips of a mix by *shares*: source ``s`` is drawn with
probability ``share[s]`` (and its clips uniformly within it), so that 232 short HDM05 clips are
not drowned by 2,800 long Bandai-Namco ones. The shares come from the config
(``EMSConfig.data_shares``, keyed by :func:`source_key`); a source the config does not name gets
a share proportional to its number of actions (content labels), so every action is drawn about
equally often.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import EmsError
from .bandai import ClipIndex, resolve_data_dir


#: the sources ems knows by name (a capture folder goes by its folder's name)
KNOWN_SOURCES = ("bandai-namco", "hdm05")


def source_key(source) -> str:
    """The name a source goes by in ``data_shares``: ``bandai-namco``, ``hdm05``, or a capture
    folder's own name."""
    return source.source if source.source in KNOWN_SOURCES else Path(source.root).name


def open_source(data_dir=None, cache_dir=None, labels=None, joint_map=None):
    """The data source a folder is: the Bandai-Namco datasets, HDM05 clips, or a capture folder of
    any humanoid BVH or ASF/AMC (:class:`~ems.data.capture.CaptureFolder`)."""
    from .capture import JOINT_MAP_FILE, LABEL_FILES, CaptureFolder

    root = resolve_data_dir(data_dir)
    own_files = any((root / f).is_file() for f in (*LABEL_FILES, JOINT_MAP_FILE))
    if labels is None and joint_map is None and not own_files:
        from .hdm05 import HDM05, is_hdm05_folder

        if is_hdm05_folder(root):
            return HDM05(root, cache_dir=cache_dir)
        from .humanml3d import HumanML3D, is_humanml3d_folder  # hook (HumanML3D source)

        if is_humanml3d_folder(root):  # hook (HumanML3D source): new_joints/*.npy with Mean.npy or texts/
            return HumanML3D(root, kind=None, cache_dir=cache_dir)
        if any(root.rglob("*.bvh")) or any(root.rglob("*.bvh.gz")):
            from .bandai import BandaiNamco

            ds = BandaiNamco(root, cache_dir=cache_dir)
            if len(ds) and all(c.dataset.startswith("dataset-") for c in ds.clips.values()):
                return ds
    return CaptureFolder(root, cache_dir=cache_dir, labels=labels, joint_map=joint_map)


def open_motion_data(data_dir=None, cache_dir=None, labels=None, joint_map=None, shares=None):
    """The motion data in a folder (:func:`open_source`), or in several (a list: a :class:`MixedData`
    drawn by ``shares``, see the module docstring). With one folder, ``shares`` may only name it or
    the sources ems knows (a preset's), so that a misspelt name is not silently ignored."""
    if isinstance(data_dir, (list, tuple)):
        dirs = [d for d in data_dir if d is not None and str(d) != ""]
        if len(dirs) > 1:
            if labels is not None or joint_map is not None:
                raise EmsError("--labels and --joint-map belong to one folder: put a labels.csv or joint_map.json "
                               "in each capture folder when you give several --data-dir")
            return MixedData([open_source(d, cache_dir) for d in dirs], shares)
        data_dir = dirs[0] if dirs else None
    source = open_source(data_dir, cache_dir, labels, joint_map)
    unknown = sorted(set(shares or {}) - {source_key(source), *KNOWN_SOURCES})
    if unknown:
        raise EmsError(f"data_shares names {', '.join(unknown)}, which is not a data source here "
                       f"({source_key(source)}; sources ems knows by name: {', '.join(KNOWN_SOURCES)})")
    return source


class MixedData(ClipIndex):
    """Several data sources as one (the same interface), drawn by shares (module docstring)."""

    source = "mixed"

    def __init__(self, sources: list, shares: dict | None = None):
        if len(sources) < 2:
            raise EmsError("a mix needs at least two data sources")
        keys = [source_key(s) for s in sources]
        if len(set(keys)) != len(keys):
            raise EmsError(f"the data folders {', '.join(str(s.root) for s in sources)} are the same source twice "
                           f"({', '.join(keys)}): give each folder once")
        self.sources = list(sources)
        self.keys = keys
        self.root = Path(sources[0].root)
        self.roots = [Path(s.root) for s in sources]
        self.cache_dir = sources[0].cache_dir
        self.clips, self._owner = {}, {}
        for k, s in zip(keys, sources):
            for name, clip in s.clips.items():
                if name in self.clips:
                    raise EmsError(f"clip {name!r} is in both {self._owner[name]} and {k}: rename one of the files")
                self.clips[name], self._owner[name] = clip, k
        self._by_key = dict(zip(keys, sources))
        # a preset names the shipped sources; one that is not in this mix is left out
        shares = {k: v for k, v in (shares or {}).items() if k in keys or k not in KNOWN_SOURCES}
        unknown = sorted(set(shares) - set(keys))
        if unknown:
            raise EmsError(f"data_shares names {', '.join(unknown)}, which is not among the data sources "
                           f"({', '.join(keys)})")
        if any(not (isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0) for v in shares.values()):
            raise EmsError(f"data_shares must be numbers > 0 (to leave a folder out, do not give it), got {shares}")
        actions = {k: len({c.content for c in s.clips.values()}) for k, s in zip(keys, sources)}
        free = 1.0 - sum(shares.values())
        rest = [k for k in keys if k not in shares]
        if free < -1e-9 or (rest and free <= 0):
            raise EmsError(f"data_shares {shares} leave no share for {', '.join(rest) or 'anything'}: "
                           "the shares of the named sources must add up to at most 1")
        for k in rest:
            shares[k] = free * actions[k] / sum(actions[r] for r in rest)
        total = sum(shares.values())
        self.shares = {k: shares[k] / total for k in keys}

    def source_of(self, name: str):
        """The source a clip comes from."""
        self.info(name)
        return self._by_key[self._owner[name]]

    def describe(self, name: str, rng=None) -> str:
        return self.source_of(name).describe(name, rng)

    def min_seconds(self, name: str) -> float:
        return self.source_of(name).min_seconds(name)

    def prepare_job(self, name: str) -> dict:
        return self.source_of(name).prepare_job(name)

    def motion(self, name: str, fps: float | None = None):
        return self.source_of(name).motion(name, fps)

    def sampling_weights(self, names) -> np.ndarray:
        """Each clip's probability of being drawn from ``names`` (a split's pool): its source's share
        spread evenly over the source's clips among ``names`` (shares of absent sources go to the rest)."""
        owners = [self._owner[n] for n in names]
        count = {k: owners.count(k) for k in set(owners)}
        w = np.array([self.shares[k] / count[k] for k in owners], dtype=np.float64)
        return w / w.sum()

    def prepared(self, fps: float | None = None, workers: int | None = None, progress: bool = False):
        from .prepare import PreparedClips

        return PreparedClips.concat([s.prepared(fps=fps, workers=workers, progress=progress) for s in self.sources])

    def summary(self) -> dict:
        parts = {k: s.summary() for k, s in zip(self.keys, self.sources)}
        add = lambda field: {f"{k}/{c}": n for k, p in parts.items() for c, n in p.get(field, {}).items()}  # noqa: E731
        splits: dict[str, int] = {}
        for p in parts.values():
            for split, n in p["splits"].items():
                splits[split] = splits.get(split, 0) + n
        return {
            "data_dir": [str(r) for r in self.roots], "clips": sum(p["clips"] for p in parts.values()),
            "hours": round(sum(p["hours"] for p in parts.values()), 3), "splits": splits,
            "shares": {k: round(v, 3) for k, v in self.shares.items()},
            "contents": add("contents"), "content_seconds": add("content_seconds"),
            "unreadable": [u for p in parts.values() for u in p.get("unreadable", [])],
            "sources": parts, "license": " ".join(dict.fromkeys(p["license"] for p in parts.values())),
        }


def data_dirs(dataset) -> list[str] | str:
    """What a checkpoint records of where its data was: one folder, or the list of a mix's."""
    roots = getattr(dataset, "roots", None)
    return [str(r) for r in roots] if roots else str(dataset.root)


def source_keys(dataset) -> list[str]:
    """What a checkpoint records of which data it saw: the :func:`source_key` of each source."""
    keys = getattr(dataset, "keys", None)
    return list(keys) if keys else [source_key(dataset)]


__all__ = ["open_motion_data", "open_source", "MixedData", "source_key", "source_keys", "data_dirs"]
