"""The package outside this repository: an sdist built from the clone, a wheel built from that
sdist, installed alone into a fresh virtual environment (dependencies from the registry or pip's
cache), finds its shipped model and recogniser from any folder: ``ems generate``, the README's
Python example, ``MotionModel.from_pretrained()``, ``ems evaluate`` and ``ems demo``."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tarfile
import time
import urllib.request

import pytest

from tests.conftest import REPO, SHIPPED

pytestmark = pytest.mark.timeout(1200)


def run(cmd, **kw):
    done = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert done.returncode == 0, f"{cmd} failed:\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(python, ems) of a fresh venv with the wheel built from the sdist, and a folder outside the clone."""
    base = tmp_path_factory.mktemp("package")
    dist = base / "dist"
    clone = base / "clone"  # the tracked files only: no build folders or egg-info of this checkout
    files = run(["git", "-C", str(REPO), "ls-files", "-z"]).stdout.split("\0")
    for name in filter(None, files):
        if (REPO / name).is_file():
            (clone / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, clone / name)
    run([sys.executable, "-c", f"from setuptools import build_meta; build_meta.build_sdist({str(dist)!r})"], cwd=clone)
    sdist, = dist.glob("ems-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = tar.getnames()
        for f in (f"{SHIPPED.name}/model.safetensors", "recognizer/recognizer.safetensors",
                  "ems-small-hdm05/model.safetensors"):  # the default model, the recogniser, the opt-in model
            assert any(n.endswith(f"checkpoints_stub/{f}") for n in names), f
        tar.extractall(base / "src", filter="data")
    src, = (base / "src").iterdir()
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dist), str(src)])
    wheel, = dist.glob("ems-*.whl")
    venv = base / "venv"
    run([sys.executable, "-m", "venv", str(venv)])
    py = venv / "bin" / "python"
    run([str(py), "-m", "pip", "install", "-q", "-c", str(REPO / "constraints.txt"), f"ems[demo] @ {wheel.as_uri()}"])
    away = base / "elsewhere"
    away.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("EMS_CHECKPOINT", "PYTHONPATH")}
    return py, venv / "bin" / "ems", away, env


def test_wheel_carries_the_model_and_generates_from_any_folder(installed):
    py, ems, away, env = installed
    where = run([str(py), "-c", "import ems, ems.shipped as s; print(ems.__file__); print(s.default_checkpoint())"],
                cwd=away, env=env).stdout.split()
    assert "site-packages" in where[0] and str(REPO) not in where[0]  # the installed copy, not the clone
    assert where[1].endswith(f"ems/checkpoints/{SHIPPED.name}")  # the same default as in the clone
    out = run([str(ems), "generate", "--action", "walks forward:2", "--action", "waves with the left hand:2",
               "--out", "w.npz"], cwd=away, env=env)
    assert "wrote w.npz" in out.stdout and (away / "w.npz").stat().st_size > 1000
    out = run([str(ems), "generate", "--checkpoint", "ems-small-hdm05", "--action", "squats:2", "--out", "s.npz"],
              cwd=away, env=env)  # the opt-in model, by its name, from the installed package
    assert "wrote s.npz" in out.stdout and "far from" not in out.stderr


def test_readme_python_example_runs_installed(installed, tmp_path):
    py, _, away, env = installed
    block = re.search(r"```python\n(import ems\n.*?)```", (REPO / "README.md").read_text(), re.S).group(1)
    script = tmp_path / "example.py"
    script.write_text(block + "\nprint(len(motion.segments), len(edited.segments))\n")
    out = run([str(py), str(script)], cwd=away, env=env)
    assert out.stdout.split()[-2:] == ["2", "2"] and (away / "walk.bvh").is_file() and (away / "walk.mp4").is_file()


def test_evaluate_uses_the_shipped_recognizer(installed, bandai_dir):
    py, ems, away, env = installed
    out = run([str(ems), "evaluate", "--data-dir", str(bandai_dir), "--sequences", "2", "--json", "e.json"],
              cwd=away, env=env | {"EMS_CACHE_DIR": str(away / "cache")})
    assert "wrote e.json" in out.stdout and '"recognizer_test_top1"' in (away / "e.json").read_text()


def test_demo_starts_installed(installed):
    py, ems, away, env = installed
    port = 7911
    proc = subprocess.Popen([str(ems), "demo", "--port", str(port)], cwd=away, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))  # never through a proxy
        deadline = time.time() + 180
        while time.time() < deadline and proc.poll() is None:
            try:
                with opener.open(f"http://127.0.0.1:{port}/", timeout=5) as r:
                    assert r.status == 200
                    break
            except OSError:
                time.sleep(1)
        else:
            pytest.fail(f"the installed demo did not serve: {proc.stdout.read() if proc.poll() is not None else ''}")
    finally:
        proc.terminate()
        proc.wait(30)
