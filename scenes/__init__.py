"""The built-in scenes as a package resource: ``localillum.scenes``.

This folder (the repository's ``scenes/``) is installed as the subpackage ``localillum.scenes``
(``[tool.setuptools.package-dir]`` in pyproject.toml; in a source checkout ``localillum/scenes`` is a
link to it), so an installed ``localillum`` finds its scenes outside the checkout. The scene files
are plain TOML read by :func:`localillum.scene.load_scene`; ``README.md`` here describes each one.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["directory", "names", "path"]


def directory() -> Path:
    """The folder holding the built-in ``*.toml`` scene files (a real directory on disk)."""
    # Installed wheels and source checkouts both unpack this package as files, so the traversable
    # is a real path; refuse anything else (a zip import) instead of handing out a broken path.
    root = resources.files(__name__)
    candidate = Path(str(root))
    if not candidate.is_dir():
        raise RuntimeError(f"localillum.scenes: {root!r} is not a directory on disk (zipped install?)")
    return candidate


def names() -> list[str]:
    """Names of the built-in scenes (file stems), sorted."""
    return sorted(p.stem for p in directory().glob("*.toml"))


def path(name: str) -> Path:
    """Path of the built-in scene ``name`` (without ``.toml``); FileNotFoundError naming the known ones."""
    candidate = directory() / f"{name}.toml"
    if not candidate.is_file():
        raise FileNotFoundError(f"no built-in scene {name!r} in {directory()} (known: {', '.join(names())})")
    return candidate
