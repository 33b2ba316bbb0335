"""Fast preparation of every clip into the model's representation, cached on disk.

Preparing a clip = read its file (:func:`ems.data.files.clip_motion`), retarget it onto SMPL-22, resample it to the model's frame
rate (slerp) and compute its features. The results for all clips live in one ``.npz`` in the
cache folder (``EMS_CACHE_DIR``, else ``$XDG_CACHE_HOME/ems`` or ``~/.cache/ems``), keyed by

* the settings (frame rate, feature and retargeting versions): another setting, another file;
* each clip's file content (BLAKE2b of its bytes): an edited or replaced clip is prepared
  again, unchanged clips are reused, removed ones dropped.

The cache is written atomically, so an interrupted run never leaves a broken cache. Cold, the
clips are prepared by a process pool (all cores); warm, loading is one file read plus hashing.
"""
from __future__ import annotations

import hashlib
import io
import zipfile
import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import EmsError
from ..config import MODEL_FPS
from ..features import FEATURE_SIZE, FeatureTransform
from ..io import atomic_write_bytes
from ..io import resolve_cache_dir
from ..motion import Motion
from .files import clip_motion

#: bump when retargeting, resampling or features change in a way the settings do not show
PREPARE_VERSION = 2


def file_hash(path: Path) -> str:
    return hashlib.blake2b(Path(path).read_bytes(), digest_size=16).hexdigest()


@dataclass
class PreparedClips:
    """All clips at the model's frame rate: concatenated arrays plus a per-clip index."""

    names: list[str]
    starts: np.ndarray  # (N,) first row of each clip
    lengths: np.ndarray  # (N,) frames of each clip
    quaternions: np.ndarray  # (T, 22, 4) float32, local rotations
    root: np.ndarray  # (T, 3) float32
    features: np.ndarray  # (T, 136) float32, raw (unnormalised)
    fps: float
    transform: FeatureTransform  # the raw features' settings (no normalisation statistics)

    def __post_init__(self):
        self._index = {n: i for i, n in enumerate(self.names)}

    def __len__(self) -> int:
        return len(self.names)

    def _rows(self, name: str) -> slice:
        try:
            i = self._index[name]
        except KeyError:
            raise EmsError(f"clip '{name}' is not among the prepared clips") from None
        return slice(int(self.starts[i]), int(self.starts[i] + self.lengths[i]))

    def clip_features(self, name: str) -> np.ndarray:
        return self.features[self._rows(name)]

    def fit_transform(self, names) -> FeatureTransform:
        """A feature transform with normalisation statistics fitted on the clips ``names`` (the
        training split): what a model trained on them normalises with."""
        return FeatureTransform(fps=self.fps).fit([self.clip_features(n) for n in names])

    @classmethod
    def concat(cls, parts: list["PreparedClips"]) -> "PreparedClips":
        """The clips of several preparations (of several data sources, at one frame rate) as one."""
        if len({p.fps for p in parts}) != 1:
            raise EmsError("prepared clips of different frame rates cannot be joined")
        lengths = np.concatenate([p.lengths for p in parts])
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
        return cls([n for p in parts for n in p.names], starts, lengths,
                   np.concatenate([p.quaternions for p in parts]), np.concatenate([p.root for p in parts]),
                   np.concatenate([p.features for p in parts]), parts[0].fps, parts[0].transform)

    def motion(self, name: str) -> Motion:
        r = self._rows(name)
        return Motion.from_quaternions(self.quaternions[r], self.root[r], fps=self.fps, name=name)


def _prepare_one(args) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    job, fps = args
    m = clip_motion(**job).resample(fps)
    f = m.features(FeatureTransform(fps=fps))
    return m.quaternions.astype(np.float32), m.root.astype(np.float32), f.astype(np.float32)


def _settings(fps: float, source: str = "bandai-namco") -> dict:
    t = FeatureTransform(fps=fps)
    return {"version": PREPARE_VERSION, "fps": fps, "feature_size": FEATURE_SIZE,
            "heading_smoothing": t.heading_smoothing, "source": source,
            # any skeleton read by its joints: the up axis is found from the first second (ems.data.humanoid)
            **({} if source == "bandai-namco" else {"up_rule": 2})}


def _clip_key(dataset, name: str) -> str:
    """The cache key of a clip: its file's content (and its skeleton file's), and the other
    settings of its job (a span, a joint map, a frame rate, the floor)."""
    job = dict(dataset.prepare_job(name))
    key = file_hash(Path(job.pop("path")))
    skeleton = job.pop("skeleton", None)
    if skeleton:  # by its content, not its path: a moved folder is not prepared again
        key += file_hash(Path(skeleton))[:16]
    job.pop("name", None)
    rest = {k: v for k, v in job.items() if v is not None and v is not False}
    if rest:
        key += hashlib.blake2b(json.dumps(rest, sort_keys=True, default=str).encode(), digest_size=8).hexdigest()
    return key


def prepare(dataset, fps: float | None = None, workers: int | None = None,
            cache_dir: str | os.PathLike | None = None, progress: bool = False) -> PreparedClips:
    """Prepare every clip of a data source (:class:`~ems.data.bandai.BandaiNamco`,
    :class:`~ems.data.hdm05.HDM05`, :class:`~ems.data.capture.CaptureFolder`), reusing the cache.
    A source's ``prepare_job(name)`` gives the keyword arguments of :func:`clip_motion`."""
    fps = float(fps or MODEL_FPS)
    source = getattr(dataset, "source", "bandai-namco")
    settings = _settings(fps, source)
    # one cache file per data folder and settings: preparing a subset never wipes the full set
    settings["data_dir"] = str(Path(dataset.root).resolve())
    key = hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:16]
    folder = resolve_cache_dir(cache_dir)
    cache_file = folder / f"{source}-{key}.npz"
    names = list(dataset.clips)
    hashes = [_clip_key(dataset, n) for n in names]

    cached: dict[str, tuple] = {}
    if cache_file.is_file():
        try:
            with np.load(cache_file, allow_pickle=False) as z:
                c_hashes, c_starts, c_lengths = z["hashes"], z["starts"], z["lengths"]
                q, r, f = z["quaternions"], z["root"], z["features"]
            for h, s, n in zip(c_hashes.tolist(), c_starts.tolist(), c_lengths.tolist()):
                cached[h] = (q[s:s + n], r[s:s + n], f[s:s + n])
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            cached = {}  # unreadable cache: rebuild it
    todo = [i for i, h in enumerate(hashes) if h not in cached]
    if todo:
        jobs = [(dataset.prepare_job(names[i]), fps) for i in todo]
        workers = workers or os.cpu_count() or 1
        iterator = None
        if workers > 1 and len(jobs) > 8:
            pool = ProcessPoolExecutor(max_workers=workers)
            iterator = pool.map(_prepare_one, jobs, chunksize=16)
        else:
            pool, iterator = None, map(_prepare_one, jobs)
        if progress:
            from tqdm import tqdm

            iterator = tqdm(iterator, total=len(jobs), desc="preparing clips", unit="clip",
                            disable=None, mininterval=1.0)  # no bar when not on a terminal
        try:
            for i, result in zip(todo, iterator):
                cached[hashes[i]] = result
        finally:
            if pool is not None:
                pool.shutdown(cancel_futures=True)  # an error stops the remaining clips
    lengths = np.array([len(cached[h][0]) for h in hashes], dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    quats = np.concatenate([cached[h][0] for h in hashes])
    root = np.concatenate([cached[h][1] for h in hashes])
    feats = np.concatenate([cached[h][2] for h in hashes])
    if todo or not cache_file.is_file() or len(cached) != len(set(hashes)):
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise EmsError(f"cannot create the cache folder {folder} ({e.strerror}); set EMS_CACHE_DIR "
                           "or --cache-dir to a folder you can write to") from None
        buf = io.BytesIO()
        np.savez(buf, names=np.array(names), hashes=np.array(hashes), starts=starts, lengths=lengths,
                 quaternions=quats, root=root, features=feats, settings=json.dumps(settings))
        atomic_write_bytes(cache_file, buf.getvalue())
    return PreparedClips(names, starts, lengths, quats, root, feats, fps, FeatureTransform(fps=fps))
