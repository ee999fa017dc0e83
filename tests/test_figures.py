"""Every figure the masters produce is readable (issues 14 and 19).

Each master is executed with a hook that records every matplotlib figure it creates (pyplot
figures and the ones widgets render themselves, with the DPI they are rendered at); at the
end each figure is audited by :func:`labkit.plots.audit.audit_figure`: data axes without
axis labels (images marked with ``labkit.plots.label_image_axes`` are exempt but need a
title), axes without a title, several series without a legend, any text below 9 pt as shown.

Labs whose figures are not fixed yet are strict xfails in ``_FIGURES_NOT_FIXED``: remove a
lab there when its figures pass.
"""

from __future__ import annotations

import json
from pathlib import Path

import nbformat
import pytest

from labkit.grading.release import read_master

ROOT = Path(__file__).resolve().parents[1]
MASTERS = sorted((ROOT / "instructor" / "source").glob("[0-9][0-9]_*.py"))

#: lab -> what is wrong today (per-lab work of issues 14 and 19).
_FIGURES_NOT_FIXED: dict[str, str] = {}  # every lab's figures pass the audit

_START = (
    "from labkit.plots.audit import start_recording as __labkit_start\n"
    "__labkit_start()\n"
    "del __labkit_start\n"
)
_END = (
    "import json as __labkit_json\n"
    "from labkit.plots.audit import audit_recorded as __labkit_audit\n"
    "print('LABKIT-FIGURES ' + __labkit_json.dumps(__labkit_audit()))\n"
)


def run_master_and_audit(path: Path, workdir: Path) -> list[dict]:
    """Execute a master with the recording hook; return the audit of every figure."""
    from nbclient import NotebookClient

    nb = read_master(path)
    nb.cells.insert(0, nbformat.v4.new_code_cell(_START))
    nb.cells.append(nbformat.v4.new_code_cell(_END))
    client = NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(workdir)}}
    )
    client.execute()
    for out in nb.cells[-1].get("outputs", []):
        text = out.get("text", "")
        if out.get("output_type") == "stream" and "LABKIT-FIGURES " in text:
            return json.loads(text.split("LABKIT-FIGURES ", 1)[1])
    raise AssertionError(f"{path.name}: the audit cell printed nothing")


def _param(p: Path):
    number = p.name[:2]
    marks = []
    if number in _FIGURES_NOT_FIXED:
        marks.append(
            pytest.mark.xfail(strict=True, reason=f"lab {number}: {_FIGURES_NOT_FIXED[number]}")
        )
    return pytest.param(p, marks=marks, id=p.stem)


@pytest.mark.slow
@pytest.mark.parametrize("path", [_param(p) for p in MASTERS])
def test_every_figure_of_the_master_is_readable(path, tmp_path):
    figures = run_master_and_audit(path, tmp_path)
    assert figures, f"{path.name} made no figure"
    bad = [f for f in figures if f["problems"]]
    report = "\n".join(
        f"- figure made in cell {f['cell']} ({f['title'] or 'no title'}):\n    "
        + "\n    ".join(f["problems"])
        for f in bad
    )
    assert not bad, f"{path.name}: {len(bad)} of {len(figures)} figures are hard to read:\n{report}"
