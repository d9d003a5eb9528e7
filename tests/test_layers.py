"""The import contract: every import of the package, its experiments and its benchmarks
(function-local and relative ones included, read from the source with `ast`), checked against
the layering written once below, and no import cycle.

Layers, bottom up (a module's layer: the longest prefix of its name in `LAYERS`):

  base      types, errors, config, frames, results, the stereo rig, log, stats
  formats   the file formats (io, npzfile)
  scene     the world description: catalogue, objects, meshes, scene files
  geometry  ERG's geometry (erg/)
  physics   the simulator and the execution of grasps (sim/, execute, cluster)
  images    rendering and stereo vision (vision/)
  ivc       IVC's stages (ivc/)
  ranking   the learned hypothesis order (reflex/)
  report    tables, plots, pictures, grasp datasets (report/)
  pipelines the one place where names become objects and stages are ordered (pipelines/)
  commands  the command line (commands/, cli)
  api       the public API (mjxgrasp/__init__.py; as a target it is skipped: every import of
            a submodule runs it anyway)
  scripts   experiments/, benchmarks/
"""

from __future__ import annotations

import ast
import pathlib
import shutil
import textwrap

import pytest

from tests.helpers import ROOT

TREES = ("mjxgrasp", "experiments", "benchmarks")

LAYERS = {
    "mjxgrasp": "api",
    "mjxgrasp.types": "base", "mjxgrasp.errors": "base", "mjxgrasp.config": "base",
    "mjxgrasp.frames": "base", "mjxgrasp.results": "base", "mjxgrasp.rig": "base",
    "mjxgrasp.log": "base", "mjxgrasp.stats": "base",
    "mjxgrasp.io": "formats", "mjxgrasp.npzfile": "formats",
    "mjxgrasp.scene": "scene",
    "mjxgrasp.erg": "geometry",
    "mjxgrasp.sim": "physics", "mjxgrasp.execute": "physics", "mjxgrasp.cluster": "physics",
    "mjxgrasp.vision": "images",
    "mjxgrasp.ivc": "ivc",
    "mjxgrasp.reflex": "ranking",
    "mjxgrasp.report": "report",
    "mjxgrasp.pipelines": "pipelines",
    "mjxgrasp.commands": "commands", "mjxgrasp.cli": "commands",
    "experiments": "scripts", "benchmarks": "scripts",
}

STAGES = {"base", "formats", "scene", "geometry", "physics", "images", "ivc", "ranking",
          "report"}
ABOVE_STAGES = {"pipelines", "commands", "scripts", "api"}
# layer -> the layers it must never import (the rules of issue 26)
FORBIDDEN = {
    **{stage: ABOVE_STAGES for stage in STAGES},
    "base": STAGES - {"base"} | ABOVE_STAGES,
    "formats": STAGES - {"base", "formats"} | ABOVE_STAGES,
    "scene": {"physics", "images", "geometry", "ivc", "ranking", "report"} | ABOVE_STAGES,
    "geometry": {"physics", "images", "formats", "scene", "ivc", "ranking", "report"}
                | ABOVE_STAGES,
    "physics": {"images", "geometry", "ivc", "ranking", "report"} | ABOVE_STAGES,
    "images": {"physics", "geometry", "ivc", "ranking", "report"} | ABOVE_STAGES,
    "pipelines": {"commands", "scripts", "api"},
    "scripts": {"commands"},
}


def layer_of(module: str) -> str | None:
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        if ".".join(parts[:n]) in LAYERS:
            return LAYERS[".".join(parts[:n])]
    return None


def _module_name(root: pathlib.Path, path: pathlib.Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules(root: pathlib.Path) -> dict[str, pathlib.Path]:
    return {_module_name(root, p): p for tree in TREES for p in sorted((root / tree).rglob("*.py"))}


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def imports(root: pathlib.Path = ROOT) -> list[tuple[str, str, bool, int]]:
    """(importer, imported module, module-level?, line) for every project import under
    `root`: `from a import b` names the module a.b when it exists, else a."""
    modules = _modules(root)
    out = []

    def resolve(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    for mod, path in modules.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]

        def visit(node, top: bool):
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                    visit(child, False)
                    continue
                if isinstance(child, ast.If) and _is_type_checking(child):
                    visit(child, False)
                    continue
                targets = []
                if isinstance(child, ast.Import):
                    targets = [a.name for a in child.names]
                elif isinstance(child, ast.ImportFrom):
                    if child.level:
                        base = package.split(".")[: len(package.split(".")) - child.level + 1]
                        head = ".".join(base + ([child.module] if child.module else []))
                    else:
                        head = child.module or ""
                    targets = [f"{head}.{a.name}" for a in child.names]
                for t in targets:
                    hit = resolve(t)
                    if hit is not None and hit != mod:
                        out.append((mod, hit, top, child.lineno))
                visit(child, top)

        visit(ast.parse(path.read_text(), str(path)), True)
    return out


def violations(root: pathlib.Path = ROOT) -> list[str]:
    bad = []
    for a, b, _, line in imports(root):
        la, lb = layer_of(a), layer_of(b)
        if la is None or lb is None:
            bad.append(f"{a}:{line} -> {b}: module without a layer (add it to LAYERS)")
        elif b != "mjxgrasp" and lb in FORBIDDEN.get(la, ()):
            bad.append(f"{a}:{line} ({la}) imports {b} ({lb})")
    return bad


def cycles(edges) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    graph: dict[str, set] = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set())
    index, low, stack, on, out = {}, {}, [], set(), []

    def strong(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                strong(w)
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

    import sys

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10000))
    try:
        for v in list(graph):
            if v not in index:
                strong(v)
    finally:
        sys.setrecursionlimit(limit)
    return out


# ---------------------------------------------------------------- the tree as it is

def test_every_module_has_a_layer():
    missing = sorted(m for m in _modules(ROOT) if layer_of(m) is None)
    assert not missing


def test_the_tree_keeps_the_contract():
    found = imports()
    assert len(found) > 500  # every import was read, function-local ones included
    assert any(not top for *_, top, _ in [(a, b, t, n) for a, b, t, n in found])
    bad = violations()
    assert not bad, "\n".join(bad)


def test_no_import_cycle():
    """No cycle among the modules, over every import (a function-local import is a
    dependence too), the package root (imported by every submodule import) aside."""
    edges = [(a, b) for a, b, _, _ in imports() if b != "mjxgrasp"]
    found = cycles(edges)
    assert not found, found


# ---------------------------------------------------------------- the check itself

def _copy(tmp_path) -> pathlib.Path:
    root = tmp_path / "tree"
    for tree in TREES:
        shutil.copytree(ROOT / tree, root / tree,
                        ignore=shutil.ignore_patterns("__pycache__", "data", "*.npz", "*.csv"))
    return root


@pytest.mark.parametrize("module, planted, rule", [
    ("mjxgrasp/erg/relations.py",
     "def _planted():\n    from mjxgrasp.pipelines import erg\n", "(geometry) imports"),
    ("mjxgrasp/sim/gripper.py",
     "def _planted():\n    from ..pipelines import reflex\n", "(physics) imports"),
    ("mjxgrasp/erg/egas.py", "import mjxgrasp.sim.model\n", "(geometry) imports"),
    ("mjxgrasp/sim/outcomes.py",
     "def _planted():\n    from mjxgrasp.vision import render\n", "(physics) imports"),
    ("mjxgrasp/scene/objects.py",
     "def _planted():\n    from mjxgrasp.sim import model\n", "(scene) imports"),
    ("experiments/reflex.py",
     "def _planted():\n    from mjxgrasp.commands import _common\n", "(scripts) imports"),
])
def test_a_planted_import_breaks_the_contract(tmp_path, module, planted, rule):
    """A stage that imports a pipeline (function-local, relative or not), geometry importing
    physics, physics importing images, a script importing the command line: each is found."""
    root = _copy(tmp_path)
    assert violations(root) == []
    path = root / module
    path.write_text(path.read_text() + "\n\n" + textwrap.dedent(planted))
    bad = violations(root)
    assert len(bad) == 1 and rule in bad[0] and module.replace("/", ".")[:-3] in bad[0], bad


def test_a_planted_cycle_is_found(tmp_path):
    root = _copy(tmp_path)
    path = root / "mjxgrasp/types.py"
    path.write_text(path.read_text() + "\n\ndef _planted():\n    from mjxgrasp import frames\n")
    edges = [(a, b) for a, b, _, _ in imports(root) if b != "mjxgrasp"]
    assert any({"mjxgrasp.types", "mjxgrasp.frames"} <= set(c) for c in cycles(edges))
