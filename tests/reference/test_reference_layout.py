"""Structure of the ``reference`` package: imports one way, Mitsuba loaded only on purpose, every
project plugin registered by the one entry point."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "reference"


def _modules() -> dict[str, ast.Module]:
    """Dotted name -> parsed source of every module of the package."""
    modules = {}
    for path in sorted(PACKAGE.glob("*.py")):
        name = "reference" if path.stem == "__init__" else f"reference.{path.stem}"
        modules[name] = ast.parse(path.read_text(), filename=str(path))
    return modules


def _run(code: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )


def test_importing_every_reference_module_does_not_import_mitsuba():
    names = [*sorted(_modules()), "localillum.radiometry"]
    code = (
        "import importlib, sys\n"
        f"for name in {names!r}:\n"
        "    importlib.import_module(name)\n"
        "loaded = sorted(m for m in ('mitsuba', 'drjit') if m in sys.modules)\n"
        "assert not loaded, loaded\n"
    )
    proc = _run(code)
    assert proc.returncode == 0, proc.stderr[-2000:]


def _imported_reference_modules(tree: ast.Module, known: set[str]) -> set[str]:
    """Modules of the package that ``tree`` imports anywhere (module level or inside functions)."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names if alias.name in known)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module in known:
            # ``from reference import cache`` imports the submodule reference.cache.
            subs = {f"{node.module}.{alias.name}" for alias in node.names} & known
            found.update(subs or {node.module})
    return found


def test_reference_modules_import_each_other_without_cycles():
    modules = _modules()
    known = set(modules)
    graph = {name: _imported_reference_modules(tree, known) - {name} for name, tree in modules.items()}
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(name: str, path: list[str]) -> None:
        state[name] = 1
        for target in sorted(graph[name]):
            assert state.get(target) != 1, f"import cycle: {' -> '.join([*path, name, target])}"
            if target not in state:
                visit(target, [*path, name])
        state[name] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [])
    # The dependency the cycle used to run through goes one way now.
    assert "reference.render" not in graph["reference.cache"]
    assert {"reference.result", "reference.mapping"} <= graph["reference.cache"] | graph["reference.result"]


def test_function_local_imports_are_only_lazy_loads_of_optional_dependencies():
    offenders = []
    for name, tree in _modules().items():
        lines = (
            (PACKAGE / ("__init__.py" if name == "reference" else f"{name.split('.')[1]}.py"))
            .read_text()
            .splitlines()
        )
        for function in ast.walk(tree):
            if not isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(function):
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    line = lines[node.lineno - 1]
                    if "# lazy:" not in line:
                        offenders.append(f"{name}:{node.lineno}: {line.strip()}")
                    else:
                        imported = (
                            [a.name for a in node.names]
                            if isinstance(node, ast.Import)
                            else [node.module or ""]
                        )
                        assert all(m.split(".")[0] in ("mitsuba", "drjit") for m in imported), line
    assert not offenders, "function-local imports without a '# lazy:' reason:\n" + "\n".join(offenders)


def test_register_plugins_registers_the_warn_spot_emitter_in_a_fresh_variant():
    # A fresh interpreter: nothing registered the emitter before register_plugins.
    code = (
        "import reference\n"
        "from reference.variant import import_mitsuba\n"
        "mi = import_mitsuba('scalar_rgb')\n"
        "reference.register_plugins(mi)\n"
        "emitter = mi.load_dict({'type': 'localillum_warn_spot', 'intensity': [1.0, 2.0, 3.0],\n"
        "                        'cutoff_angle': 30.0, 'exponent': 4.0})\n"
        "assert 'WarnSpot' in str(emitter), str(emitter)\n"
        "for name in ('localillum_phong', 'localillum_blinn'):\n"
        "    mi.load_dict({'type': name})\n"
        "mi.load_dict({'type': 'unshadowed'})\n"
        "print('ok')\n"
    )
    proc = _run(code)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("ok"), proc.stderr[-2000:]
