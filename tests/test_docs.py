"""The documentation stays true to the code: every page is in both indexes, every benchmark in
docs/benchmarks.md, every layer of the code in docs/model.md's layer table, and the counts the
README and the docs quote (the actions the default model knows, the size of the shipped
checkpoints) are the code's own."""
from __future__ import annotations

import re

from ems.shipped import checkpoint_meta
from ems.text.vocab import trained_actions

from .conftest import REPO, SHIPPED
from .test_structure import LAYERS

DOCS = REPO / "docs"


def test_every_doc_page_is_in_both_indexes():
    pages = sorted(p.name for p in DOCS.glob("*.md") if p.name != "README.md")
    index, readme = (DOCS / "README.md").read_text(), (REPO / "README.md").read_text()
    assert [p for p in pages if f"]({p})" not in index] == [], "docs/README.md's table lacks them"
    assert [p for p in pages if f"](docs/{p})" not in readme.split("## Documentation")[1]] == [], \
        "the README's Documentation table lacks them"


def test_every_benchmark_is_in_docs_benchmarks():
    text = (DOCS / "benchmarks.md").read_text()
    missing = [p.name for p in sorted((REPO / "benchmarks").glob("*.py")) if p.name not in text]
    assert missing == [], f"docs/benchmarks.md does not name {missing}"


def test_the_layer_table_names_every_layer_of_the_code():
    table = (DOCS / "model.md").read_text().split("### How the code is layered")[1].split("\n\n")[2]
    rows = {int(m.group(1)): m.group(2) for m in re.finditer(r"^\| (\d) \| (.*?) \|", table, re.M)}
    assert sorted(rows) == list(range(len(LAYERS)))
    for k, names in enumerate(LAYERS):
        for name in names:
            if not name:
                continue
            path = name.replace(".", "/")
            cells = re.findall(r"`([^`]+)`", rows[k])
            assert any(c in (name, path + ".py") or c.startswith(path + "/") for c in cells), \
                f"layer {k} of docs/model.md lacks `{name}`"


def test_the_quoted_counts_are_the_codes():
    known = len(trained_actions(checkpoint_meta(SHIPPED)))
    readme = (REPO / "README.md").read_text()
    quoted = re.findall(r"knows the (\d+) actions of its training data", " ".join(readme.split()))
    assert quoted and all(int(n) == known for n in quoted), (quoted, known)
    model = " ".join((DOCS / "model.md").read_text().split())
    assert f"`{SHIPPED.name}` knows {known} actions" in model
    card = " ".join((SHIPPED / "README.md").read_text().split())
    assert f"The model knows {known} actions" in card
    size = sum(p.stat().st_size for p in (REPO / "checkpoints_stub").rglob("*") if p.is_file()) / 1e6
    said = re.search(r"about (\d+) MB", " ".join((DOCS / "install.md").read_text().split()))
    assert said and abs(int(said.group(1)) - size) <= 0.15 * size, (said and said.group(0), f"{size:.1f} MB")


def test_the_unit_tier_needs_no_data(tmp_path):
    """The README's first test command, ``pytest -m unit``, passes with no data folder at all
    (this test left out of the inner run)."""
    import os
    import subprocess
    import sys

    env = os.environ | {"EMS_TEST_SHARED_DATA": str(tmp_path / "no-data")}
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-m", "unit", "-p", "no:cacheprovider",
                           "-k", "not test_the_unit_tier_needs_no_data"], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:]
    assert " passed" in done.stdout and "deselected" in done.stdout
