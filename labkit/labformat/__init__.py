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
>>> ex.judge(5.0, ex.reference(*case.args), case).passed
True
>>> ex.judge(6.0, ex.reference(*case.args), case).message
'value: expected 5, got 6, off by 1 (tolerance atol=1e-09, rtol=1e-07).'
>>> lab = Lab("99", "demo", "A demo lab", (ex,))
>>> lab.notebook, lab.total_points, ex.reference_name
('99_demo.ipynb', 1.0, 'numpy.sum')
"""

from __future__ import annotations

import copy
import importlib
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from labkit.labformat.answers import Outcome, compare_outputs, diagnose, frozen

__all__ = [
    "Case",
    "Outcome",
    "Mistake",
    "Exercise",
    "Lab",
    "compare_outputs",
    "diagnose",
    "frozen",
    "resolve_dotted",
]


@dataclass(frozen=True)
class Case:
    """One call of an exercise: ``fn(*args, **kwargs)``.

    Parameters
    ----------
    args, kwargs
        Plain data only (see the module docstring).
    label : str
        Short description shown to the student for public cases ("8 points, no noise").
    category : str
        For hidden cases: what kind of case it is ("a board tilted 70°", "noise 1 px"),
        shown in the feedback when it fails. Never an input or an expected value.
    requires : tuple of str
        Concepts the case tests ("normalisation"): some catalogued :class:`Mistake` that
        ``lacks`` each of them must fail this case (``tests/test_mistakes.py`` checks it).
    scored : bool
        False for a case added after a cohort handed in: ``labkit.check`` runs it and the
        feedback names its failure, but it counts for no points, so that submissions made
        against the earlier lab grade exactly as before (the points of labs 00-04 are fixed).

    Examples
    --------
    >>> case = Case(args=(np.eye(3),), kwargs={"tol": 1e-9}, label="identity")
    >>> case.label, dict(case.kwargs)
    ('identity', {'tol': 1e-09})
    >>> Case(label="noisy", category="noise 1 px", requires=("normalisation",)).requires
    ('normalisation',)
    """

    args: tuple[Any, ...] = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    label: str = ""
    category: str = ""
    requires: tuple[str, ...] = ()
    scored: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.requires, str):
            raise TypeError(f"requires must be a tuple of concepts, e.g. ({self.requires!r},)")


@dataclass(frozen=True)
class Mistake:
    """A catalogued wrong implementation of an exercise, and what the feedback must name.

    Parameters
    ----------
    name : str
        Short identifier ("transposed", "degrees", "in_place").
    implementation : callable
        The wrong implementation, with the exercise's signature, written as a student would.
        Self-contained: it may use NumPy as ``np`` and imports in its body, nothing else of
        its module and no other exercise (its source is pasted into a notebook to test the
        grader).
    names : tuple of str
        Substrings (case-insensitive) that must all appear in what the student is told
        about the failing cases. Required when ``loses_points``.
    loses_points : bool, keyword-only
        False for an equivalent answer that must be accepted (full marks).
    lacks : tuple of str, keyword-only
        Concepts this implementation lacks, matched against :attr:`Case.requires`.
    explain : str, keyword-only
        If set, the comparison recognises this mistake: a failing answer that matches the
        implementation's output on the case gets this sentence (value-free: it is shown for
        hidden cases too).
    public : bool, keyword-only
        The public cases catch it (default). False: only hidden cases can; say why in ``note``.
    note : str, keyword-only
        For the catalogue's reader (why it is a typical mistake, why only hidden cases catch it).
    costs_points : bool, keyword-only
        False when only cases with ``scored=False`` catch it: the check fails and names it,
        the grade does not change (cases added after a cohort handed in cost no points).

    Raises
    ------
    ValueError
        If ``name`` is empty, or a mistake that loses points names nothing.

    Examples
    --------
    >>> m = Mistake("negated", lambda x: -x, names=("sign",))
    >>> m.loses_points, m.implementation(2.0)
    (True, -2.0)
    >>> Mistake("vague", lambda x: x)
    Traceback (most recent call last):
    ...
    ValueError: mistake 'vague': say what the message must name (names=("...",)) or set loses_points=False
    """  # noqa: E501

    name: str
    implementation: Callable[..., Any]
    names: tuple[str, ...] = ()
    loses_points: bool = field(default=True, kw_only=True)
    lacks: tuple[str, ...] = field(default=(), kw_only=True)
    explain: str = field(default="", kw_only=True)
    public: bool = field(default=True, kw_only=True)
    note: str = field(default="", kw_only=True)
    costs_points: bool = field(default=True, kw_only=True)

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("a mistake needs a name")
        for attr in ("names", "lacks"):
            if isinstance(getattr(self, attr), str):
                raise TypeError(f"mistake {self.name!r}: {attr} must be a tuple of str")
        if self.loses_points and not self.names:
            raise ValueError(
                f"mistake {self.name!r}: say what the message must name "
                '(names=("...",)) or set loses_points=False'
            )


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
    mistakes : tuple of Mistake
        The catalogue of wrong implementations students really write; each must lose points
        and be named by the feedback (``tests/test_mistakes.py``), and those with an
        ``explain`` are recognised by :meth:`judge`.
    time_limit : float
        Seconds ``labkit.check`` gives the student's function for all public cases together.

    Raises
    ------
    ValueError
        If ``name`` is not a Python identifier, ``kind`` is unknown, ``points < 0``, two
        mistakes share a name, or a variable exercise lists mistakes.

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
    mistakes: tuple[Mistake, ...] = ()
    time_limit: float = 20.0

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"exercise name must be a Python identifier, got {self.name!r}")
        if self.kind not in ("function", "variable"):
            raise ValueError(f"kind must be 'function' or 'variable', got {self.kind!r}")
        if self.points < 0:
            raise ValueError(f"points must be >= 0, got {self.points}")
        names = [m.name for m in self.mistakes]
        if len(set(names)) != len(names):
            raise ValueError(f"exercise {self.name!r}: two mistakes share a name in {names}")
        if self.mistakes and self.kind != "function":
            raise ValueError(f"exercise {self.name!r}: only function exercises list mistakes")

    @property
    def reference_name(self) -> str:
        """Dotted name of the reference function (always banned while grading)."""
        ref = self.reference
        return f"{getattr(ref, '__module__', '?')}.{getattr(ref, '__qualname__', '?')}"

    def judge(
        self,
        got: Any,
        expected: Any,
        case: Case,
        *,
        mistake_outputs: Mapping[str, Any] | None = None,
    ) -> Outcome:
        """Compare a student's output with the reference output for ``case``.

        The exercise's ``compare`` (default :func:`compare_outputs`) decides; a failing
        answer that matches a catalogued mistake with an ``explain`` gets that sentence.

        Parameters
        ----------
        got, expected
            The student's output and the reference's.
        case : Case
            The case (its inputs are needed to recognise mistakes).
        mistake_outputs : mapping, keyword-only, optional
            ``{mistake name: its output on this case}`` computed beforehand (the judge does
            it once per batch, :meth:`mistake_outputs`); computed here when missing.
        """
        out = (
            self.compare(got, expected, case)
            if self.compare is not None
            else compare_outputs(got, expected, rtol=self.rtol, atol=self.atol)
        )
        if out.passed or not any(m.explain for m in self.mistakes):
            return out
        if mistake_outputs is None:
            mistake_outputs = self.mistake_outputs(case)
        said = []
        rtol, atol = max(self.rtol, 1e-6), max(self.atol, 1e-9)
        for m in self.mistakes:
            if not m.explain or m.name not in mistake_outputs:
                continue
            wrong = mistake_outputs[m.name]
            try:
                if compare_outputs(wrong, expected, rtol=rtol, atol=atol).passed:
                    continue  # this case cannot tell the mistake from the right answer
                if compare_outputs(got, wrong, rtol=rtol, atol=atol).passed:
                    said.append(m.explain)
            except Exception:  # noqa: BLE001 - recognising is a bonus, never a failure
                continue
        if not said:
            return out
        if self.compare is None:  # the recognised mistake replaces the generic diagnosis
            out = compare_outputs(got, expected, rtol=self.rtol, atol=self.atol, explain=False)
            return Outcome(
                False, " ".join([out.message, *said]), diagnosis=" ".join(said), kind=out.kind
            )
        return Outcome(
            False,
            " ".join([out.message, *said]).strip(),
            diagnosis=" ".join([*said, out.diagnosis]).strip(),
            kind=out.kind or "values",
        )

    def mistake_outputs(self, case: Case) -> dict[str, Any]:
        """Return the outputs of the catalogued mistakes that have an ``explain``, on ``case``.

        A mistake that raises on the case is left out.
        """
        outputs: dict[str, Any] = {}
        for m in self.mistakes:
            if not m.explain:
                continue
            try:  # quietly: a catalogued mistake's warnings are not the student's
                with warnings.catch_warnings(), np.errstate(all="ignore"):
                    warnings.simplefilter("ignore")
                    outputs[m.name] = m.implementation(
                        *copy.deepcopy(case.args), **copy.deepcopy(dict(case.kwargs))
                    )
            except Exception:  # noqa: BLE001 - a mistake may crash on some case
                continue
        return outputs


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
    summary : str, keyword-only
        One line on what the lab teaches (the start page ``labs/index.ipynb`` shows it).
    minutes : int, keyword-only
        Estimated time to work through the lab (0: not given).
    prerequisites : tuple of str, keyword-only
        What to know or have done first ("Lab 00", "least squares").
    objectives : tuple of str, keyword-only
        Learning objectives ("write the DLT as A q = 0 and solve it by the SVD").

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
    summary: str = field(default="", kw_only=True)
    minutes: int = field(default=0, kw_only=True)
    prerequisites: tuple[str, ...] = field(default=(), kw_only=True)
    objectives: tuple[str, ...] = field(default=(), kw_only=True)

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
