"""The persistent text-feature cache and the shipped feature pack (ems.text.feature_cache): the
same features as the encoder, a miss when the encoder changes, safe with two processes, and the
shipped texts never load the language model."""
from __future__ import annotations

import shutil
import subprocess
import sys

import pytest
import torch

from ems.text.encoder import MINILM, TextFeatures, model_path, pack_path
from ems.text.feature_cache import FeatureCache, FeaturePack, encoder_fingerprint, write_pack

NEW = ["a person juggles three oranges", "then hops on one leg like a kangaroo"]


def test_cache_gives_the_encoders_features(tmp_path):
    first = TextFeatures(cache_dir=tmp_path)
    fresh = first.encode(NEW)
    assert first.encoded == 2
    again = TextFeatures(cache_dir=tmp_path)  # another process, in effect: only the disk is shared
    cached = again.encode(NEW)
    assert again.encoded == 0 and again._model is None  # the language model was never loaded
    for a, b in zip(fresh, cached):
        assert a.dtype == b.dtype == torch.float32 and a.shape == b.shape and torch.equal(a, b)
    # and they are the encoder's output (rounded to the float16 they are stored at)
    from transformers import AutoModel, AutoTokenizer

    tok = AutoTokenizer.from_pretrained(model_path(MINILM))
    lm = AutoModel.from_pretrained(model_path(MINILM)).eval()
    with torch.no_grad():
        ids = tok([NEW[0]], return_tensors="pt")
        ref = lm(**ids).last_hidden_state[0]
    torch.testing.assert_close(cached[0], ref, atol=2e-3, rtol=1e-3)


def test_fingerprint_changes_with_the_encoder(tmp_path):
    enc = tmp_path / "enc"
    enc.mkdir()
    (enc / "config.json").write_text('{"hidden_size": 384}')
    (enc / "model.safetensors").write_bytes(b"weights-1")
    fp = encoder_fingerprint(enc, "mine", 32, cache_dir=tmp_path / "c")
    assert fp == encoder_fingerprint(enc, "mine", 32, cache_dir=tmp_path / "c")  # stable (and memoised)
    assert fp != encoder_fingerprint(enc, "mine", 16, cache_dir=tmp_path / "c")  # another token limit
    (enc / "model.safetensors").write_bytes(b"weights-2")  # same name and size, other weights
    changed = encoder_fingerprint(enc, "mine", 32, cache_dir=tmp_path / "c")
    assert changed != fp
    old = FeatureCache(fp, tmp_path / "c")
    old.put({"walks": torch.ones(3, 4, dtype=torch.float16)})
    assert set(old.get(["walks"])) == {"walks"}
    assert FeatureCache(changed, tmp_path / "c").get(["walks"]) == {}  # the new encoder never reads it


def test_pack_is_read_only_for_its_encoder(tmp_path):
    feats = {"walks": torch.randn(4, 8).half(), "runs": torch.randn(3, 8).half()}
    write_pack(tmp_path / "p.safetensors", feats, "fp-a")
    pack = FeaturePack(tmp_path / "p.safetensors", "fp-a")
    got = pack.get(["walks", "jumps"])
    assert set(got) == {"walks"} and torch.equal(got["walks"], feats["walks"]) and len(pack) == 2
    assert len(FeaturePack(tmp_path / "p.safetensors", "fp-b")) == 0  # another encoder: ignored
    assert len(FeaturePack(tmp_path / "missing.safetensors", "fp-a")) == 0


def test_damaged_entry_is_a_miss_and_is_rewritten(tmp_path):
    tf = TextFeatures(cache_dir=tmp_path)
    want = tf.encode([NEW[0]])[0]
    entry, = (tmp_path / "text-features").rglob("*/*.safetensors")
    entry.write_bytes(entry.read_bytes()[:50])  # truncated
    again = TextFeatures(cache_dir=tmp_path)
    assert torch.equal(again.encode([NEW[0]])[0], want) and again.encoded == 1
    third = TextFeatures(cache_dir=tmp_path)  # the entry was written again
    assert torch.equal(third.encode([NEW[0]])[0], want) and third.encoded == 0


WRITER = """
import sys
from ems.text.encoder import TextFeatures
tf = TextFeatures(cache_dir=sys.argv[1])
tf.encode([f"a person waves {k} times" for k in range(40)])
print(tf.encoded)
"""


def test_two_processes_fill_the_cache_at_once(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path)], stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    reader = TextFeatures(cache_dir=tmp_path)
    got = reader.encode([f"a person waves {k} times" for k in range(40)])
    assert reader.encoded == 0 and len(got) == 40
    assert not list((tmp_path / "text-features").rglob("*.tmp*"))  # no temporary file left behind


def test_shipped_texts_never_load_the_language_model(tmp_path):
    if not pack_path(MINILM).is_file():
        pytest.fail(f"no shipped feature pack at {pack_path(MINILM)}: run benchmarks/write_feature_pack.py")
    tf = TextFeatures(persistent=False, cache_dir=tmp_path)
    assert len(tf.stores()[0]) > 500  # the pack matches the installed encoder
    feats = tf.encode(["The person firstly walks forward", "then waves with the left hand",
                       "finally, walks back quickly"])
    assert tf.encoded == 0 and tf._model is None and all(f.shape[1] == 384 for f in feats)


def test_a_copied_encoder_has_the_same_fingerprint(tmp_path):
    copy = tmp_path / "minilm"
    shutil.copytree(model_path(MINILM), copy)
    assert encoder_fingerprint(copy, MINILM, 128, tmp_path) == TextFeatures(cache_dir=tmp_path).fingerprint


def test_readme_and_demo_examples_never_load_the_language_model(shipped_model, tmp_path, monkeypatch):
    from ems.demo.results import generate_both
    from ems.demo.timeline import EXAMPLES, Row, example_tracks

    model, kept = shipped_model, shipped_model.text_features
    # a fresh, memory-only text encoder for this test; monkeypatch gives the shared model its own back
    monkeypatch.setattr(model, "text_features",
                        TextFeatures(kept.name, kept.max_tokens, persistent=False, cache_dir=tmp_path))
    model.generate([("a person walks forward", 3), ("the person waves with the left hand", 2),
                    ("turns around", 2), ("walks back quickly", 4)], seed=0)
    model.generate_full("a person walks forward, waves with the left hand, turns around and walks back quickly", 11)
    for name, rows in EXAMPLES.items():
        generate_both(model, [Row(*r) for r in rows], 0, root=tmp_path)
        if example_tracks(name):  # and as the page opens it: with its "while" rows
            generate_both(model, [Row(*r) for r in rows], 0, root=tmp_path, tracks=example_tracks(name))
    assert model.vocabulary.nearest("waves the left hand")[0].label == "wave-left-hand"
    assert model.text_features.encoded == 0 and model.text_features._model is None
