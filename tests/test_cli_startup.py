"""The command line starts without the heavy libraries: ``ems --help``, every argument error and
``ems data info`` never import torch or transformers (they take seconds to import on 2 cores)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

# runs ems.cli.main in a fresh interpreter and reports the exit status and what got imported
PROBE = """
import json, sys
from ems.cli import main
try:
    rc = main(sys.argv[1:])
except SystemExit as e:
    rc = e.code
print(json.dumps({"rc": rc, "heavy": sorted(m for m in ("torch", "transformers", "gradio") if m in sys.modules)}))
"""


def probe(*args: str, cwd) -> dict:
    done = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True, cwd=cwd, timeout=120)
    return {**json.loads(done.stdout.strip().splitlines()[-1]), "stderr": done.stderr}


ARGUMENT_ERRORS = [
    ("nonsense",),
    ("generate",),  # no --action / --full / --json
    ("generate", "--action", "walks:x", "--out", "a.npz"),
    ("generate", "--action", "walks", "--out", "a.npz"),
    ("generate", "--action", "walks:2", "--out", "a.txt"),
    ("generate", "--full", "a person walks", "--out", "a.npz"),
    ("generate", "--action", "walks:2", "--fps", "0", "--out", "a.npz"),
    ("generate", "--json", "missing.json", "--out", "a.npz"),
    ("generate", "--edit", "prev.npz", "--action", "walks:2", "--out", "a.npz"),
    ("train", "--config", "huge"),
    ("train", "--set", "no_such_field=1"),
    ("train", "--set", "width=wide"),
    ("train-prior", "--config", "huge", "--out", "p"),
    ("train-recognizer", "--steps", "0", "--out", "r"),
    ("evaluate", "--sequences", "1"),
    ("evaluate", "--json", "results.txt"),
    ("demo", "--port", "eighty"),
    ("data", "preview", "--out", "a.txt", "some-clip"),
    ("data", "export", "--out", "a.bvh"),
    ("data", "info", "--data-dir", "no/such/folder"),
]


@pytest.mark.parametrize("args", [("--help",), ("generate", "--help"), ("train", "--help"), ("demo", "--help")])
def test_help_imports_no_torch(args, tmp_path):
    r = probe(*args, cwd=tmp_path)
    assert r["rc"] == 0 and r["heavy"] == [], r


@pytest.mark.parametrize("args", ARGUMENT_ERRORS, ids=lambda a: " ".join(a))
def test_argument_errors_exit_2_without_torch(args, tmp_path):
    r = probe(*args, cwd=tmp_path)
    assert r["rc"] == 2, r
    assert r["heavy"] == [], r
    assert r["stderr"].count("error") >= 1 and "Traceback" not in r["stderr"]
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_data_info_imports_no_torch(bandai_dir, tmp_path):
    r = probe("data", "info", "--data-dir", str(bandai_dir), cwd=tmp_path)
    assert r["rc"] == 0 and r["heavy"] == [], r


def test_the_demo_page_is_built_without_torch(tmp_path):
    """``ems demo`` serves its page before PyTorch is imported (the model loads behind it): the
    checkpoint check and the whole Gradio page need neither torch nor transformers."""
    pytest.importorskip("gradio", reason="the demo needs Gradio: pip install -e '.[demo]'")
    code = ("import json, sys\nfrom ems.demo.app import build_app\napp = build_app()\n"
            "print(json.dumps({'name': app.ems_model.name, 'heavy': sorted(m for m in ('torch', 'transformers') "
            "if m in sys.modules)}))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    r = json.loads(done.stdout.strip().splitlines()[-1])
    assert r["heavy"] == [] and r["name"], (r, done.stderr[-2000:])
