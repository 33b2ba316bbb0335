"""The opt-in model ``ems-small-hdm05`` (ems.shipped.OPT_IN): chosen by name, never the default,
honest about what it knows and under which terms, and it does the HDM05 actions its card says it
performs, judged on the real test actor by the actions' own measures (ems.action_measures)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ems.errors import EmsError
from ems.shipped import MODELS, OPT_IN, checkpoint_folder, default_checkpoint, shipped_dir

from .conftest import REPO

NAME = "ems-small-hdm05"
FOLDER = REPO / "checkpoints_stub" / NAME


def test_a_shipped_model_is_found_by_its_name_and_a_folder_wins(tmp_path, monkeypatch):
    monkeypatch.delenv("EMS_CHECKPOINT", raising=False)
    monkeypatch.chdir(tmp_path)
    assert NAME in OPT_IN and NAME not in MODELS
    assert checkpoint_folder(NAME) == shipped_dir() / NAME
    assert checkpoint_folder(None) == default_checkpoint() and default_checkpoint().name == MODELS[0]
    (tmp_path / NAME).mkdir()  # a folder of that name where the user stands is what they meant
    assert checkpoint_folder(NAME) == Path(NAME)  # relative to where they stand
    assert checkpoint_folder("no-such-model") == Path("no-such-model")  # not shipped: left for the caller's message
    assert checkpoint_folder("sub/ems-small") == Path("sub/ems-small")  # a path is never a name
    from ems.checkpoint import load_model

    with pytest.raises(EmsError, match="no checkpoint at no-such-model"):
        load_model("no-such-model")


def test_its_config_names_both_datasets_and_what_it_does_not_perform():
    meta = json.loads((FOLDER / "config.json").read_text())
    assert meta["training"]["sources"] == ["bandai-namco", "hdm05"]
    actions = set(meta["training"]["actions"])
    assert {"squat", "jump", "throw-ball", "lie-down", "walk", "wave-right-hand"} <= actions and len(actions) == 35
    # measured by benchmarks/action_measures.py --record: what it was trained on but does not do
    assert "lie-down" in meta["training"]["not_performed"] and "squat" not in meta["training"]["not_performed"]


def test_its_card_gives_both_licences_and_the_hdm05_citation():
    card = (FOLDER / "README.md").read_text()
    assert "CC BY-NC 4.0" in card and "CC BY-SA 3.0" in card
    assert "HDM05" in card and "Müller" in card
    assert "never the default" in card


def test_ems_vocab_lists_its_new_actions_and_marks_the_unperformed(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ems.cli", "vocab", "--checkpoint", NAME], capture_output=True,
                         text=True, cwd=tmp_path, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert "35 trained actions" in out.stdout
    squat, = [line for line in lines if line.split()[:1] == ["squat"]]
    lie, = [line for line in lines if line.split()[:1] == ["lie-down"]]
    assert "NOT PERFORMED" not in squat and "NOT PERFORMED" in lie


@pytest.fixture(scope="module")
def opt_in_model():
    import torch

    from ems.model.motion_model import MotionModel

    torch.set_num_threads(1)
    return MotionModel.from_pretrained(NAME)


@pytest.mark.parametrize("label", ["squat", "jump", "throw-ball", "circle-arms-backward"])
def test_it_performs_hdm05_actions_as_the_real_test_actor_does(opt_in_model, hdm05_dir, label):
    """Three seeds of the label's canonical text, each judged against the median of the real
    test-actor (``mm``) clips by the benchmark's rule (0.6-1.6 x real): at least two pass."""
    from ems.action_measures import MEASURES, measure, passes
    from ems.data.hdm05 import HDM05
    from ems.data.labels import CONTENTS

    ds = HDM05(hdm05_dir)
    real, seconds = [], []
    for n in ds.names(split="test", content=label):
        m = ds.motion(n, fps=opt_in_model.transform.fps)
        real.append(measure(label, m.joints, m.fps))
        seconds.append(m.num_frames / m.fps)
    median = np.median(real, axis=0)
    ok = 0
    for seed in range(3):
        g = opt_in_model.generate([(CONTENTS[label][0], max(1.0, round(float(np.median(seconds)), 1)))], seed=seed)
        got = measure(label, g.joints, g.fps)
        ok += all(passes(v, r, mes.small_is_goal) for v, r, mes in zip(got, median, MEASURES[label]))
    assert ok >= 2, f"{label}: {ok} of 3 seeds pass (real median {median})"


def test_the_default_model_does_not_claim_hdm05_actions(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ems.cli", "vocab"], capture_output=True, text=True, cwd=tmp_path,
                         timeout=120, env={k: v for k, v in os.environ.items() if k != "EMS_CHECKPOINT"})
    listed = {line.split()[0] for line in out.stdout.splitlines()[1:] if line.startswith("  ") and line.split()}
    assert "walk" in listed and "squat" not in listed
