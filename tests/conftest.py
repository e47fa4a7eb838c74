"""Shared fixtures and automatic markers for the test suite.

Markers (registered in pyproject.toml): ``mitsuba``, ``opengl``, ``browser``, ``slow``. The first
three are applied here from what a test module imports (read from its syntax tree, not grepped), so
``-m "not mitsuba"`` deselects every test that can load Mitsuba; ``slow`` is set by the tests
themselves. Test helpers shared by several modules live in ``tests/support/``.

Tests write only inside their temporary folders: for the whole session ``LOCALILLUM_CACHE`` (the
reference, radiosity and report cache, inherited by subprocesses) points into pytest's temporary
folder, and the session fails if anything under the user's default cache
(``~/.cache/localillum``) was created, changed or removed meanwhile (:func:`pytest_sessionfinish`).
"""

from __future__ import annotations

import ast
import functools
import os
import shutil
import tempfile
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


USER_CACHE = Path.home() / ".cache" / "localillum"


def _tree(root: Path) -> dict[str, tuple[int, int]]:
    """Relative path -> (size, mtime_ns) of every file under ``root`` (empty if it is absent)."""
    if not root.is_dir():
        return {}
    out = {}
    for path in root.rglob("*"):
        try:
            stat = path.stat()
        except OSError:
            continue
        out[str(path.relative_to(root))] = (stat.st_size, stat.st_mtime_ns)
    return out


def pytest_sessionstart(session: pytest.Session) -> None:
    # The session's own cache, before any test module is imported or any test runs.
    cache = Path(tempfile.mkdtemp(prefix="localillum-test-cache-"))
    session.config.stash[_CACHE] = cache
    session.config.stash[_PREVIOUS] = os.environ.get("LOCALILLUM_CACHE")
    session.config.stash[_BEFORE] = _tree(USER_CACHE)
    os.environ["LOCALILLUM_CACHE"] = str(cache)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    cache = session.config.stash.get(_CACHE, None)
    if cache is not None:
        shutil.rmtree(cache, ignore_errors=True)
    previous = session.config.stash.get(_PREVIOUS, None)
    if previous is None:
        os.environ.pop("LOCALILLUM_CACHE", None)
    else:
        os.environ["LOCALILLUM_CACHE"] = previous
    before = session.config.stash.get(_BEFORE, None)
    if before is None:
        return
    after = _tree(USER_CACHE)
    changed = sorted(
        set(before) ^ set(after) | {k for k in before.keys() & after.keys() if before[k] != after[k]}
    )
    if changed:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        message = f"tests wrote into the user's cache {USER_CACHE}: {changed[:10]}"
        if reporter is not None:
            reporter.write_line(f"ERROR: {message}", red=True)


_CACHE = pytest.StashKey[Path]()
_PREVIOUS = pytest.StashKey[str | None]()
_BEFORE = pytest.StashKey[dict[str, tuple[int, int]]]()
