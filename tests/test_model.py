"""The EMS model end to end with the `tiny` config: training, checkpoints, generation, editing."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from ems.config import preset
from ems.errors import EmsError
from ems.model.motion_model import MotionModel

from .conftest import SHIPPED

ACTIONS = [("a person walks forward", 3.0), ("the person waves with the left hand", 2.0),
           ("turns around", 2.0), ("walks back quickly", 4.0)]


def test_checkpoint_is_safetensors_and_json(tiny_run):
    files = sorted(p.name for p in (tiny_run / "checkpoint").iterdir())
    assert files == ["config.json", "model.safetensors"]
    meta = json.loads((tiny_run / "checkpoint" / "config.json").read_text())
    assert meta["config"]["name"] == "tiny" and len(meta["transform"]["mean"]) == 136
    assert meta["training"]["step"] == preset("tiny").steps


def test_training_logs_every_loss_term_and_the_cache(tiny_run):
    log = [json.loads(line) for line in (tiny_run / "train_log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == list(range(1, preset("tiny").steps + 1))
    for key in ("rec_text", "rec_motion", "rec_synthetic", "rec_connection", "emb", "nat", "con"):
        assert key in log[-1]
    assert [r for r in log if r["phase"] == "ems"][-1]["nat"] > 0  # the frozen prior is in use
    assert "val_rec_text" in log[-1]
    # the motion cache in the loop: offered every atom's head and tail after each step of the EMS
    # phase only (the warm-up and the text phase have no N_cvae), every offer counted once
    branches = ("cache_replaced_ground_truth", "cache_improved", "cache_below_threshold", "cache_not_better")
    offers = [sum(r[k] for k in branches) for r in log]
    for before, r, now in zip([0] + offers, log, offers):
        assert now >= before and (now > before) == (r["phase"] == "ems")
        assert 0.0 <= r["cache_generated"] <= 1.0  # (which offers a tiny run's cache takes: tests/test_units.py)


def test_the_warm_up_trains_the_motion_autoencoder_only(tiny_run, bandai_dir, cache_dir, prepared, tmp_path):
    from ems.train import train

    cfg = preset("tiny")
    log = [json.loads(line) for line in (tiny_run / "train_log.jsonl").read_text().splitlines()]
    phases = [r["phase"] for r in log]
    joint = cfg.steps - cfg.autoencoder_steps - cfg.text_steps
    assert phases == ["autoencoder"] * cfg.autoencoder_steps + ["ems"] * joint + ["text"] * cfg.text_steps
    assert all(r["rec_text"] == 0 and r["rec_motion"] > 0 for r in log[:cfg.autoencoder_steps])
    assert all(r["rec_text"] > 0 for r in log[cfg.autoencoder_steps:cfg.steps - cfg.text_steps])
    assert all(r["match"] > 0 and r["rec_motion"] == 0 for r in log[cfg.steps - cfg.text_steps:])
    warm = train(preset("tiny"), bandai_dir, tmp_path, cache_dir=cache_dir, progress=False,
                 stop_after=cfg.autoencoder_steps)
    torch.manual_seed(cfg.seed)
    fresh = MotionModel(cfg, warm.transform)
    for name in ("text_encoder", "decoder", "motion_encoder"):
        same = all(torch.equal(a, b) for a, b in zip(getattr(warm, name).parameters(), getattr(fresh, name).parameters()))
        assert same == (name == "text_encoder"), name


def test_init_fine_tunes_from_a_checkpoint_keeping_its_transform(tiny_run, bandai_dir, hdm05_dir, cache_dir,
                                                                  tmp_path):
    """``init``: the run starts from the checkpoint's weights with its normalisation, on a second
    dataset too (a learning rate of 0 leaves the start's weights as they are)."""
    from ems.train import train

    start = MotionModel.from_pretrained(tiny_run / "checkpoint")
    frozen = preset("tiny", lr=0.0, autoencoder_lr=0.0, text_lr=0.0)
    model = train(frozen, [bandai_dir, hdm05_dir], tmp_path / "ft", cache_dir=cache_dir, progress=False,
                  init=tiny_run / "checkpoint", stop_after=3)  # a checkpoint every 3 steps in tiny
    assert model.transform.to_dict() == start.transform.to_dict()
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), start.state_dict().values()))
    torch.manual_seed(frozen.seed)
    fresh = MotionModel(frozen, start.transform)
    assert not all(torch.equal(a, b) for a, b in zip(model.decoder.parameters(), fresh.decoder.parameters()))
    meta = json.loads((tmp_path / "ft" / "checkpoint" / "config.json").read_text())
    assert meta["training"]["init"] == str(tiny_run / "checkpoint")
    assert meta["training"]["sources"] == ["bandai-namco", "hdm05"]


def test_init_from_another_architecture_says_which_fields_differ(tiny_run, bandai_dir, cache_dir, tmp_path):
    from ems.train import train

    with pytest.raises(EmsError, match=r"width \(32 vs 48\)"):
        train(preset("tiny", width=48), bandai_dir, tmp_path / "bad", cache_dir=cache_dir, progress=False,
              init=tiny_run / "checkpoint", stop_after=1)


def test_the_text_phase_trains_the_text_encoder_alone(tiny_run, prepared, dataset):
    import numpy as np

    from ems.data.atoms import AtomicSamples
    from ems.methods.base import text_match_terms
    from ems.objective import phase_at

    model = MotionModel.from_pretrained(tiny_run / "checkpoint")  # its own copy: the shared fixture stays untouched
    batch = AtomicSamples(dataset, prepared, model.cfg, model.transform, "train", count=6).batch(
        6, np.random.default_rng(0))
    text_phase = phase_at(model.method.phases(model.cfg), model.cfg.steps - 1)
    model.train()
    terms = text_match_terms(model, batch)
    text_phase.objective.total(terms).backward()
    moved = {name.split(".")[0] for name, p in model.named_parameters() if p.grad is not None and p.grad.abs().sum() > 0}
    assert text_phase.name == "text" and text_phase.trains == ("text_encoder",)
    assert moved == {"text_encoder"} and float(terms["match"].detach()) > 0


def test_loading_twice_gives_identical_motion(tiny_run, tiny):
    again = MotionModel.from_pretrained(tiny_run / "checkpoint")
    for (name, p), q in zip(tiny.state_dict().items(), again.state_dict().values()):
        assert torch.equal(p, q), name
    a = tiny.generate(ACTIONS, seed=5).joints
    b = again.generate(ACTIONS, seed=5).joints
    # not bit-equal when other tests ran first: a caption's language-model features are cached
    # from the batch it was first encoded in, and batch shape changes float rounding (~1e-9)
    np.testing.assert_allclose(a, b, atol=1e-6)


def test_factorized_motion_has_the_requested_timeline(tiny):
    m = tiny.generate(ACTIONS, seed=0)
    assert [s.text for s in m.segments] == [t for t, _ in ACTIONS]
    ends = np.cumsum([s for _, s in ACTIONS])
    assert [s.end for s in m.segments] == pytest.approx(ends, abs=0.5 / 12.5 + 1e-9)  # within half a frame
    assert m.num_frames == round(ends[-1] * 12.5) and m.segments[-1].end == pytest.approx(m.duration)
    assert np.isfinite(m.joints).all()


def test_sampling_is_seeded_and_deterministic_mode_ignores_seeds(tiny):
    a, b, c = (tiny.generate(ACTIONS, seed=s).joints for s in (1, 1, 2))
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-4
    d1, d2 = (tiny.generate(ACTIONS, seed=s, deterministic=True).joints for s in (1, 2))
    np.testing.assert_array_equal(d1, d2)


def test_full_description_is_one_segment_of_the_asked_length(tiny):
    m = tiny.generate_full("a person walks forward, waves with the left hand and walks back", 11.0, seed=0)
    assert len(m.segments) == 1 and m.num_frames == round(11.0 * 12.5)


def test_regenerating_one_action_leaves_the_rest_untouched(tiny):
    m = tiny.generate(ACTIONS, seed=0)
    edited = tiny.regenerate(m, 2, text="turns left", seconds=3.0, seed=7)
    P, fps = tiny.cfg.window, 12.5
    f0, f1 = m.features(tiny.transform), edited.features(tiny.transform)
    a, b = round(m.segments[2].start * fps), round(m.segments[2].end * fps)
    np.testing.assert_array_equal(f1[:a - P], f0[:a - P])  # everything before, identical
    shift = round(3.0 * fps) - (b - a)
    np.testing.assert_array_equal(f1[b + shift + P:], f0[b + P:])  # everything after, identical
    np.testing.assert_array_equal(edited.joints[:a - P], m.joints[:a - P])
    assert [s.text for s in edited.segments] == ["a person walks forward", "the person waves with the left hand",
                                                 "turns left", "walks back quickly"]
    assert edited.segments[2].duration == pytest.approx(3.0, abs=0.5 / 12.5 + 1e-9)
    assert np.abs(f1[a:b] - f0[a:b]).max() > 1e-3  # the action itself did change


@pytest.mark.parametrize("actions, message", [
    ([], "at least one action"),
    ([("", 2.0)], "empty text"),
    ([(3, 2.0)], "must be text"),
    ([("walks", 0.0)], "positive"),
    ([("walks", -1.0)], "positive"),
    ([("walks", "abc")], "number of seconds"),
    ([("walks", float("nan"))], "positive"),
    ([("walks", 60.0)], "outside the supported range"),
    ([("walks", 2.0)] * 257, "more than the limit"),
    ([("walks " * 100, 2.0)], "characters long"),
    ([("walks", 2.0, 3)], "pair"),
])
def test_bad_actions_get_one_clear_error(actions, message):
    from tests.test_units import stub_model  # input checks need no trained model

    with pytest.raises(EmsError, match=message):
        stub_model().generate(actions)


def test_non_ascii_text_is_fine():
    from tests.test_units import stub_model

    assert stub_model().generate([("a person waves — happily ☺", 2.0)], seed=0).num_frames == 25


def test_corrupt_checkpoint_is_reported(tiny_run, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(tiny_run / "checkpoint", bad)
    (bad / "model.safetensors").write_bytes(b"\x00" * 64)
    with pytest.raises(EmsError, match="cannot be read"):
        MotionModel.from_pretrained(bad)
    with pytest.raises(EmsError, match="not an ems checkpoint"):
        MotionModel.from_pretrained(tmp_path)


def test_shared_connection_encoder_switch(tiny_run, bandai_dir, cache_dir, tmp_path):
    from ems.train import train

    cfg = preset("tiny", separate_connection_encoder=False, steps=2, text_steps=0)
    model = train(cfg, bandai_dir, tmp_path / "shared", cache_dir=cache_dir, progress=False,
                  prior_dir=tiny_run / "prior")
    assert model.connection_encoder is model.motion_encoder
    again = MotionModel.from_pretrained(tmp_path / "shared" / "checkpoint")
    assert again.connection_encoder is again.motion_encoder
    n_shared = sum(p.numel() for p in again.parameters())
    n_separate = sum(p.numel() for p in MotionModel(preset("tiny"), again.transform).parameters())
    assert n_shared < n_separate


def _train_cmd(*args):
    return [sys.executable, "-m", "ems.train", *map(str, args)]


def test_killed_run_resumes_and_finishes(bandai_dir, cache_dir, tiny_run, tmp_path):
    out = tmp_path / "run"
    env = dict(os.environ, EMS_CACHE_DIR=str(cache_dir))
    cmd = _train_cmd("--config", "tiny", "--steps", 40, "--set", "checkpoint_every=2", "--data-dir", bandai_dir,
                     "--out", out, "--prior", tiny_run / "prior")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    state = out / "training_state.json"
    deadline = time.time() + 300
    while time.time() < deadline and not (state.exists() and json.loads(state.read_text())["step"] >= 4):
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed_at = json.loads(state.read_text())["step"]
    assert 4 <= killed_at < 40
    r = subprocess.run(_train_cmd("--resume", out, "--prior", tiny_run / "prior"), env=env, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(state.read_text())["step"] == 40
    MotionModel.from_pretrained(out / "checkpoint")  # the checkpoint is whole
    steps = [json.loads(line)["step"] for line in (out / "train_log.jsonl").read_text().splitlines()]
    assert steps[-1] == 40 and set(range(killed_at + 1, 41)) <= set(steps)


def test_ddp_on_two_cpu_processes_matches_one(bandai_dir, cache_dir, tiny_run, tmp_path):
    env = dict(os.environ, EMS_CACHE_DIR=str(cache_dir), OMP_NUM_THREADS="1")
    common = ["--config", "tiny", "--steps", 4, "--set", "full_fraction=0.25", "--set", "num_threads=1",
              "--data-dir", bandai_dir, "--prior", tiny_run / "prior"]
    one = subprocess.run(_train_cmd(*common, "--out", tmp_path / "one"), env=env, capture_output=True,
                         text=True, timeout=600)
    assert one.returncode == 0, one.stderr[-2000:]
    two = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2",
                          "--master_port", "29517", "-m", "ems.train", *map(str, common), "--out", tmp_path / "two"],
                         env=env, capture_output=True, text=True, timeout=600)
    assert two.returncode == 0, two.stderr[-3000:]
    one_model = MotionModel.from_pretrained(tmp_path / "one" / "checkpoint")
    a, b = one_model.state_dict(), MotionModel.from_pretrained(tmp_path / "two" / "checkpoint").state_dict()
    torch.manual_seed(0)  # the initial weights depend on the seed alone
    init = MotionModel(preset("tiny", full_fraction=0.25, num_threads=1), one_model.transform).state_dict()
    # Adam turns tiny gradient differences on near-zero gradients into full steps, so compare
    # the whole update: the two runs must have moved the weights (nearly) the same way
    flat = lambda d: torch.cat([v.flatten().float() for v in d.values()])
    update_one, update_two = flat(a) - flat(init), flat(b) - flat(init)
    cosine = float(torch.nn.functional.cosine_similarity(update_one, update_two, dim=0))
    print(f"cosine of the two updates: {cosine:.4f}")
    assert float(update_one.norm()) > 1e-2 and cosine > 0.9


# ----------------------------------------------------------------------------- `ems generate`

def _cli(*args):
    from ems.cli import main

    return main([str(a) for a in args])


def test_cli_generates_from_actions_json_and_full(tiny_run, tmp_path, capsys):
    ck = tiny_run / "checkpoint"
    assert _cli("generate", "--action", "a person walks forward:3", "--action", "waves with the left hand:2",
                "--out", tmp_path / "walk.npz", "--checkpoint", ck) == 0
    from ems.export import load_motion

    m = load_motion(tmp_path / "walk.npz")
    assert [s.text for s in m.segments] == ["a person walks forward", "waves with the left hand"]
    (tmp_path / "t.json").write_text(json.dumps({"texts": ["walks", "turns left"], "durations": [2, 2.5]}))
    assert _cli("generate", "--json", tmp_path / "t.json", "--seed", 3, "--out", tmp_path / "t.gif",
                "--checkpoint", ck) == 0
    assert (tmp_path / "t.gif").read_bytes()[:3] == b"GIF"
    assert _cli("generate", "--full", "a person walks and waves", "--seconds", 4, "--out", tmp_path / "f.bvh",
                "--checkpoint", ck) == 0
    assert load_motion(tmp_path / "f.bvh").duration == pytest.approx(4.0, abs=0.05)


def test_cli_edit_changes_only_the_chosen_action(tiny_run, tmp_path):
    from ems.export import load_motion

    ck = tiny_run / "checkpoint"
    _cli("generate", *sum((["--action", f"{t}:{s}"] for t, s in ACTIONS), []), "--out", tmp_path / "a.npz",
         "--checkpoint", ck)
    assert _cli("generate", "--edit", tmp_path / "a.npz", "--index", 2, "--action", "turns left:2",
                "--out", tmp_path / "b.npz", "--checkpoint", ck) == 0
    a, b = load_motion(tmp_path / "a.npz"), load_motion(tmp_path / "b.npz")
    start = round(a.segments[2].start * a.fps) - 3
    np.testing.assert_allclose(b.joints[:start], a.joints[:start], atol=1e-5)
    assert b.segments[2].text == "turns left"


@pytest.mark.parametrize("args, message", [
    (["--action", "walks"], "TEXT:SECONDS"),
    (["--action", "walks:soon"], "the duration must be a number of seconds, got 'soon'"),
    (["--action", "walks:nan"], "must be a finite number of seconds"),
    (["--action", "walks:0"], "positive"),
    (["--full", "walks"], "needs --seconds"),
    (["--json", "missing.json"], "no such file"),
    (["--edit", "prev.npz", "--action", "walks:2"], "needs --index"),
])
def test_cli_bad_generate_input(tmp_path, capsys, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)  # each fails before any checkpoint is loaded: the shipped one is named
    assert _cli("generate", *args, "--out", tmp_path / "x.npz", "--checkpoint", SHIPPED) == 2
    assert message in capsys.readouterr().err


def test_cli_malformed_timeline_and_missing_checkpoint(tmp_path, capsys):
    (tmp_path / "bad.json").write_text("{texts: [")
    assert _cli("generate", "--json", tmp_path / "bad.json", "--out", tmp_path / "x.npz",
                "--checkpoint", SHIPPED) == 2
    assert "not valid JSON" in capsys.readouterr().err
    (tmp_path / "odd.json").write_text(json.dumps({"texts": ["walks"], "durations": [1, 2]}))
    assert _cli("generate", "--json", tmp_path / "odd.json", "--out", tmp_path / "x.npz",
                "--checkpoint", SHIPPED) == 2
    assert "1 texts but 2 durations" in capsys.readouterr().err
    assert _cli("generate", "--action", "walks:2", "--out", tmp_path / "x.npz", "--checkpoint", tmp_path / "none") == 2
    assert "no checkpoint" in capsys.readouterr().err
