"""Every notebook in notebooks/ runs top to bottom without error (small budget)."""

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))


def test_every_notebook_the_readme_names_exists_and_runs_here():
    import re

    readme = (NOTEBOOK_DIR.parent / "README.md").read_text()
    named = set(re.findall(r"notebooks/([\w-]+\.ipynb)", readme))
    assert named, "the README names no notebook"
    # Each one the README points to is collected by test_notebook_runs below.
    assert named <= {p.name for p in NOTEBOOKS}, f"missing from {NOTEBOOK_DIR}: {sorted(named - {p.name for p in NOTEBOOKS})}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, monkeypatch):
    nb = nbformat.read(path, as_version=4)
    # Stored without outputs, so diffs stay readable and nothing stale is shown.
    assert all(
        not cell.get("outputs") for cell in nb.cells if cell.cell_type == "code"
    ), f"{path.name} is stored with outputs; clear them before committing"
    # The kernel inherits the environment: the notebooks read their budget from it.
    monkeypatch.setenv("SB3_SKEWFIT_NOTEBOOK_BUDGET", "small")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    client = nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOK_DIR)}}
    )
    client.execute()  # raises CellExecutionError, with the failing cell, on any error
    errors = [o for cell in nb.cells for o in cell.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
