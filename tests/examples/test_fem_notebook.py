"""Execute examples/fem_patch_tests.ipynb at its small default size and check its physics."""

import json
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK = Path(__file__).resolve().parents[2] / "examples" / "fem_patch_tests.ipynb"


def test_fem_notebook_runs_and_reproduces_theory():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert not cell.get("outputs"), "notebook must be stored without outputs"
    nb.cells.append(nbformat.v4.new_code_cell(
        "import json; print('RESULT' + json.dumps({'patch': float(patch_max_error), "
        "'forces': float(nodal_force_max_error), 'p1': float(p1_order), "
        "'p2': float(p2_order)}))"))
    root = NOTEBOOK.parents[1]
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(root)}})
    client.execute()
    text = "".join(o.get("text", "") for o in nb.cells[-1].outputs)
    result = json.loads(text.split("RESULT", 1)[1])
    assert result["patch"] < 1e-10  # constant strain reproduced exactly
    assert result["forces"] < 1e-12  # total force and moment of point loads kept
    assert result["p1"] == pytest.approx(2.0, abs=0.15)  # L2 order p + 1
    assert result["p2"] == pytest.approx(3.0, abs=0.2)
