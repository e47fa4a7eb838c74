"""Issue 16, problem 4: every malformed input ends in a clear error (exit 1 or 2, one line naming
the file, key or option), never a traceback; SIGINT/SIGTERM exit 130 leaving no temporary file.

The probes are those of ``tests/support/probes.py`` (also run by ``tools/probe_safety.py``).
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from localillum_cli.main import main
from tests.support.probes import careless_outputs, malformed_inputs, snapshot
from tests.support.processes import wait_for_line

ROOT = Path(__file__).resolve().parents[2]


def _run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exit_info:  # argparse usage errors
        return int(exit_info.code or 0)


@pytest.mark.parametrize("probe", malformed_inputs(), ids=lambda p: p.name)
def test_problem4_malformed_input_gives_one_clear_line(probe, tmp_path: Path, capsys) -> None:
    argv = probe.setup(tmp_path)
    code = _run(argv)
    err = capsys.readouterr().err
    assert code in probe.expect, err
    assert "Traceback" not in err and "internal error" not in err
    if code:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "error" in lines[0], err
        assert not (tmp_path / "out.exr").exists()  # nothing half written


@pytest.mark.parametrize("probe", careless_outputs(), ids=lambda p: p.name)
def test_problem1_careless_output_destroys_nothing(probe, tmp_path: Path, capsys) -> None:
    argv = probe.setup(tmp_path)
    before = snapshot(tmp_path)
    code = _run(argv)
    assert code in probe.expect, capsys.readouterr().err
    after = snapshot(tmp_path)
    assert {k: v for k, v in after.items() if k in before} == before


def test_problem4_debug_shows_the_traceback(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe")
    assert main(["--debug", "render", str(bad), "-o", str(tmp_path / "o.exr")]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_problem4_out_of_memory_is_a_runtime_failure(tmp_path: Path) -> None:
    # Under an address-space limit, a tessellation the machine cannot hold must end in exit 1 and
    # one line (before: a MemoryError traceback).
    scene = ROOT / "scenes" / "lambert_sphere.toml"
    code = (
        "import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30)); "
        "from localillum_cli.main import main; sys.exit(main(sys.argv[1:]))"
    )
    result = subprocess.run(
        [
            sys.executable,
            "-c",
            code,
            "render",
            str(scene),
            "-o",
            str(tmp_path / "o.exr"),
            "--tessellation",
            "20000",
            "--threads",
            "1",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert result.returncode == 1, result.stderr[-2000:]
    assert "out of memory" in result.stderr and "Traceback" not in result.stderr
    assert list(tmp_path.iterdir()) == []


def _interrupt(tmp_path: Path, sig: signal.Signals) -> subprocess.CompletedProcess:
    # A render that runs long enough to be interrupted while working (large image, fine mesh).
    scene = ROOT / "scenes" / "lambert_sphere.toml"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "localillum_cli",
            "render",
            str(scene),
            "-o",
            str(tmp_path / "o.exr"),
            "--width",
            "1000",
            "--height",
            "1000",
            "--tessellation",
            "200",
            # 64 samples per pixel: 16 frames of 2^22 samples, many seconds on any machine, so the
            # signal always arrives during the render
            "--samples-per-pixel",
            "64",
            "--verbose",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Wait for the readiness line (the render has started), not a fixed delay.
    head = wait_for_line(process, "localillum render: rendering", timeout=120)
    process.send_signal(sig)
    out, err = process.communicate(timeout=120)
    return subprocess.CompletedProcess(process.args, process.returncode, out, head + err)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_problem4_signal_exits_130_without_traceback_or_temporary_file(tmp_path: Path, sig) -> None:
    result = _interrupt(tmp_path, sig)
    assert result.returncode == 130, result.stderr[-2000:]
    assert "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1].endswith("interrupted")
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []


def test_problem4_sigterm_during_a_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    # Before: SIGTERM during the EXR write left an empty hidden .tmp file (the default action
    # kills the process before the cleanup). With the command line's handler the signal raises,
    # the atomic write removes its temporary file and the command exits 130.
    code = (
        "import os, signal, sys, time\n"
        "from localillum_cli.main import _on_sigterm\n"
        "from localillum.imageio import atomic_write\n"
        "signal.signal(signal.SIGTERM, _on_sigterm)\n"
        "def write(tmp):\n"
        "    open(tmp, 'wb').write(b'partial')\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    time.sleep(30)\n"
        "try:\n"
        f"    atomic_write({str(tmp_path / 'o.exr')!r}, write)\n"
        "except KeyboardInterrupt:\n"
        "    sys.exit(130)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 130, result.stderr
    assert list(tmp_path.iterdir()) == []
