"""Re-run the probe families of issue 16 and print their counts.

    PYTHONPATH=. python3 tools/probe_safety.py [--random N] [--timeout S] [--seed K]

- malformed inputs (``tests/support/probes.malformed_inputs``): clear errors (exit 1/2 with one line,
  no traceback) vs tracebacks, and how many were accepted (exit 0, an image written);
- careless CLI uses (``careless_outputs``): destructive exits (a pre-existing file changed);
- random valid scenes through ``localillum reference`` (``random_scene``, integrators direct and gi,
  4 spp): finished, clear errors, tracebacks and hangs (still running after ``--timeout`` seconds).

Each probe runs the real command line in a subprocess, in its own temporary folder.
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.support.probes import careless_outputs, malformed_inputs, random_scene, snapshot  # noqa: E402


def _command(argv: list[str], timeout: float) -> tuple[int | None, str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    try:
        result = subprocess.run(
            [sys.executable, "-m", "localillum_cli", *argv],
            capture_output=True,
            text=True,
            cwd=ROOT,
            env=env,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return None, ""
    return result.returncode, result.stderr


def _clear(code: int | None, err: str) -> bool:
    lines = [line for line in err.strip().splitlines() if line]
    return code in (1, 2) and len(lines) == 1 and "Traceback" not in err and "internal error" not in err


def malformed(timeout: float) -> dict[str, int]:
    counts = {"probes": 0, "clear errors": 0, "accepted (image)": 0, "tracebacks or unclear": 0}
    for probe in malformed_inputs():
        with tempfile.TemporaryDirectory() as folder:
            code, err = _command(probe.setup(Path(folder)), timeout)
        counts["probes"] += 1
        if code == 0:
            counts["accepted (image)"] += 1
        elif _clear(code, err):
            counts["clear errors"] += 1
        else:
            counts["tracebacks or unclear"] += 1
            print(f"  unclear: {probe.name}: exit {code}: {err.strip()[-300:]}", file=sys.stderr)
    return counts


def careless(timeout: float) -> dict[str, int]:
    counts = {"probes": 0, "destructive exits": 0, "refused": 0}
    for probe in careless_outputs():
        with tempfile.TemporaryDirectory() as folder:
            argv = probe.setup(Path(folder))
            before = snapshot(Path(folder))
            code, _ = _command(argv, timeout)
            after = snapshot(Path(folder))
        counts["probes"] += 1
        if {k: v for k, v in after.items() if k in before} != before:
            counts["destructive exits"] += 1
            print(f"  destructive: {probe.name} (exit {code})", file=sys.stderr)
        elif code:
            counts["refused"] += 1
    return counts


def references(count: int, timeout: float, seed: int) -> dict[str, int]:
    counts = {"renders": 0, "finished": 0, "clear errors": 0, "tracebacks": 0, "hangs": 0}
    rng = random.Random(seed)
    for index in range(count):
        text = random_scene(rng)
        integrator = ("direct", "gi")[index % 2]
        with tempfile.TemporaryDirectory() as folder:
            scene = Path(folder) / f"random_{index}.toml"
            scene.write_text(text)
            code, err = _command(
                [
                    "reference",
                    str(scene),
                    "--integrator",
                    integrator,
                    "--spp",
                    "4",
                    "--cache",
                    str(Path(folder) / "cache"),
                    "-o",
                    str(Path(folder) / "r.exr"),
                ],
                timeout,
            )
        counts["renders"] += 1
        if code is None:
            counts["hangs"] += 1
            print(f"  hang: scene {index} ({integrator}):\n{text}", file=sys.stderr)
        elif code == 0:
            counts["finished"] += 1
        elif _clear(code, err):
            counts["clear errors"] += 1
        else:
            counts["tracebacks"] += 1
            print(f"  traceback: scene {index}: {err.strip()[-400:]}", file=sys.stderr)
    return counts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=30, help="random scenes through `reference` (0: skip)")
    parser.add_argument(
        "--timeout", type=float, default=120.0, help="seconds before a probe counts as a hang"
    )
    parser.add_argument("--seed", type=int, default=16)
    args = parser.parse_args()
    print("malformed inputs:", malformed(args.timeout))
    print("careless CLI uses:", careless(args.timeout))
    if args.random:
        print("random scenes through reference:", references(args.random, args.timeout, args.seed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
