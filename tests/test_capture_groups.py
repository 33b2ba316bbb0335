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


def test_reconstructed_windows_are_the_decoders_own_output_of_real_windows(shipped_model, dataset, prepared):
    """``--reconstruct``: one window per real test clip of the label, at most 4 s, made by
    M_enc's mean and M_dec; a reconstruction of a walk moves its feet like the walk it encodes
    (mean foot speed within 0.5-2 x real), where a still motion would not."""
    from benchmarks.capture_test import real_windows, reconstructed_windows

    frames = 50
    rec = reconstructed_windows(shipped_model, dataset, prepared, "walk", frames, np.random.default_rng(0))
    real, lengths = real_windows(dataset, prepared, "walk", "test", frames, np.random.default_rng(0))
    assert rec.shape == real.shape and len(rec) == len(lengths) > 0
    feet = [10, 11]  # left_foot, right_foot in SMPL-22
    ratio = rec[:, GROUPS["per-joint speed (mean)"]][:, feet].mean() / real[:, GROUPS["per-joint speed (mean)"]][:, feet].mean()
    assert 0.5 < ratio < 2.0
