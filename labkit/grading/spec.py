"""The exercise specification: what a lab asks for and how an answer is judged.

A lab is a master ``instructor/source/NN_name.py`` (a jupytext percent notebook) plus a :class:`Lab`
object in ``labkit.exercises.labNN`` listing its :class:`Exercise` objects. Exercises
are matched by *name* (the student's function or variable), never by cell id.

Cases hold plain data only (numbers, strings, numpy arrays of numbers or bools, and
lists/tuples/dicts of those) because they travel between the trusted judge and the
student's sandboxed kernel as JSON/npz, never as pickles.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = ["Case", "Outcome", "Exercise", "Lab", "compare_outputs"]


@dataclass(frozen=True)
class Case:
    """One call of an exercise: ``fn(*args, **kwargs)``.

    Parameters
    ----------
    args, kwargs
        Plain data only (see the module docstring).
    label : str
        Short description shown to the student for public cases ("8 points, no noise").
    """

    args: tuple[Any, ...] = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    label: str = ""


@dataclass(frozen=True)
class Outcome:
    """The verdict on one case: passed or not, and a message that teaches."""

    passed: bool
    message: str = ""


@dataclass(frozen=True)
class Exercise:
    """One graded exercise.

    Parameters
    ----------
    name : str
        The function (or variable) the student defines; unique across all labs.
    title : str
        Human title ("Build the DLT matrix").
    points : float
        Points for passing every case; partial credit is proportional to cases passed.
    reference : callable
        The library's reference solution, called with the same arguments as the student.
        For ``kind="variable"`` it takes no argument and returns the expected value.
    public_cases : callable () -> sequence of Case
        Cases students see and run with ``labkit.check``.
    hidden_cases : callable (rng) -> sequence of Case, optional
        Generator of hidden cases from a seed chosen at grading time.
    kind : {"function", "variable"}
        A function called on each case, or a variable whose value is compared.
    rtol, atol : float
        Tolerances of the default comparison :func:`compare_outputs`.
    compare : callable (got, expected, case) -> Outcome, optional
        A custom comparison (e.g. equality up to scale and sign). Runs in the judge.
    hints : tuple of str
        Progressive hints, from a nudge to nearly the answer.
    banned : tuple of str
        Dotted names of callables that must not be reached while this exercise is graded,
        e.g. ``"cv2.calibrateCamera"``. The reference itself is always banned.
    why : str
        One sentence on why the exercise matters, shown with the hints.
    """

    name: str
    title: str
    points: float
    reference: Callable[..., Any]
    public_cases: Callable[[], Sequence[Case]]
    hidden_cases: Callable[[np.random.Generator], Sequence[Case]] | None = None
    kind: Literal["function", "variable"] = "function"
    rtol: float = 1e-7
    atol: float = 1e-9
    compare: Callable[[Any, Any, Case], Outcome] | None = None
    hints: tuple[str, ...] = ()
    banned: tuple[str, ...] = ()
    why: str = ""

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"exercise name must be a Python identifier, got {self.name!r}")
        if self.kind not in ("function", "variable"):
            raise ValueError(f"kind must be 'function' or 'variable', got {self.kind!r}")
        if self.points < 0:
            raise ValueError(f"points must be >= 0, got {self.points}")

    @property
    def reference_name(self) -> str:
        """Dotted name of the reference function (always banned while grading)."""
        ref = self.reference
        return f"{getattr(ref, '__module__', '?')}.{getattr(ref, '__qualname__', '?')}"

    def judge(self, got: Any, expected: Any, case: Case) -> Outcome:
        """Compare a student's output with the reference output for ``case``."""
        if self.compare is not None:
            return self.compare(got, expected, case)
        return compare_outputs(got, expected, rtol=self.rtol, atol=self.atol)


@dataclass(frozen=True)
class Lab:
    """A lab: its number, notebook name, title and exercises (in notebook order)."""

    number: str
    name: str
    title: str
    exercises: tuple[Exercise, ...]

    def __post_init__(self) -> None:
        names = [e.name for e in self.exercises]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"lab {self.number}: duplicate exercise names {sorted(dup)}")

    @property
    def notebook(self) -> str:
        """File name of the notebook, e.g. ``"01_least_squares_calibration.ipynb"``."""
        return f"{self.number}_{self.name}.ipynb"

    @property
    def total_points(self) -> float:
        """Sum of the exercises' points."""
        return float(sum(e.points for e in self.exercises))

    def exercise(self, name: str) -> Exercise:
        """Return the exercise called ``name``."""
        for e in self.exercises:
            if e.name == name:
                return e
        known = ", ".join(e.name for e in self.exercises)
        raise KeyError(f"lab {self.number} has no exercise {name!r}; its exercises: {known}")


def _describe(x: Any) -> str:
    if x is None:
        return "None (did the function forget to `return`?)"
    if isinstance(x, np.ndarray):
        return f"array of shape {x.shape}"
    return type(x).__name__


def compare_outputs(
    got: Any, expected: Any, *, rtol: float, atol: float, path: str = ""
) -> Outcome:
    """Default comparison: same structure, same shapes, values within tolerance.

    Tuples and lists are compared element by element, dicts key by key; numbers and arrays
    with ``|got - expected| <= atol + rtol * |expected|``. The message names the first
    failing element, the expected shape and the tolerance.

    Examples
    --------
    >>> compare_outputs(np.array([1.0, 2.0]), np.array([1.0, 2.5]), rtol=0, atol=1e-9).message
    'element [1]: expected 2.5, got 2, off by 0.5 (tolerance atol=1e-09, rtol=0)'
    """
    where = f"{path}: " if path else ""
    if isinstance(expected, (tuple, list)):
        if not isinstance(got, (tuple, list)) or len(got) != len(expected):
            return Outcome(
                False,
                f"{where}expected a tuple of {len(expected)} values, got {_describe(got)}"
                + (f" of length {len(got)}" if isinstance(got, (tuple, list)) else ""),
            )
        for i, (g, e) in enumerate(zip(got, expected, strict=True)):
            out = compare_outputs(
                g, e, rtol=rtol, atol=atol, path=f"{path}[{i}]" if path else f"output [{i}]"
            )
            if not out.passed:
                return out
        return Outcome(True)
    if isinstance(expected, Mapping):
        if not isinstance(got, Mapping) or set(got) != set(expected):
            return Outcome(
                False, f"{where}expected a dict with keys {sorted(expected)}, got {_describe(got)}"
            )
        for k in expected:
            out = compare_outputs(got[k], expected[k], rtol=rtol, atol=atol, path=f"{path}[{k!r}]")
            if not out.passed:
                return out
        return Outcome(True)
    if isinstance(expected, str) or isinstance(expected, bool):
        ok = type(got) is type(expected) and got == expected
        return Outcome(ok, "" if ok else f"{where}expected {expected!r}, got {got!r}")
    exp = np.asarray(expected)
    if got is None:
        return Outcome(False, f"{where}expected {_describe(expected)}, got {_describe(got)}")
    try:
        g = np.asarray(got, dtype=np.float64) if exp.dtype.kind in "fiu" else np.asarray(got)
    except (TypeError, ValueError):
        return Outcome(False, f"{where}expected {_describe(expected)}, got {_describe(got)}")
    if g.shape != exp.shape:
        hint = ""
        if g.ndim == 2 and g.shape == exp.shape[::-1]:
            hint = " (transposed? labkit stacks points as rows: use `.T`)"
        return Outcome(False, f"{where}expected shape {exp.shape}, got shape {g.shape}{hint}")
    if exp.dtype.kind == "b":
        bad = np.argwhere(g != exp)
        if bad.size:
            idx = tuple(int(i) for i in bad[0])
            return Outcome(False, f"{where}element {list(idx)}: expected {exp[idx]}, got {g[idx]}")
        return Outcome(True)
    if not np.all(np.isfinite(g)):
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(g))[0]) if g.ndim else ()
        return Outcome(False, f"{where}output contains NaN or inf (first at {list(idx)})")
    close = np.abs(g - exp) <= atol + rtol * np.abs(exp)
    if not np.all(close):
        idx = tuple(int(i) for i in np.argwhere(~close)[0]) if exp.ndim else ()
        e_v, g_v = (exp[idx], g[idx]) if exp.ndim else (exp, g)
        loc = f"element {list(idx)}" if exp.ndim else "value"
        diff = abs(float(g_v) - float(e_v))
        return Outcome(
            False,
            f"{where}{loc}: expected {float(e_v):.10g}, got {float(g_v):.10g}, "
            f"off by {diff:.2g} (tolerance atol={atol:g}, rtol={rtol:g})",
        )
    return Outcome(True)
