"""Re-run the probe families of issue 16 and print their counts.

    PYTHONPATH=. python3 tools/probe_safety.py [--random N] [--timeout S] [--seed K]

- malformed inputs (``tests/support/probes.malformed_inputs``): clear errors (exit 1/2 with one line,
  no traceback) vs tracebacks, and how many were accepted (exit 0, an image written);
- careless CLI uses (``careless_outputs``): destructive exits (a pre-existing file changed);
- random valid scenes through ``localillum reference`` (``random_scene``, integrators direct and gi,
  4 spp): finished, clear errors, tracebacks and hangs (still running after ``--timeout`` seconds).

- the families of issue 23 (``tests/support/import_probes``, ``input_probes``): import inputs and outputs, compare
  inputs, report options and tampered baselines, each counted as destructive exits, internal
  errors, silent passes and unclear outcomes (``--families`` only, ``--no-families`` to skip).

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

from tests.support.import_probes import import_inputs, import_outputs, judge  # noqa: E402
from tests.support.input_probes import baseline_inputs, compare_inputs, report_options  # noqa: E402
from tests.support.probes import careless_outputs, malformed_inputs, random_scene, snapshot  # noqa: E402


def _command(argv: list[str], timeout: float, cache: str | None = None) -> tuple[int | None, str]:
    code, _, err = _run(argv, timeout, cache)
    return code, err


#: The checkout whose command line the probes run (``--code``; default: this one).
CODE = [ROOT]


def _run(argv: list[str], timeout: float, cache: str | None = None) -> tuple[int | None, str, str]:
    env = dict(os.environ, PYTHONPATH=str(CODE[0]))
    if cache is not None:
        env["LOCALILLUM_CACHE"] = cache
    try:
        result = subprocess.run(
            [sys.executable, "-m", "localillum_cli", *argv],
            capture_output=True,
            text=True,
            cwd=CODE[0],
            env=env,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return None, "", ""
    return result.returncode, result.stdout, result.stderr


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


FAMILY_COLUMNS = ("probes", "as expected", "destructive exits", "internal errors", "silent passes", "unclear")


def families(timeout: float) -> dict[str, dict[str, int]]:
    """The issue-23 families: per family the counts of :data:`FAMILY_COLUMNS`."""
    table: dict[str, dict[str, int]] = {}
    for case in import_inputs() + import_outputs() + compare_inputs() + report_options():
        row = table.setdefault(case.family, dict.fromkeys(FAMILY_COLUMNS, 0))
        with tempfile.TemporaryDirectory() as name:
            folder = Path(name)
            argv = case.setup(folder)
            before = snapshot(folder)
            code, out, err = _run(argv, timeout, str(folder / "cache"))
            verdict = judge(case, folder, before, -1 if code is None else code, out, err)
        _count(row, case.name, verdict)
    with tempfile.TemporaryDirectory() as name:
        root = Path(name)
        scene = ROOT / "scenes" / "lambert_sphere.toml"
        common = ["report", "--quick", "--size", "24", "--scenes", str(scene), "--cache", str(root / "cache")]
        _run([*common, "--out", str(root / "first")], timeout * 10)
        for number, case in enumerate(baseline_inputs()):
            row = table.setdefault(case.family, dict.fromkeys(FAMILY_COLUMNS, 0))
            folder = root / f"case{number}"
            folder.mkdir()
            baseline = case.make(folder, root / "first")
            before = snapshot(baseline)
            code, _, err = _run([*common, "--out", str(folder / "out"), "--baseline", str(baseline)], timeout)
            errors = [line for line in err.splitlines() if "error" in line]
            destructive = snapshot(baseline) != before
            internal = "Traceback" in err or "internal error" in err or code not in (0, 1, 2, 130)
            silent = code == 0
            unclear = "" if code == case.expect else f"exit {code}, expected {case.expect}"
            if not unclear and not (folder / "out" / "index.html").is_file():
                unclear = "no index.html"
            if not unclear and code == 2 and (len(errors) != 1 or case.fragment not in errors[0]):
                unclear = f"not one line with {case.fragment!r}: {errors}"
            _count(row, case.name, _Verdict(destructive, internal, silent, unclear))
    return table


class _Verdict:
    def __init__(self, destructive: bool, internal: bool, silent: bool, unclear: str):
        self.destructive, self.internal, self.silent, self.unclear = destructive, internal, silent, unclear

    @property
    def ok(self) -> bool:
        return not (self.destructive or self.internal or self.silent or self.unclear)


def _count(row: dict[str, int], name: str, verdict: object) -> None:
    row["probes"] += 1
    row["as expected"] += bool(verdict.ok)  # type: ignore[attr-defined]
    row["destructive exits"] += bool(verdict.destructive)  # type: ignore[attr-defined]
    row["internal errors"] += bool(verdict.internal)  # type: ignore[attr-defined]
    row["silent passes"] += bool(verdict.silent)  # type: ignore[attr-defined]
    row["unclear"] += bool(verdict.unclear) and not verdict.ok  # type: ignore[attr-defined]
    if not verdict.ok:  # type: ignore[attr-defined]
        print(f"  {name}: {verdict.__dict__}", file=sys.stderr)


def _table(table: dict[str, dict[str, int]]) -> str:
    lines = ["| family | " + " | ".join(FAMILY_COLUMNS) + " |", "|---" * (len(FAMILY_COLUMNS) + 1) + "|"]
    for family, row in table.items():
        lines.append(f"| {family} | " + " | ".join(str(row[c]) for c in FAMILY_COLUMNS) + " |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=30, help="random scenes through `reference` (0: skip)")
    parser.add_argument(
        "--timeout", type=float, default=120.0, help="seconds before a probe counts as a hang"
    )
    parser.add_argument("--seed", type=int, default=16)
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--families", action="store_true", help="only the issue-23 families")
    which.add_argument("--no-families", action="store_true", help="skip the issue-23 families")
    parser.add_argument(
        "--code",
        type=Path,
        default=ROOT,
        help="the checkout whose command line is probed (e.g. an older one)",
    )
    args = parser.parse_args()
    CODE[0] = args.code.resolve()
    if not args.families:
        print("malformed inputs:", malformed(args.timeout))
        print("careless CLI uses:", careless(args.timeout))
        if args.random:
            print("random scenes through reference:", references(args.random, args.timeout, args.seed))
    if not args.no_families:
        print(_table(families(args.timeout)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
