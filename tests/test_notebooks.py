"""Notebooks are tested like code: each one in notebooks/ is executed top to bottom.

They are committed without outputs (checked here too), so a notebook that no longer
runs against the current API fails CI instead of rotting.
"""

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks():
    assert NOTEBOOKS, "notebooks/ holds no notebook"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_is_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    dirty = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and (c.outputs or c.execution_count)]
    assert not dirty, f"{path.name}: cells {dirty} have outputs; clear them before committing"


#: Run first in the kernel: count the matplotlib figures each cell creates (pyplot's and
#: bare ``Figure()`` objects alike), keyed by the cell's execution count.
TRACK = """
import matplotlib.figure as _vl_mf
_vl_made, _vl_per_cell = [0], {}
_vl_init = _vl_mf.Figure.__init__
def _vl_count(self, *a, **k):
    _vl_init(self, *a, **k)
    _vl_made[0] += 1
_vl_mf.Figure.__init__ = _vl_count
def _vl_post(result):
    if result.execution_count is not None:
        _vl_per_cell[result.execution_count] = _vl_made[0]
    _vl_made[0] = 0
get_ipython().events.register("post_run_cell", _vl_post)
"""
REPORT = "import json as _vl_json; print(_vl_json.dumps(_vl_per_cell))"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs_and_shows_its_figures(path, monkeypatch):
    """Executed top to bottom with the inline backend a reader has; every code cell that
    creates a figure shows one (an image in its outputs)."""
    import json

    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(path, as_version=4)
    n = len(nb.cells)
    nb.cells.insert(0, nbformat.v4.new_code_cell(TRACK))
    nb.cells.append(nbformat.v4.new_code_cell(REPORT))
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    )
    client.execute()  # raises CellExecutionError naming the failing cell
    made = {int(k): v for k, v in json.loads(nb.cells[-1].outputs[0]["text"]).items()}
    silent = []
    for i, cell in enumerate(nb.cells[1:n + 1]):
        if cell.cell_type != "code" or not made.get(cell.execution_count):
            continue
        images = [o for o in cell.outputs if "image/png" in o.get("data", {})]
        if len(images) < made[cell.execution_count]:
            silent.append((i, made[cell.execution_count], len(images)))
    assert not silent, f"{path.name}: (cell, figures made, images shown): {silent}"
