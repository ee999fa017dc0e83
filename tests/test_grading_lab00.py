"""Lab 00's notebooks run headless: the master cleanly, the untouched student one to the end."""

from __future__ import annotations

import nbformat
import pytest

from labkit.grading.release import find_repo_root, read_master

ROOT = find_repo_root()


def _errors(path):
    from nbclient import NotebookClient

    nb = read_master(path) if path.suffix == ".py" else nbformat.read(path, as_version=4)
    NotebookClient(
        nb, timeout=60, allow_errors=True, kernel_name="python3", shutdown_kernel="immediate"
    ).execute()
    return [
        (i, o)
        for i, c in enumerate(nb.cells)
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.output_type == "error"
    ], nb


@pytest.mark.slow
def test_master_runs_without_errors_and_shows_the_widget():
    errors, nb = _errors(ROOT / "instructor" / "source" / "00_orientation.py")
    assert errors == []
    texts = [
        o.get("data", {}).get("text/plain", "")
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
    ]
    assert sum("[PASS]" in t for t in texts) == 4
    assert any(
        c.get("outputs")
        and "application/vnd.jupyter.widget-view+json" in c.outputs[0].get("data", {})
        for c in nb.cells
        if c.cell_type == "code"
    )


@pytest.mark.slow
def test_untouched_student_version_runs_to_the_end_and_says_what_is_to_do():
    """No error (Run All would stop there): the stubs are reported, the drawing is skipped."""
    errors, nb = _errors(ROOT / "labs" / "00_orientation.ipynb")
    assert errors == []
    texts = [
        o.get("data", {}).get("text/plain", "") + o.get("text", "")
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
    ]
    assert sum("[TODO]" in t for t in texts) == 4
    assert any("Skipped: this cell needs `intrinsic_matrix`" in t for t in texts)
    assert any("0 of 5 points so far" in t for t in texts)  # the progress table
