"""The labs' start page (``labs/index.ipynb``) and the "next lab" links of every notebook.

Both are written by ``labkit release`` from the labs' specifications (:class:`Lab` fields
``summary``, ``minutes``, ``prerequisites``, ``objectives``), so they never drift from the
labs: the start page lists every lab, what it teaches, its estimated time and
prerequisites, and explains how checking, hints and hand-in work; each student notebook
ends with a link to the next lab and back to the start page.

Examples
--------
>>> text = navigation_markdown("00", ["00", "01"])
>>> "[Lab 01" in text and "index.ipynb" in text
True
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # (imports nothing at run time: `labkit lab` needs only START_PAGE)
    from labkit.labformat import Lab

__all__ = ["START_PAGE", "navigation_markdown", "start_page_notebook", "start_page_bytes"]

#: The start page's file name, next to the student notebooks.
START_PAGE = "index.ipynb"


def _lab(number: str) -> Lab | None:
    from labkit.exercises import get_lab

    try:
        return get_lab(number)
    except (KeyError, TypeError):
        return None


def _title(number: str) -> tuple[str, str]:
    """(notebook file, title) of a lab."""
    lab = _lab(number)
    if lab is None:
        return f"{number}.ipynb", f"Lab {number}"
    return lab.notebook, lab.title


def navigation_markdown(number: str, numbers: Sequence[str]) -> str:
    """Return the closing Markdown of lab ``number``: the next lab and the start page.

    Parameters
    ----------
    number : str
        This lab.
    numbers : sequence of str
        Every released lab, in order.
    """
    ordered = sorted(numbers)
    later = [n for n in ordered if n > number]
    home = f"[all labs and how they work]({START_PAGE})"
    if later:
        nb, title = _title(later[0])
        return (
            "---\n\n"
            f"**Next: [Lab {later[0]} — {title}]({nb})** · back to {home}\n\n"
            "Before you go on, `labkit.check()` shows where you stand in this lab."
        )
    return (
        "---\n\n"
        f"This is the last lab. Back to {home}.\n\n"
        "`labkit.check()` shows where you stand in this lab."
    )


_HOW = """\
## How a lab works

- **Run the cells from top to bottom** (Shift+Enter runs a cell and moves on; *Run > Run All
  Cells* runs them all). Code cells share their variables, so after a kernel restart run
  them again from the top.
- **Exercises** are functions whose body is `raise NotImplementedError(...)`. Write your code
  in its place and run the cell.
- **Check yourself** with the `labkit.check("name")` cell under each exercise: it runs your
  function on a few *public* cases and says, case by case, what was expected, what is wrong
  and what you probably did (for example "your result is the transpose of the expected
  one"). It also tells you when your function changes its input in place, raises, or does
  not return. `labkit.check()` with no name shows the whole lab: every exercise, its points,
  passed / failed / to do, and your total.
- **Hints:** `labkit.hint("name")` shows the next hint each time you call it. Working alone,
  not for a grade? `labkit.show_solution("name")` shows the library's implementation.
- **Unfinished exercises never stop the notebook:** a cell that needs one says so in one
  line ("Skipped: this cell needs ...") and the rest of the lab, widgets included, still
  runs. Come back to it when the check passes.
- **Hand in:** in JupyterLab's terminal (*File > New > Terminal*; it opens in this folder)
  run `labkit check NN_name.ipynb` (for example `labkit check 00_orientation.ipynb`). It runs
  the notebook in a fresh kernel, as the grader does. When you hand in, *hidden* cases are
  graded too: write code that works for any valid input, not only the shown cases. Shortcuts
  that do a whole exercise (OpenCV's calibration functions, labkit's own estimators) earn no
  points there.
"""


def _cell(kind: str, source: str, index: int) -> Any:
    import nbformat

    cell = (
        nbformat.v4.new_markdown_cell(source)
        if kind == "markdown"
        else nbformat.v4.new_code_cell(source)
    )
    digest = hashlib.sha1(f"{kind}\0{source}".encode()).hexdigest()[:8]
    cell["id"] = f"index-{index:03d}-{digest}"
    return cell


def _minutes(m: int) -> str:
    if m <= 0:
        return "—"
    return f"about {m} min" if m < 90 else f"about {m / 60:.1f} h".replace(".0 h", " h")


def start_page_notebook(numbers: Sequence[str]) -> Any:
    """Return the start page for the labs ``numbers`` as a notebook (Markdown cells only)."""
    import nbformat  # here, so that START_PAGE is importable without it (``labkit lab``)

    rows = ["| lab | what it teaches | time | before it |", "|---|---|---|---|"]
    details = []
    for n in sorted(numbers):
        lab = _lab(n)
        nb, title = _title(n)
        summary = (lab.summary if lab is not None else "") or title
        prereq = ", ".join(lab.prerequisites) if lab is not None and lab.prerequisites else "—"
        minutes = _minutes(lab.minutes) if lab is not None else "—"
        rows.append(f"| [Lab {n}: {title}]({nb}) | {summary} | {minutes} | {prereq} |")
        if lab is not None and lab.objectives:
            bullets = "\n".join(f"- {o}" for o in lab.objectives)
            details.append(f"### Lab {n}: {title}\n\nAfter it you can:\n\n{bullets}")
    first_nb, _ = _title(sorted(numbers)[0]) if numbers else ("", "")
    first = _lab(sorted(numbers)[0]) if numbers else None
    takes = f"it takes {_minutes(first.minutes)} and " if first and first.minutes > 0 else ""
    intro = (
        "# Camera calibration labs — start here\n\n"
        "These notebooks teach camera calibration by doing it: you write the key steps "
        "yourself (a few lines of NumPy each), check them as you go, and see what they do "
        "on synthetic and real images. Every lab runs without a camera.\n\n"
        + (
            f"**New here? Open [Lab 00]({first_nb}) first:** {takes or 'it '}shows how every "
            "lab works."
            if first_nb
            else ""
        )
        + "\n\nYou need Python and a little NumPy (arrays, slicing, `@` for matrix products). "
        "The maths is introduced where it is used: linear algebra (matrices, the SVD) and a "
        "first course in least squares help."
    )
    cells = [_cell("markdown", intro, 0), _cell("markdown", "## The labs\n\n" + "\n".join(rows), 1)]
    cells.append(_cell("markdown", _HOW, 2))
    if details:
        cells.append(_cell("markdown", "## What each lab teaches\n\n" + "\n\n".join(details), 3))
    cells.append(
        _cell(
            "markdown",
            "## A read-only copy\n\nEvery lab is also rendered with its figures as a static "
            "web page (ask your course for its address), for reading before you install "
            "anything. The solutions are not in it.",
            len(cells),
        )
    )
    nb = nbformat.v4.new_notebook(cells=cells)
    nb.nbformat, nb.nbformat_minor = 4, 5
    nb.metadata = nbformat.from_dict(
        {
            "kernelspec": {
                "display_name": "Python 3 (ipykernel)",
                "language": "python",
                "name": "python3",
            },
            "language_info": {"name": "python"},
        }
    )
    return nb


def start_page_bytes(numbers: Sequence[str]) -> bytes:
    """Return the start page's exact bytes (deterministic: ``release --check`` compares them)."""
    import nbformat

    nb = start_page_notebook(numbers)
    nbformat.validate(nb)
    return (nbformat.writes(nb) + "\n").encode("utf-8")
