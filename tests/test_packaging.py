"""A wheel of the project, installed with its ``[report]`` extra into an empty venv outside the
checkout, renders a built-in scene by name and runs the quick report (issue 9, item 7).

Slow (it builds a wheel and installs the report's dependencies; pip's cache makes repeats fast) and
needs the package index. Everything runs from a directory outside the checkout, with PYTHONPATH
cleared, so only the installed wheel can be imported.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = [pytest.mark.slow, pytest.mark.mitsuba]


def _run(args: list[str | Path], cwd: Path, env: dict[str, str], timeout: float) -> str:
    done = subprocess.run(
        [str(a) for a in args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )
    assert done.returncode == 0, (
        f"{args} failed ({done.returncode}):\n{done.stdout[-4000:]}\n{done.stderr[-4000:]}"
    )
    return done.stdout


def test_wheel_in_fresh_venv_renders_and_reports_outside_checkout(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, ROOT], tmp_path, env, 600)
    (wheel,) = dist.glob("localillum-*.whl")

    venv.EnvBuilder(with_pip=True, clear=True).create(tmp_path / "venv")
    bindir = tmp_path / "venv" / ("Scripts" if os.name == "nt" else "bin")
    python = bindir / "python"
    _run(
        [python, "-m", "pip", "install", "-q", "--disable-pip-version-check", f"{wheel}[report]"],
        tmp_path,
        env,
        1800,
    )

    work = tmp_path / "elsewhere"
    work.mkdir()
    venv_env = {**env, "PATH": os.pathsep.join([str(bindir), env.get("PATH", "")])}
    # The installed package, not the checkout: its files live in the venv.
    probe = (
        "import localillum, localillum.scenes as s; print(localillum.__file__)\n"
        "print(s.path('lambert_sphere'))"
    )
    where = _run([python, "-c", probe], work, venv_env, 120).split()
    assert all(str(tmp_path / "venv") in w and str(ROOT) not in w for w in where), where

    cli = bindir / "localillum"
    _run(
        [cli, "render", "lambert_sphere", "-o", "x.exr", "--width", "64", "--height", "48"],
        work,
        venv_env,
        300,
    )
    check = (
        "import json, numpy as np; from localillum.imageio import read_exr;"
        "c, h = read_exr('x.exr'); rgb = c['RGB'];"
        "print(json.dumps([list(rgb.shape), bool(np.isfinite(rgb).all()), float(rgb.max())]))"
    )
    header = _run([python, "-c", check], work, venv_env, 120)
    shape, finite, peak = json.loads(header.strip().splitlines()[-1])
    assert shape == [48, 64, 3] and finite and peak > 0
    assert (work / "x.png").stat().st_size > 0

    _run(
        [cli, "report", "--quick", "--scenes", "lambert_sphere", "--out", "R", "--cache", tmp_path / "cache"],
        work,
        venv_env,
        1200,
    )
    index = (work / "R" / "index.html").read_text(encoding="utf-8")
    assert index.lstrip().lower().startswith("<!doctype html") and "lambert_sphere" in index
    assert index.rstrip().lower().endswith("</html>")
    summary = json.loads((work / "R" / "index.json").read_text(encoding="utf-8"))
    assert "lambert_sphere" in json.dumps(summary)
