"""``docs/lab.ipynb`` (the lab's controls as widgets) executed with a real Jupyter kernel."""

from __future__ import annotations

import os
from pathlib import Path

import nbclient
import nbformat
import pytest

pytest.importorskip("ipywidgets")
pytest.importorskip("mitsuba")

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "docs" / "lab.ipynb"


@pytest.mark.slow
def test_lab_notebook_runs_with_its_widgets(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    # The kernel is a subprocess: it finds this checkout's packages through PYTHONPATH.
    monkeypatch.setenv("PYTHONPATH", str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    monkeypatch.setenv("LOCALILLUM_CACHE", str(tmp_path / "cache"))
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        notebook, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOK.parent)}}
    )
    client.execute()  # raises CellExecutionError on any failing cell
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    # The widget panel was displayed (a widget view, not a repr string).
    views = [o for o in outputs if "application/vnd.jupyter.widget-view+json" in o.get("data", {})]
    assert len(views) == 1
    printed = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    print(printed)
    assert "API relMSE" in printed and ": equal" in printed
    assert "(64 spp)" in printed and "Phong: relMSE" in printed
