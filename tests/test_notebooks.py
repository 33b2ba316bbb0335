"""The teaching notebooks: stored without outputs, and each runs top to bottom with its small
settings (EMS_NOTEBOOK_FAST=1, the same code as the full run); a failing cell fails the test."""
import json
import os
import time
from pathlib import Path

import pytest

from tests.conftest import BANDAI, REPO

NOTEBOOKS = sorted((REPO / "notebooks").glob("[0-9][0-9]_*.ipynb"))


def test_there_are_notebooks():
    assert NOTEBOOKS, "notebooks/ has no NN_name.ipynb files"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_outputs_are_stripped(path):
    nb = json.loads(path.read_text())
    for k, cell in enumerate(nb["cells"]):
        if cell["cell_type"] == "code":
            assert cell.get("outputs") == [] and cell.get("execution_count") is None, \
                f"{path.name} cell {k} has outputs: run `python notebooks/strip.py` before committing"
    assert "widgets" not in nb.get("metadata", {})


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_imports_the_library_and_narrates(path):
    nb = json.loads(path.read_text())
    code = "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    text = "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown")
    assert "import ems" in code or "from ems" in code
    assert len(text) > 1500, f"{path.name} says too little next to its code"
    assert "class " not in code, f"{path.name} defines classes: library code belongs in ems/"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_runs(path, tmp_path, prepared, cache_dir):
    """``prepared`` warms the shared preparation cache once, so that no notebook pays for it."""
    nbformat = pytest.importorskip("nbformat", reason="pip install -e '.[dev]' (nbclient, nbformat, ipykernel)")
    from nbclient import NotebookClient

    if not BANDAI.is_dir():
        pytest.skip(f"the notebooks need the Bandai-Namco data at {BANDAI}")
    nb = nbformat.read(path, as_version=4)
    env = {"EMS_NOTEBOOK_FAST": "1", "EMS_DATA_DIR": str(BANDAI), "EMS_NOTEBOOK_OUT": str(tmp_path),
           "EMS_CACHE_DIR": str(cache_dir)}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        t = time.perf_counter()
        NotebookClient(nb, timeout=600, kernel_name="python3",
                       resources={"metadata": {"path": str(path.parent)}}).execute()
        print(f"{path.name}: {time.perf_counter() - t:.0f} s")
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
