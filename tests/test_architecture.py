"""Import direction (issue 9): packages import one way, the renderer never loads Mitsuba, and no
modules import each other (issue 24).

Four independent checks. (a) import-linter reads every import statement of every module (including
the lazy ones inside functions) and checks the contracts in pyproject.toml's ``[tool.importlinter]``:
``localillum_cli > lab > comparison > reference > localillum``, the layers of ``comparison``'s
subpackages, ``peers`` on ``localillum`` only, and ``localillum`` free of Mitsuba/drjit and the
report stack. (b) Each package is imported in a fresh interpreter and ``sys.modules`` is inspected
afterwards: what the import really loads, transitive third-party imports included, which a static
check of our own files cannot see. (c) The import graph of all five packages (grimp's, as
import-linter reads it) has no cycle. (d) Condensed to ``comparison``'s subpackages, the same graph
goes down the order of pyproject.toml's ``comparison`` layers, and those layers name every
subpackage there is (issue 24).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Top-level modules that must not be loaded by importing the key (a module or package).
HEAVY = ("mitsuba", "drjit", "matplotlib", "scipy", "skimage", "colour", "flip_evaluator")
FORBIDDEN_AFTER_IMPORT: dict[str, tuple[str, ...]] = {
    "localillum": ("reference", "comparison", "peers", "localillum_cli", "OpenGL", "tqdm", *HEAVY),
    "localillum.render": ("reference", "comparison", "peers", "localillum_cli", "OpenGL", "tqdm", *HEAVY),
    "localillum.scenes": ("reference", "comparison", "peers", "localillum_cli", *HEAVY),
    # peers: the OpenGL peer loads PyOpenGL, nothing from the physical side or the report.
    "peers": ("reference", "comparison", "localillum_cli", *HEAVY),
    # reference imports Mitsuba lazily (variant probing), so even it leaves mitsuba unloaded on import.
    "reference": ("comparison", "peers", "localillum_cli", "mitsuba", "drjit", "matplotlib"),
    "comparison": ("peers", "localillum_cli", "mitsuba", "drjit", "dask", "distributed"),
    # the default (in-process) report and the command line never load Dask (issue 15)
    "comparison.report.run": ("dask", "distributed"),
    "comparison.distributed.tasks": ("dask", "distributed"),
    "comparison.distributed.task_graph": ("dask", "distributed"),
    "localillum_cli.main": ("dask", "distributed", "tornado", "mitsuba", "drjit"),
    # the lab's package and its subcommand load nothing until a lab starts (issue 22)
    "lab": ("localillum_cli", "tornado", "mitsuba", "drjit", "comparison", "reference", "ipywidgets"),
    "lab.command": ("localillum_cli", "tornado", "mitsuba", "drjit", "comparison", "reference"),
}

_PROBE = (
    "import importlib, json, sys; importlib.import_module(sys.argv[1]); "
    "print(json.dumps(sorted(sys.modules)))"
)


def loaded_after_import(module: str) -> set[str]:
    """Top-level names in ``sys.modules`` of a fresh interpreter after ``import module``."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, module], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, f"import {module} failed:\n{done.stderr}"
    return {name.split(".")[0] for name in json.loads(done.stdout.strip().splitlines()[-1])}


@pytest.mark.parametrize("module", sorted(FORBIDDEN_AFTER_IMPORT))
def test_fresh_import_loads_nothing_from_above(module: str) -> None:
    loaded = loaded_after_import(module)
    assert module.split(".")[0] in loaded  # the probe really imported it
    wrong = sorted(loaded & set(FORBIDDEN_AFTER_IMPORT[module]))
    assert not wrong, f"`import {module}` loaded {wrong}"


def test_import_contracts_hold() -> None:
    """``lint-imports`` on pyproject.toml's contracts; its report is the failure message."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    code = (
        "import sys; from importlinter.cli import lint_imports; "
        "sys.exit(lint_imports(config_filename='pyproject.toml', no_cache=True, no_logo=True))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, f"import contracts broken:\n{done.stdout}\n{done.stderr}"
    assert "0 broken" in done.stdout and " kept" in done.stdout, done.stdout


PACKAGES = ("localillum", "reference", "comparison", "peers", "localillum_cli")

# Run in a fresh interpreter with this checkout first on the path (as the probe above), so the graph
# is this tree's: every import statement of every module, the lazy ones inside functions included,
# as import-linter's grimp reads them (only ``if TYPE_CHECKING:`` imports are left out).
_GRAPH = (
    "import json, sys, grimp; g = grimp.build_graph(*sys.argv[1:], cache_dir=None, "
    "exclude_type_checking_imports=True); "
    "print(json.dumps({m: sorted(g.find_modules_directly_imported_by(m)) for m in g.modules}))"
)


def strongly_connected(graph: dict[str, list[str]]) -> list[list[str]]:
    """The strongly connected components of ``graph`` (module -> modules it imports) with more than
    one module or a self-import: each is a set of modules that import each other (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    components: list[list[str]] = []

    def visit(module: str) -> None:
        index[module] = low[module] = len(index)
        stack.append(module)
        for imported in graph.get(module, ()):
            if imported not in index:
                visit(imported)
                low[module] = min(low[module], low[imported])
            elif imported in stack:
                low[module] = min(low[module], index[imported])
        if low[module] == index[module]:
            component = []
            while True:
                member = stack.pop()
                component.append(member)
                if member == module:
                    break
            if len(component) > 1 or module in graph.get(module, ()):
                components.append(sorted(component))

    for module in sorted(graph):
        if module not in index:
            visit(module)
    return components


def test_strongly_connected_finds_cycles_and_only_cycles() -> None:
    graph = {"a": ["b"], "b": ["c", "d"], "c": ["a"], "d": ["e"], "e": [], "f": ["f"], "g": ["e"]}
    assert sorted(strongly_connected(graph)) == [["a", "b", "c"], ["f"]]
    assert strongly_connected({"a": ["b"], "b": []}) == []


def import_graph(*packages: str) -> dict[str, list[str]]:
    """Module -> the project modules it imports, for ``packages`` (grimp, in a fresh interpreter)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run(
        [sys.executable, "-c", _GRAPH, *packages],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, f"import graph failed:\n{done.stderr}"
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_no_import_cycle_among_project_modules() -> None:
    """No two modules of the project import each other, directly or through others (issue 24):
    a cycle makes import order matter and hides which stage depends on which."""
    graph = import_graph(*PACKAGES)
    assert {module.split(".")[0] for module in graph} == set(PACKAGES)  # the graph is the project's
    assert len(graph) > 100
    cycles = strongly_connected(graph)
    assert not cycles, "modules that import each other:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def comparison_layers() -> list[set[str]]:
    """The layers of pyproject.toml's contract over ``comparison``'s subpackages, top first, each
    a set of the subpackages in it (``a | b``: independent)."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    (contract,) = [
        c for c in config["tool"]["importlinter"]["contracts"] if c.get("containers") == ["comparison"]
    ]
    assert contract["type"] == "layers" and contract.get("exhaustive") is True
    return [{name.strip() for name in layer.split("|")} for layer in contract["layers"]]


def subpackage_edges(graph: dict[str, list[str]], container: str) -> set[tuple[str, str]]:
    """(importer, imported) pairs of ``container``'s children (subpackage or module) that the
    module graph holds, each child standing for everything inside it."""
    edges = set()
    for module, imports in graph.items():
        for imported in imports:
            a, b = module.split("."), imported.split(".")
            if a[0] == b[0] == container and len(a) > 1 and len(b) > 1 and a[1] != b[1]:
                edges.add((a[1], b[1]))
    return edges


def test_subpackage_edges_condense_the_module_graph() -> None:
    graph = {
        "c": ["c.a.x"],
        "c.a.x": ["c.a.y", "c.b"],
        "c.a.y": [],
        "c.b": ["c.d.z"],
        "c.d.z": [],
        "e": ["c.b"],
    }
    assert subpackage_edges(graph, "c") == {("a", "b"), ("b", "d")}


def test_comparison_subpackages_import_down_their_layers() -> None:
    """Each subpackage of ``comparison`` imports only subpackages of lower layers (never one of its
    own layer: those are independent), the subpackage graph has no cycle, and the layers name
    every child of ``comparison`` (``ls comparison`` is the architecture: docs/architecture.md)."""
    layers = comparison_layers()
    rank = {name: depth for depth, layer in enumerate(layers) for name in layer}
    children = {
        p.stem if p.suffix == ".py" else p.name
        for p in (ROOT / "comparison").iterdir()
        if (p.suffix == ".py" and p.name != "__init__.py") or (p / "__init__.py").is_file()
    }
    assert set(rank) == children, f"layers {sorted(rank)} vs subpackages {sorted(children)}"
    edges = subpackage_edges(import_graph("comparison"), "comparison")
    assert len(edges) > 20  # the graph is comparison's
    # a strict order, so no cycle either
    upward = sorted(f"{a} -> {b}" for a, b in edges if rank[a] >= rank[b])
    assert not upward, "imports against the layers of comparison:\n" + "\n".join(upward)
