"""The checkpoints that ship with ``ems``: where they are, and which one is the default.

In the repository they live in ``checkpoints_stub/``; a wheel or sdist built from it carries the
same folders inside the package, as ``ems/checkpoints/`` (``setup.py`` maps one onto the other),
so an installed ``ems`` finds its models without a source tree. ``EMS_CHECKPOINT`` overrides the
default model for every entry point (the CLI, the demo, ``MotionModel.from_pretrained()``).
"""
from __future__ import annotations

import os
from pathlib import Path

from .errors import EmsError

#: the shipped models, best first (by their model cards' measurements); the first one present is the default
MODELS = ("ems-small", "ems-base")
#: shipped models that are never the default, chosen by name (``--checkpoint ems-small-hdm05``): they
#: know more actions but lose some of what the default does (their model cards say what)
OPT_IN = ("ems-small-hdm05",)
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


def best_shipped() -> Path | None:
    """The first model of :data:`MODELS` that this installation has, or None."""
    return next((shipped_dir() / n for n in MODELS if (shipped_dir() / n / "model.safetensors").is_file()), None)


def default_checkpoint() -> Path:
    """``$EMS_CHECKPOINT`` if set, else the best shipped model."""
    if os.environ.get("EMS_CHECKPOINT"):
        return Path(os.environ["EMS_CHECKPOINT"])
    if best_shipped() is not None:
        return best_shipped()
    raise EmsError(f"no shipped checkpoint in {shipped_dir()} (this installation has none): pass --checkpoint "
                   "FOLDER (a folder with config.json and model.safetensors) or set EMS_CHECKPOINT")


def checkpoint_folder(checkpoint=None) -> Path:
    """The checkpoint folder meant by a ``--checkpoint`` value: none -> :func:`default_checkpoint`;
    an existing folder -> that folder; the bare name of a shipped checkpoint (``ems-small-hdm05``,
    no folder of that name here) -> the shipped one; anything else is returned as a path, for the
    caller's "no checkpoint at ..." message."""
    if checkpoint is None or str(checkpoint) == "":
        return default_checkpoint()
    path = Path(checkpoint)
    if path.is_dir() or len(path.parts) != 1:
        return path
    return shipped_dir() / path.name if (shipped_dir() / path.name).is_dir() else path


def default_recognizer() -> Path:
    """The shipped action recogniser (FID and Acc in ``ems evaluate``)."""
    return shipped_dir() / RECOGNIZER


def checkpoint_meta(folder) -> dict:
    """A checkpoint folder's ``config.json``, checked without PyTorch: the folder holds
    ``config.json`` (a JSON object with a valid ``config`` and a ``transform``) and a complete
    ``model.safetensors`` (its header parses and its tensors fill the file). Whether the tensors fit
    the config is for :meth:`ems.MotionModel.from_pretrained`; this is what the demo checks before serving."""
    import json

    from .config import EMSConfig

    folder = Path(folder)
    cfg_file, weights = folder / "config.json", folder / "model.safetensors"
    if not cfg_file.is_file() or not weights.is_file():
        raise EmsError(f"{folder} is not an ems checkpoint: it needs config.json and model.safetensors")
    try:
        meta = json.loads(cfg_file.read_text(encoding="utf-8"))
        if not isinstance(meta, dict):
            raise ValueError("it must hold a JSON object")
        EMSConfig.from_dict(meta["config"])
        if not isinstance(meta["transform"], dict):
            raise ValueError("its transform must be a JSON object")
    except KeyError as e:
        raise EmsError(f"{cfg_file} is not a valid ems config (it lacks {e}); the checkpoint's config.json was "
                       "edited or is not from ems") from None
    except (ValueError, TypeError, AttributeError) as e:  # JSONDecodeError and UnicodeDecodeError included
        raise EmsError(f"{cfg_file} is not a valid ems config ({e})") from None
    _check_safetensors(weights)
    return meta


def trained_sources(meta: dict) -> tuple[str, ...]:
    """The data sources a checkpoint was trained on (``config.json``'s ``training.sources``:
    ``bandai-namco``, ``hdm05`` or a folder's name); one from before they were recorded: Bandai-Namco."""
    return tuple((meta.get("training") or {}).get("sources") or ("bandai-namco",))


def _check_safetensors(path: Path) -> None:
    """The safetensors layout: an 8-byte little-endian header size, a JSON header naming each
    tensor's byte range, then the bytes, which must fill the file exactly."""
    import json

    size = path.stat().st_size
    corrupt = f"{path} cannot be read (%s); the checkpoint is corrupt"
    with open(path, "rb") as f:
        head = f.read(8)
        n = int.from_bytes(head, "little") if len(head) == 8 else 0
        if n == 0:
            raise EmsError(corrupt % f"{size} bytes, too short for safetensors")
        if n > size - 8:
            raise EmsError(corrupt % "it is truncated, or not safetensors: its header is longer than the file")
        try:
            header = json.loads(f.read(n))
            end = max((int(v["data_offsets"][1]) for k, v in header.items() if k != "__metadata__"), default=0)
        except (ValueError, TypeError, KeyError, IndexError, AttributeError):
            raise EmsError(corrupt % "its header is damaged") from None
    if 8 + n + end != size:
        raise EmsError(corrupt % f"{size} bytes where its header describes {8 + n + end}")
