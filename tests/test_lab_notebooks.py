"""Every lab notebook runs: the master to the end, the student version to its first stub.

These execute real kernels, so they are marked ``slow`` (CI runs them). The time each
notebook takes is printed; the budget (45 s per lab on 2 cores) is tracked by the
benchmarks, not asserted here.
"""

from __future__ import annotations

import time
from pathlib import Path

import nbformat
import pytest

from labkit.grading.release import read_master

ROOT = Path(__file__).resolve().parents[1]
MASTERS = sorted((ROOT / "instructor" / "source").glob("[0-9][0-9]_*.py"))
STUDENTS = sorted((ROOT / "labs").glob("[0-9][0-9]_*.ipynb"))

pytestmark = pytest.mark.slow


def _execute(path: Path, tmp_path: Path):
    from nbclient import NotebookClient

    nb = read_master(path) if path.suffix == ".py" else nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, timeout=180, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    t0 = time.perf_counter()
    try:
        client.execute()
        return nb, None, time.perf_counter() - t0
    except Exception as exc:  # noqa: BLE001 - inspected by the caller
        return nb, exc, time.perf_counter() - t0


def test_there_are_notebooks():
    assert MASTERS, "no master notebooks in instructor/source"
    assert {p.stem for p in STUDENTS} == {p.stem for p in MASTERS}, (
        "labs/ and instructor/source/ hold different labs: run `labkit release`"
    )


@pytest.mark.parametrize("path", MASTERS, ids=[p.stem for p in MASTERS])
def test_master_notebook_runs_without_error(path, tmp_path):
    nb, exc, seconds = _execute(path, tmp_path)
    print(f"{path.name}: {seconds:.1f} s")
    assert exc is None, f"{path.name} failed after {seconds:.1f} s:\n{exc}"


@pytest.mark.parametrize("path", STUDENTS, ids=[p.stem for p in STUDENTS])
def test_student_notebook_runs_to_first_stub(path, tmp_path):
    """A fresh student notebook fails only on an exercise stub, never on anything else.

    A lab whose cells call the exercise functions only through ``labkit.check`` (which
    reports a stub as "not implemented yet") runs to the end instead; that is fine too,
    as long as it really holds stubs.
    """
    from nbclient.exceptions import CellExecutionError

    nb, exc, seconds = _execute(path, tmp_path)
    print(f"{path.name}: {seconds:.1f} s to the first stub")
    if exc is None:
        stubs = sum(
            "raise NotImplementedError" in c.source for c in nb.cells if c.cell_type == "code"
        )
        assert stubs, f"{path.name} ran to the end and holds no exercise stub"
        return
    assert isinstance(exc, CellExecutionError), exc
    assert exc.ename == "NotImplementedError", (
        f"{path.name} stopped on {exc.ename} before reaching an exercise stub:\n{exc}"
    )
