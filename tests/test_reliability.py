"""Bad input, table by table: the command line, the Python API and files. Each case gets exactly
one clear message (one ``ems: error:`` line in the CLI, an :class:`ems.EmsError` in Python), a
non-zero exit, no traceback, and leaves no output file (not even a temporary one) behind.

The demo's API and its load (concurrent users, memory) are in ``benchmarks/reliability.py``
and ``tests/test_demo_browser.py``."""
from __future__ import annotations

import contextlib
import gzip
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from ems.cli import main
from ems.errors import EmsError
from tests.conftest import SHIPPED


def _edit_config(folder: Path, change) -> None:
    meta = json.loads((folder / "config.json").read_text())
    change(meta)
    (folder / "config.json").write_text(json.dumps(meta))


def _truncate(path: Path, keep: int) -> None:
    path.write_bytes(path.read_bytes()[:keep])


# name -> how to damage a copy of the shipped checkpoint
CHECKPOINTS = {
    "weights truncated": lambda d: _truncate(d / "model.safetensors", 1000),
    "weights header only": lambda d: _truncate(d / "model.safetensors", 8),
    "weights empty": lambda d: (d / "model.safetensors").write_bytes(b""),
    "weights not safetensors": lambda d: (d / "model.safetensors").write_bytes(b"\x80\x04pickle" * 100),
    "weights missing": lambda d: (d / "model.safetensors").unlink(),
    "config missing": lambda d: (d / "config.json").unlink(),
    "config not json": lambda d: (d / "config.json").write_text("{width: 128"),
    "config binary": lambda d: (d / "config.json").write_bytes(b"\xff\xfe\x00\x01"),
    "config a list": lambda d: (d / "config.json").write_text("[1, 2]"),
    "config without transform": lambda d: _edit_config(d, lambda m: m.pop("transform")),
    "config transform damaged": lambda d: _edit_config(d, lambda m: m.__setitem__("transform", {"mean": [1]})),
    "config without config": lambda d: _edit_config(d, lambda m: m.pop("config")),
    "width 64 beside 128-wide weights": lambda d: _edit_config(d, lambda m: m["config"].__setitem__("width", 64)),
    "width not a number": lambda d: _edit_config(d, lambda m: m["config"].__setitem__("width", "wide")),
    "width absurd": lambda d: _edit_config(d, lambda m: m["config"].__setitem__("width", 1 << 20)),
    "layers negative": lambda d: _edit_config(d, lambda m: m["config"].__setitem__("layers", -1)),
    "heads zero": lambda d: _edit_config(d, lambda m: m["config"].__setitem__("heads", 0)),
    "latent a float": lambda d: _edit_config(d, lambda m: m["config"].__setitem__("latent", 1.5)),
    "unknown field": lambda d: _edit_config(d, lambda m: m["config"].__setitem__("bogus", 1)),
    "text_dim wrong": lambda d: _edit_config(d, lambda m: m.__setitem__("text_dim", 10)),
    "method unknown": lambda d: _edit_config(d, lambda m: m["config"].__setitem__("method", "magic")),
    "text encoder absent": lambda d: _edit_config(d, lambda m: m["config"].__setitem__("text_encoder", "/no/such/encoder")),
    "tensor of the wrong shape": lambda d: _swap_tensor(d),
}


def _swap_tensor(folder: Path) -> None:
    from safetensors.torch import load_file, save_file

    state = load_file(str(folder / "model.safetensors"))
    key = next(k for k in state if k.endswith("proj.weight"))
    state[key] = state[key][:, :-1].contiguous()
    save_file(state, str(folder / "model.safetensors"))


def _write_inputs(w: Path) -> None:
    (w / "bad.json").write_text("{not json")
    (w / "list.json").write_text("[1, 2]")
    (w / "mismatch.json").write_text(json.dumps({"texts": ["walks", "runs"], "durations": [1]}))
    (w / "types.json").write_text(json.dumps({"texts": [1, 2], "durations": [2, 2]}))
    (w / "durations.json").write_text(json.dumps({"texts": ["walks"], "durations": ["two"]}))
    (w / "utf16.json").write_bytes(json.dumps({"texts": ["walks"], "durations": [2]}).encode("utf-16"))
    (w / "empty.json").write_text("")
    (w / "nothing.json").write_text(json.dumps({"texts": [], "durations": []}))
    (w / "corrupt.npz").write_bytes(b"PK\x03\x04garbage")
    np.savez(w / "foreign.npz", a=np.zeros(3))
    (w / "trunc.bvh").write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0")
    (w / "empty.bvh").write_text("")
    (w / "binary.bvh.gz").write_bytes(b"\x1f\x8b\x08garbage")
    with gzip.open(w / "notbvh.bvh.gz", "wt") as f:
        f.write("this is not a bvh file\n")


CLI_CASES = {
    "no arguments": [],
    "unknown command": ["dance"],
    "generate: seconds not a number": ["generate", "--action", "walks:two", "--out", "o.npz"],
    "generate: no seconds": ["generate", "--action", "walks", "--out", "o.npz"],
    "generate: empty text": ["generate", "--action", ":3", "--out", "o.npz"],
    "generate: blank text": ["generate", "--action", "   :3", "--out", "o.npz"],
    "generate: text too long": ["generate", "--action", "w" * 400 + ":3", "--out", "o.npz"],
    "generate: seconds nan": ["generate", "--action", "walks:nan", "--out", "o.npz"],
    "generate: seconds inf": ["generate", "--action", "walks:inf", "--out", "o.npz"],
    "generate: seconds zero": ["generate", "--action", "walks:0", "--out", "o.npz"],
    "generate: seconds negative": ["generate", "--action", "walks:-2", "--out", "o.npz"],
    "generate: seconds too short": ["generate", "--action", "walks:0.1", "--out", "o.npz"],
    "generate: seconds too long": ["generate", "--action", "walks:11", "--out", "o.npz"],
    "generate: seconds absurd": ["generate", "--action", "walks:1e300", "--out", "o.npz"],
    "generate: too many actions": ["generate", *["--action", "walks:1"] * 257, "--out", "o.npz"],
    "generate: output suffix": ["generate", "--action", "walks:2", "--out", "o.txt"],
    "generate: output folder missing": ["generate", "--action", "walks:2", "--out", "no/such/o.npz"],
    "generate: output is a folder": ["generate", "--action", "walks:2", "--out", "."],
    "generate: fps zero": ["generate", "--action", "walks:2", "--fps", "0", "--out", "o.bvh"],
    "generate: fps absurd": ["generate", "--action", "walks:2", "--fps", "1000", "--out", "o.bvh"],
    "generate: seed not an int": ["generate", "--action", "walks:2", "--seed", "x", "--out", "o.npz"],
    "generate: full without seconds": ["generate", "--full", "a person walks", "--out", "o.npz"],
    "generate: full too long": ["generate", "--full", "w" * 2100, "--seconds", "5", "--out", "o.npz"],
    "generate: full seconds negative": ["generate", "--full", "walks", "--seconds", "-5", "--out", "o.npz"],
    "generate: full seconds too long": ["generate", "--full", "walks", "--seconds", "100", "--out", "o.npz"],
    "generate: action and full": ["generate", "--action", "walks:2", "--full", "walks", "--out", "o.npz"],
    "timeline: not json": ["generate", "--json", "bad.json", "--out", "o.npz"],
    "timeline: a list": ["generate", "--json", "list.json", "--out", "o.npz"],
    "timeline: lengths differ": ["generate", "--json", "mismatch.json", "--out", "o.npz"],
    "timeline: texts not text": ["generate", "--json", "types.json", "--out", "o.npz"],
    "timeline: durations not numbers": ["generate", "--json", "durations.json", "--out", "o.npz"],
    "timeline: utf-16": ["generate", "--json", "utf16.json", "--out", "o.npz"],
    "timeline: empty file": ["generate", "--json", "empty.json", "--out", "o.npz"],
    "timeline: no actions": ["generate", "--json", "nothing.json", "--out", "o.npz"],
    "timeline: missing": ["generate", "--json", "missing.json", "--out", "o.npz"],
    "edit: corrupt npz": ["generate", "--edit", "corrupt.npz", "--index", "0", "--action", "walks:2", "--out", "o.npz"],
    "edit: foreign npz": ["generate", "--edit", "foreign.npz", "--index", "0", "--action", "walks:2", "--out", "o.npz"],
    "edit: missing file": ["generate", "--edit", "missing.npz", "--index", "0", "--action", "walks:2", "--out", "o.npz"],
    "edit: truncated bvh": ["generate", "--edit", "trunc.bvh", "--index", "0", "--action", "walks:2", "--out", "o.npz"],
    "edit: empty bvh": ["generate", "--edit", "empty.bvh", "--index", "0", "--action", "walks:2", "--out", "o.npz"],
    "edit: broken gzip": ["generate", "--edit", "binary.bvh.gz", "--index", "0", "--action", "walks:2", "--out", "o.npz"],
    "edit: gzip of text": ["generate", "--edit", "notbvh.bvh.gz", "--index", "0", "--action", "walks:2", "--out", "o.npz"],
    "edit: no index": ["generate", "--edit", "corrupt.npz", "--action", "walks:2", "--out", "o.npz"],
    "checkpoint: missing": ["generate", "--checkpoint", "no-such-checkpoint", "--action", "walks:2", "--out", "o.npz"],
    "checkpoint: a file": ["generate", "--checkpoint", "bad.json", "--action", "walks:2", "--out", "o.npz"],
    "train: unknown preset": ["train", "--config", "huge"],
    "train: unknown field": ["train", "--set", "bogus=1"],
    "train: field of the wrong type": ["train", "--set", "width=wide"],
    "train: field out of range": ["train", "--set", "width=0"],
    "train: no data": ["train", "--config", "tiny", "--data-dir", "no/such/data", "--out", "run"],
    "evaluate: too few sequences": ["evaluate", "--sequences", "1"],
    "evaluate: output suffix": ["evaluate", "--json", "o.txt"],
    "data info: no data": ["data", "info", "--data-dir", "no/such/data"],
    "data export: no target": ["data", "export", "--out", "o.bvh"],
    "data preview: output suffix": ["data", "preview", "--out", "o.txt", "clip"],
    "vocab: empty text": ["vocab", ""],
    "demo: port not a number": ["demo", "--port", "eighty"],
}


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    w = tmp_path_factory.mktemp("bad-input")
    _write_inputs(w)
    return w


def run_cli(argv, cwd: Path) -> tuple[int, str]:
    err, out = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            rc = main(argv)
        except SystemExit as e:  # argparse
            rc = e.code
    return rc, err.getvalue()


def outputs(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.split(".")[0] in ("o", "") or ".tmp" in p.name)


def assert_one_clear_error(rc, stderr: str) -> None:
    assert rc not in (0, None), stderr
    assert "Traceback" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if "error:" in line]
    assert len(errors) == 1, stderr
    assert len(errors[0]) > len("ems: error: ") + 10, stderr  # says something


@pytest.mark.parametrize("argv", CLI_CASES.values(), ids=CLI_CASES.keys())
def test_cli_bad_input(argv, workdir):
    before = outputs(workdir)
    rc, stderr = run_cli(argv, workdir)
    assert_one_clear_error(rc, stderr)
    assert outputs(workdir) == before


@pytest.mark.parametrize("damage", CHECKPOINTS.values(), ids=CHECKPOINTS.keys())
def test_damaged_checkpoint(damage, tmp_path):
    folder = tmp_path / "ckpt"
    shutil.copytree(SHIPPED, folder, ignore=shutil.ignore_patterns("train_log.jsonl", "*.png"))
    damage(folder)
    rc, stderr = run_cli(["generate", "--checkpoint", str(folder), "--action", "walks:2", "--out", "o.npz"], tmp_path)
    assert_one_clear_error(rc, stderr)
    assert rc == 2 and not (tmp_path / "o.npz").exists()


# without its text encoder a checkpoint still generates its trained texts: the demo serves them
# (and warns), so that case is the command line's only
DEMO_CHECKPOINTS = {k: v for k, v in CHECKPOINTS.items() if k != "text encoder absent"}


@pytest.mark.parametrize("damage", DEMO_CHECKPOINTS.values(), ids=DEMO_CHECKPOINTS.keys())
def test_damaged_checkpoint_stops_the_demo(damage, tmp_path):
    """``ems demo`` checks the checkpoint before serving (without PyTorch) and loads it behind the
    served page; either way a damaged one ends the demo with its one message and exit 2."""
    pytest.importorskip("gradio", reason="the demo needs Gradio: pip install -e '.[demo]'")
    import socket

    folder = tmp_path / "ckpt"
    shutil.copytree(SHIPPED, folder, ignore=shutil.ignore_patterns("train_log.jsonl", "*.png"))
    damage(folder)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rc, stderr = run_cli(["demo", "--checkpoint", str(folder), "--port", str(port)], tmp_path)
    assert_one_clear_error(rc, stderr)
    assert rc == 2


# timeline JSON sent to the demo's API (/generate_timeline); each must be refused with its message
# (tests/test_demo_browser.py, and benchmarks/reliability.py against the running `ems demo`)
DEMO_API_TIMELINES = {
    "not JSON": "{texts: walks",
    "a list": "[1, 2]",
    "empty": "",
    "no durations": json.dumps({"texts": ["walks"]}),
    "texts not a list": json.dumps({"texts": "walks", "durations": [2]}),
    "one text, two durations": json.dumps({"texts": ["walks"], "durations": [2, 2]}),
    "no rows": json.dumps({"texts": [], "durations": []}),
    "duration negative": json.dumps({"texts": ["walks"], "durations": [-1]}),
    "duration zero": json.dumps({"texts": ["walks"], "durations": [0]}),
    "duration text": json.dumps({"texts": ["walks"], "durations": ["two"]}),
    "duration too long": json.dumps({"texts": ["walks"], "durations": [11]}),
    "duration NaN": '{"texts": ["walks"], "durations": [NaN]}',
    "text empty": json.dumps({"texts": [""], "durations": [2]}),
    "text a number": json.dumps({"texts": [3], "durations": [2]}),
    "text too long": json.dumps({"texts": ["w" * 400], "durations": [2]}),
    "text of control characters": json.dumps({"texts": ["walks\x00\x07"], "durations": [2]}),
    "too many rows": json.dumps({"texts": ["walks"] * 300, "durations": [1] * 300}),
    "too long in total": json.dumps({"texts": ["walks"] * 7, "durations": [10] * 7}),  # 70 s, 7 rows
}


API_ACTIONS = {
    "None": None, "a number": 5, "a string": "walks", "empty": [], "a pair missing": [("walks",)],
    "a triple": [("walks", 1, 2)], "text None": [(None, 2)], "text a number": [(3, 2)],
    "text bytes": [(b"walks", 2)], "text empty": [("", 2)], "text blank": [("   ", 2)],
    "text too long": [("w" * 301, 2)], "seconds None": [("walks", None)], "seconds text": [("walks", "x")],
    "seconds nan": [("walks", float("nan"))], "seconds negative": [("walks", -1)], "seconds tiny": [("walks", 0.1)],
    "seconds too long": [("walks", 11)], "too many actions": [("walks", 1)] * 257,
    "too long in total": [("walks", 10)] * 181, "a dict": {"walks": 2},
}


@pytest.mark.parametrize("actions", API_ACTIONS.values(), ids=API_ACTIONS.keys())
def test_api_generate_bad_actions(shipped_model, actions):
    with pytest.raises(EmsError) as e:
        shipped_model.generate(actions)
    assert len(str(e.value)) > 10


API_FULL = {"text None": (None, 5), "text empty": ("", 5), "text too long": ("w" * 2001, 5),
            "seconds zero": ("walks", 0), "seconds too long": ("walks", 61), "seconds text": ("walks", "x")}


@pytest.mark.parametrize("text, seconds", API_FULL.values(), ids=API_FULL.keys())
def test_api_generate_full_bad(shipped_model, text, seconds):
    with pytest.raises(EmsError):
        shipped_model.generate_full(text, seconds)


def test_api_regenerate_and_loading_bad(shipped_model, tmp_path):
    from ems.model.motion_model import MotionModel

    motion = shipped_model.generate([("walks forward", 2), ("waves with the left hand", 2)])
    for args in ((None, 0), (motion, 5), (motion, -3), (motion, "first")):
        with pytest.raises(EmsError):
            shipped_model.regenerate(*args, text="bows", seconds=2)
    with pytest.raises(EmsError):
        shipped_model.regenerate(motion, 0, text="", seconds=2)
    (tmp_path / "file").write_text("x")
    for folder in (tmp_path / "missing", tmp_path / "file", tmp_path):
        with pytest.raises(EmsError):
            MotionModel.from_pretrained(folder)


def test_a_write_that_fails_half_way_leaves_the_old_file(shipped_model, tmp_path, monkeypatch):
    """An .npz write interrupted after some bytes: the file that was there stays as it was, no temporary file."""
    from ems import io as ems_io

    out = tmp_path / "walk.npz"
    out.write_bytes(b"the old file")
    motion = shipped_model.generate([("walks forward", 2)])
    real = Path.write_bytes

    def half_then_fail(self, data):
        real(self, data[: len(data) // 2])
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", half_then_fail)
    with pytest.raises((EmsError, OSError)):
        with ems_io.atomic_output(out) as tmp:
            tmp.write_bytes(b"x" * 1000)
    monkeypatch.undo()
    assert out.read_bytes() == b"the old file"
    assert [p.name for p in tmp_path.iterdir()] == ["walk.npz"]
    from ems.export import save_npz

    save_npz(out, motion)  # and a real write still works
    assert out.stat().st_size > 1000


def test_many_generations_do_not_grow_memory(shipped_model):
    """Resident memory over 150 generations in one process, after 10 that warm it up, grows by
    less than 50 MB (``benchmarks/reliability.py`` runs 500, and 200 through the demo)."""
    def rss_mb() -> float:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
        pytest.skip("no /proc/self/status on this system")

    timeline = [("walks forward", 1.5), ("waves with the left hand", 1.5), ("bows", 1.0)]
    for seed in range(10):
        shipped_model.generate(timeline, seed=seed)
    warm = rss_mb()
    for seed in range(10, 160):
        shipped_model.generate(timeline, seed=seed)
    assert rss_mb() - warm < 50, (warm, rss_mb())
