"""Issue 23, the probe families of ``localillum import`` (``tests/support/import_probes.py``, also
run by ``tools/probe_safety.py``): every hostile or careless input ends in its expected exit code
with one line naming the file and element, never destroys a file that existed before, leaves
nothing half written, and never passes silently (a drop or an approximation is always stated)."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("mitsuba")

from localillum_cli.main import main
from tests.support.import_probes import import_inputs, import_outputs, judge
from tests.support.probes import snapshot


def _run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exit_info:  # argparse usage errors
        return int(exit_info.code or 0)


@pytest.mark.parametrize("case", import_inputs() + import_outputs(), ids=lambda c: c.name)
def test_import_probe(case, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch) -> None:
    monkeypatch.setenv("LOCALILLUM_CACHE", str(tmp_path / "cache"))
    argv = case.setup(tmp_path)
    before = snapshot(tmp_path)
    code = _run(argv)
    captured = capsys.readouterr()
    verdict = judge(case, tmp_path, before, code, captured.out, captured.err)
    assert verdict.ok, (verdict, captured.err[-1500:], captured.out[-1500:])
