"""Lab 00's notebooks execute headless: the master cleanly, the student version up to a stub."""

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
def test_student_version_runs_to_the_first_stub_only():
    errors, nb = _errors(ROOT / "labs" / "00_orientation.ipynb")
    assert errors and all(o.ename == "NotImplementedError" for _, o in errors)
    texts = [
        o.get("data", {}).get("text/plain", "")
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
    ]
    assert sum("[TODO]" in t for t in texts) == 4
