"""``localillum lab`` on the command line: bad options and scenes exit 2 with one line, the server
listens on 127.0.0.1 by default, prints its URL, serves the page, and stops on SIGTERM (exit 130)."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

pytest.importorskip("tornado")

ROOT = Path(__file__).resolve().parents[2]


def _lab(*args: str, cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    command = [
        sys.executable,
        "-m",
        "localillum_cli",
        "lab",
        "--no-reference",
        "--snapshots",
        str(cwd / "s"),
        *args,
    ]
    return subprocess.Popen(
        command, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--size", "5"], "--size: expected an integer in [16, 512], got 5"),
        (["--port", "70000"], "--port: expected 0..65535"),
        (["missing.toml"], "missing.toml"),
        (["no_such_scene"], "no such scene file"),
    ],
)
def test_bad_options_exit_2_with_one_line(tmp_path: Path, args: list[str], message: str) -> None:
    process = _lab("--port", "0", *args, cwd=tmp_path)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 2, (out, err)
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_a_taken_port_is_an_input_error(tmp_path: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        process = _lab("--port", str(port), cwd=tmp_path)
        out, err = process.communicate(timeout=120)
    assert process.returncode == 2 and "cannot listen on 127.0.0.1" in err, (out, err)


def test_serves_on_localhost_and_stops_on_sigterm(tmp_path: Path) -> None:
    scene = tmp_path / "mine.toml"
    scene.write_text(
        (ROOT / "scenes" / "lambert_sphere.toml").read_text().replace('"lambert_sphere"', '"mine"')
    )
    process = _lab("--port", "0", str(scene), cwd=tmp_path)
    try:
        line = process.stdout.readline() if process.stdout else ""
        found = re.fullmatch(
            r"localillum lab: serving (http://127\.0\.0\.1:(\d+)/lab/)  \(Ctrl-C to stop\)\n", line
        )
        assert found, line
        with urllib.request.urlopen(found.group(1), timeout=30) as page:
            html = page.read().decode()
        assert "localillum lab" in html and "../viewer.js" in html
        with urllib.request.urlopen(found.group(1).replace("/lab/", "/viewer.js"), timeout=30) as script:
            assert b"LocalillumViewer" in script.read()  # the report's own viewer, served
    finally:
        process.send_signal(signal.SIGTERM)
        _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err


def test_the_server_binds_to_the_loopback_address_by_default(tmp_path: Path) -> None:
    import asyncio

    from lab.engine import LabEngine
    from lab.server import LabServer
    from lab.state import SceneLibrary

    engine = LabEngine(
        SceneLibrary(builtins=False, files=[ROOT / "scenes" / "lambert_sphere.toml"]),
        cache_dir=None,
        snapshot_dir=tmp_path,
        reference=False,
    )

    async def bound() -> list[str]:
        server = LabServer(engine, port=0)
        try:
            return [s.getsockname()[0] for s in server.sockets]
        finally:
            server.stop()

    try:
        assert asyncio.run(bound()) == ["127.0.0.1"]
    finally:
        engine.close()
