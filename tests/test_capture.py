"""A user's own capture (ems.data.capture): folders of BVH files of other skeletons, built from
Bandai-Namco clips (renamed to Mixamo and CMU names, re-posed, z up, inches, 60 fps), with a
labels file, must give the same SMPL-22 clips as the Bandai retargeting, and the data commands
and training must run on them."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from ems.cli import main
from ems.data.bvh import read_bvh, write_bvh
from ems.data.capture import CaptureFolder, words_of_file_name
from ems.data.sources import open_motion_data
from ems.data.retarget import bandai_joints
from ems.errors import EmsError

from benchmarks.skeletons import BANDAI, CONVENTIONS, renamed, reposed, z_up

from .conftest import clip_path

CLIPS = {"walk": ("dataset-2_walk_normal_001", "walks forward"), "run": ("dataset-2_run_normal_001", "runs forward"),
         "wave": ("dataset-2_wave-left-hand_normal_001", "waves the left hand"),
         "wave2": ("dataset-2_wave-right-hand_normal_001", "waves the right hand")}


def inches(bvh):
    return dataclasses.replace(bvh, offsets=bvh.offsets / 2.54, positions=bvh.positions / 2.54)


def at_60_fps(bvh):
    return dataclasses.replace(bvh, frame_time=bvh.frame_time / 2, rotations=np.repeat(bvh.rotations, 2, 0),
                               positions=np.repeat(bvh.positions, 2, 0))


@pytest.fixture(scope="module")
def capture(tmp_path_factory, bandai_dir):
    """mixamo/: z-up re-posed Mixamo rigs at 60 fps; cmu/: CMU (ASF) names in inches; labels.csv."""
    root = tmp_path_factory.mktemp("capture")
    (root / "mixamo").mkdir()
    (root / "cmu").mkdir()
    rows = ["file,text"]
    for k, (key, (clip, text)) in enumerate(CLIPS.items()):
        b = read_bvh(clip_path(clip))
        write_bvh(root / "mixamo" / f"{key}_01.bvh", at_60_fps(z_up(reposed(renamed(b, CONVENTIONS["Mixamo"]), k))))
        write_bvh(root / "cmu" / f"{key}_02.bvh", inches(renamed(b, CONVENTIONS["CMU (ASF)"])))
        rows += [f"mixamo/{key}_01.bvh,{text}", f"cmu/{key}_02.bvh,a person {text}."]
    (root / "labels.csv").write_text("\n".join(rows) + "\n")
    return root


def test_a_folder_of_other_skeletons_reads_as_the_same_smpl_clips(capture, tmp_path):
    ds = open_motion_data(capture, cache_dir=tmp_path)
    assert isinstance(ds, CaptureFolder) and len(ds) == 8
    skeletons = ds.summary()["skeletons"]
    assert skeletons["mixamo"] == [{"convention": "Mixamo", "up": "z", "units": "cm", "fps": 60.0, "files": 4}]
    assert skeletons["cmu"] == [{"convention": "CMU", "up": "y", "units": "inch", "fps": 30.0, "files": 4}]
    assert ds.describe("cmu/wave_02") == "a person waves the left hand."
    prepared = ds.prepared(fps=30)
    for key, (clip, _) in CLIPS.items():
        truth = bandai_joints(read_bvh(clip_path(clip))) - bandai_joints(read_bvh(clip_path(clip)))[:1, :1] * [1, 0, 1]
        for name in (f"mixamo/{key}_01", f"cmu/{key}_02"):
            got = prepared.motion(name).joints
            got = got - got[:1, :1] * [1, 0, 1]
            n = min(len(got), len(truth))
            err = np.linalg.norm(got[:n] - truth[:n], axis=-1)
            assert err.mean() < 0.02, (name, err.mean())  # metres: the same motion, whatever the file


def test_segments_paraphrases_and_splits_come_from_a_json_labels_file(capture, tmp_path):
    labels = {"mixamo/walk_01.bvh": [{"start": 0.0, "end": 2.0, "text": "walks forward"},
                                     {"start": 2.0, "end": 4.0, "text": "keeps walking", "split": "test"}],
              "cmu/wave_02.bvh": ["waves the left hand", "waves with the left hand"]}
    path = tmp_path / "labels.json"
    path.write_text(json.dumps(labels))
    ds = CaptureFolder(capture, cache_dir=tmp_path, labels=path)
    assert sorted(ds.clips) == ["cmu/wave_02", "mixamo/walk_01#0", "mixamo/walk_01#1"]
    assert ds.info("mixamo/walk_01#1").split == "test"
    assert ds.unlabelled and "cmu/run_02" in ds.unlabelled  # left out, and said
    m = ds.motion("mixamo/walk_01#1")
    assert abs(m.duration - 2.0) < 0.05
    assert "cmu/walk_02" not in ds
    rng = np.random.default_rng(0)
    assert {ds.describe("cmu/wave_02", rng) for _ in range(20)} == set(labels["cmu/wave_02.bvh"])
    # the span is the file's seconds 2-4: the walk's joints there
    full = open_motion_data(capture, cache_dir=tmp_path).motion("mixamo/walk_01")
    np.testing.assert_allclose(m.joints, full.joints[120:240], atol=1e-6)


@pytest.mark.parametrize("content, message", [
    ("file,text\nmissing.bvh,walks\n", "not a .bvh or .amc file under"),
    ("name,words\nx,y\n", "must name the columns"),
    ("file,text,start,end\nmixamo/walk_01.bvh,walks,3,1\n", "0 <= start < end"),
    ("file,text,start,end\nmixamo/walk_01.bvh,walks,a,1\n", "must be a number"),
    ("file,text,split\nmixamo/walk_01.bvh,walks,holdout\n", "split must be one of"),
])
def test_a_bad_labels_file_gets_one_clear_error(capture, tmp_path, content, message):
    path = tmp_path / "labels.csv"
    path.write_text(content)
    with pytest.raises(EmsError, match=message):
        CaptureFolder(capture, labels=path)


def test_a_folder_without_labels_takes_its_file_names_and_says_so(tmp_path, bandai_dir):
    write_bvh(tmp_path / "walk_fast_01.bvh", renamed(read_bvh(clip_path(CLIPS["walk"][0])), CONVENTIONS["Unreal"]))
    ds = open_motion_data(tmp_path)
    assert ds.describe("walk_fast_01") == "walk fast" == words_of_file_name("takes/walk_fast_01")
    assert ds.summary()["labels"].startswith("none")


def test_the_data_commands_and_training_run_on_a_capture_folder(capture, tmp_path, capsys):
    common = ["--data-dir", str(capture), "--cache-dir", str(tmp_path / "cache")]
    assert main(["data", "info", *common]) == 0
    out = capsys.readouterr().out
    assert "mixamo/: 4 files, Mixamo skeleton, z up, cm, 60 fps" in out and "cmu/: 4 files, CMU skeleton" in out
    assert main(["data", "export", "mixamo/run_01", *common, "--out", str(tmp_path / "run.bvh")]) == 0
    assert read_bvh(tmp_path / "run.bvh").num_frames > 30
    assert main(["train", "--config", "tiny", "--steps", "3", *common, "--out", str(tmp_path / "run")]) == 0
    meta = json.loads((tmp_path / "run" / "training_state.json").read_text())
    assert meta["labels"] == str(capture / "labels.csv")
    assert (tmp_path / "run" / "checkpoint" / "model.safetensors").is_file()


def test_an_unreadable_skeleton_in_a_folder_is_named(tmp_path, bandai_dir, capsys):
    opaque = renamed(read_bvh(clip_path(CLIPS["walk"][0])), {n: f"j{k:02d}" for k, n in enumerate(BANDAI)})
    write_bvh(tmp_path / "opaque.bvh", opaque)
    (tmp_path / "labels.csv").write_text("file,text\nopaque.bvh,walks\n")
    assert main(["data", "info", "--data-dir", str(tmp_path)]) == 0  # the folder's summary still prints
    assert "cannot tell which of its joints" in capsys.readouterr().out
    with pytest.raises(EmsError, match="cannot tell which of its joints"):
        open_motion_data(tmp_path).motion("opaque")
