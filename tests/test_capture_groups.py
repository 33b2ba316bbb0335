"""The capture test's feature groups (benchmarks/capture_test.py): each group's columns are the
statistics its name says, computed by hand on a random window."""
from __future__ import annotations

import numpy as np

from benchmarks.capture_test import GROUPS, window_features


def test_each_feature_group_reads_the_statistics_it_names():
    rng = np.random.default_rng(0)
    fps = 12.5
    local = rng.normal(size=(40, 22, 3))
    root = np.cumsum(rng.normal(size=(40, 3)), axis=0)
    f = window_features(local, root, fps)
    speed = np.linalg.norm(np.diff(local, axis=0), axis=-1) * fps
    acc = np.linalg.norm(np.diff(local, 2, axis=0), axis=-1) * fps ** 2
    ground = np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=-1) * fps
    np.testing.assert_allclose(f[GROUPS["per-joint speed (mean)"]], speed.mean(0))
    np.testing.assert_allclose(f[GROUPS["per-joint acceleration (mean)"]], acc.mean(0))
    np.testing.assert_allclose(f[GROUPS["per-joint acceleration (spread over the window)"]], acc.std(0))
    g = f[GROUPS["pelvis ground speed (all statistics)"]]
    np.testing.assert_allclose(g, [ground.mean(), ground.std(), *np.percentile(ground, (10, 50, 90))])
    assert len(f) == GROUPS["pelvis ground speed (all statistics)"].stop  # the last columns
