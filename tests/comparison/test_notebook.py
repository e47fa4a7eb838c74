"""``docs/example.ipynb`` executed with a real Jupyter kernel (nbclient + ipykernel), not just parsed."""

from __future__ import annotations

import os
from pathlib import Path

import nbclient
import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "docs" / "example.ipynb"


@pytest.mark.slow
def test_example_notebook_runs_and_shows_images(monkeypatch: pytest.MonkeyPatch) -> None:
    # The kernel is a subprocess: it finds this checkout's packages through PYTHONPATH.
    monkeypatch.setenv("PYTHONPATH", str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOK.parent)}}
    )
    client.execute()  # raises CellExecutionError on any failing cell
    outputs = [output for cell in notebook.cells if cell.cell_type == "code" for output in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    pngs = [
        o
        for o in outputs
        if o.output_type in ("execute_result", "display_data") and "image/png" in o.get("data", {})
    ]
    # The rasterizer's Image, the GI Reference (their _repr_png_) and the matplotlib figure.
    assert len(pngs) == 3
    printed = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    print(printed)
    for rung in ("unshadowed", "direct", "gi"):
        assert f"{rung}: relMSE" in printed
