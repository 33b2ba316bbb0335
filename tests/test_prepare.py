"""The preparation cache: keyed by file content and settings, reused when warm."""
from __future__ import annotations

import gzip
import shutil

import numpy as np
import pytest

import ems.data.prepare as prepare_module
from ems.data.bandai import BandaiNamco
from ems.features import MODEL_FPS

from .conftest import D2

NAMES = ["dataset-2_walk_normal_001", "dataset-2_wave-left-hand_normal_001",
         "dataset-2_run_active_010", "dataset-2_walk-turn-right_active_010"]


@pytest.fixture
def small_copy(bandai_dir, tmp_path):
    """A data folder with four real clips (and their labels) that the test may change."""
    root = tmp_path / "data" / "Bandai-Namco-Research-Motiondataset-2"
    (root / "data").mkdir(parents=True)
    shutil.copytree(D2.parent / "cfg", root / "cfg")
    for n in NAMES:
        for ext in (".bvh.gz", ".json"):
            shutil.copy(D2 / f"{n}{ext}", root / "data" / f"{n}{ext}")
    return tmp_path / "data"


@pytest.fixture
def count_preparations(monkeypatch):
    calls = []
    real = prepare_module._prepare_one

    def counting(args):
        calls.append(args[0]["path"])  # (job, fps): the clip's file
        return real(args)

    monkeypatch.setattr(prepare_module, "_prepare_one", counting)
    return calls


def test_all_real_clips_prepare(prepared, dataset):
    assert len(prepared) == len(dataset) > 2500
    assert prepared.features.shape[1] == 136 and prepared.fps == MODEL_FPS
    assert np.isfinite(prepared.features).all()


def test_prepared_clip_matches_direct_conversion(prepared, dataset):
    direct = dataset.motion(NAMES[1], fps=MODEL_FPS)
    np.testing.assert_allclose(prepared.motion(NAMES[1]).joints, direct.joints, atol=1e-4)


def test_warm_run_reuses_the_cache(small_copy, tmp_path, count_preparations):
    ds = BandaiNamco(small_copy, cache_dir=tmp_path / "cache")
    first = ds.prepared(workers=1)
    assert len(count_preparations) == 4
    second = ds.prepared(workers=1)
    assert len(count_preparations) == 4  # nothing prepared again
    np.testing.assert_array_equal(first.features, second.features)


def test_changed_clip_is_prepared_again(small_copy, tmp_path, count_preparations):
    ds = BandaiNamco(small_copy, cache_dir=tmp_path / "cache")
    before = ds.prepared(workers=1)
    path = ds.clips[NAMES[0]].path
    text = gzip.decompress(path.read_bytes()).decode()
    head, motion = text.split("MOTION\n")
    lines = motion.splitlines()
    frames = int(lines[0].split(":")[1]) - 30
    path.write_bytes(gzip.compress((head + "MOTION\n" + f"Frames:\t{frames}\n" + "\n".join(lines[1:frames + 2]) + "\n").encode()))
    after = BandaiNamco(small_copy, cache_dir=tmp_path / "cache").prepared(workers=1)
    assert count_preparations[4:] == [str(path)]  # only the edited clip
    assert len(after.clip_features(NAMES[0])) < len(before.clip_features(NAMES[0]))
    np.testing.assert_array_equal(after.clip_features(NAMES[1]), before.clip_features(NAMES[1]))


def test_other_settings_use_another_cache_file(small_copy, tmp_path, count_preparations):
    ds = BandaiNamco(small_copy, cache_dir=tmp_path / "cache")
    ds.prepared(workers=1)
    other = ds.prepared(fps=15, workers=1)
    assert other.fps == 15 and len(count_preparations) == 8
    assert len(list((tmp_path / "cache").glob("*.npz"))) == 2


def test_corrupt_cache_is_rebuilt(small_copy, tmp_path, count_preparations):
    ds = BandaiNamco(small_copy, cache_dir=tmp_path / "cache")
    ds.prepared(workers=1)
    (cache_file,) = (tmp_path / "cache").glob("*.npz")
    cache_file.write_bytes(b"garbage")
    again = ds.prepared(workers=1)
    assert len(count_preparations) == 8 and len(again) == 4


def test_data_folder_is_never_written(small_copy, tmp_path):
    before = sorted(p.name for p in small_copy.rglob("*"))
    BandaiNamco(small_copy, cache_dir=tmp_path / "cache").prepared(workers=1)
    assert sorted(p.name for p in small_copy.rglob("*")) == before


def test_a_broken_clip_stops_a_parallel_run_with_its_name(bandai_dir, tmp_path):
    root = tmp_path / "data" / "Bandai-Namco-Research-Motiondataset-2"
    (root / "data").mkdir(parents=True)
    names = sorted(p.name[:-7] for p in D2.glob("dataset-2_walk_*.bvh.gz"))[:11]
    for n in names:  # enough clips for the process pool
        shutil.copy(D2 / f"{n}.bvh.gz", root / "data")
    broken = root / "data" / f"{names[5]}.bvh.gz"
    broken.write_bytes(broken.read_bytes()[:3000])
    from ems.errors import BvhError

    with pytest.raises(BvhError, match=f"{names[5]}.bvh.gz: the gzip stream is broken or truncated"):
        BandaiNamco(tmp_path / "data", cache_dir=tmp_path / "cache").prepared(workers=2)


def test_truncated_cache_is_rebuilt(small_copy, tmp_path, count_preparations):
    ds = BandaiNamco(small_copy, cache_dir=tmp_path / "cache")
    ds.prepared(workers=1)
    (cache_file,) = (tmp_path / "cache").glob("*.npz")
    cache_file.write_bytes(cache_file.read_bytes()[:5000])
    assert len(ds.prepared(workers=1)) == 4 and len(count_preparations) == 8


def test_unusable_cache_folder_is_one_clear_error(small_copy, tmp_path):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("x")
    from ems.errors import EmsError

    with pytest.raises(EmsError, match="cannot create the cache folder"):
        BandaiNamco(small_copy, cache_dir=blocker / "cache").prepared(workers=1)


def test_a_subset_folder_keeps_its_own_cache(small_copy, tmp_path, dataset, prepared):
    BandaiNamco(small_copy, cache_dir=dataset.cache_dir).prepared(workers=1)
    again = dataset.prepared()  # the full set's cache file is untouched
    assert len(again) == len(prepared)
