"""Token features kept on disk: a text is encoded once per machine, and the texts the shipped
models were trained on are never encoded at all.

The frozen language model (``ems.text.encoder``) costs seconds to import and load; its output for
a given text never changes. Two stores hold it, both keyed by the *encoder fingerprint* (a hash of
the encoder's name, the token limit and every file of the encoder's folder, so that another or an
updated encoder never reads features of the old one) and by the exact text:

* :class:`FeatureCache`: one safetensors file per text under ``CACHE/text-features/FINGERPRINT/``
  (``CACHE`` = ``$EMS_CACHE_DIR`` or ``~/.cache/ems``), written atomically, so that two processes
  can fill it at once (the same text gives the same bytes; the last rename wins);
* :class:`FeaturePack`: one read-only safetensors file of many texts, shipped beside the
  checkpoints (``text-features/NAME.safetensors``), written by :func:`write_pack`.

Features are float16 (:func:`ems.text.encoder.TextFeatures` rounds the encoder's output to it
before use, so a cached text gives the model exactly what a freshly encoded one does).
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from ..io import atomic_write_bytes, resolve_cache_dir

FORMAT = 1  # bump when the stored features change meaning


def text_key(text: str) -> str:
    return hashlib.blake2b(text.encode("utf-8"), digest_size=16).hexdigest()


def _file_digest(path: Path, memo: dict) -> str:
    st = path.stat()
    key = f"{path}|{st.st_size}|{st.st_mtime_ns}"
    if key not in memo:
        h = hashlib.blake2b(digest_size=16)
        with open(path, "rb") as f:
            while chunk := f.read(1 << 20):
                h.update(chunk)
        memo[key] = h.hexdigest()
    return memo[key]


def encoder_fingerprint(folder: str | os.PathLike, name: str, max_tokens: int, cache_dir=None) -> str:
    """A hash of the encoder: its name, the token limit, and the name, size and content of every file
    of its folder (file hashes are remembered by path, size and modification time in the cache)."""
    folder = Path(folder)
    memo_file = resolve_cache_dir(cache_dir) / "text-features" / "file-digests.json"
    try:
        memo = json.loads(memo_file.read_text())
    except (OSError, ValueError):
        memo = {}
    known = len(memo)
    h = hashlib.blake2b(f"{FORMAT}|{name}|{max_tokens}".encode(), digest_size=12)
    if folder.is_dir():
        for f in sorted(p for p in folder.rglob("*") if p.is_file()):
            h.update(f"{f.relative_to(folder).as_posix()}|{_file_digest(f, memo)}".encode())
    if len(memo) != known:
        try:
            memo_file.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(memo_file, json.dumps(memo).encode())
        except Exception:  # a read-only cache only costs the hashing next time
            pass
    return h.hexdigest()


class FeatureCache:
    """Per-machine store of token features: ``get(texts) -> {text: tensor}``, ``put({text: tensor})``."""

    def __init__(self, fingerprint: str, cache_dir=None):
        self.folder = resolve_cache_dir(cache_dir) / "text-features" / fingerprint
        self.writable = True

    def _path(self, text: str) -> Path:
        k = text_key(text)
        return self.folder / k[:2] / f"{k}.safetensors"

    def get(self, texts) -> dict:
        from safetensors import safe_open

        out = {}
        for t in texts:
            path = self._path(t)
            if not path.is_file():
                continue
            try:
                with safe_open(str(path), framework="pt") as f:
                    if f.metadata().get("text") == t:  # a hash collision would hold another text
                        out[t] = f.get_tensor("features")
            except Exception:  # a damaged entry is only a miss; it is written again
                continue
        return out

    def put(self, features: dict) -> None:
        from safetensors.torch import save

        if not self.writable:
            return
        for t, x in features.items():
            path = self._path(t)
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                atomic_write_bytes(path, save({"features": x.contiguous()}, metadata={"text": t}))
            except Exception:  # an unwritable cache folder: features are computed each time instead
                self.writable = False
                return


class FeaturePack:
    """A read-only file of many texts' features (shipped with the package); empty if absent or
    written for another encoder."""

    def __init__(self, path: str | os.PathLike, fingerprint: str):
        from safetensors import safe_open

        self.path, self._file, self.keys = Path(path), None, set()
        if self.path.is_file():
            try:
                f = safe_open(str(self.path), framework="pt")
                if f.metadata().get("fingerprint") == fingerprint:
                    self._file, self.keys = f, set(f.keys())
            except Exception:
                pass

    def get(self, texts) -> dict:
        return {t: self._file.get_tensor(text_key(t)) for t in texts if text_key(t) in self.keys}

    def __len__(self) -> int:
        return len(self.keys)


def write_pack(path: str | os.PathLike, features: dict, fingerprint: str) -> None:
    """Write ``{text: tensor}`` as a pack for the encoder of ``fingerprint`` (atomically)."""
    from safetensors.torch import save

    tensors = {text_key(t): x.contiguous() for t, x in features.items()}
    meta = {"fingerprint": fingerprint, "format": str(FORMAT), "texts": json.dumps(sorted(features))}
    atomic_write_bytes(path, save(tensors, metadata=meta))
