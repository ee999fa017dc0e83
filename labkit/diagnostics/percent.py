"""Percent errors, and reading true values back out of a table of them (lab 06).

Calibration reports often give only ``% error = 100 |estimate - true| / |true|``. Given the
estimate (e.g. a published starting value) and the percentage, the true value is one of
two numbers, ``estimate / (1 + e)`` or ``estimate / (1 - e)`` with ``e = percent / 100``:
the true value lies above or below the estimate. :func:`true_value_candidates` returns
both; the context has to choose, and :func:`simplest_true_value` picks the one that needs
the fewest decimals to reproduce the printed percentage (true values of a simulation are
usually typed in as round numbers).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array

__all__ = ["percent_error", "true_value_candidates", "simplest_true_value"]


def percent_error(estimate: ArrayLike, truth: ArrayLike) -> NDArray[np.float64]:
    """``100 |estimate - truth| / |truth|``, elementwise (``inf`` where ``truth == 0``).

    Examples
    --------
    >>> percent_error([-45.0, 1.77], [-47.5, 1.81]).round(3)
    array([5.263, 2.21 ])
    """
    e = as_float_array(estimate, "estimate")
    t = as_float_array(truth, "truth")
    if e.shape != t.shape:
        raise ValueError(
            f"`estimate` and `truth` must have the same shape, got {e.shape} and {t.shape}"
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(t == 0, np.where(e == 0, 0.0, np.inf), 100.0 * np.abs(e - t) / np.abs(t))


def true_value_candidates(estimate: ArrayLike, percent: ArrayLike) -> NDArray[np.float64]:
    """Return the two true values that give ``percent`` % error for ``estimate``: ``(N, 2)``.

    Column 0 is ``estimate / (1 + e)`` (the truth nearer zero than the estimate), column 1
    ``estimate / (1 - e)`` (farther), ``e = percent / 100``.

    Raises
    ------
    ValueError
        For an estimate of 0 (every nonzero truth is 100 % away from it: the percentage
        carries no information) or a percentage of exactly 100 (the far candidate is
        infinite) or a negative one.

    Examples
    --------
    >>> true_value_candidates([-45.0, 0.100], [5.263, 4.762]).round(4)
    array([[-42.7501, -47.4999],
           [  0.0955,   0.105 ]])
    """
    x = as_float_array(estimate, "estimate").reshape(-1)
    p = as_float_array(percent, "percent").reshape(-1)
    if x.shape != p.shape:
        raise ValueError(
            f"`estimate` and `percent` must have the same length, got {x.shape} and {p.shape}"
        )
    if np.any(x == 0):
        raise ValueError(
            "an estimate of 0 is 100 % away from every nonzero truth: its percent error "
            "says nothing about the true value"
        )
    if np.any(p < 0) or np.any(p == 100):
        raise ValueError("expected percentages >= 0 and != 100")
    e = p / 100.0
    return np.column_stack([x / (1 + e), x / (1 - e)])


def simplest_true_value(estimate: float, printed_percent: str) -> tuple[float, int]:
    """Return the true value with the fewest decimals that reproduces a printed percent error.

    For each candidate of :func:`true_value_candidates`, find the fewest decimals ``d``
    (0 to 6) such that ``round(candidate, d)`` gives ``printed_percent`` when its percent
    error is printed with as many decimals as ``printed_percent`` has.

    Parameters
    ----------
    estimate : float
        The value the percentage was computed for (the talk's ideal camera).
    printed_percent : str
        The percentage exactly as printed, e.g. ``"5.263"``.

    Returns
    -------
    value : float
        The rounded candidate needing the fewest decimals (ties: the one nearer ``estimate``).
    decimals : int

    Raises
    ------
    ValueError
        If no candidate reproduces the percentage with up to 6 decimals.

    Examples
    --------
    >>> simplest_true_value(-45.0, "5.263"), simplest_true_value(45.0, "7.143")
    ((-47.5, 1), (42.0, 0))
    >>> simplest_true_value(0.100, "4.762")
    (0.105, 3)
    """
    text = str(printed_percent).strip()
    places = len(text.split(".")[1]) if "." in text else 0
    cand = true_value_candidates([float(estimate)], [float(text)])[0]
    found: list[tuple[int, float, float]] = []
    for c in cand:
        for d in range(7):
            v = round(float(c), d)
            if v != 0 and f"{percent_error([estimate], [v])[0]:.{places}f}" == text:
                found.append((d, abs(v - float(estimate)), v))
                break
    if not found:
        raise ValueError(
            f"no value with up to 6 decimals gives {text} % error for {estimate}; check the "
            f"percentage and the estimate it refers to"
        )
    d, _, v = min(found)
    return v, d
