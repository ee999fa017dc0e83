"""Lab 05's mistake catalogue: the wrong implementations students really write, as code.

Each :class:`Mistake` is a function with the exercise's signature that does what a
student who made that mistake would do. :func:`diagnosing` wraps an exercise's comparison
so that when an answer fails, the judge also runs the catalogued mistakes on the same
inputs (in its own process, on plain data) and, if the answer matches one of them, says
which: "this is what happens when ...". Tests check that every mistake loses points and
is named.

(The lab-independent mechanism is being built for all labs on branch ``feedback``; this
module keeps lab 05's catalogue in a form it can adopt: a name, a message and a function.)
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from labkit.labformat import Case, Outcome, compare_outputs

__all__ = ["Mistake", "diagnosing"]


@dataclass(frozen=True)
class Mistake:
    """A catalogued wrong implementation.

    Parameters
    ----------
    name : str
        Short identifier (``"arccos"``).
    message : str
        What went wrong, completing "this looks like ..." ("the unsigned arccos angle of
        Eq. 20").
    fn : callable
        The wrong implementation, same signature as the exercise.

    Examples
    --------
    >>> m = Mistake("double", "doubling instead of adding one", lambda x: 2 * x)
    >>> m.fn(3)
    6
    """

    name: str
    message: str
    fn: Callable[..., Any]


def _flat(x: Any) -> np.ndarray | None:
    """All numbers of a (nested) output as one float vector, or None if not numeric."""
    if isinstance(x, (tuple, list)):
        parts = [_flat(v) for v in x]
        arrays = [p for p in parts if p is not None]
        if len(arrays) < len(parts):
            return None
        return np.concatenate(arrays) if arrays else np.zeros(0)
    try:
        return np.asarray(x, dtype=float).ravel()
    except (TypeError, ValueError):
        return None


def _distance(a: Any, b: Any) -> float:
    """Largest absolute difference of two outputs of the same shape (inf if not comparable)."""
    fa, fb = _flat(a), _flat(b)
    if fa is None or fb is None or fa.shape != fb.shape:
        return float("inf")
    same = (fa == fb) | (np.isnan(fa) & np.isnan(fb))
    with np.errstate(invalid="ignore"):
        d = np.where(same, 0.0, np.abs(fa - fb))
    return float(np.max(d)) if d.size else 0.0


def diagnosing(
    compare: Callable[[Any, Any, Case], Outcome] | None,
    mistakes: Sequence[Mistake],
    *,
    rtol: float,
    atol: float,
    sign_free: bool = False,
) -> Callable[[Any, Any, Case], Outcome]:
    """Wrap a comparison so that a failing answer that matches a catalogued mistake is named.

    Parameters
    ----------
    compare : callable ``(got, expected, case) -> Outcome`` or None
        The exercise's comparison (``None``: :func:`labkit.labformat.compare_outputs` with
        ``rtol``, ``atol``).
    mistakes : sequence of Mistake
    rtol, atol : float
        The exercise's tolerances.
    sign_free : bool, keyword-only
        The answer is defined up to its sign (a plane ``(n, d)``): compare with both.

    Returns
    -------
    callable ``(got, expected, case) -> Outcome``

    Notes
    -----
    A failing answer is attributed to the catalogued mistake whose output on the same
    inputs it is closest to, if it is at least twenty times closer to it than to the
    expected answer (or within the exercise's tolerance of it): a mistake implemented a
    little differently (another formula, another library) is still recognised, an
    unrelated wrong answer is not.

    Examples
    --------
    >>> from labkit.labformat import Case
    >>> judge = diagnosing(None, [Mistake("double", "doubling", lambda x: 2.0 * x)],
    ...                    rtol=1e-9, atol=1e-9)
    >>> judge(6.0, 4.0, Case(args=(3.0,))).message
    'value: expected 4, got 6, off by 2 (tolerance atol=1e-09, rtol=1e-09). -- this looks like doubling [double]'
    """  # noqa: E501

    def base(got: Any, expected: Any, case: Case) -> Outcome:
        if compare is not None:
            return compare(got, expected, case)
        return compare_outputs(got, expected, rtol=rtol, atol=atol)

    def distance(got: Any, other: Any) -> float:
        d = _distance(got, other)
        if sign_free:
            g = _flat(got)
            if g is not None:
                d = min(d, _distance(-g, _flat(other)))
        return d

    def judge(got: Any, expected: Any, case: Case) -> Outcome:
        out = base(got, expected, case)
        if out.passed:
            return out
        d_exp = distance(got, expected)
        best: tuple[float, Mistake] | None = None
        for m in mistakes:
            try:
                with warnings.catch_warnings(), np.errstate(all="ignore"):
                    warnings.simplefilter("ignore")
                    wrong = m.fn(*case.args, **dict(case.kwargs))
            except Exception:  # noqa: BLE001 - a mistake that cannot run names nothing
                continue
            if base(got, wrong, case).passed:
                d = 0.0
            else:
                d = distance(got, wrong)
                if not d <= d_exp / 20:
                    continue
            if best is None or d < best[0]:
                best = (d, m)
        if best is None:
            return out
        m = best[1]
        return Outcome(False, f"{out.message} -- this looks like {m.message} [{m.name}]")

    return judge
