"""Checkpoints: loading a model by folder or default, and a training run's resumable state.

A model checkpoint is a folder of ``model.safetensors`` + ``config.json``
(:meth:`ems.model.motion_model.MotionModel.save_pretrained` / :meth:`~ems.model.motion_model.MotionModel.from_pretrained`).
A training run also keeps ``training_state.safetensors`` + ``training_state.json`` (optimiser
moments, step, random states, config, data folder) beside its ``checkpoint/`` folder, so that
``ems train --resume RUN`` continues where a killed run stopped. Nothing here unpickles anything.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from .errors import EmsError
from .io import atomic_write_bytes
from .shipped import checkpoint_folder

STATE_JSON, STATE_TENSORS = "training_state.json", "training_state.safetensors"


def load_model(path=None, device: str | torch.device = "cpu"):
    """The model in checkpoint folder ``path`` (default: ``$EMS_CHECKPOINT`` or the best shipped
    model, :mod:`ems.shipped`), with one clear error if there is none."""
    from .model.motion_model import MotionModel

    path = checkpoint_folder(path)
    if not path.is_dir():
        raise EmsError(f"no checkpoint at {path}: pass --checkpoint FOLDER (a folder with config.json and "
                       "model.safetensors) or set EMS_CHECKPOINT")
    return MotionModel.from_pretrained(path, device)


def has_training_state(run: Path) -> bool:
    return (Path(run) / STATE_JSON).is_file()


def read_training_meta(run: Path) -> dict:
    """A run's ``training_state.json`` (its config, data folder, step, ...)."""
    run = Path(run)
    if not has_training_state(run):
        raise EmsError(f"nothing to resume in {run}: it has no {STATE_JSON}")
    return json.loads((run / STATE_JSON).read_text())


def save_training_state(run: Path, optimizer, step: int, rng: np.random.Generator, extra: dict) -> None:
    """The optimiser's state, the step and every random state, written atomically."""
    from safetensors.torch import save

    tensors, meta = {}, {"step": step, "rng": rng.bit_generator.state, "torch_rng": None, **extra}
    opt = optimizer.state_dict()
    for pid, st in opt["state"].items():
        for name, value in st.items():
            tensors[f"{pid}.{name}"] = value.detach().cpu().reshape(-1) if value.ndim == 0 else value.detach().cpu()
    meta["param_groups"] = opt["param_groups"]
    meta["torch_rng"] = torch.get_rng_state().tolist()
    atomic_write_bytes(run / STATE_TENSORS, save(tensors) if tensors else save({"empty": torch.zeros(1)}))
    atomic_write_bytes(run / STATE_JSON, json.dumps(meta).encode())


def load_training_state(run: Path, optimizer, rng: np.random.Generator) -> tuple[int, dict]:
    """Restore ``optimizer``, ``rng`` and torch's random state from a run; (step, meta)."""
    from safetensors.torch import load_file

    meta = read_training_meta(run)
    tensors = load_file(str(Path(run) / STATE_TENSORS))
    state: dict = {}
    for key, value in tensors.items():
        if key == "empty":
            continue
        pid, name = key.split(".", 1)
        state.setdefault(int(pid), {})[name] = value.reshape(()) if name == "step" else value
    optimizer.load_state_dict({"state": state, "param_groups": meta["param_groups"]})
    torch.set_rng_state(torch.tensor(meta["torch_rng"], dtype=torch.uint8))
    rng.bit_generator.state = meta["rng"]
    return int(meta["step"]), meta
