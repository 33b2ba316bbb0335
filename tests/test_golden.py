"""The golden outputs of ``tests/golden/record.py``: what the shipped checkpoint generates for
fixed seeds, what ``ems evaluate`` reports on a small fixed split, and what a few training steps
of EMS and each baseline compute. A change of structure must leave all of them as they were;
an intended change of behaviour re-records them (and says why in its commit)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.golden import record as golden

GOLDEN = json.loads((golden.HERE / "golden.json").read_text())


@pytest.fixture(scope="module")
def arrays():
    from safetensors.numpy import load_file

    return load_file(str(golden.HERE / "golden.safetensors"))


#: on the recording machine (same chip model, flags, versions, threads) the bytes must match;
#: elsewhere the numbers up to float rounding (another chip of one family rounds differently)
SAME_MACHINE = golden.fingerprint() == GOLDEN["fingerprint"]


def assert_same(actual: np.ndarray, expected: np.ndarray, what: str, atol: float = 1e-4) -> None:
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape}, recorded {expected.shape}"
    if SAME_MACHINE:
        diff = np.abs(actual - expected).max()
        assert actual.tobytes() == expected.tobytes(), f"{what}: differs from the recording by up to {diff:g}"
    else:
        np.testing.assert_allclose(actual, expected, rtol=0, atol=atol, err_msg=what)


def assert_close_tree(actual, expected, path: str = "") -> None:
    """Nested dicts / lists of numbers equal (exactly on the recording machine)."""
    if isinstance(expected, dict):
        assert set(actual) == set(expected), f"{path}: keys {sorted(set(actual) ^ set(expected))} differ"
        for k in expected:
            assert_close_tree(actual[k], expected[k], f"{path}/{k}")
    elif isinstance(expected, list):
        assert len(actual) == len(expected), f"{path}: {len(actual)} items, recorded {len(expected)}"
        for k, (a, e) in enumerate(zip(actual, expected)):
            assert_close_tree(a, e, f"{path}[{k}]")
    elif isinstance(expected, float) and not SAME_MACHINE:
        assert math.isclose(actual, expected, rel_tol=1e-3, abs_tol=1e-5), f"{path}: {actual} vs recorded {expected}"
    else:
        assert actual == expected, f"{path}: {actual!r} vs recorded {expected!r}"


def test_the_shipped_checkpoint_generates_the_recorded_motion(arrays, tmp_path):
    assert golden.SHIPPED.name == GOLDEN["checkpoint"], "the default shipped checkpoint changed: re-record"
    model = golden.isolated_model(tmp_path / "text")  # not the session's model: no features other tests cached
    for name, feats in golden.generation_cases(model).items():
        assert_same(feats, arrays[f"generate/{name}"], name)


def test_evaluate_reports_the_recorded_numbers(bandai_dir, cache_dir):
    assert_close_tree(golden.evaluate_report(golden.SHIPPED, cache_dir), GOLDEN["evaluate"], "evaluate")


@pytest.mark.parametrize("method", list(golden.TRAINING))
def test_training_computes_the_recorded_losses(method, bandai_dir, cache_dir, prepared, tmp_path, arrays):
    log, feats = golden.training_run(method, cache_dir, tmp_path / method)
    recorded = GOLDEN["training"][method]
    if not any(k.startswith("cache_") for k in log[0]):
        # recorded when every method's log carried the motion cache's counts; only EMS keeps a cache,
        # so a baseline's recorded counts must be those of a cache never offered anything
        recorded = [{k: v for k, v in r.items() if not k.startswith("cache_")} for r in recorded]
        assert all(v == 0 for r in GOLDEN["training"][method] for k, v in r.items() if k.startswith("cache_"))
    assert_close_tree(log, recorded, f"training {method}")
    assert_same(feats, arrays[f"train/{method}"], f"{method} after training", atol=1e-3)
