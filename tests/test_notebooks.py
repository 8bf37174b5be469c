"""Every notebook in notebooks/ executes top to bottom with small settings."""

import os
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, monkeypatch, tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("UAVOBS_NOTEBOOK_QUICK", "1")
    # the kernel's own backend (inline), as a user gets it: figures must show
    monkeypatch.delenv("MPLBACKEND", raising=False)
    # a fresh IPython profile: the user's ~/.ipython startup files and kernel config would
    # run in the kernel (one forcing Agg leaves no figure), and none is written into $HOME
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    )
    client.execute()
    errors = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors
    # every code cell ran and the notebook produced output
    assert all(c.get("execution_count") for c in nb.cells if c.cell_type == "code")
    # every notebook draws, and its figures reach the reader (a library that forces a
    # non-interactive backend, or a notebook that does, leaves none)
    images = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if "image/png" in o.get("data", {})
    ]
    assert images, f"{path.name} shows no figure"
    assert os.environ["UAVOBS_NOTEBOOK_QUICK"] == "1"


def test_there_are_notebooks():
    names = {p.stem for p in NOTEBOOKS}
    assert {"observability_maps", "closed_loop", "moo1_vs_moo2", "algorithms_gd_igd"} <= names
