"""Issue 23, the probe families of ``localillum compare`` and of the ``report`` / ``render``
options (``tests/support/import_probes.py``, also run by ``tools/probe_safety.py``): each ends
in exit 2 with one line naming the file, key or option, destroys nothing and never passes
silently."""

from __future__ import annotations

from pathlib import Path

import pytest

from localillum_cli.main import main
from tests.support.import_probes import judge
from tests.support.input_probes import compare_inputs, report_options
from tests.support.probes import snapshot


def _run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exit_info:  # argparse usage errors
        return int(exit_info.code or 0)


@pytest.mark.parametrize("case", compare_inputs() + report_options(), ids=lambda c: c.name)
def test_input_probe(case, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch) -> None:
    monkeypatch.setenv("LOCALILLUM_CACHE", str(tmp_path / "cache"))
    argv = case.setup(tmp_path)
    before = snapshot(tmp_path)
    code = _run(argv)
    captured = capsys.readouterr()
    verdict = judge(case, tmp_path, before, code, captured.out, captured.err)
    assert verdict.ok, (verdict, captured.err[-1500:])


def test_truncated_exr_keeps_the_librarys_messages_off_stdout(tmp_path: Path, capfd) -> None:
    # Before: the OpenEXR binding printed "Warning: Exception raised reading pixel data" on stdout
    # and its C library a chunk error on stderr, and the error said "has 0 parts".
    case = next(c for c in compare_inputs() if c.name == "reference_truncated")
    assert _run(case.setup(tmp_path)) == 2
    out, err = capfd.readouterr()
    assert out == "" and "0 parts" not in err
    assert len(err.strip().splitlines()) == 1 and "EXR_ERR" in err  # the library's reason, in our line
