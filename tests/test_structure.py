"""The shape of the code base: no import circles, and layers that only import downwards.

Every import counts, at the top of a module or inside a function: a deferred import is still a
dependency. The layers, bottom to top (docs/model.md has the map):

0. foundations: errors, io, rotations, skeleton, limits, config, tuning, shipped
1. representation and text: features, motion, text, and data.labels (the datasets' label tables)
2. data and motion operations: data, augment, contact, metrics, action_measures, tracks, constraints
   (their structures and checks) and constraints.exact (the exact correction), timeline (the file)
3. the model's parts: model.layers, model.paths, model.prior, model.critic, losses, objective, motion_cache
4. the methods (EMS and the baselines): methods, and constraints.search (the latent search)
5. the model and its files: model.motion_model, checkpoint, prior_training
6. what uses a model or writes files: generate, train, evaluate, recognition, export, rig, views,
   constraints.arguments (constraints read from the command line's forms and files)
7. applications: cli, demo, and the package's front door ``ems``
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "ems"

LAYERS = [
    ("errors", "io", "rotations", "skeleton", "limits", "config", "tuning", "shipped"),
    ("features", "motion", "text", "data.labels"),
    ("data", "augment", "contact", "metrics", "action_measures", "tracks", "constraints", "constraints.exact",
     "timeline"),
    ("model.layers", "model.paths", "model.prior", "model.critic", "losses", "objective", "motion_cache"),
    ("methods", "constraints.search"),
    ("model.motion_model", "model", "checkpoint", "prior_training"),
    ("generate", "train", "evaluate", "recognition", "export", "rig", "views", "constraints.arguments"),
    ("cli", "demo", ""),
]

#: imports that go up a layer on purpose, each with its reason
UPWARD = {
    ("ems.model.motion_model", "ems.generate"): "MotionModel.generate / generate_full / regenerate are shortcuts for "
                                       "ems.generate's functions, imported when called",
}


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The ``ems`` modules that module ``name`` imports anywhere in its source."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else [])) \
                if node.level else node.module
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        found |= {t for t in targets if t in known and t != name}
    return found


def graph() -> dict[str, set[str]]:
    mods = modules()
    return {name: imports(name, path, set(mods)) for name, path in mods.items()}


def layer(module: str) -> int:
    """The layer of ``ems.x.y``: the longest matching entry of :data:`LAYERS`."""
    rel = module[len("ems."):] if module != "ems" else ""
    best = None
    for k, names in enumerate(LAYERS):
        for n in names:
            if rel == n or (n and rel.startswith(n + ".")):
                if best is None or len(n) > best[1]:
                    best = (k, len(n))
    if best is None:
        raise AssertionError(f"{module} is in no layer of tests/test_structure.py: place it")
    return best[0]


def circles(g: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_the_walker_sees_deferred_and_relative_imports():
    g = graph()
    assert "ems.generate" in g["ems.model.motion_model"]  # deferred, inside a method
    assert "ems.methods" in g["ems.model.motion_model"]  # relative, two dots
    assert "ems.data.batch" in g["ems.data.atoms"]  # relative, one dot
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circles():
    found = circles(graph())
    assert not found, "import circles (each a set of modules importing each other): " + "; ".join(
        " <-> ".join(c) for c in found)


def test_every_import_goes_down_the_layers():
    g = graph()
    upward = sorted((a, b) for a, targets in g.items() for b in targets
                    if layer(b) > layer(a) and (a, b) not in UPWARD)
    assert not upward, "imports from a lower layer to a higher one: " + ", ".join(f"{a} -> {b}" for a, b in upward)
    stale = [edge for edge in UPWARD if edge[1] not in g.get(edge[0], ())]
    assert not stale, f"allowed upward imports that no longer exist: {stale}"


@pytest.mark.parametrize("module", ["ems.motion", "ems.features", "ems.skeleton"])
def test_the_motion_types_import_no_writer_renderer_or_model(module):
    g = graph()
    assert not {m for m in g[module] if m.startswith(("ems.export", "ems.views", "ems.model", "ems.data"))}


def test_every_method_of_the_config_is_implemented():
    from ems.config import METHODS
    from ems.methods import METHODS as IMPLEMENTED

    from ems.methods import IMPLEMENTATIONS

    assert tuple(IMPLEMENTED) == METHODS and set(IMPLEMENTATIONS) == set(METHODS)  # none left out
    for name, method in IMPLEMENTED.items():
        assert method.name == name


REPO = PACKAGE.parent
#: a repository path named in code or docs (a folder of the repository, then a file with a known suffix)
CITED = __import__("re").compile(
    r"(?<![\w/.-])((?:docs|benchmarks|tests|ems|notebooks|checkpoints_stub|demo)/[\w./-]*\.(?:md|py|ipynb|jsonl|json|png|yml|toml))(?![\w-])")


def cited_paths():
    for folder in ("ems", "tests", "benchmarks", "docs", "notebooks", "demo", "checkpoints_stub"):
        for path in (REPO / folder).rglob("*"):
            if path.suffix in (".py", ".md", ".ipynb") and ".ipynb_checkpoints" not in path.parts:
                for m in CITED.finditer(path.read_text(encoding="utf-8", errors="replace")):
                    yield path.relative_to(REPO), m.group(1).rstrip(".")
    for name in ("README.md",):
        for m in CITED.finditer((REPO / name).read_text()):
            yield Path(name), m.group(1).rstrip(".")


def test_code_and_docs_cite_only_files_in_the_repository():
    generated = ("benchmarks/results/", "tests/golden/")  # written by the benchmarks and the recorder
    missing = sorted({(str(src), cited) for src, cited in cited_paths()
                      if not (REPO / cited).exists() and not cited.startswith(generated) and "*" not in cited})
    assert not missing, "files cited but not in the repository: " + "; ".join(f"{s} cites {c}" for s, c in missing)


def test_no_private_name_is_imported_across_modules():
    """A name with a leading underscore is its module's own: no other module of ``ems``, no
    benchmark and no test imports it (make it public, with a docstring, where it is shared)."""
    roots = [PACKAGE, PACKAGE.parent / "benchmarks", PACKAGE.parent / "tests"]
    found = []
    for root in roots:
        for path in root.rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").split(".")[0] == "ems"):
                    found += [f"{path.relative_to(PACKAGE.parent)}: {a.name}" for a in node.names
                              if a.name.startswith("_") and not a.name.startswith("__")]
    assert found == [], found
