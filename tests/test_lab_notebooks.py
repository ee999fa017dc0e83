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


#: Student notebooks whose Run All still stops at an unfinished exercise (issue 19): their
#: cells that need an exercise are not guarded with ``labkit.ready(...)`` yet. Remove a lab
#: here when its notebook runs to the end; the test is a strict xfail until then.
_NOT_YET_RUN_ALL: set[str] = set()


def _errors(nb) -> list[str]:
    out = []
    for i, cell in enumerate(nb.cells):
        for o in cell.get("outputs", []) if cell.cell_type == "code" else []:
            if o.get("output_type") == "error":
                out.append(f"cell {i}: {o.get('ename')}: {o.get('evalue')}")
            elif o.get("output_type") == "stream" and o.get("name") == "stderr":
                text = o.get("text", "")
                if "Traceback" in text or "Error" in text:
                    out.append(f"cell {i} (stderr): {text[:200]}")
    return out


@pytest.mark.parametrize(
    "path",
    [
        pytest.param(
            p,
            marks=[
                pytest.mark.xfail(
                    strict=True,
                    reason=f"lab {p.name[:2]}: cells that need an exercise are not guarded with "
                    "labkit.ready yet (issue 19)",
                )
            ]
            if p.name[:2] in _NOT_YET_RUN_ALL
            else [],
            id=p.stem,
        )
        for p in STUDENTS
    ],
)
def test_student_notebook_runs_to_the_end(path, tmp_path):
    """Run All on an untouched student notebook reaches the end with no error output.

    Cells that need an unfinished exercise say so in one line (``labkit.ready``) instead of
    raising, because JupyterLab stops a Run All at the first error.
    """
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb,
        timeout=180,
        kernel_name="python3",
        allow_errors=True,
        resources={"metadata": {"path": str(tmp_path)}},
    )
    client.execute()
    errors = _errors(nb)
    assert not errors, f"{path.name}: Run All shows errors:\n" + "\n".join(errors)
