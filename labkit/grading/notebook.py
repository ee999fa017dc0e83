"""What students call in a lab notebook: ``check``, ``hint`` and ``show_solution``.

``labkit.check("name")`` runs the exercise's *public* cases on the student's function
(found by name in the notebook) and returns a small report that Jupyter shows as HTML and
a terminal as text. This self-check runs in the student's own kernel, which is fine: it
teaches, it does not grade. Grading (:mod:`labkit.grading.judge`) never trusts the kernel.

In graded mode (environment variable ``LABKIT_GRADED=1``, set by the grader and usable by an
instructor for an exam) ``check`` does nothing and ``show_solution`` refuses.
"""

from __future__ import annotations

import copy
import html
import inspect
import os
import re
import sys
import textwrap
from dataclasses import dataclass, field
from typing import Any

from labkit.labformat import Exercise, Outcome

__all__ = [
    "check",
    "hint",
    "show_solution",
    "CheckReport",
    "TextCard",
    "graded_mode",
    "reset_hints",
]

_HINTS_SHOWN: dict[str, int] = {}
_WHY_SHOWN: set[str] = set()


def _pts(points: float) -> str:
    """``1 point``, ``2 points``, ``0.5 points``."""
    return f"{points:g} point" + ("" if points == 1 else "s")


def _html_text(text: str) -> str:
    """Escape ``text`` for HTML and show its `backtick` spans as code."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text))


def graded_mode() -> bool:
    """Return True when ``LABKIT_GRADED`` is set to 1/true/yes (grading, exams)."""
    return os.environ.get("LABKIT_GRADED", "").strip().lower() in ("1", "true", "yes")


@dataclass
class CaseLine:
    """One public case in a report."""

    label: str
    passed: bool
    message: str


@dataclass
class CheckReport:
    """The result of :func:`check`: shown as HTML in Jupyter, as text elsewhere."""

    name: str
    title: str
    points: float
    cases: list[CaseLine] = field(default_factory=list)
    has_hidden: bool = False
    status: str = "checked"  # checked | not implemented | missing | graded mode | error
    note: str = ""
    hint: str = ""

    @property
    def passed(self) -> bool:
        """Every public case passed."""
        return self.status == "checked" and bool(self.cases) and all(c.passed for c in self.cases)

    def _summary(self) -> str:
        if self.status == "graded mode":
            return "graded run: labkit.check does nothing here."
        if self.status == "not implemented":
            return (
                "not implemented yet: replace the `raise NotImplementedError(...)` line of "
                f"`{self.name}` with your code, run that cell, then run this one again."
            )
        if self.status == "missing":
            return self.note
        n_ok = sum(c.passed for c in self.cases)
        if self.passed:
            if self.has_hidden:
                return (
                    f"all {len(self.cases)} public cases pass. Hidden cases will also be "
                    f"graded when "
                    "you hand in: make sure your code works for any valid input."
                )
            return f"all {len(self.cases)} cases pass ({_pts(self.points)})."
        return f"{n_ok} of {len(self.cases)} public cases pass."

    def __str__(self) -> str:
        mark = "PASS" if self.passed else ("TODO" if self.status == "not implemented" else "FAIL")
        if self.status == "graded mode":
            mark = "SKIP"
        lines = [
            f"[{mark}] {self.name} — {self.title} ({_pts(self.points)})",
            f"  {self._summary()}",
        ]
        if self.status == "checked":
            for c in self.cases:
                lines.append(
                    f"  {'ok  ' if c.passed else 'FAIL'} {c.label}"
                    + ("" if c.passed else f": {c.message}")
                )
        if self.hint and not self.passed and self.status != "graded mode":
            lines.append(f"  hint: {self.hint}  (more hints: labkit.hint({self.name!r}))")
        return "\n".join(lines)

    __repr__ = __str__

    def _repr_html_(self) -> str:
        e = html.escape
        color = {"PASS": "#1a7f37", "FAIL": "#cf222e"}.get("PASS" if self.passed else "FAIL")
        if self.status in ("not implemented", "graded mode"):
            color = "#9a6700"
        rows = ""
        if self.status == "checked":
            for c in self.cases:
                sym = "&#10004;" if c.passed else "&#10008;"
                col = "#1a7f37" if c.passed else "#cf222e"
                msg = (
                    ""
                    if c.passed
                    else f"<br><span style='color:#57606a'>{_html_text(c.message)}</span>"
                )
                rows += (
                    f"<li style='list-style:none;margin:2px 0'><span "
                    f"style='color:{col}'>{sym}</span> "
                    f"{e(c.label)}{msg}</li>"
                )
        hint = ""
        if self.hint and not self.passed and self.status != "graded mode":
            hint = (
                f"<div style='margin-top:4px'><b>Hint:</b> {e(self.hint)} <span style="
                f"'color:#57606a'>(more hints: <code>labkit.hint({e(repr(self.name))})</code>)"
                "</span></div>"
            )
        rows = f"<ul style='padding-left:4px;margin:4px 0'>{rows}</ul>" if rows else ""
        return (
            f"<div class='labkit-check' style='border-left:4px solid {color};padding:4px 10px;"
            f"margin:4px 0;font-family:sans-serif;font-size:13px'>"
            f"<b>{e(self.name)}</b> — {e(self.title)} <span "
            f"style='color:#57606a'>({_pts(self.points)})"
            f"</span><div style='color:{color}'>{_html_text(self._summary())}</div>"
            f"{rows}{hint}</div>"
        )


@dataclass
class TextCard:
    """A titled block of text (hints, solutions) shown as HTML or text."""

    title: str
    body: str
    code: bool = False

    def __str__(self) -> str:
        return f"{self.title}\n{textwrap.indent(self.body, '  ')}"

    __repr__ = __str__

    def _repr_html_(self) -> str:
        body = (
            f"<pre style='margin:4px 0'>{html.escape(self.body)}</pre>"
            if self.code
            else f"<div style='white-space:pre-wrap'>{html.escape(self.body)}</div>"
        )
        return (
            f"<div class='labkit-card' style='border-left:4px solid #0969da;padding:4px "
            f"10px;margin:4px 0;"
            f"font-family:sans-serif;font-size:13px'><b>{html.escape(self.title)}</b>{body}</div>"
        )


def _find(name: str) -> tuple[Any, Exercise]:
    from labkit.exercises import all_labs, find_exercise

    try:
        return find_exercise(name)
    except KeyError as exc:  # a typo: suggest the closest exercise name
        import difflib

        names = [ex.name for lab in all_labs() for ex in lab.exercises]
        close = difflib.get_close_matches(str(name), names, n=1)
        if not close:
            raise
        raise KeyError(f"{exc.args[0]}. Did you mean {close[0]!r}?") from None


def _caller_namespace() -> dict[str, Any]:
    frame = sys._getframe(2)
    try:
        from IPython import get_ipython

        ip = get_ipython()
        if (
            ip is not None
            and frame.f_globals is not ip.user_ns
            and "__name__" not in frame.f_globals
        ):
            return ip.user_ns
    except ImportError:
        pass
    return frame.f_globals


def _run_case(ex: Exercise, fn: Any, case: Any) -> tuple[Outcome, bool]:
    """Outcome of one public case, and whether the stub was still there."""
    args = copy.deepcopy(case.args)
    kwargs = copy.deepcopy(dict(case.kwargs))
    try:
        got = fn(*args, **kwargs)
    except NotImplementedError:
        return Outcome(False, "not implemented yet"), True
    except Exception as exc:  # noqa: BLE001 - any error of the student's code is feedback
        return Outcome(False, f"raised {type(exc).__name__}: {exc}"), False
    expected = ex.reference(*copy.deepcopy(case.args), **copy.deepcopy(dict(case.kwargs)))
    try:
        return ex.judge(got, expected, case), False
    except Exception as exc:  # noqa: BLE001
        return Outcome(
            False, f"the result could not be compared ({type(exc).__name__}: {exc})"
        ), False


def check(name: str, fn: Any = None) -> CheckReport:
    """Run the public cases of exercise ``name`` on your function and report.

    Parameters
    ----------
    name : str
        The exercise (and function) name, e.g. ``"to_homogeneous_points"``.
    fn : callable, optional
        The function to check; by default the one called ``name`` in the notebook.

    Returns
    -------
    CheckReport
        Shown as HTML in Jupyter and as text in a terminal.

    Examples
    --------
    >>> import numpy as np
    >>> def to_homogeneous_points(p):
    ...     p = np.asarray(p, dtype=float)
    ...     return np.hstack([p, np.ones((len(p), 1))])
    >>> print(check("to_homogeneous_points", to_homogeneous_points))  # doctest: +ELLIPSIS
    [PASS] to_homogeneous_points — Append a 1 to every point (1 point)
      all 3 public cases pass. Hidden cases will also be graded ...
    """
    if graded_mode():  # the grader runs the notebook: nothing to do, and fast
        return CheckReport(name=name, title="", points=0.0, status="graded mode")
    _lab, ex = _find(name)
    report = CheckReport(
        name=ex.name,
        title=ex.title,
        points=float(ex.points),
        has_hidden=ex.hidden_cases is not None,
        hint=ex.hints[0] if ex.hints else "",
    )
    if fn is None:
        ns = _caller_namespace()
        if ex.name not in ns:
            report.status = "missing"
            report.note = (
                f"no {'function' if ex.kind == 'function' else 'variable'} called `{ex.name}` "
                "in this notebook yet: run the cell that defines it first (keep the name exactly)."
            )
            return report
        fn = ns[ex.name]
    if ex.kind == "variable":
        out = ex.judge(fn, ex.reference(), None)  # type: ignore[arg-type]
        report.cases.append(CaseLine("value", out.passed, out.message))
        return report
    if not callable(fn):
        report.status = "missing"
        report.note = f"`{ex.name}` is a {type(fn).__name__}, not a function."
        return report
    stubs = 0
    cases = list(ex.public_cases())
    for i, case in enumerate(cases):
        out, stub = _run_case(ex, fn, case)
        stubs += stub
        report.cases.append(CaseLine(case.label or f"case {i + 1}", out.passed, out.message))
    if stubs == len(cases):
        report.status = "not implemented"
    if report.hint and not report.passed:
        # the card shows the first hint, so labkit.hint() goes on with the second
        _HINTS_SHOWN[ex.name] = max(_HINTS_SHOWN.get(ex.name, 0), 1)
    return report


def hint(name: str) -> TextCard:
    """Show the next hint for exercise ``name`` (each call shows one more).

    Examples
    --------
    >>> reset_hints()
    >>> print(hint("intrinsic_matrix"))  # doctest: +ELLIPSIS
    Hint 1 of 3 for intrinsic_matrix
      K is 3x3 and upper triangular...
    """
    _lab, ex = _find(name)
    if not ex.hints:
        return TextCard(f"No hints for {ex.name}", ex.why or "Re-read the exercise text.")
    k = _HINTS_SHOWN.get(ex.name, 0)
    if k >= len(ex.hints):
        body = ex.hints[-1] + "\n(That was the last hint.)"
        if not graded_mode():
            body += f" labkit.show_solution({ex.name!r}) shows the reference solution."
        return TextCard(f"Hint {len(ex.hints)} of {len(ex.hints)} for {ex.name}", body)
    _HINTS_SHOWN[ex.name] = k + 1
    body = ex.hints[k]
    if ex.why and ex.name not in _WHY_SHOWN:
        _WHY_SHOWN.add(ex.name)
        body += f"\nWhy it matters: {ex.why}"
    return TextCard(f"Hint {k + 1} of {len(ex.hints)} for {ex.name}", body)


def reset_hints() -> None:
    """Start the hints of every exercise from the first one again."""
    _HINTS_SHOWN.clear()
    _WHY_SHOWN.clear()


def show_solution(name: str) -> TextCard:
    """Show the reference implementation of exercise ``name`` (refused in graded mode)."""
    _lab, ex = _find(name)
    if graded_mode():
        return TextCard(f"Solution of {ex.name}", "Not available in graded mode (LABKIT_GRADED=1).")
    try:
        src = inspect.getsource(ex.reference)
    except (OSError, TypeError):
        src = f"{ex.reference_name} (source not available)"
    where = ex.reference_name
    return TextCard(f"Reference solution of {ex.name} ({where})", textwrap.dedent(src), code=True)
