"""The lab format: what a lab asks for and how an answer is judged.

This module is neutral ground: the lab specifications (:mod:`labkit.exercises`) and the
grader (:mod:`labkit.grading`) both import it, and it imports neither, so the two never
import each other in a cycle (grading may import the exercises, never the reverse).

A lab is a master ``instructor/source/NN_name.py`` (a jupytext percent notebook) plus a
package ``labkit.exercises.labNN`` whose ``LAB`` (a :class:`Lab`) lists its
:class:`Exercise` objects. Exercises are matched by *name* (the student's function or
variable), never by cell id.

Cases hold plain data only (numbers, strings, numpy arrays of numbers or bools, and
lists/tuples/dicts of those) because they travel between the trusted judge and the
student's sandboxed kernel as JSON/npz, never as pickles.

Examples
--------
>>> import numpy as np
>>> ex = Exercise(
...     name="total",
...     title="Add the elements",
...     points=1.0,
...     reference=np.sum,
...     public_cases=lambda: [Case(args=(np.array([2.0, 3.0]),), label="two numbers")],
... )
>>> case = ex.public_cases()[0]
>>> ex.judge(5.0, ex.reference(*case.args), case)
Outcome(passed=True, message='')
>>> ex.judge(6.0, ex.reference(*case.args), case).message
'value: expected 5, got 6, off by 1 (tolerance atol=1e-09, rtol=1e-07)'
>>> lab = Lab("99", "demo", "A demo lab", (ex,))
>>> lab.notebook, lab.total_points, ex.reference_name
('99_demo.ipynb', 1.0, 'numpy.sum')
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = ["Case", "Outcome", "Exercise", "Lab", "compare_outputs", "resolve_dotted"]


@dataclass(frozen=True)
class Case:
    """One call of an exercise: ``fn(*args, **kwargs)``.

    Parameters
    ----------
    args, kwargs
        Plain data only (see the module docstring).
    label : str
        Short description shown to the student for public cases ("8 points, no noise").

    Examples
    --------
    >>> case = Case(args=(np.eye(3),), kwargs={"tol": 1e-9}, label="identity")
    >>> case.label, dict(case.kwargs)
    ('identity', {'tol': 1e-09})
    """

    args: tuple[Any, ...] = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    label: str = ""


@dataclass(frozen=True)
class Outcome:
    """The verdict on one case: passed or not, and a message that teaches.

    Examples
    --------
    >>> Outcome(False, "expected shape (3,), got shape (2,)").passed
    False
    """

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

    Raises
    ------
    ValueError
        If ``name`` is not a Python identifier, ``kind`` is unknown or ``points < 0``.

    Examples
    --------
    >>> ex = Exercise("scale", "Scale a vector", 1.0, np.multiply, lambda: [Case(args=(2.0, 3.0))])
    >>> ex.judge(6.0, 6.0, Case()).passed, ex.kind
    (True, 'function')
    >>> Exercise("not valid", "Bad", 1.0, np.multiply, lambda: [])
    Traceback (most recent call last):
    ...
    ValueError: exercise name must be a Python identifier, got 'not valid'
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
    """A lab: its number, notebook name, title and exercises (in notebook order).

    Parameters
    ----------
    number : str
        Two digits, ``"00"`` to ``"99"``; the master is ``instructor/source/NN_name.py``.
    name : str
        The notebook's name after the number (``"least_squares_calibration"``).
    title : str
        Human title, shown in feedback and gradebooks.
    exercises : tuple of Exercise
        In notebook order; names must be unique.

    Raises
    ------
    ValueError
        If two exercises share a name.

    Examples
    --------
    >>> ex = Exercise("scale", "Scale a vector", 2.0, np.multiply, lambda: [])
    >>> lab = Lab("99", "demo", "A demo lab", (ex,))
    >>> lab.notebook, lab.total_points, lab.exercise("scale") is ex
    ('99_demo.ipynb', 2.0, True)
    """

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


def resolve_dotted(dotted: str) -> Any:
    """Return the object a dotted name such as ``"cv2.calibrateCamera"`` names.

    The longest importable prefix is imported as a module and the rest is looked up as
    attributes, so ``"labkit.models.pinhole.PinholeCamera.project"`` gives the method.
    Used to check that every ``banned`` name and every reference of a lab exists.

    Parameters
    ----------
    dotted : str
        ``module.attribute...``, e.g. ``"numpy.linalg.svd"``.

    Returns
    -------
    object
        The module attribute (or the module itself).

    Raises
    ------
    ValueError
        If ``dotted`` is empty or not made of identifiers.
    LookupError
        If no prefix is an importable module or an attribute is missing; the message
        says which part was not found.

    Examples
    --------
    >>> resolve_dotted("numpy.linalg.svd").__name__
    'svd'
    >>> resolve_dotted("numpy.linalg.no_such_function")
    Traceback (most recent call last):
    ...
    LookupError: 'numpy.linalg.no_such_function': module 'numpy.linalg' has no attribute 'no_such_function'
    """  # noqa: E501
    parts = dotted.split(".") if isinstance(dotted, str) else []
    if not parts or not all(p.isidentifier() for p in parts):
        raise ValueError(f"expected a dotted name such as 'cv2.calibrateCamera', got {dotted!r}")
    for i in range(len(parts), 0, -1):
        mod_name = ".".join(parts[:i])
        try:
            obj: Any = importlib.import_module(mod_name)
        except ImportError as exc:
            missing = getattr(exc, "name", None)
            if missing is not None and not (mod_name + ".").startswith(missing + "."):
                # the module exists but one of *its* imports failed: say so, do not hide it
                raise LookupError(f"{dotted!r}: importing {mod_name!r} failed ({exc})") from exc
            continue
        where = mod_name
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                kind = "module" if where == mod_name else "object"
                raise LookupError(f"{dotted!r}: {kind} {where!r} has no attribute {attr!r}")
            obj = getattr(obj, attr)
            where = f"{where}.{attr}"
        return obj
    raise LookupError(f"{dotted!r}: no importable module {parts[0]!r}; is it installed?")
