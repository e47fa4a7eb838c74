"""Layout of the comparison.stability package: imports at module level only, no Mitsuba on import."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import comparison.stability

PACKAGE = Path(comparison.stability.__file__).parent


def _function_local_imports(path: Path) -> list[str]:
    """'file:line' of every import statement inside a function or method body of ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for inner in ast.walk(node):
                if isinstance(inner, (ast.Import, ast.ImportFrom)):
                    found.append(f"{path.name}:{inner.lineno}")
    return found


def test_no_function_local_imports():
    modules = sorted(PACKAGE.glob("*.py"))
    assert len(modules) >= 10  # the package, not a single file
    local = [hit for module in modules for hit in _function_local_imports(module)]
    assert local == [], f"imports inside functions: {local}"


def test_import_does_not_load_mitsuba_or_matplotlib():
    # A fresh interpreter: this test process may already have imported Mitsuba elsewhere.
    code = (
        "import sys, comparison.stability\n"
        "loaded = [m for m in ('mitsuba', 'drjit', 'matplotlib') if m in sys.modules]\n"
        "assert not loaded, loaded\n"
    )
    env = {**os.environ, "PYTHONPATH": str(PACKAGE.parent.parent)}
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert result.returncode == 0, result.stderr


def test_public_names_are_exported():
    for name in comparison.stability.__all__:
        assert hasattr(comparison.stability, name), name
    assert set(comparison.stability.EMPIRICAL_SWEEPS) == {
        "shininess",
        "distance",
        "grazing_light",
        "grazing_view",
        "tessellation",
        "robustness",
        "sliver",
        "far_vertex",
        "shadow_bias",
        "shadow_resolution",
        "shadow_grazing",
    }
