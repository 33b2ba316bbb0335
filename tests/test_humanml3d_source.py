"""HumanML3D / KIT-ML as a data source (ems.data.humanml3d): the real fixture opens, prepares and
loads through the same path as every source; hand-made folders in the layout (the fixture's clip
copied under several ids, with captions and split files) give the documented texts, content
labels and splits, `ems data info` reads them, and a `tiny` run trains on one mixed with
Bandai-Namco."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from ems.data.bandai import split_of
from ems.data.files import clip_motion, floor_height
from ems.data.humanml3d import NO_SPLIT, UNLABELLED, HumanML3D
from ems.data.joint_files import joints_motion
from ems.data.prepare import prepare
from ems.data.sources import MixedData, open_motion_data
from ems.features import MODEL_FPS, FeatureTransform

from .conftest import HUMANML3D_FIXTURE, REPO

CLIP = "012314"  # 170 frames at 20 fps: 8.5 s
#: the keys every source's summary has (ems.data.hdm05's)
SUMMARY_KEYS = {"clips", "hours", "clip_seconds", "splits", "split_seconds", "contents", "content_seconds", "styles",
                "style_seconds", "skeletons", "unreadable", "license", "data_dir"}


@pytest.fixture(scope="module")
def fixture_dir():
    if not (HUMANML3D_FIXTURE / "new_joints" / f"{CLIP}.npy").is_file():
        pytest.skip(f"the HumanML3D fixture is not at {HUMANML3D_FIXTURE} (set EMS_TEST_SHARED_DATA to the "
                    "shared/data folder)")
    return HUMANML3D_FIXTURE


def caption(text: str, verb: str | None, start: float = 0.0, end: float = 0.0) -> str:
    """A ``caption#tokens#start#end`` line, its tokens tagging ``verb`` as HumanML3D's do."""
    tokens = "a/DET person/NOUN" + (f" {verb}/VERB" if verb else "") + " forward/ADV"
    return f"{text}#{tokens}#{start}#{end}"


def layout(root, texts: dict, splits: dict | None = None, ids=()):
    """A HumanML3D-layout folder: the fixture's clip under each id of ``texts`` (lines of its
    texts/{id}.txt; None: no file) and of ``ids``, ``Mean.npy``, and the ``splits`` files."""
    (root / "new_joints").mkdir(parents=True)
    (root / "texts").mkdir()
    shutil.copy(HUMANML3D_FIXTURE / "Mean.npy", root)
    for id in [*texts, *ids]:
        shutil.copy(HUMANML3D_FIXTURE / "new_joints" / f"{CLIP}.npy", root / "new_joints" / f"{id}.npy")
    for id, lines in texts.items():
        if lines is not None:
            (root / "texts" / f"{id}.txt").write_text("\n".join(lines) + "\n")
    for split, listed in (splits or {}).items():
        (root / f"{split}.txt").write_text("".join(f"{i}\n" for i in listed))
    return root


@pytest.fixture
def captioned(fixture_dir, tmp_path):
    """A: two whole-clip paraphrases and three spans (one too short); B: a caption tagging no verb;
    C: no captions; D: only a span caption; E: in no split file. B is in train and test."""
    return layout(tmp_path / "hml", {
        "A": [caption("a person walks forward.", "walk"),
              caption("someone strolls ahead", "stroll", float("nan"), float("nan")),
              caption("a man kicks.", "kick", 2.0, 4.5), caption("jumps.", "jump", 5.0, 5.5),
              caption("waves past the end", "wave", 6.0, 30.0)],
        "B": ["forward and back.#forward/ADV and/CCONJ back/ADV#0.0#0.0"],
        "C": None,
        "D": [caption("a person runs.", "run", 1.0, 3.0)],
        "E": [caption("a person sits.", "sit")],
    }, {"train": ["A", "B", "C", "D"], "test": ["B"]})


# ----------------------------------------------------------------------------- the real fixture

def test_the_fixture_opens_as_a_humanml3d_source_with_the_summary_of_every_source(fixture_dir, tmp_path):
    ds = open_motion_data(fixture_dir, cache_dir=tmp_path)
    assert isinstance(ds, HumanML3D) and (ds.source, ds.kind, ds.fps) == ("humanml3d", "humanml3d", 20.0)
    c = ds.info(CLIP)
    # no texts/: the clip is indexed (info, preview, prepare) but in no split, so never trained on
    assert (list(ds.clips), c.content, c.style, c.split, ds.describe(CLIP)) == \
        ([CLIP], UNLABELLED, "normal", NO_SPLIT, CLIP)
    assert ds.names(split="train") == [] and ds.names() == [CLIP]
    s = ds.summary()
    assert SUMMARY_KEYS <= set(s) and (s["clips"], s["clip_seconds"]["max"], s["splits"]) == (1, 8.5, {NO_SPLIT: 1})
    assert s["skeletons"] == {"new_joints": [{"convention": "SMPL-22 joints", "up": "y", "units": "m", "fps": 20.0,
                                              "files": 1}]}
    assert s["unlabelled_files"] == [CLIP] and "HumanML3D" in s["license"]


def test_the_fixture_clip_is_one_path_from_its_file_to_a_motion(fixture_dir):
    ds = HumanML3D(fixture_dir)
    job = ds.prepare_job(CLIP)
    assert job == {"path": str(fixture_dir / "new_joints" / f"{CLIP}.npy"), "kind": "humanml3d", "start": None,
                   "end": None, "floor": True}
    m = ds.motion(CLIP)
    raw = joints_motion(job["path"], "humanml3d").joints
    # the file's joints, moved up onto the floor its feet stand on (HumanML3D puts the lowest joint at 0)
    assert not m.has_rotations and np.allclose(m.joints, raw - [0.0, floor_height(raw), 0.0])
    assert np.array_equal(clip_motion(**job).joints, m.joints)
    assert m.joints[..., 1].min() == pytest.approx(0.0377, abs=1e-3)


def test_the_fixture_clip_prepares_to_the_features_and_motion_of_humanml3d_motion(fixture_dir, tmp_path):
    ds = HumanML3D(fixture_dir)
    p = prepare(ds, cache_dir=tmp_path / "cache")
    want = ds.motion(CLIP, fps=MODEL_FPS)
    assert p.names == [CLIP] and p.lengths.tolist() == [want.num_frames] == [106]
    assert np.allclose(p.clip_features(CLIP), want.features(FeatureTransform(fps=MODEL_FPS)), atol=1e-4)
    got = p.motion(CLIP)
    assert np.allclose(got.root, want.root, atol=1e-5)
    assert np.abs(np.abs((got.quaternions * want.quaternions).sum(-1)) - 1).max() < 1e-5  # the same rotations
    files = list((tmp_path / "cache").glob("humanml3d-*.npz"))
    assert len(files) == 1
    again = HumanML3D(fixture_dir, cache_dir=tmp_path / "cache").prepared()  # warm: the cache file is reused
    assert np.array_equal(again.features, p.features) and list((tmp_path / "cache").glob("*.npz")) == files


# ----------------------------------------------------------------------------- hand-made folders

def test_whole_clip_captions_are_a_clips_texts_and_spans_are_clips_of_their_own(captioned):
    ds = open_motion_data(captioned)
    assert isinstance(ds, HumanML3D)
    assert list(ds.clips) == ["A", "A#0", "A#2", "B", "C", "D", "D#0", "E"]  # A#1 (0.5 s) is too short
    a = ds.info("A")
    assert a.texts == ("a person walks forward.", "someone strolls ahead")  # 0.0/0.0 and NaN: the whole clip
    assert [(ds.info(n).texts, ds.info(n).start, ds.info(n).end) for n in ("A#0", "A#2", "D#0")] == [
        (("a man kicks.",), 2.0, 4.5), (("waves past the end",), 6.0, 8.5), (("a person runs.",), 1.0, 3.0)]
    assert ds.summary()["short_spans"] == ["A#1 (5-5.5 s)"]
    rng = np.random.default_rng(0)
    assert {ds.describe("A", rng) for _ in range(20)} == set(a.texts) and ds.describe("A") == a.texts[0]


def test_content_labels_are_the_first_captions_verb(captioned):
    ds = HumanML3D(captioned)
    assert {n: c.content for n, c in ds.clips.items()} == {
        "A": "walk", "A#0": "kick", "A#2": "wave", "B": UNLABELLED, "C": UNLABELLED, "D": UNLABELLED, "D#0": "run",
        "E": "sit"}


def test_splits_come_from_the_split_files_and_uncaptioned_clips_are_in_none(captioned):
    ds = HumanML3D(captioned)
    # B is listed in train and test: test wins; C has no captions and D only a span: the whole
    # clips are in no split, D's span takes D's split; E is in no split file
    assert {n: c.split for n, c in ds.clips.items()} == {
        "A": "train", "A#0": "train", "A#2": "train", "B": "test", "C": NO_SPLIT, "D": NO_SPLIT, "D#0": "train",
        "E": NO_SPLIT}
    assert ds.names(split="train") == ["A", "A#0", "A#2", "D#0"] and ds.names(split="test") == ["B"]
    s = ds.summary()
    assert (s["unlabelled_files"], s["not_in_split_files"]) == (["C", "D"], ["E"])
    assert s["splits"] == {NO_SPLIT: 3, "test": 1, "train": 4} and s["split_seconds"]["train"] == 8.5 + 2.5 + 2.5 + 2.0


def test_a_span_clip_is_its_span_of_the_file(captioned):
    ds = HumanML3D(captioned)
    m, raw = ds.motion("A#0"), ds.joints("A")[40:90]  # 2.0-4.5 s at 20 fps
    shift = m.joints - raw
    assert m.num_frames == 50 and np.allclose(shift, shift[0, 0]) and np.allclose(shift[0, 0, [0, 2]], 0.0)
    assert [(s.text, s.start, s.end) for s in m.segments] == [("a man kicks.", 0.0, 2.5)]


def test_without_split_files_splits_hash_the_id_and_a_mirror_takes_its_twins(fixture_dir, tmp_path):
    ids = [f"{k:06d}" for k in range(40)]
    twin = next(i for i in ids if split_of(i) != split_of(f"M{i}"))
    root = layout(tmp_path / "h", {i: [caption("a person walks.", "walk")] for i in [*ids, f"M{twin}"]})
    ds = open_motion_data(root)
    assert all(ds.info(i).split == split_of(i) for i in ids)
    assert ds.info(f"M{twin}").split == split_of(twin) != split_of(f"M{twin}")


def test_a_kit_folder_is_told_by_its_joints(fixture_dir, tmp_path):
    from .test_other_datasets import as_mmm

    root = tmp_path / "kit"
    (root / "new_joints").mkdir(parents=True)
    (root / "texts").mkdir()
    np.save(root / "new_joints" / "00001.npy", as_mmm(HumanML3D(fixture_dir).joints(CLIP)).astype(np.float32))
    (root / "texts" / "00001.txt").write_text(caption("a person walks.", "walk") + "\n")
    ds = open_motion_data(root)
    assert isinstance(ds, HumanML3D) and (ds.kind, ds.fps, ds.prepare_job("00001")["kind"]) == ("kit", 12.5, "kit")
    assert ds.summary()["skeletons"] == {"new_joints": [
        {"convention": "MMM-21 joints", "up": "y", "units": "mm", "fps": 12.5, "files": 1}]}
    m = ds.motion("00001")  # the file's 170 frames, read at KIT's rate, in metres
    assert m.joints.shape == (170, 22, 3) and m.duration == 13.6 and 1.0 < m.joints[..., 1].max() < 2.5


def test_data_info_reads_a_captioned_folder(captioned, tmp_path):
    env = {**os.environ, "EMS_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(REPO)}
    r = subprocess.run([sys.executable, "-m", "ems.cli", "data", "info", "--data-dir", str(captioned)],
                       capture_output=True, text=True, env=env, cwd=REPO, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "8 clips" in r.stdout and "new_joints/: 5 files, SMPL-22 joints skeleton, y up, m, 20 fps" in r.stdout
    assert "2 files have no label and are left out: C, D" in r.stdout and "kick" in r.stdout
    r = subprocess.run([sys.executable, "-m", "ems.cli", "data", "info", "--json", "--data-dir", str(captioned)],
                       capture_output=True, text=True, env=env, cwd=REPO, timeout=300)
    assert r.returncode == 0 and json.loads(r.stdout)["contents"]["walk"] == 1


# ----------------------------------------------------------------------------- the route to training

def test_a_tiny_run_trains_on_humanml3d_mixed_with_bandai_namco(fixture_dir, bandai_dir, cache_dir, tmp_path):
    from ems.config import preset
    from ems.data.sequences import SequenceBuilder
    from ems.train import train

    hml = layout(tmp_path / "hml3d", {
        "000001": [caption("a person walks forward.", "walk"), caption("a man kicks.", "kick", 2.0, 4.5)],
        "000002": [caption("a person jumps up and down.", "jump")],
        "000003": [caption("someone waves with the right hand.", "wave")],
    }, {"train": ["000001", "000002", "000003"]})
    cfg = preset("tiny", data_shares={"hml3d": 0.5})  # a mix's source goes by its folder's name
    out = tmp_path / "run"
    train(cfg, [bandai_dir, hml], out, cache_dir=cache_dir, progress=False)
    meta = json.loads((out / "training_state.json").read_text())
    assert meta["data_dir"] == [str(bandai_dir), str(hml)] and (out / "checkpoint" / "model.safetensors").is_file()
    card = json.loads((out / "checkpoint" / "config.json").read_text())
    assert {"walk", "kick", "jump", "wave"} <= set(card["training"]["actions"])
    # the training sequences (AtomicSamples builds these) draw HumanML3D clips
    ds = open_motion_data([bandai_dir, hml], cache_dir=cache_dir, shares=cfg.data_shares)
    assert isinstance(ds, MixedData) and ds.shares["hml3d"] == 0.5
    builder = SequenceBuilder(ds, ds.prepared(fps=cfg.fps), "train", seed=cfg.seed, min_actions=1)
    drawn = {c for spec in builder.specs(cfg.train_sequences) for c in spec.clips}
    assert drawn & {"000001", "000001#0", "000002", "000003"}
