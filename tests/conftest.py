"""Shared fixtures. The real data lives beside the checkout at ../shared/data (as in CI), or
wherever ``EMS_TEST_SHARED_DATA`` says: that variable is read here and nowhere else, and every
test takes its data paths from this module (``BANDAI``, ``D1``, ``D2``, ``clip_path``,
``cfg_labels``, ``HUMANML3D_FIXTURE``, ``HDM05``) or from the ``bandai_dir`` / ``hdm05_dir`` fixtures."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from ems.shipped import MODELS, best_shipped

REPO = Path(__file__).resolve().parents[1]
# the benchmarks import their shared harness as a sibling module (benchmarks/harness.py), as they do
# when run as scripts; the tests import some of their functions
sys.path.append(str(REPO / "benchmarks"))
SHARED_DATA = Path(os.environ.get("EMS_TEST_SHARED_DATA", REPO.parent / "shared" / "data"))
BANDAI = SHARED_DATA / "bandai-namco"
HUMANML3D_FIXTURE = SHARED_DATA / "fixtures" / "humanml3d"
HDM05 = SHARED_DATA / "hdm05-subset"
D2 = BANDAI / "Bandai-Namco-Research-Motiondataset-2" / "data"
D1 = BANDAI / "Bandai-Namco-Research-Motiondataset-1" / "data"


def clip_path(name: str) -> Path:
    folder = D1 if name.startswith("dataset-1") else D2
    return folder / f"{name}.bvh.gz"


def cfg_labels(kind: str) -> list[str]:
    """Every ``kind`` ("content" or "style") label in the datasets' cfg files, with its
    ``dataset-N_`` prefix, in file order (dataset-2's files lack a final newline)."""
    labels = []
    for folder in (D1.parent, D2.parent):
        text = (folder / "cfg" / f"{kind}_label.txt").read_text()
        labels += [line.strip() for line in text.splitlines() if line.strip()]
    return labels


@pytest.fixture(scope="session")
def bandai_dir() -> Path:
    if not BANDAI.is_dir():
        pytest.skip(f"the Bandai-Namco data is not at {BANDAI} (set EMS_TEST_SHARED_DATA to the shared/data folder)")
    return BANDAI


@pytest.fixture(scope="session")
def hdm05_dir() -> Path:
    if not HDM05.is_dir():
        pytest.skip(f"the HDM05 subset is not at {HDM05} (set EMS_TEST_SHARED_DATA to the shared/data folder)")
    return HDM05


@pytest.fixture(scope="session")
def hdm05(hdm05_dir, cache_dir):
    from ems.data.hdm05 import HDM05 as Source

    return Source(hdm05_dir, cache_dir=cache_dir)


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
    from ems.model.motion_model import MotionModel

    return MotionModel.from_pretrained(tiny_run / "checkpoint")


@pytest.fixture(autouse=True)
def _isolated_cache(monkeypatch, tmp_path_factory):
    # never touch the user's ~/.cache/ems from tests
    monkeypatch.setenv("EMS_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "ems-cache-default"))


#: the default shipped checkpoint (the first of ``ems.shipped.MODELS`` in checkpoints_stub/)
SHIPPED = REPO / "checkpoints_stub" / (best_shipped() or Path(MODELS[0])).name


@pytest.fixture(scope="session")
def shipped_model():
    """The default shipped checkpoint (what the README's commands and the demo use)."""
    from ems.model.motion_model import MotionModel

    if not (SHIPPED / "model.safetensors").is_file():
        # not a skip: the checkpoint is committed (checkpoints_stub/), so without it the checkout is broken
        pytest.fail(f"no shipped checkpoint at {SHIPPED}: it is committed in checkpoints_stub/, so this "
                    "checkout is incomplete")
    return MotionModel.from_pretrained(SHIPPED)


#: skips that say something about the machine, not about a missing dependency or data; matched
#: against a skip's reason only (not its file name), so name the machine's limit exactly
SKIPS_ALLOWED_IN_CI = ("root can write anywhere",)


def in_ci() -> bool:
    """``CI`` set to anything but an explicit no (as ``.ci/run`` and most CI services set it)."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no", "off")


def skip_reason(report) -> str:
    """The reason a skipped report gives: ``longrepr`` is (file, line, "Skipped: reason")."""
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2])
    return str(longrepr)


def _fail_if_skipped_in_ci(report) -> None:
    if (report.skipped and not hasattr(report, "wasxfail")  # an expected failure is not a skip
            and in_ci() and not any(a in skip_reason(report) for a in SKIPS_ALLOWED_IN_CI)):
        report.outcome = "failed"
        report.longrepr = ("skipped in CI, where every dependency and the data must be present: "
                           f"{report.longrepr}")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """In CI a test skipped for a missing dependency or missing data fails instead: CI has every
    extra and the data. This covers ``pytest.skip``, ``skipif`` and ``pytest.importorskip`` in a
    test or a fixture."""
    outcome = yield
    _fail_if_skipped_in_ci(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """The same for a whole module skipped while it is collected (a module-level
    ``pytest.importorskip("gradio")``), which never reaches ``pytest_runtest_makereport``."""
    outcome = yield
    _fail_if_skipped_in_ci(outcome.get_result())


@pytest.fixture(scope="session")
def demo_app():
    """The demo's Gradio app, built around the shipped checkpoint but not served."""
    pytest.importorskip("gradio", reason="the demo needs Gradio: pip install -e '.[demo]'")
    from ems.demo import build_app

    return build_app()


@pytest.fixture(scope="session")
def demo_page(demo_app):
    """The demo page's components by name (:class:`ems.demo.page.Page`): its callbacks take it first."""
    return demo_app.ems_page


#: fixtures that bring real data, a trained model or a served demo
DATA_FIXTURES = {"bandai_dir", "hdm05_dir", "hdm05", "dataset", "prepared", "tiny_run", "tiny_model_dir", "tiny",
                 "shipped_model", "served", "demo_process", "fig1_result"}
#: the modules of the data-free unit tier (``pytest -m unit``, about 15 s): their tests that use none
#: of DATA_FIXTURES read no data, load no language model or checkpoint and start no browser
#: (tests/test_docs.py runs the tier with no data folder to keep it so)
UNIT_MODULES = {"test_units.py", "test_metrics.py", "test_constraints.py", "test_structure.py", "test_docs.py",
                "test_tracks.py", "test_contact.py", "test_critic.py", "test_floor.py", "test_glb.py",
                "test_losses_cache.py", "test_motion_losses.py", "test_skeleton_features.py", "test_model_card.py",
                "test_ci_skips.py", "test_demo.py", "test_fuzz.py", "test_text.py", "test_motion_export.py", "test_render.py",
                "test_model.py"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        module = item.nodeid.split("::")[0].rsplit("/", 1)[-1]
        if module in UNIT_MODULES and not DATA_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.unit)
