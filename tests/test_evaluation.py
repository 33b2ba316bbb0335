"""Issue 4's machinery on real data: the action recogniser, the baselines, the evaluator and `ems evaluate`."""
from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import torch

from ems.config import preset
from ems.errors import EmsError
from ems.model.motion_model import MotionModel

ACTIONS = [("a person walks forward", 3.0), ("the person waves with the left hand", 2.0), ("turns left", 2.0)]


def read_with(prepared, transform):
    """The session's prepared clips read with a model's feature transform (as ``ems evaluate``
    sets it): a shallow copy, so the shared ``prepared`` fixture keeps its own transform."""
    view = copy.copy(prepared)
    view.transform = transform
    return view


@pytest.fixture(scope="session")
def recognizer(dataset, prepared, tmp_path_factory):
    from ems.recognition import train_recognizer

    out = tmp_path_factory.mktemp("recognizer")
    train_recognizer(dataset, prepared, steps=80, progress=False, out=out)
    from ems.recognition import ActionRecognizer

    return ActionRecognizer.load(out)


@pytest.fixture(scope="session")
def baseline_runs(bandai_dir, cache_dir, prepared, tmp_path_factory):
    from ems.train import train

    runs = {}
    for method in ("temos", "teach", "text-context"):
        out = tmp_path_factory.mktemp(f"tiny-{method}")
        train(preset("tiny", method=method), bandai_dir, out, cache_dir=cache_dir, progress=False)
        runs[method] = out
    return runs


def test_recogniser_names_real_test_clips_far_above_chance(recognizer, dataset):
    # 26 content labels: chance is 4 %; even 80 steps of training name most real test clips
    assert recognizer.labels == dataset.contents
    assert recognizer.meta["test_top1"] > 0.4
    assert recognizer.meta["test_top5"] >= recognizer.meta["test_top1"]


def test_recogniser_round_trip_and_corrupt_file(recognizer, prepared, dataset, tmp_path):
    from ems.recognition import ActionRecognizer

    recognizer.save(tmp_path / "r")
    again = ActionRecognizer.load(tmp_path / "r")
    clips = [prepared.clip_features(n) for n in dataset.names(split="test")[:5]]
    np.testing.assert_array_equal(recognizer.logits(clips), again.logits(clips))
    # a Motion and its prepared features give the same recogniser features
    m = prepared.motion(dataset.names(split="test")[0])
    np.testing.assert_allclose(recognizer.features([m]), recognizer.features(clips[:1]), atol=1e-4)
    (tmp_path / "r" / "recognizer.safetensors").write_bytes(b"not a tensor file")
    with pytest.raises(EmsError, match="corrupt"):
        ActionRecognizer.load(tmp_path / "r")
    with pytest.raises(EmsError, match="train-recognizer"):
        ActionRecognizer.load(tmp_path / "nothing")


@pytest.mark.parametrize("method", ["temos", "teach", "text-context"])
def test_baselines_generate_the_timeline_and_refuse_local_editing(baseline_runs, method):
    model = MotionModel.from_pretrained(baseline_runs[method] / "checkpoint")
    assert model.cfg.method == method
    m = model.generate(ACTIONS, seed=0)
    assert [s.text for s in m.segments] == [t for t, _ in ACTIONS]
    assert m.num_frames == round(7.0 * 12.5) and np.isfinite(m.joints).all()
    a, b = model.generate(ACTIONS, seed=3).joints, model.generate(ACTIONS, seed=3).joints
    np.testing.assert_array_equal(a, b)
    with pytest.raises(EmsError, match="connection net"):
        model.regenerate(m, 1, text="runs forward")


def test_text_context_joins_atoms_by_averaging_only_near_boundaries(baseline_runs):
    from ems.text import prompt_heads

    model = MotionModel.from_pretrained(baseline_runs["text-context"] / "checkpoint")
    texts, durations = [t for t, _ in ACTIONS], [38, 25, 25]
    feats = model.method.generate(model, texts, durations, 0, True)
    prompts = prompt_heads(texts)
    ctx = [("", prompts[0], prompts[1]), (prompts[0], prompts[1], prompts[2]), (prompts[1], prompts[2], "")]
    with torch.no_grad():
        mu, _ = model.encode_text(ctx)
        atoms = model.decode(mu, torch.tensor(durations))
    P = model.cfg.window
    raw = np.concatenate([atoms[k, :d].numpy() for k, d in enumerate(durations)])
    near = np.zeros(len(raw), bool)
    for b in (38, 63):
        near[b - P:b + P] = True
    np.testing.assert_allclose(feats[~near], raw[~near], atol=1e-5)
    assert np.abs(feats[near] - raw[near]).max() > 1e-4  # the joins were smoothed


def test_teach_reads_the_previous_actions_last_frames():
    from ems.data.batch import Padded, TrainingBatch
    from ems.methods.teach import past_frames

    win = torch.arange(2 * 9 * 1, dtype=torch.float32).reshape(2, 9, 1).repeat(1, 1, 136)
    batch = TrainingBatch(seed=0, global_rows=2, rows=[0, 1], atoms=Padded(win, torch.tensor([4, 5])),
                          contexts=[("", "a", "b"), ("a", "b", "")], windows=Padded(win, torch.tensor([9, 7])),
                          window_pads=torch.tensor([[3, 2], [0, 2]]), keys=[(0, 1), (0, 0)], head_ok=[True, True],
                          prev_is_ground_truth=[False, False], connection_lengths=torch.tensor([4, 5]),
                          synthetic=None, synthetic_contexts=[], full_rows=[], full=None, full_contexts=[])
    past, valid = past_frames(batch, 2)
    assert past[0, :, 0].tolist() == [1.0, 2.0]  # frames 1 and 2: the last 2 of the 3 previous frames
    assert valid[0].tolist() == [True, True]
    assert not valid[1].any() and float(past[1].abs().sum()) == 0.0  # a first action has no past


def test_without_synthetic_data_trains_no_twin_and_no_contrast(bandai_dir, cache_dir, prepared, tmp_path):
    from ems.train import train

    train(preset("tiny", synthetic=False), bandai_dir, tmp_path, cache_dir=cache_dir, progress=False)
    log = [json.loads(line) for line in (tmp_path / "train_log.jsonl").read_text().splitlines()]
    ems_steps = [r for r in log if r["phase"] == "ems"]
    assert ems_steps and all(r["rec_synthetic"] == 0 and r["con"] == 0 for r in ems_steps)
    assert all(r["rec_connection"] > 0 for r in ems_steps)


def test_evaluate_sequences_reports_every_number(tiny_model_dir, dataset, prepared, recognizer):
    from ems.evaluate import evaluate_sequences

    model = MotionModel.from_pretrained(tiny_model_dir)
    out = evaluate_sequences(model, dataset, read_with(prepared, model.transform), recognizer, "test", 3, seed=1)
    for key in ("acc_top1", "acc_top5", "fid_train", "fid_test", "diversity", "multimodality", "peak_jerk",
                "area_under_jerk", "peak_jerk_ground_truth", "foot_skating_m_s"):
        assert np.isfinite(out[key]), key
    assert 0 <= out["acc_top1"] <= out["acc_top5"] <= 1
    assert out["atomic_actions"] >= 6 and out["sequences"] == 3
    assert set(out["factorized"]) == set(out["full_description"]) and out["factorized"]["APE root"] > 0
    assert out["peak_jerk_ground_truth"] > 0


def test_cli_evaluate_writes_json_and_rejects_bad_input(tiny_model_dir, bandai_dir, cache_dir, recognizer, tmp_path,
                                                        capsys):
    from ems.cli import main

    recognizer.save(tmp_path / "rec")
    common = ["evaluate", "--checkpoint", str(tiny_model_dir), "--data-dir", str(bandai_dir), "--cache-dir",
              str(cache_dir), "--recognizer", str(tmp_path / "rec"), "--sequences", "2"]
    assert main(common + ["--json", str(tmp_path / "r.txt")]) == 2
    assert ".json" in capsys.readouterr().err
    assert main(common[:-1] + ["1"]) == 2
    assert main(common + ["--json", str(tmp_path / "r.json"), "--seed", "4"]) == 0
    r = json.loads((tmp_path / "r.json").read_text())
    assert r["split"] == "test" and r["seed"] == 4 and r["sequences"] == 2 and len(r["checkpoint_sha256"]) == 64
    assert main(common + ["--split", "long"]) == 0


# -- fidelity: generated and autoencoded motion against real test clips (the shipped checkpoint: no training)

FIDELITY_KEYS = {f"{g}_{m}" for g in ("walk", "run") for m in ("foot_swing_m", "stride_frequency_hz", "foot_height_range_m",
                 "ankle_height_range_m", "foot_skating_m_s", "speed_m_s")} | {"walk_facing_drift_deg"} | \
    {f"wave_{side}_{m}" for side in ("left", "right") for m in ("oscillation_m", "wrist_distance_m", "frequency_hz")}


def test_fidelity_reports_every_measure_against_the_same_real_clips(shipped_model, dataset, prepared):
    from ems.evaluate import autoencoder_fidelity, fidelity

    prepared = read_with(prepared, shipped_model.transform)
    planted = fidelity(shipped_model, dataset, prepared, seeds=2)
    raw = fidelity(shipped_model, dataset, prepared, seeds=2, plant_feet=False)
    decoded = autoencoder_fidelity(shipped_model, dataset, prepared)
    for result in (planted, raw, decoded):
        assert set(result) == FIDELITY_KEYS
        for key, v in result.items():
            assert np.isfinite(v["generated"]) and v["real"] > 0, key
            assert v["ratio"] == pytest.approx(v["generated"] / v["real"]), key
            assert v["real"] == planted[key]["real"], key  # one set of real clips (their first 5 s) for all
    # the foot cleanup pins planted feet and leaves the path alone
    assert planted["walk_foot_skating_m_s"]["generated"] < raw["walk_foot_skating_m_s"]["generated"]
    assert planted["walk_speed_m_s"]["generated"] == pytest.approx(raw["walk_speed_m_s"]["generated"], rel=0.05)
    assert planted["walk_facing_drift_deg"]["real"] < 10  # real forward walks hold their course
    # the autoencoder reproduces the real clips' path: same ground speed, within a few percent
    assert decoded["walk_speed_m_s"]["ratio"] == pytest.approx(1.0, abs=0.1)
    # real rates: runs stride faster than walks; waves swing about once or twice a second
    assert planted["run_stride_frequency_hz"]["real"] > planted["walk_stride_frequency_hz"]["real"] > 0.7
    assert 0.8 < planted["wave_left_frequency_hz"]["real"] < 2.5


def test_reconstruct_decodes_a_real_clip_at_its_length(shipped_model, dataset, prepared):
    from ems.evaluate import reconstruct

    name = dataset.names(split="test", content="walk")[0]
    features = prepared.clip_features(name)[:40]
    before = features.copy()
    joints = reconstruct(shipped_model, features)
    assert joints.shape == (40, 22, 3) and np.isfinite(joints).all()
    np.testing.assert_array_equal(features, before)  # frame 0's root motion is set on a copy
    np.testing.assert_array_equal(reconstruct(shipped_model, features), joints)  # z = mu: deterministic


def test_autoencoder_direction_counts_clips_decoded_the_way_they_travel(shipped_model, dataset, prepared, monkeypatch):
    import ems.evaluate as ev

    prepared = read_with(prepared, shipped_model.transform)
    # a perfect autoencoder gives back each clip's own joints: every backward walk stays backward
    monkeypatch.setattr(ev, "reconstruct", lambda model, f: ems_motion(f, shipped_model))
    perfect = ev.autoencoder_direction(shipped_model, dataset, prepared)
    assert perfect["clips"] == len(dataset.names(split="train", content="walk-back")) + \
        len(dataset.names(split="val", content="walk-back")) > 0
    assert perfect["real_m"] < -1.0  # the real clips walk backward
    assert perfect["same_direction"] == 1.0 and perfect["decoded_m"] == pytest.approx(perfect["real_m"], abs=0.05)
    # one that walks everything forward keeps none
    monkeypatch.setattr(ev, "reconstruct", lambda model, f: _forward(ems_motion(f, shipped_model)))
    assert ev.autoencoder_direction(shipped_model, dataset, prepared)["same_direction"] == 0.0


def ems_motion(features, model):
    from ems.motion import Motion

    return Motion.from_features(np.asarray(features, np.float64), model.transform).joints


def _forward(joints):
    """The same poses carried forward along the initial facing at 1 m/s (12.5 fps)."""
    from ems.metrics import facing

    h0 = facing(joints[:3]).mean()
    out = joints - joints[:, :1] * np.array([1.0, 0.0, 1.0])  # pelvis over the origin
    step = np.arange(len(joints))[:, None] / 12.5 * np.array([np.sin(h0), 0.0, np.cos(h0)])
    return out + step[:, None] + joints[:1, :1] * np.array([1.0, 0.0, 1.0])
