"""Build a read-only copy of every lab with its outputs, as static HTML (no solutions).

    python scripts/build_site.py [--out _site] [--lab 00 --lab 01] [--timeout 600]

For each master ``instructor/source/NN_name.py`` the master is executed (so every figure,
check report and widget snapshot is there), then each cell's *student* source (what
``labkit release`` writes: solutions replaced by their stubs, instructor-only cells dropped)
is paired with the master cell's outputs, and the result is rendered with
``jupyter nbconvert``'s HTML exporter. The start page ``index.ipynb`` becomes
``index.html``; links between labs point at the ``.html`` pages.

Before writing a page the script checks that no line of any solution region appears in the
page's notebook (sources or text outputs), and fails otherwise. The output folder
(``_site/`` by default) is git-ignored; CI builds it (``.ci/run``).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from labkit.grading.release import (  # noqa: E402
    BEGIN,
    END,
    INSTRUCTOR_TAG,
    find_masters,
    read_master,
    release_notebook,
)
from labkit.grading.startpage import START_PAGE, navigation_markdown, start_page_notebook  # noqa: E402

BANNER = (
    "> **A read-only copy of this lab, with its outputs.** The exercises show their stubs, not "
    "their solutions. To do the lab, install labkit and run `labkit lab` "
    "(see the [start page](index.html))."
)


def solution_lines(master) -> set[str]:
    """Lines of the master's solution regions that would give a solution away."""
    lines: set[str] = set()
    outside: set[str] = set()  # lines the student's notebook has anyway give nothing away
    for cell in master.cells:
        inside = False
        for line in cell.source.splitlines():
            s = line.strip()
            if s.startswith(BEGIN):
                inside = True
            elif s.startswith(END):
                inside = False
            elif inside and len(s) >= 12 and not s.startswith("#"):
                lines.add(s)
            elif not inside:
                outside.add(s)
    return lines - outside


def execute(master, workdir: Path, timeout: int):
    """Run a master notebook top to bottom in a fresh kernel; return it with its outputs."""
    from nbclient import NotebookClient

    client = NotebookClient(
        master,
        timeout=timeout,
        kernel_name="python3",
        resources={"metadata": {"path": str(workdir)}},
    )
    client.execute()
    return master


def site_notebook(executed, number: str, numbers: list[str]):
    """The student version of ``executed`` with the master's outputs."""
    kept = [
        c for c in executed.cells if INSTRUCTOR_TAG not in c.get("metadata", {}).get("tags", [])
    ]
    student = release_notebook(
        executed,
        lab_number=number,
        where=f"lab {number}",
        footer=navigation_markdown(number, numbers),
    )
    for s_cell, m_cell in zip(student.cells, kept, strict=False):
        if s_cell.cell_type == "code" and m_cell.cell_type == "code":
            s_cell["outputs"] = m_cell.get("outputs", [])
            s_cell["execution_count"] = m_cell.get("execution_count")
    student.cells.insert(0, nbformat.v4.new_markdown_cell(BANNER))
    widgets = executed.metadata.get("widgets")
    if widgets:
        student.metadata["widgets"] = widgets
    return student


def leaked(nb, secrets: set[str]) -> list[str]:
    """Solution lines found in the notebook's sources or text outputs."""
    texts = []
    for cell in nb.cells:
        texts.append(cell.source)
        for out in cell.get("outputs", []):
            texts.append(str(out.get("text", "")))
            for value in out.get("data", {}).values():
                if isinstance(value, str):
                    texts.append(value)
    blob = "\n".join(texts)
    return sorted(s for s in secrets if s in blob)


_LINK = re.compile(r'href="((?:\d\d_[A-Za-z0-9_]+)|index)\.ipynb"')


def to_html(nb) -> str:
    """Render with nbconvert's HTML exporter; links to other labs point at their pages."""
    from nbconvert import HTMLExporter

    body, _resources = HTMLExporter(template_name="lab").from_notebook_node(nb)
    return _LINK.sub(r'href="\1.html"', body)


def build(out: Path, labs: list[str] | None, timeout: int) -> list[Path]:
    """Build the site into ``out``; returns the pages written."""
    masters = find_masters(ROOT / "instructor" / "source")
    numbers = sorted(masters)
    wanted = numbers if not labs else [f"{int(n):02d}" for n in labs]
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for number in wanted:
        t0 = time.perf_counter()
        master = read_master(masters[number])
        secrets = solution_lines(master)
        with tempfile.TemporaryDirectory(prefix="labkit-site-") as tmp:
            executed = execute(master, Path(tmp), timeout)
        page = site_notebook(executed, number, numbers)
        found = leaked(page, secrets)
        if found:
            raise SystemExit(
                f"lab {number}: the page would show solution lines, refusing: {found[:3]}"
            )
        path = out / f"{masters[number].stem}.html"
        path.write_text(to_html(page), encoding="utf-8")
        written.append(path)
        print(f"lab {number}: {path} ({time.perf_counter() - t0:.0f} s)", flush=True)
    index = out / START_PAGE.replace(".ipynb", ".html")
    index.write_text(to_html(start_page_notebook(numbers)), encoding="utf-8")
    written.append(index)
    print(f"start page: {index}")
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "_site", help="output folder")
    parser.add_argument("--lab", action="append", metavar="NN", help="only these labs")
    parser.add_argument("--timeout", type=int, default=600, help="seconds per cell")
    args = parser.parse_args(argv)
    build(args.out, args.lab, args.timeout)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
