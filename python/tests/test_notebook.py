"""examples/paper.ipynb runs without error (nbclient, the kernel of this
venv, matplotlib's Agg backend), in under a minute, and is stored without
outputs."""

import json
import os
import sys
import time

import pytest

from conftest import REPO

NOTEBOOK = REPO / "examples" / "paper.ipynb"

nbformat = pytest.importorskip("nbformat", reason="nbformat is needed to read the notebook")
nbclient = pytest.importorskip("nbclient", reason="nbclient is needed to execute the notebook")
pytest.importorskip("matplotlib", reason="the notebook plots with matplotlib")
pytest.importorskip("ipykernel", reason="the notebook needs an IPython kernel")


def test_notebook_is_stored_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, "no code cell"
    assert all(not c.outputs and c.execution_count is None for c in code), "saved with outputs"


@pytest.fixture
def kernel_name(monkeypatch, tmp_path):
    """A kernel spec, in a temporary Jupyter path, that runs this very
    interpreter (a user-wide "python3" spec could point elsewhere)."""
    spec = tmp_path / "jupyter" / "kernels" / "etde-test"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "etde test", "language": "python"}), encoding="utf-8")
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    return "etde-test"


def test_notebook_executes(monkeypatch, kernel_name):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    # Report which interpreter the kernel runs: it must be this venv's.
    nb.cells.append(nbformat.v4.new_code_cell("import sys, etde; print('KERNEL', sys.prefix, etde.__file__)"))
    client = nbclient.NotebookClient(nb, kernel_name=kernel_name, timeout=120, allow_errors=False,
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    t0 = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - t0
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors, errors
    last = "".join(o.get("text", "") for o in nb.cells[-1].outputs)
    assert f"KERNEL {sys.prefix} " in last, f"the kernel is not this venv's python: {last!r} vs {sys.prefix}"
    import etde

    assert os.path.realpath(last.split()[-1]) == os.path.realpath(etde.__file__), "the kernel imports another etde"
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    for expected in ("network fixed point", "holds:", "stable cells", "z (exact)"):
        assert expected in text, f"{expected!r} missing from the notebook's output"
    assert elapsed < 30, f"the notebook took {elapsed:.1f} s"
    # Executing wrote nothing beside the notebook.
    assert sorted(p.name for p in NOTEBOOK.parent.iterdir() if p.suffix in (".h5", ".png", ".svg", ".nc")) == []
