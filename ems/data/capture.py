"""A user's own capture: a folder of BVH or ASF/AMC files of any humanoid skeleton, with a labels file.

    my-capture/
        labels.csv          file,text[,start,end][,split]
        walk_01.bvh
        session2/long_take.bvh
        cmu/07.asf          an Acclaim skeleton, and the motions that move it
        cmu/07_01.amc

The labels file (``labels.csv`` or ``labels.json`` in the folder, or any file given with
``--labels``) gives each clip its text: one row per clip, or several rows per file with
``start`` / ``end`` seconds, one per action, as BABEL labels a long take. More rows for the same
clip (no times) are paraphrases of it, drawn at random in training. JSON takes the same rows as
a list of objects, or ``{"walk_01.bvh": "walks forward", "long_take.bvh": [{"start": 0,
"end": 2.5, "text": "walks forward"}, ...]}``. A folder without a labels file still works for
``ems data info | preview | export | prepare``; its texts are then its file names' words
("walk_fast_01.bvh" -> "walk fast"), which ``ems data info`` says.

An AMC file moves the ASF of its folder whose name begins its own (or the folder's only ASF;
:func:`ems.data.files.find_asf`), at the rate its name ends in (``_120``), else 120 fps.
Each file's skeleton is read by what its joints are (:mod:`ems.data.humanoid`), or by a joint
map (``joint_map.json`` in the folder or ``--joint-map``); its up axis, units and frame rate
from the file. Splits come from the ``split`` column, else from a hash of each clip's name:
10 % test and 10 % val (at least 2 clips each once the folder has 8 clips; below that every
clip trains and validation uses training clips). The folder is only read, never written.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import re
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import DataNotFound, EmsError
from ..limits import number
from ..motion import Motion
from .bandai import SPLITS, ClipIndex, ClipInfo, resolve_data_dir
from .files import capture_length, find_asf, is_capture_file, read_capture, stem

LABEL_FILES = ("labels.csv", "labels.json")
JOINT_MAP_FILE = "joint_map.json"
LICENSE_NOTE = "Your own capture: its terms are yours (models trained on it inherit them)."
#: below this many clips a folder has no val or test split (every clip trains)
MIN_CLIPS_FOR_SPLITS = 8


def _clip_path_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root).as_posix()
    return rel[:len(rel) - len(path.name)] + stem(path)


def words_of_file_name(name: str) -> str:
    """A text from a file name: "session2/walk_fast_01" -> "walk fast"."""
    stem = name.rsplit("/", 1)[-1]
    text = " ".join(w for w in re.split(r"[\s_\-.]+", stem) if w and not w.isdigit())
    return text.lower() or stem


@dataclass(frozen=True)
class Label:
    """One row of a labels file: a file (relative to the folder), a text, optionally a time span."""

    file: str
    text: str
    start: float | None = None
    end: float | None = None
    split: str | None = None


def _number(value, what: str, where: str) -> float | None:
    """A label's start or end: None if blank, else :func:`ems.limits.number` in seconds."""
    if value is None or str(value).strip() == "":
        return None
    return number(value, f"{where}: {what}", "seconds")


def _row(d: dict, where: str) -> Label:
    file, text = str(d.get("file") or "").strip(), " ".join(str(d.get("text") or "").split())
    if not file or not text:
        raise EmsError(f"{where}: every label needs a file and a text (got file={file!r}, text={text!r})")
    start, end = _number(d.get("start"), "start", where), _number(d.get("end"), "end", where)
    if (start is None) != (end is None) or (start is not None and not 0 <= start < end):
        raise EmsError(f"{where}: give both start and end seconds with 0 <= start < end (got {start}, {end})")
    split = (str(d.get("split") or "").strip() or None)
    if split is not None and split not in SPLITS:
        raise EmsError(f"{where}: split must be one of {', '.join(SPLITS)}, got {split!r}")
    return Label(file, text, start, end, split)


def read_labels(path: Path) -> list[Label]:
    """The rows of a labels file (CSV with a header ``file,text[,start,end][,split]``, or JSON)."""
    path = Path(path)
    try:
        raw = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise EmsError(f"{path}: no such labels file") from None
    except UnicodeDecodeError:
        raise EmsError(f"{path}: a labels file must be UTF-8 text") from None
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(raw)
        except json.JSONDecodeError as e:
            raise EmsError(f"{path} is not valid JSON ({e})") from None
        rows = []
        if isinstance(data, dict):
            for file, value in data.items():
                items = value if isinstance(value, list) else [value]
                for item in items:
                    rows.append({"file": file, **item} if isinstance(item, dict) else {"file": file, "text": item})
        elif isinstance(data, list) and all(isinstance(d, dict) for d in data):
            rows = data
        else:
            raise EmsError(f'{path}: expected {{"file.bvh": "text", ...}} or a list of {{"file", "text", '
                           '"start", "end"}} objects')
        return [_row(d, f"{path} (label {k + 1})") for k, d in enumerate(rows)]
    reader = csv.DictReader(io.StringIO(raw))
    if not reader.fieldnames or not {"file", "text"} <= {f.strip() for f in reader.fieldnames}:
        raise EmsError(f"{path}: the first line must name the columns, at least file,text "
                       f"(optional: start,end,split); got {reader.fieldnames}")
    return [_row({k.strip(): v for k, v in d.items() if k}, f"{path} line {k + 2}") for k, d in enumerate(reader)]


@dataclass(frozen=True)
class CaptureClip(ClipInfo):
    """A clip of a capture folder: a whole file or a labelled span of it, with its texts."""

    texts: tuple[str, ...] = ()
    start: float | None = None  # seconds into the file
    end: float | None = None
    assigned_split: str | None = None
    ranked_split: str = "train"

    @property
    def split(self) -> str:
        return self.assigned_split or self.ranked_split


class CaptureFolder(ClipIndex):
    """The clips of a folder of humanoid BVH or ASF/AMC files (the same interface as
    :class:`~ems.data.bandai.BandaiNamco`)."""

    source = "humanoid"

    def __init__(self, data_dir=None, cache_dir=None, labels=None, joint_map=None):
        from .joint_matching import read_joint_map

        self.root = resolve_data_dir(data_dir)
        self.cache_dir = cache_dir
        files = sorted(f for f in self.root.rglob("*") if is_capture_file(f) and f.is_file())
        if not files:
            zips = sorted(self.root.rglob("*.zip"))
            if zips:  # a download not yet extracted (the Bandai-Namco datasets come as data.zip)
                raise DataNotFound(f"{self.root} holds {zips[0]} but no .bvh, .bvh.gz or .amc files: unzip it "
                                   f"(e.g. `unzip {zips[0]} -d {zips[0].parent}`) and try again.")
            raise DataNotFound(f"No .bvh, .bvh.gz or .amc files under {self.root}.")
        self.files = {_clip_path_name(f, self.root): f for f in files}
        map_file = Path(joint_map) if joint_map else self.root / JOINT_MAP_FILE
        self.joint_map = read_joint_map(map_file) if (joint_map or map_file.is_file()) else None
        if labels is None:
            labels = next((self.root / f for f in LABEL_FILES if (self.root / f).is_file()), None)
        self.labels_file = Path(labels) if labels is not None else None
        self.unlabelled: list[str] = []
        self.clips: dict[str, CaptureClip] = {}
        if self.labels_file is None:
            for name, f in self.files.items():
                self._add(name, f, (words_of_file_name(name),))
        else:
            self._from_labels(read_labels(self.labels_file))
        self._rank_splits()

    def _add(self, name, path, texts, start=None, end=None, split=None):
        folder = Path(name).parent.as_posix()
        self.clips[name] = CaptureClip(name, folder if folder != "." else self.root.name, texts[0].lower(),
                                       "normal", path, texts, start, end, split)

    def _from_labels(self, labels: list[Label]):
        by_file: dict[str, list[Label]] = {}
        for lab in labels:
            key = lab.file[:-len(".gz")] if lab.file.endswith(".gz") else lab.file
            key = key[:len(key) - len(Path(key).name)] + stem(key)
            if key not in self.files:
                raise EmsError(f"{self.labels_file}: labels name {lab.file!r}, which is not a .bvh or .amc file under "
                               f"{self.root} (file names are relative to that folder)")
            by_file.setdefault(key, []).append(lab)
        self.unlabelled = [n for n in self.files if n not in by_file]
        for key, rows in by_file.items():
            whole = [r for r in rows if r.start is None]
            spans = sorted((r for r in rows if r.start is not None), key=lambda r: (r.start, r.end))
            if whole:
                self._add(key, self.files[key], tuple(r.text for r in whole), split=whole[0].split)
            for k, r in enumerate(spans):
                self._add(f"{key}#{k}", self.files[key], (r.text,), r.start, r.end, r.split)
        if not self.clips:
            raise EmsError(f"{self.labels_file} labels no clip")

    def _rank_splits(self):
        """Hash-ranked splits for the clips the labels do not place."""
        free = sorted((n for n, c in self.clips.items() if c.assigned_split is None),
                      key=lambda n: hashlib.sha256(n.encode("utf-8")).digest())
        k = max(2, round(0.1 * len(free))) if len(free) >= MIN_CLIPS_FOR_SPLITS else 0
        for i, n in enumerate(free):
            split = "test" if i < k else "val" if i < 2 * k else "train"
            self.clips[n] = replace(self.clips[n], ranked_split=split)

    # -- lookup (as BandaiNamco) -------------------------------------------------------------
    def describe(self, name: str, rng=None) -> str:
        """The clip's text (one of its paraphrases, drawn with ``rng`` when it has several)."""
        texts = self.clips[name].texts
        return texts[int(rng.integers(len(texts)))] if rng is not None and len(texts) > 1 else texts[0]

    # -- loading -------------------------------------------------------------------------------
    def prepare_job(self, name: str) -> dict:
        """The clip's :func:`ems.data.files.clip_motion` arguments (its file, span and joint map)."""
        c = self.clips[name]
        job = {"path": str(c.path), "start": c.start, "end": c.end, "joint_map": self.joint_map}
        return job | ({"skeleton": str(find_asf(c.path))} if c.path.suffix.lower() == ".amc" else {})

    def bvh(self, name: str):
        """The clip's file as arrays (:func:`ems.data.files.read_capture`)."""
        return read_capture(self.info(name).path)

    def motion(self, name: str, fps: float | None = None) -> Motion:
        """The clip on the SMPL-22 skeleton (its span of the file), at the file's rate or ``fps``."""
        from .files import clip_motion

        m = clip_motion(**self.prepare_job(self.info(name).name), name=name)
        return m if fps is None else m.resample(fps)

    def prepared(self, fps=None, workers=None, progress=False):
        from .prepare import prepare

        return prepare(self, fps=fps, workers=workers, cache_dir=self.cache_dir, progress=progress)

    # -- summary -------------------------------------------------------------------------------
    def skeletons(self) -> dict[str, dict]:
        """Per folder: the detected convention(s), up axis, units and frame rate(s) of its files."""
        from .humanoid import smpl_joints

        found: dict[str, Counter] = {}
        problems = []
        for name, path in self.files.items():
            folder = Path(name).parent.as_posix()
            folder = folder if folder != "." else "."
            try:
                _, r = smpl_joints(read_capture(path), self.joint_map, source=str(path))
            except EmsError as e:
                problems.append(str(e))
                continue
            found.setdefault(folder, Counter())[(r.convention, r.up, r.unit, round(r.fps, 3))] += 1
        out = {folder: [{"convention": k[0], "up": k[1], "units": k[2], "fps": k[3], "files": n}
                        for k, n in c.most_common()] for folder, c in sorted(found.items())}
        return {"folders": out, "unreadable": problems}

    def summary(self) -> dict:
        durations, unreadable = {}, []
        for name, c in self.clips.items():
            try:
                frames, frame_time = capture_length(c.path)
            except EmsError as e:
                unreadable.append(str(e))
                continue
            length = frames * frame_time
            if c.end is not None and c.end > length + frame_time:
                unreadable.append(f"{name}: its label ends at {c.end:g} s but {c.path.name} lasts {length:.2f} s")
                continue
            durations[name] = (c.end - c.start) if c.end is not None else length
        if not durations:
            raise DataNotFound(f"none of the {len(self.clips)} clips under {self.root} can be read: {unreadable[0]}")
        readable = [c for n, c in self.clips.items() if n in durations]
        by = lambda key: dict(sorted(Counter(key(c) for c in readable).items()))
        seconds = lambda key: {k: round(sum(durations[c.name] for c in readable if key(c) == k), 1) for k in by(key)}
        d = list(durations.values())
        skeletons = self.skeletons()
        return {
            "data_dir": str(self.root), "clips": len(readable), "hours": round(sum(d) / 3600, 3),
            "clip_seconds": {"min": round(min(d), 2), "mean": round(sum(d) / len(d), 2), "max": round(max(d), 2)},
            "labels": str(self.labels_file) if self.labels_file else "none: texts from file names",
            "joint_map": self.joint_map, "unlabelled_files": self.unlabelled,
            "skeletons": skeletons["folders"],
            "datasets": by(lambda c: c.dataset), "splits": by(lambda c: c.split),
            "split_seconds": seconds(lambda c: c.split),
            "contents": by(lambda c: c.content), "content_seconds": seconds(lambda c: c.content),
            "styles": by(lambda c: c.style), "style_seconds": seconds(lambda c: c.style),
            "unreadable": unreadable + skeletons["unreadable"], "license": LICENSE_NOTE,
        }
