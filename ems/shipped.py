"""The checkpoints that ship with ``ems``: where they are, and which one is the default.

In the repository they live in ``checkpoints_stub/``; a wheel or sdist built from it carries the
same folders inside the package, as ``ems/checkpoints/`` (``setup.py`` maps one onto the other),
so an installed ``ems`` finds its models without a source tree. ``EMS_CHECKPOINT`` overrides the
default model for every entry point (the CLI, the demo, ``EMS.from_pretrained()``).
"""
from __future__ import annotations

import os
from pathlib import Path

from .errors import EmsError

#: the shipped models, best first (by their model cards' measurements); the first one present is the default
MODELS = ("ems-small",)
RECOGNIZER = "recognizer"


def shipped_dir() -> Path:
    """The folder holding the shipped checkpoints (installed package data, else the source tree's)."""
    installed = Path(__file__).resolve().parent / "checkpoints"
    if installed.is_dir():
        return installed
    return Path(__file__).resolve().parents[1] / "checkpoints_stub"


def shipped(name: str) -> Path:
    """One shipped checkpoint folder by name, e.g. ``shipped("ems-small")``."""
    folder = shipped_dir() / name
    if not folder.is_dir():
        known = sorted(p.name for p in shipped_dir().iterdir() if p.is_dir()) if shipped_dir().is_dir() else []
        raise EmsError(f"no shipped checkpoint named {name!r} in {shipped_dir()}"
                       + (f"; shipped: {', '.join(known)}" if known else "; this installation has none")
                       + ". Pass a checkpoint folder instead")
    return folder


def default_checkpoint() -> Path:
    """``$EMS_CHECKPOINT`` if set, else the best shipped model."""
    if os.environ.get("EMS_CHECKPOINT"):
        return Path(os.environ["EMS_CHECKPOINT"])
    for name in MODELS:
        if (shipped_dir() / name / "model.safetensors").is_file():
            return shipped_dir() / name
    raise EmsError(f"no shipped checkpoint in {shipped_dir()} (this installation has none): pass --checkpoint "
                   "FOLDER (a folder with config.json and model.safetensors) or set EMS_CHECKPOINT")


def default_recognizer() -> Path:
    """The shipped action recogniser (FID and Acc in ``ems evaluate``)."""
    return shipped_dir() / RECOGNIZER
