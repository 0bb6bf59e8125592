"""Execute examples/fluid_channel_cylinder.ipynb at its small default size and check physics."""

import json
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[2] / "examples" / "fluid_channel_cylinder.ipynb"


def test_fluid_notebook_runs_and_is_accurate(tmp_path):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
        "store the notebook without outputs"
    NotebookClient(nb, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(NOTEBOOK.parents[1])}}).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.outputs if o.get("name") == "stdout")
    line = next(s for s in text.splitlines() if s.startswith("RESULT "))
    result = json.loads(line[len("RESULT "):])
    # TRT with magic 3/16: halfway walls exact (validation.md 6.1)
    assert result["poiseuille_error"] < 1e-9
    # Schaefer-Turek 2D-1 at 10 cells per diameter: c_D within 3 % of 5.5795
    assert result["c_D"] == pytest.approx(5.57953523384, rel=0.03)
    assert 0.0 < result["c_L"] < 0.02
