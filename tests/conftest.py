"""Shared fixtures. The real data lives beside the checkout at ../shared/data (as in CI)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from ems.shipped import MODELS, best_shipped

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("EMS_TEST_SHARED_DATA", REPO.parent / "shared" / "data"))
BANDAI = SHARED_DATA / "bandai-namco"
HUMANML3D_FIXTURE = SHARED_DATA / "fixtures" / "humanml3d"
D2 = BANDAI / "Bandai-Namco-Research-Motiondataset-2" / "data"
D1 = BANDAI / "Bandai-Namco-Research-Motiondataset-1" / "data"


def clip_path(name: str) -> Path:
    folder = D1 if name.startswith("dataset-1") else D2
    return folder / f"{name}.bvh.gz"


@pytest.fixture(scope="session")
def bandai_dir() -> Path:
    if not BANDAI.is_dir():
        pytest.skip(f"the Bandai-Namco data is not at {BANDAI} (set EMS_TEST_SHARED_DATA to the shared/data folder)")
    return BANDAI


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("ems-cache")


@pytest.fixture(scope="session")
def dataset(bandai_dir, cache_dir):
    from ems.data.bandai import BandaiNamco

    return BandaiNamco(bandai_dir, cache_dir=cache_dir)


@pytest.fixture(scope="session")
def prepared(dataset):
    """Every clip at the model rate (the cold preparation runs once per test session)."""
    return dataset.prepared()


@pytest.fixture(scope="session")
def tiny_run(bandai_dir, cache_dir, prepared, tmp_path_factory):
    """A `tiny` EMS trained on the real data (seconds); its run folder."""
    from ems.config import preset
    from ems.train import train

    out = tmp_path_factory.mktemp("tiny-run")
    train(preset("tiny"), bandai_dir, out, cache_dir=cache_dir, progress=False)
    return out


@pytest.fixture(scope="session")
def tiny_model_dir(tiny_run):
    return tiny_run / "checkpoint"


@pytest.fixture(scope="session")
def tiny(tiny_run):
    from ems.model.ems import EMS

    return EMS.from_pretrained(tiny_run / "checkpoint")


@pytest.fixture(autouse=True)
def _isolated_cache(monkeypatch, tmp_path_factory):
    # never touch the user's ~/.cache/ems from tests
    monkeypatch.setenv("EMS_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "ems-cache-default"))


#: the default shipped checkpoint (the first of ``ems.shipped.MODELS`` in checkpoints_stub/)
SHIPPED = REPO / "checkpoints_stub" / (best_shipped() or Path(MODELS[0])).name


@pytest.fixture(scope="session")
def shipped_model():
    """The default shipped checkpoint (what the README's commands and the demo use)."""
    from ems.model.ems import EMS

    if not (SHIPPED / "model.safetensors").is_file():
        pytest.skip(f"no shipped checkpoint at {SHIPPED}")
    return EMS.from_pretrained(SHIPPED)


#: skips that say something about the machine, not about a missing dependency or data
SKIPS_ALLOWED_IN_CI = ("root can write anywhere",)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """In CI (``CI`` set, as ``.ci/run`` and most CI services do) a test skipped for a missing
    dependency or missing data fails instead: CI has every extra and the data."""
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get("CI") and not any(a in str(report.longrepr) for a in SKIPS_ALLOWED_IN_CI):
        report.outcome = "failed"
        report.longrepr = f"skipped in CI, where every dependency and the data must be present: {report.longrepr}"
