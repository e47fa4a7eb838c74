"""Shared fixtures and automatic markers for the test suite.

Markers (registered in pyproject.toml): ``mitsuba``, ``opengl``, ``browser``, ``slow``. The first
three are applied here from what a test module imports (read from its syntax tree, not grepped), so
``-m "not mitsuba"`` deselects every test that can load Mitsuba; ``slow`` is set by the tests
themselves. Test helpers shared by several modules live in ``tests/support/``.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

from localillum import scenes

ROOT = Path(__file__).resolve().parents[1]
EXTERNAL = ROOT.parent / "shared" / "external"

# Marker -> imported modules (a name or a dotted prefix) that make a test module need it.
# comparison.report (the runs of a scene, the Stability page, the studies), comparison.stability
# (its noise ladder) and the command line render Mitsuba references.
_IMPORT_MARKERS: dict[str, tuple[str, ...]] = {
    "mitsuba": (
        "mitsuba",
        "drjit",
        "reference",
        "comparison.report",
        "comparison.stability",
        "localillum_cli",
    ),
    "opengl": ("OpenGL", "peers"),
    "browser": ("support.browser",),  # the report tests that drive Chromium
}


@functools.cache
def _imported_modules(path: Path) -> frozenset[str]:
    """Every module a Python file imports anywhere (function-local imports included)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return frozenset(names)


@functools.cache
def _mentions_chromium(path: Path) -> bool:
    """True if a string literal of the module names the Chromium executable."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return any(
        isinstance(node, ast.Constant)
        and isinstance(node.value, str)
        and node.value.rsplit("/", 1)[-1] in ("chromium", "chromium-browser")
        for node in ast.walk(tree)
    )


def _needs(imported: frozenset[str], prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for name in imported for p in prefixes)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        path = Path(str(item.path))
        if path.suffix != ".py":
            continue
        imported = _imported_modules(path)
        for marker, prefixes in _IMPORT_MARKERS.items():
            if _needs(imported, prefixes):
                item.add_marker(getattr(pytest.mark, marker))
        if _mentions_chromium(path):
            item.add_marker(pytest.mark.browser)


@pytest.fixture(scope="session")
def root_dir() -> Path:
    """The repository root."""
    return ROOT


@pytest.fixture(scope="session")
def scenes_dir() -> Path:
    """The built-in scenes' folder (the one ``localillum.scenes`` serves)."""
    return scenes.directory()


@pytest.fixture(scope="session")
def external_dir() -> Path:
    """../shared/external (real external meshes and scenes); skips where a fresh clone lacks it."""
    if not EXTERNAL.is_dir():
        pytest.skip("../shared/external is not present (fresh clone)")
    return EXTERNAL


@pytest.fixture
def tmp_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty reference cache directory for one test (``LOCALILLUM_CACHE`` points at it)."""
    cache = tmp_path / "reference-cache"
    cache.mkdir()
    monkeypatch.setenv("LOCALILLUM_CACHE", str(cache))
    return cache
