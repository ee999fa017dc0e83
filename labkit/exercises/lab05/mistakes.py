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


def diagnosing(
    compare: Callable[[Any, Any, Case], Outcome] | None,
    mistakes: Sequence[Mistake],
    *,
    rtol: float,
    atol: float,
) -> Callable[[Any, Any, Case], Outcome]:
    """Wrap a comparison so that a failing answer that matches a catalogued mistake is named.

    Parameters
    ----------
    compare : callable ``(got, expected, case) -> Outcome`` or None
        The exercise's comparison (``None``: :func:`labkit.labformat.compare_outputs` with
        ``rtol``, ``atol``).
    mistakes : sequence of Mistake
    rtol, atol : float
        Tolerances for matching an answer with a mistake's output.

    Returns
    -------
    callable ``(got, expected, case) -> Outcome``

    Examples
    --------
    >>> from labkit.labformat import Case
    >>> judge = diagnosing(None, [Mistake("double", "doubling", lambda x: 2.0 * x)],
    ...                    rtol=1e-9, atol=1e-9)
    >>> judge(6.0, 4.0, Case(args=(3.0,))).message
    'value: expected 4, got 6, off by 2 (tolerance atol=1e-09, rtol=1e-09) -- this looks like doubling [double]'
    """  # noqa: E501

    def base(got: Any, expected: Any, case: Case) -> Outcome:
        if compare is not None:
            return compare(got, expected, case)
        return compare_outputs(got, expected, rtol=rtol, atol=atol)

    def judge(got: Any, expected: Any, case: Case) -> Outcome:
        out = base(got, expected, case)
        if out.passed:
            return out
        for m in mistakes:
            try:
                with warnings.catch_warnings(), np.errstate(all="ignore"):
                    warnings.simplefilter("ignore")
                    wrong = m.fn(*case.args, **dict(case.kwargs))
            except Exception:  # noqa: BLE001 - a mistake that cannot run names nothing
                continue
            if base(got, wrong, case).passed:
                return Outcome(False, f"{out.message} -- this looks like {m.message} [{m.name}]")
        return out

    return judge
