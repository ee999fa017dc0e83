"""What students call in a lab notebook: ``check``, ``ready``, ``hint`` and ``show_solution``.

``labkit.check("name")`` runs the exercise's *public* cases on the student's function
(found by name in the notebook) and returns a small report that Jupyter shows as HTML and
a terminal as text. This self-check runs in the student's own kernel, which is fine: it
teaches, it does not grade. Grading (:mod:`labkit.grading.judge`) never trusts the kernel.

- Each case gets copies of its inputs; a function that changes an input in place fails
  that case with a message naming the argument (the notebook's own data is never handed
  to it). An exception names the student's cell and line; the public cases of an exercise
  share a time limit (``Exercise.time_limit``, or ``check(..., timeout=)``).
- ``labkit.check()`` with no argument shows the whole lab: every exercise, its points,
  passed / failed / to do, and the total.
- ``labkit.ready("name", ...)`` guards a cell that needs finished exercises: True when they
  pass their public check, else one friendly line and False, never an error, so Run All
  reaches the end of the notebook.

In graded mode (environment variable ``LABKIT_GRADED=1``, set by the grader and usable by an
instructor for an exam) ``check`` does nothing, ``ready`` only asks that the names exist and
``show_solution`` refuses.
"""

from __future__ import annotations

import contextlib
import copy
import html
import inspect
import os
import re
import signal
import sys
import sysconfig
import textwrap
import threading
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from labkit.labformat import Case, Exercise, Lab, Outcome
from labkit.labformat.answers import changed_values, error_advice, mutation_outcome

__all__ = [
    "check",
    "ready",
    "hint",
    "show_solution",
    "CheckReport",
    "LabReport",
    "ReadyNotice",
    "TextCard",
    "graded_mode",
    "reset_hints",
    "run_case",
]

_HINTS_SHOWN: dict[str, int] = {}
_WHY_SHOWN: set[str] = set()
#: exercise name -> (the function checked, its status: "" when it passed)
_READY: dict[str, tuple[Any, str]] = {}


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
    status: str = "checked"  # checked | not implemented | missing | graded mode | timeout
    note: str = ""
    hint: str = ""

    @property
    def passed(self) -> bool:
        """Every public case passed."""
        return self.status == "checked" and bool(self.cases) and all(c.passed for c in self.cases)

    @property
    def failures(self) -> str:
        """The messages of the failing cases (what the student is told is wrong)."""
        return " ".join(c.message for c in self.cases if not c.passed) + (
            f" {self.note}" if self.status == "timeout" else ""
        )

    def _summary(self) -> str:
        if self.status == "graded mode":
            return "graded run: labkit.check does nothing here."
        if self.status == "not implemented":
            return (
                "not implemented yet: replace the `raise NotImplementedError(...)` line of "
                f"`{self.name}` with your code, run that cell, then run this one again."
            )
        if self.status in ("missing", "timeout"):
            return self.note
        n_ok = sum(c.passed for c in self.cases)
        n = len(self.cases)
        if self.passed:
            cases = (
                "the public case passes"
                if n == 1
                else ("both public cases pass" if n == 2 else f"all {n} public cases pass")
            )
            if self.has_hidden:
                return (
                    f"{cases}. Hidden cases will also be graded when you hand in: make sure "
                    "your code works for any valid input."
                )
            return f"{cases} ({_pts(self.points)})."
        return f"{n_ok} of {n} public case{'' if n == 1 else 's'} pass{'es' if n == 1 else ''}."

    def __str__(self) -> str:
        mark = "PASS" if self.passed else ("TODO" if self.status == "not implemented" else "FAIL")
        if self.status == "graded mode":
            mark = "SKIP"
        lines = [
            f"[{mark}] {self.name} — {self.title} ({_pts(self.points)})",
            f"  {self._summary()}",
        ]
        if self.status in ("checked", "timeout"):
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
        if self.status in ("checked", "timeout"):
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


def _find(name: str) -> tuple[Lab, Exercise]:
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


def _caller_namespace(depth: int = 2) -> dict[str, Any]:
    frame = sys._getframe(depth)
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


def _show(obj: Any) -> None:
    """Display ``obj`` in Jupyter (HTML), or print it elsewhere."""
    try:
        from IPython import get_ipython

        if get_ipython() is not None:
            from IPython.display import display

            display(obj)
            return
    except ImportError:
        pass
    print(str(obj))


# ----------------------------------------------------------------------- one call


class CheckTimeout(BaseException):
    """Raised in the student's function when a check's time limit is reached.

    A ``BaseException`` so that the student's own ``except Exception`` cannot swallow it.
    """


@contextlib.contextmanager
def _time_limit(seconds: float | None) -> Iterator[None]:
    """Raise :class:`CheckTimeout` in this thread after ``seconds`` (POSIX main thread).

    Elsewhere (Windows, a worker thread) there is no limit. A timer already armed (pytest's
    timeout, say) is re-armed with what is left of it afterwards.
    """
    usable = (
        seconds is not None
        and seconds > 0
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if not usable:
        yield
        return

    def _expired(signum: int, frame: Any) -> None:
        raise CheckTimeout()

    t0 = time.monotonic()
    previous = signal.signal(signal.SIGALRM, _expired)
    old_delay, old_interval = signal.setitimer(signal.ITIMER_REAL, float(seconds))  # type: ignore[arg-type]
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if old_delay > 0:
            left = old_delay - (time.monotonic() - t0)
            signal.setitimer(signal.ITIMER_REAL, max(left, 1e-3), old_interval)


def _library_dirs() -> tuple[str, ...]:
    dirs = {str(Path(__file__).resolve().parents[1])}  # the labkit package
    for key in ("stdlib", "platstdlib", "purelib", "platlib"):
        path = sysconfig.get_paths().get(key)
        if path:
            dirs.add(str(Path(path).resolve()))
    return tuple(sorted(dirs))


def _cell_label(filename: str) -> str:
    """``Cell In[7]`` for a Jupyter cell (as Jupyter's tracebacks say), else the file name."""
    try:
        from IPython import get_ipython

        ip = get_ipython()
        if ip is not None:
            named = ip.compile.format_code_name(filename)
            if named:
                return f"{named[0]} {named[1]}"
    except Exception:  # noqa: BLE001 - an old or odd IPython: fall back to the file name
        pass
    return os.path.basename(filename)


def where_raised(exc: BaseException) -> str:
    """Return ``"Cell In[7], line 3, in `f`: `return a / b`"`` for the student's frame.

    The deepest frame of the traceback that is not labkit, the standard library or an
    installed package (so the student's own cell or file). ``""`` if there is none.
    """
    lib = _library_dirs()
    user = []
    for fr in traceback.extract_tb(exc.__traceback__):
        fname = fr.filename or ""
        if fname.startswith("<frozen") or fname.startswith("<labkit"):
            continue
        try:
            resolved = str(Path(fname).resolve()) if not fname.startswith("<") else fname
        except (OSError, ValueError):
            resolved = fname
        if any(resolved.startswith(d + os.sep) for d in lib):
            continue
        user.append(fr)
    if not user:
        return ""
    fr = user[-1]
    code = (fr.line or "").strip()
    text = f"{_cell_label(fr.filename)}, line {fr.lineno}, in `{fr.name}`"
    return text + (f": `{code}`" if code else "")


def _positional_names(fn: Any) -> list[str]:
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return []
    kinds = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    return [p.name for p in params if p.kind in kinds]


@dataclass
class _Call:
    """What one protected call did: its value or exception, and the inputs it changed."""

    value: Any = None
    error: BaseException | None = None
    changed: list[tuple[str, int, int, int]] = field(default_factory=list)
    seconds: float = 0.0


def _protected_call(fn: Any, case: Case, timeout: float | None) -> _Call:
    """Call ``fn`` on copies of the case's inputs, under a time limit; see what changed."""
    args, kwargs = copy.deepcopy(case.args), copy.deepcopy(dict(case.kwargs))
    call = _Call()
    t0 = time.perf_counter()
    try:
        with _time_limit(timeout):
            call.value = fn(*args, **kwargs)
    except CheckTimeout as exc:
        call.error = exc
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 - any error of the student's code is feedback
        call.error = exc
    call.seconds = time.perf_counter() - t0
    names = _positional_names(fn)
    for i, (before, after) in enumerate(zip(case.args, args, strict=True)):
        n_changed, n_values = changed_values(before, after)
        if n_changed:
            call.changed.append((names[i] if i < len(names) else "", i + 1, n_changed, n_values))
    for k in case.kwargs:
        n_changed, n_values = changed_values(case.kwargs[k], kwargs[k])
        if n_changed:
            call.changed.append((k, 0, n_changed, n_values))
    return call


def run_case(ex: Exercise, fn: Any, case: Case, *, timeout: float | None = None) -> Outcome:
    """Run one case of ``ex`` on the student's ``fn`` as ``labkit.check`` does.

    ``fn`` gets copies of the inputs (a changed input fails the case, ``kind="mutated"``);
    an exception is reported with the student's line (``kind="error"``), a stub as "not
    implemented yet", a time-out as ``kind="timeout"``; otherwise the exercise judges the
    output (:meth:`Exercise.judge`, which recognises catalogued mistakes).

    Examples
    --------
    >>> from labkit.exercises import find_exercise
    >>> _, ex = find_exercise("from_homogeneous_points")
    >>> def f(ph):
    ...     ph /= ph[:, -1:]
    ...     return ph[:, :-1]
    >>> out = run_case(ex, f, ex.public_cases()[0])
    >>> out.kind, "`ph` (argument 1) in place" in out.message
    ('mutated', True)
    """
    call = _protected_call(fn, case, timeout)
    if isinstance(call.error, CheckTimeout):
        return Outcome(
            False,
            f"stopped after {timeout:g} s: `{ex.name}` did not return (an endless loop? a "
            "`while` whose condition never becomes false?)",
            diagnosis="did not return within the time limit (an endless loop?)",
            kind="timeout",
        )
    if isinstance(call.error, NotImplementedError):
        return Outcome(False, "not implemented yet", kind="missing")
    if call.error is not None:
        exc = call.error
        where = where_raised(exc)
        text = f"raised {type(exc).__name__}: {exc}".rstrip(": ")
        advice = error_advice(type(exc).__name__, str(exc))
        if advice:
            text += f" ({advice})"
        return Outcome(
            False,
            text + (f" ({where})" if where else ""),
            diagnosis=f"raised {type(exc).__name__}"
            + (f" ({where})" if where else "")
            + (f": {advice}" if advice else ""),
            kind="error",
        )
    expected = ex.reference(*copy.deepcopy(case.args), **copy.deepcopy(dict(case.kwargs)))
    try:
        out = ex.judge(call.value, expected, case)
    except Exception as exc:  # noqa: BLE001
        out = Outcome(
            False, f"the result could not be compared ({type(exc).__name__}: {exc})", kind="type"
        )
    if call.changed:
        name, pos, n_changed, n_values = call.changed[0]
        mut = mutation_outcome(ex.name, name, pos, n_changed, n_values)
        if not out.passed:
            mut = Outcome(
                False,
                f"{mut.message} Besides, {out.message}",
                diagnosis=mut.diagnosis,
                kind="mutated",
            )
        return mut
    return out


def check(
    name: str | None = None, fn: Any = None, *, lab: str | None = None, timeout: float | None = None
) -> CheckReport | LabReport:
    """Run the public cases of exercise ``name`` on your function and report.

    Parameters
    ----------
    name : str, optional
        The exercise (and function) name, e.g. ``"to_homogeneous_points"``. Without it
        (or with a lab number such as ``"02"``), every exercise of the notebook's lab is
        checked and shown as a table with the total (:class:`LabReport`).
    fn : callable, optional
        The function to check; by default the one called ``name`` in the notebook.
    lab : str, keyword-only, optional
        The lab for the table (default: from the notebook's file name, else from the
        exercise names defined in the notebook).
    timeout : float, keyword-only, optional
        Seconds for all public cases together (default: the exercise's ``time_limit``).

    Returns
    -------
    CheckReport or LabReport
        Shown as HTML in Jupyter and as text in a terminal.

    Examples
    --------
    >>> import numpy as np
    >>> def to_homogeneous_points(p):
    ...     p = np.asarray(p, dtype=float)
    ...     return np.hstack([p, np.ones((len(p), 1))])
    >>> print(check("to_homogeneous_points", to_homogeneous_points))  # doctest: +ELLIPSIS
    [PASS] to_homogeneous_points — Append a 1 to every point (1 point)
      all 4 public cases pass. Hidden cases will also be graded ...
    """
    if name is None or (isinstance(name, str) and name.strip().isdigit()):
        ns = _caller_namespace()
        return _check_lab(ns, lab if name is None else name, timeout)
    if graded_mode():  # the grader runs the notebook: nothing to do, and fast
        return CheckReport(name=name, title="", points=0.0, status="graded mode")
    _lab, ex = _find(name)
    if fn is None:
        ns = _caller_namespace()
        fn = ns.get(ex.name, _MISSING)
    return _check_exercise(ex, fn, timeout)


_MISSING = object()


def _check_exercise(ex: Exercise, fn: Any, timeout: float | None) -> CheckReport:
    report = CheckReport(
        name=ex.name,
        title=ex.title,
        points=float(ex.points),
        has_hidden=ex.hidden_cases is not None,
        hint=ex.hints[0] if ex.hints else "",
    )
    if fn is _MISSING:
        report.status = "missing"
        report.note = (
            f"no {'function' if ex.kind == 'function' else 'variable'} called `{ex.name}` "
            "in this notebook yet: run the cell that defines it first (keep the name exactly)."
        )
        return report
    if ex.kind == "variable":
        out = ex.judge(fn, ex.reference(), Case(label="value"))
        report.cases.append(CaseLine("value", out.passed, out.message))
        return report
    if not callable(fn):
        report.status = "missing"
        report.note = f"`{ex.name}` is a {type(fn).__name__}, not a function."
        return report
    budget = ex.time_limit if timeout is None else float(timeout)
    spent = 0.0
    stubs = 0
    cases = list(ex.public_cases())
    for i, case in enumerate(cases):
        label = case.label or f"case {i + 1}"
        left = budget - spent
        if left <= 0:
            report.cases.append(CaseLine(label, False, "not run: the time limit was used up"))
            continue
        t0 = time.perf_counter()
        out = run_case(ex, fn, case, timeout=left)
        spent += time.perf_counter() - t0
        if out.kind == "timeout":
            report.status = "timeout"
            report.note = (
                f"stopped after {budget:g} s: `{ex.name}` did not return (an endless loop? a "
                "`while` whose condition never becomes false?). labkit.check gives the public "
                f"cases {budget:g} s in all; `labkit.check({ex.name!r}, timeout=120)` waits "
                "longer."
            )
            out = Outcome(False, "did not return in time (see above)", kind="timeout")
        stubs += out.kind == "missing" and out.message == "not implemented yet"
        report.cases.append(CaseLine(label, out.passed, out.message))
    if stubs == len(cases):
        report.status = "not implemented"
    if report.hint and not report.passed:
        # the card shows the first hint, so labkit.hint() goes on with the second
        _HINTS_SHOWN[ex.name] = max(_HINTS_SHOWN.get(ex.name, 0), 1)
    _READY[ex.name] = (fn, _status_word(report))
    return report


def _status_word(report: CheckReport) -> str:
    """Say why the exercise is not ready (for :func:`ready`); ``""`` if it passed."""
    if report.passed:
        return ""
    if report.status == "not implemented":
        return "not done yet: it still raises NotImplementedError"
    if report.status == "missing":
        return "not defined yet: run the cell that defines it"
    if report.status == "timeout":
        return "its check ran out of time"
    if any("in place" in c.message for c in report.cases if not c.passed):
        return "its check fails: it changes its input in place"
    return "its check fails"


# ----------------------------------------------------------------------- ready


@dataclass
class ReadyNotice:
    """The one line :func:`ready` shows when a cell is skipped."""

    missing: list[tuple[str, str, str]]  # (name, title, why)

    def _parts(self) -> list[str]:
        return [f"`{n}` ({why})" for n, _t, why in self.missing]

    def _text(self) -> str:
        parts = self._parts()
        needs = parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]
        calls = [f"`labkit.check({n!r})`" for n, _t, _w in self.missing]
        checks = calls[0] if len(calls) == 1 else ", ".join(calls[:-1]) + " and " + calls[-1]
        verb = "passes" if len(calls) == 1 else "both pass" if len(calls) == 2 else "all pass"
        return (
            f"Skipped: this cell needs {needs}. The rest of the notebook still runs; come back "
            f"to this cell when {checks} {verb}."
        )

    def __str__(self) -> str:
        return "⏭ " + self._text()

    __repr__ = __str__

    def _repr_html_(self) -> str:
        return (
            "<div class='labkit-ready' style='border-left:4px solid #9a6700;padding:2px 10px;"
            "margin:4px 0;font-family:sans-serif;font-size:13px;color:#57606a'>&#9197; "
            f"{_html_text(self._text())}</div>"
        )


def ready(*names: str) -> bool:
    """Return True when the named exercises are done; otherwise say so in one line.

    Use it to guard a cell that needs your functions, so that Run All still reaches the
    end of the notebook while an exercise is unfinished::

        if labkit.ready("intrinsic_matrix", "project_pinhole"):
            q = project_pinhole(intrinsic_matrix(500, 500, 319.5, 239.5), R, t, X)

    An exercise is done when its function is defined in the notebook and passes its public
    check (run once per version of the function, then remembered). ``ready`` never raises
    for the student's code. In graded mode it only asks that the names are defined.

    Parameters
    ----------
    *names : str
        Exercise names.

    Returns
    -------
    bool

    Examples
    --------
    >>> def intrinsic_matrix(fx, fy, cx, cy):
    ...     raise NotImplementedError
    >>> ready("intrinsic_matrix")  # doctest: +ELLIPSIS
    ⏭ Skipped: this cell needs `intrinsic_matrix` (not done yet: it still raises ...
    False
    """
    if not names:
        raise TypeError('ready() needs exercise names, e.g. labkit.ready("project_pinhole")')
    ns = _caller_namespace()
    missing: list[tuple[str, str, str]] = []
    for name in names:
        _lab, ex = _find(name)
        fn = ns.get(ex.name, _MISSING)
        if graded_mode():
            why = "" if fn is not _MISSING else "not defined yet"
        elif fn is _MISSING:
            why = "not defined yet: run the cell that defines it"
        else:
            cached = _READY.get(ex.name)
            if cached is not None and cached[0] is fn:
                why = cached[1]
            else:
                try:
                    why = _status_word(_check_exercise(ex, fn, None))
                except Exception as exc:  # noqa: BLE001 - ready() never stops Run All
                    why = f"its check could not run ({type(exc).__name__})"
        if why:
            missing.append((ex.name, ex.title, why))
    if not missing:
        return True
    _show(ReadyNotice(missing))
    return False


# ----------------------------------------------------------------------- the whole lab


@dataclass
class LabRow:
    """One exercise in a :class:`LabReport`."""

    name: str
    title: str
    points: float
    status: str  # passed | failed | to do | not defined
    detail: str = ""

    @property
    def earned(self) -> float:
        """Points the public check gives (all of them when it passes)."""
        return self.points if self.status == "passed" else 0.0


@dataclass
class LabReport:
    """``labkit.check()``: every exercise of the lab, with points and the total."""

    number: str
    title: str
    rows: list[LabRow] = field(default_factory=list)
    note: str = ""

    @property
    def total(self) -> float:
        """Points of the exercises that pass their public check."""
        return float(sum(r.earned for r in self.rows))

    @property
    def max_total(self) -> float:
        """Points available."""
        return float(sum(r.points for r in self.rows))

    def _footer(self) -> str:
        done = sum(r.status == "passed" for r in self.rows)
        return (
            f"{done} of {len(self.rows)} exercises pass their public check: "
            f"{self.total:g} of {self.max_total:g} points so far. Hidden cases are graded when "
            'you hand in; `labkit.check("name")` shows the details of one exercise.'
        )

    def __str__(self) -> str:
        if not self.rows:
            return self.note
        w = max(len(r.name) for r in self.rows)
        lines = [f"Lab {self.number}: {self.title}"]
        if self.note:
            lines.append(self.note)
        for r in self.rows:
            lines.append(
                f"  {r.name:<{w}}  {_pts(r.points):>9}  {r.status:<11}"
                + (f"  {r.detail}" if r.detail else "")
            )
        lines.append(f"  {'total':<{w}}  {self.total:g} / {self.max_total:g}")
        lines.append(self._footer())
        return "\n".join(lines)

    __repr__ = __str__

    def _repr_html_(self) -> str:
        e = html.escape
        if not self.rows:
            return f"<div class='labkit-lab'>{e(self.note)}</div>"
        colors = {
            "passed": "#1a7f37",
            "failed": "#cf222e",
            "to do": "#9a6700",
            "not defined": "#9a6700",
        }
        body = "".join(
            f"<tr><td><code>{e(r.name)}</code></td><td>{e(r.title)}</td>"
            f"<td style='text-align:right'>{r.earned:g} / {r.points:g}</td>"
            f"<td style='color:{colors.get(r.status, '#57606a')}'>{e(r.status)}</td>"
            f"<td style='color:#57606a'>{e(r.detail)}</td></tr>"
            for r in self.rows
        )
        return (
            "<div class='labkit-lab' style='font-family:sans-serif;font-size:13px'>"
            f"<b>Lab {e(self.number)}: {e(self.title)}</b>"
            + (f"<div>{e(self.note)}</div>" if self.note else "")
            + "<table style='border-collapse:collapse;margin:4px 0'><tr><th>exercise</th>"
            "<th>title</th><th>points</th><th>status</th><th></th></tr>"
            f"{body}<tr><td><b>total</b></td><td></td><td style='text-align:right'><b>"
            f"{self.total:g} / {self.max_total:g}</b></td><td></td><td></td></tr></table>"
            f"<div style='color:#57606a'>{_html_text(self._footer())}</div></div>"
        )


def _notebook_lab(ns: dict[str, Any]) -> str | None:
    """Return the lab of the running notebook, from its path (Jupyter's ``__session__``)."""
    for path in (ns.get("__session__"), os.environ.get("JPY_SESSION_NAME")):
        if isinstance(path, str):
            m = re.match(r"^(\d\d)_", os.path.basename(path))
            if m:
                return m.group(1)
    return None


def _check_lab(ns: dict[str, Any], number: str | None, timeout: float | None) -> LabReport:
    from labkit.exercises import all_labs, get_lab

    if number is None:
        number = _notebook_lab(ns)
    if number is None:  # the lab whose exercises this notebook defines most of
        scores = [(sum(ex.name in ns for ex in lab.exercises), lab.number) for lab in all_labs()]
        best = max(scores, default=(0, ""))
        number = best[1] if best[0] else None
    if number is None:
        return LabReport("", "", note='Cannot tell which lab this is: use labkit.check(lab="00").')
    lab = get_lab(number)
    report = LabReport(lab.number, lab.title)
    if graded_mode():
        report.note = "graded run: labkit.check does nothing here."
        return report
    for ex in lab.exercises:
        fn = ns.get(ex.name, _MISSING)
        rep = _check_exercise(ex, fn, timeout)
        n_ok, n = sum(c.passed for c in rep.cases), len(rep.cases)
        if rep.status == "missing":
            status, detail = "not defined", "run the cell that defines it"
        elif rep.status == "not implemented":
            status, detail = "to do", ""
        elif rep.passed:
            status, detail = "passed", f"{n} public case{'' if n == 1 else 's'}"
        else:
            status = "failed"
            detail = (
                "time limit reached" if rep.status == "timeout" else f"{n_ok} of {n} public cases"
            )
        report.rows.append(LabRow(ex.name, ex.title, float(ex.points), status, detail))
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
    if k + 1 == len(ex.hints):
        body += "\n(That was the last hint.)"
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
