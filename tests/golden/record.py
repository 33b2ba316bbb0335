"""Record the golden outputs that hold refactors to the behaviour they started from.

    .venv/bin/python tests/golden/record.py            # rewrite tests/golden/ (after an intended change)

What is recorded (``tests/test_golden.py`` compares against it):

* the default shipped checkpoint's output for fixed seeds: a factorized timeline (sampled and
  z = mu), a full description, and a local edit of one action (raw features, float64);
* ``ems evaluate`` on a small fixed split (two test sequences, seed 0) with that checkpoint;
* a few training steps of the ``tiny`` preset for EMS and each baseline (every loss term of
  every step, and the trained model's z = mu output for one timeline).

Nothing is read from a cache another run filled: the generation cases run on a model of their own
whose text features come from the shipped feature pack or the language model alone
(:func:`isolated_model`), ``ems evaluate`` runs with a text-feature cache of its own, and each
training run starts from an empty one (training keeps its features in memory). The text features
of a text encoded among others can differ in the last bit from the same text encoded alone, so a
shared cache would make the recorded bytes depend on what ran before.

The recording machine's fingerprint (torch version, CPU, threads) is stored with it: on the same
machine the test asks for the same bytes; elsewhere, for the same numbers up to float rounding
(different CPUs pick different matrix kernels).
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO))

from tests.conftest import BANDAI, SHIPPED  # noqa: E402

#: the timelines and seeds of the generation cases
TIMELINE = [("walks forward", 3.0), ("waves with the right hand", 2.5), ("turns left", 2.0)]
FULL = ("A person walks forward, then waves with the right hand.", 6.0)
EDIT = (1, "jumps", 2.0)
#: the training runs: method -> overrides of the tiny preset
TRAINING = {
    "ems": {},
    "temos": {"method": "temos", "steps": 4, "autoencoder_steps": 1, "text_steps": 1, "synthetic": False},
    "teach": {"method": "teach", "steps": 4, "autoencoder_steps": 1, "text_steps": 1, "synthetic": False},
    "text-context": {"method": "text-context", "steps": 4, "autoencoder_steps": 1, "text_steps": 1},
}
EVALUATE = ["--split", "test", "--sequences", "2", "--seed", "0"]


def fingerprint() -> dict:
    import torch

    import hashlib

    info = {}
    if Path("/proc/cpuinfo").is_file():  # the first processor's fields: "AMD EPYC" alone names many chips
        for line in Path("/proc/cpuinfo").read_text().split("\n\n")[0].splitlines():
            key, _, value = line.partition(":")
            info[key.strip()] = value.strip()
    flags = hashlib.sha256(info.get("flags", "").encode()).hexdigest()[:12]
    cpu = " / ".join(info.get(k, "") for k in ("model name", "cpu family", "model", "stepping")) + f" / flags {flags}"
    return {"torch": torch.__version__, "numpy": np.__version__, "machine": platform.machine(), "cpu": cpu,
            "threads": torch.get_num_threads()}


def isolated_model(text_cache: Path):
    """The default shipped checkpoint, its text features read from the shipped pack or encoded anew
    into ``text_cache`` (an empty folder): never from a cache that other runs filled."""
    from ems.model.motion_model import MotionModel
    from ems.text.encoder import TextFeatures

    model = MotionModel.from_pretrained(SHIPPED)
    model.text_features = TextFeatures(model.cfg.text_encoder, model.cfg.max_text_tokens, cache_dir=text_cache)
    return model


def generation_cases(model) -> dict[str, np.ndarray]:
    """Raw features of each generation case."""
    t = model.transform
    out = {
        "factorized_seed0": model.generate(TIMELINE, seed=0).features(t),
        "factorized_seed7": model.generate(TIMELINE, seed=7).features(t),
        "factorized_mu": model.generate(TIMELINE, deterministic=True).features(t),
        "full_seed0": model.generate_full(*FULL, seed=0).features(t),
    }
    base = model.generate(TIMELINE, seed=0)
    index, text, seconds = EDIT
    out["edit_seed3"] = model.regenerate(base, index, text=text, seconds=seconds, seed=3).features(t)
    return out


def evaluate_report(checkpoint: Path, cache_dir: Path) -> dict:
    """``ems evaluate`` on the fixed split, less what depends on the machine or the folder."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "evaluate.json"
        subprocess.run([sys.executable, "-m", "ems.cli", "evaluate", "--checkpoint", str(checkpoint), *EVALUATE,
                        "--data-dir", str(BANDAI), "--cache-dir", str(cache_dir), "--json", str(path)],
                       check=True, capture_output=True,
                       env={**os.environ, "TQDM_DISABLE": "1", "EMS_CACHE_DIR": str(Path(tmp) / "ems-cache")})
        report = json.loads(path.read_text())  # (its text features: a cache of its own, EMS_CACHE_DIR below)
    for key in ("checkpoint", "data_dir", "seconds"):
        report.pop(key, None)
    return report


def training_run(method: str, cache_dir: Path, out: Path):
    """Train the tiny preset with ``TRAINING[method]``; (log records, z = mu features of TIMELINE)."""
    from ems.config import preset
    from ems.train import train

    model = train(preset("tiny", **TRAINING[method]), BANDAI, out, cache_dir=cache_dir, progress=False)
    log = [json.loads(line) for line in (out / "train_log.jsonl").read_text().splitlines()]
    return log, model.generate(TIMELINE, deterministic=True).features(model.transform)


def record() -> None:
    from safetensors.numpy import save_file

    arrays, meta = {}, {"fingerprint": fingerprint(), "checkpoint": SHIPPED.name}
    with tempfile.TemporaryDirectory() as tmp:
        arrays |= {f"generate/{k}": v for k, v in generation_cases(isolated_model(Path(tmp) / "text")).items()}
        cache = Path(tmp) / "cache"
        meta["evaluate"] = evaluate_report(SHIPPED, cache)
        meta["training"] = {}
        for method in TRAINING:
            log, feats = training_run(method, cache, Path(tmp) / method)
            meta["training"][method] = log
            arrays[f"train/{method}"] = feats
    save_file({k: np.ascontiguousarray(v) for k, v in arrays.items()}, str(HERE / "golden.safetensors"))
    (HERE / "golden.json").write_text(json.dumps(meta, indent=1) + "\n")
    print(f"wrote {HERE / 'golden.safetensors'} and {HERE / 'golden.json'}")


if __name__ == "__main__":
    record()
