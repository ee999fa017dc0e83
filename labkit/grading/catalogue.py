"""Run the labs' mistake catalogues: each mistake must lose points and be named.

Every :class:`~labkit.labformat.Exercise` lists the wrong implementations students really
write (:class:`~labkit.labformat.Mistake`). This module puts them through the feedback
machinery:

- :func:`evaluate` in-process, as ``labkit.check`` (public cases) and the judge's comparison
  (hidden cases, from a seed) see them: caught or not, and is every ``names`` substring in
  what the student is told;
- :func:`mistake_notebooks` the master notebook with the mistakes pasted in (one cell per
  exercise, renamed to the exercise's name), for grading through the real judge; several
  mistakes of *different* exercises share a notebook, so a lab costs as many kernels as its
  longest catalogue;
- :func:`table` the per-lab table "catalogued / caught / named" (``scripts/mistake_table.py``).

``tests/test_mistakes.py`` asserts all of it for every lab.

Examples
--------
>>> from labkit.exercises import get_lab
>>> rows = evaluate(get_lab("00"), seed=1)
>>> all(r.caught and r.named for r in rows if r.mistake.loses_points)
True
"""

from __future__ import annotations

import inspect
import re
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import nbformat
import numpy as np

from labkit.grading.notebook import run_case
from labkit.labformat import Case, Exercise, Lab, Mistake

__all__ = [
    "MistakeResult",
    "evaluate",
    "mistake_source",
    "mistake_notebooks",
    "named_in",
    "table",
]


@dataclass
class MistakeResult:
    """What the feedback machinery made of one catalogued mistake (in-process)."""

    lab: str
    exercise: Exercise
    mistake: Mistake
    public_failed: int = 0
    public_total: int = 0
    hidden_failed: int = 0
    hidden_total: int = 0
    told: str = ""  # what the student reads about the failing cases
    missing_names: list[str] = field(default_factory=list)

    @property
    def caught(self) -> bool:
        """Loses points (some case fails); for an accepted equivalent answer: passes all."""
        failed = self.public_failed + self.hidden_failed
        return failed > 0 if self.mistake.loses_points else failed == 0

    @property
    def caught_by_public(self) -> bool:
        """A public case fails (so ``labkit.check`` shows it before the hand-in)."""
        return self.public_failed > 0

    @property
    def named(self) -> bool:
        """Every ``names`` substring is in what the student is told."""
        return not self.missing_names


def named_in(text: str, names: Sequence[str]) -> list[str]:
    """Return the ``names`` (case-insensitive substrings) that ``text`` lacks."""
    low = text.lower()
    return [n for n in names if n.lower() not in low]


def _hidden(ex: Exercise, lab: Lab, seed: int) -> list[Case]:
    if ex.hidden_cases is None:
        return []
    k = lab.exercises.index(ex)
    return list(ex.hidden_cases(np.random.default_rng([seed, k])))


def evaluate(lab: Lab, *, seed: int = 0) -> list[MistakeResult]:
    """Put every catalogued mistake of ``lab`` through the public and hidden cases.

    Public cases are run exactly as ``labkit.check`` runs them (their full messages are
    what the student reads); hidden cases as the judge compares them (only the category and
    the value-free diagnosis are told).

    Parameters
    ----------
    lab : Lab
    seed : int, keyword-only
        Seed of the hidden cases (the judge's per-exercise generator ``[seed, index]``).

    Returns
    -------
    list of MistakeResult
        In catalogue order.
    """
    rows = []
    for ex in lab.exercises:
        public = list(ex.public_cases())
        hidden = _hidden(ex, lab, seed)
        for m in ex.mistakes:
            r = MistakeResult(lab.number, ex, m, public_total=len(public), hidden_total=len(hidden))
            told = []
            for case in public:
                out = run_case(ex, m.implementation, case, timeout=ex.time_limit)
                if not out.passed:
                    r.public_failed += 1
                    told.append(out.message)
            for case in hidden:
                out = run_case(ex, m.implementation, case, timeout=ex.time_limit)
                if not out.passed:
                    r.hidden_failed += 1
                    told.append(f"{case.category or 'a hidden case'}: {out.diagnosis}")
            r.told = " ".join(told)
            if m.loses_points:
                r.missing_names = named_in(r.told, m.names)
            rows.append(r)
    return rows


def mistake_source(ex: Exercise, mistake: Mistake) -> str:
    """Return the mistake's source as a notebook cell defining ``ex.name``.

    Raises
    ------
    ValueError
        If the source cannot be found or does not define one function.
    """
    try:
        src = textwrap.dedent(inspect.getsource(mistake.implementation))
    except (OSError, TypeError) as exc:
        raise ValueError(
            f"mistake {mistake.name!r} of {ex.name}: its implementation must be a function "
            f"defined in a module (its source is pasted into a notebook): {exc}"
        ) from exc
    fn_name = getattr(mistake.implementation, "__name__", "")
    new, n = re.subn(
        rf"^def\s+{re.escape(fn_name)}\s*\(", f"def {ex.name}(", src, count=1, flags=re.M
    )
    if n != 1 or fn_name == "<lambda>":
        raise ValueError(
            f"mistake {mistake.name!r} of {ex.name}: write the implementation as a module-level "
            "`def` (not a lambda), so that its source can be pasted into a notebook"
        )
    return f"# catalogued mistake {ex.name}/{mistake.name}\nimport numpy as np\n\n\n{new}"


def mistake_notebooks(
    lab: Lab, master: Path
) -> list[tuple[str, bytes, list[tuple[Exercise, Mistake]]]]:
    """Return notebooks for the real judge: the master with catalogued mistakes pasted in.

    Notebook ``k`` holds the ``k``-th mistake of every exercise that has one (in a cell
    appended at the end, so the exercise's name is redefined after the master's solution);
    the grader's result for each exercise is then that mistake's.

    Parameters
    ----------
    lab : Lab
    master : pathlib.Path
        The lab's master ``instructor/source/NN_name.py`` (or ``.ipynb``).

    Returns
    -------
    list of (student id, notebook bytes, [(exercise, mistake), ...])
    """
    from labkit.grading.release import read_master

    depth = max((len(ex.mistakes) for ex in lab.exercises), default=0)
    out = []
    for k in range(depth):
        nb = read_master(master)
        placed = []
        for ex in lab.exercises:
            if k < len(ex.mistakes):
                m = ex.mistakes[k]
                nb.cells.append(nbformat.v4.new_code_cell(mistake_source(ex, m)))
                placed.append((ex, m))
        for i, cell in enumerate(nb.cells):
            cell["id"] = f"cell-{i}"
        out.append((f"mistakes-{k + 1:02d}", nbformat.writes(nb).encode("utf-8"), placed))
    return out


def table(rows: Sequence[MistakeResult]) -> str:
    """Return the Markdown table of a lab's catalogue: catalogued / caught / named per exercise."""
    lines = [
        "| exercise | mistakes catalogued | caught (public check) | named | accepted equivalents |",
        "|---|---|---|---|---|",
    ]
    by_ex: dict[str, list[MistakeResult]] = {}
    for r in rows:
        by_ex.setdefault(r.exercise.name, []).append(r)
    tot = [0, 0, 0, 0, 0]
    for name, rs in by_ex.items():
        losing = [r for r in rs if r.mistake.loses_points]
        acc = [r for r in rs if not r.mistake.loses_points]
        c = sum(r.caught for r in losing)
        cp = sum(r.caught_by_public for r in losing)
        nm = sum(r.caught and r.named for r in losing)
        ok_acc = sum(r.caught for r in acc)
        lines.append(f"| `{name}` | {len(losing)} | {c} ({cp}) | {nm} | {ok_acc} of {len(acc)} |")
        for i, v in enumerate((len(losing), c, cp, nm, ok_acc)):
            tot[i] += v
    lines.append(f"| **total** | {tot[0]} | {tot[1]} ({tot[2]}) | {tot[3]} | {tot[4]} |")
    missed = [r for r in rows if not (r.caught and r.named)]
    for r in missed:
        why = "not caught" if not r.caught else f"not named ({', '.join(r.missing_names)})"
        lines.append(f"\n- `{r.exercise.name}` / `{r.mistake.name}`: {why}")
    return "\n".join(lines)
