"""Judging one answer: compare it with the expected one and say what the student probably did.

Part of the lab format (:mod:`labkit.labformat` re-exports :func:`compare_outputs` and
:class:`Outcome`): the lab specifications, the in-notebook check and the trusted judge all
use it, and it imports none of them.

- :func:`compare_outputs` the default comparison: structure, shape, values within a
  tolerance; on a failure, how many elements differ, the largest error and where, and a
  diagnosis (:func:`diagnose`);
- :func:`diagnose` the generic diagnosis: transposed, negated, degrees/radians, right up to
  a scale (or a negative scale), inverse, columns or rows in another order, reflection
  instead of rotation, not orthonormal, a constant offset (pixel origin), squared or square
  root, a wrong bottom row (0, ..., 0, 1), whole numbers where fractions are expected
  (integer division, rounding), close but outside the tolerance, one row or column wrong;
- :func:`changed_values` and :func:`mutation_outcome` the "changed its input in place"
  verdict shared by ``labkit.check`` and the judge;
- :func:`frozen` a read-only deep copy for scene data handed to notebooks.

Every diagnosis sentence comes in two forms: the public one may quote numbers of the
student's own answer; the hidden one (``hidden=True``, :attr:`Outcome.diagnosis`) never
quotes an input or an expected value, so it can be shown for hidden cases.

Examples
--------
>>> import numpy as np
>>> K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
>>> out = compare_outputs(K.T, K, rtol=1e-12, atol=1e-12)
>>> out.passed, out.kind
(False, 'values')
>>> print(out.diagnosis)  # doctest: +ELLIPSIS
Your result is the transpose of the expected one (rows and columns swapped)...
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "Outcome",
    "compare_outputs",
    "diagnose",
    "changed_values",
    "mutation_outcome",
    "frozen",
    "error_advice",
    "accept_either_sign",
    "OUTCOME_KINDS",
]

#: The values :attr:`Outcome.kind` takes ("" for a pass or an unclassified failure).
OUTCOME_KINDS = ("", "shape", "type", "nan", "values", "mutated", "error", "timeout", "missing")


@dataclass(frozen=True)
class Outcome:
    """The verdict on one case: passed or not, and a message that teaches.

    Parameters
    ----------
    passed : bool
    message : str
        Everything the student is told about a public case (may quote values).
    diagnosis : str
        What the student probably did, in words that quote no input and no expected value:
        shown for hidden cases, where ``message`` is not.
    kind : str
        One of :data:`OUTCOME_KINDS`: what failed ("shape", "values", "mutated", ...).

    Examples
    --------
    >>> Outcome(False, "expected shape (3,), got shape (2,)", kind="shape").passed
    False
    """

    passed: bool
    message: str = ""
    diagnosis: str = ""
    kind: str = ""


# ----------------------------------------------------------------------- diagnosis


@dataclass(frozen=True)
class _Finding:
    """One diagnosis sentence; ``hidden`` is the value-free form (default: the same)."""

    key: str
    text: str
    hidden: str = ""

    def say(self, hidden: bool) -> str:
        return (self.hidden or self.text) if hidden else self.text


_KNOWN_FACTORS = (
    (2.0, "2"),
    (0.5, "1/2"),
    (math.sqrt(2.0), "√2"),
    (1 / math.sqrt(2.0), "1/√2"),
    (math.pi, "π"),
    (1 / math.pi, "1/π"),
    (2 * math.pi, "2π"),
    (1 / (2 * math.pi), "1/(2π)"),
    (1000.0, "1000 (a unit: m vs mm?)"),
    (0.001, "1/1000 (a unit: mm vs m?)"),
    (100.0, "100 (a unit: m vs cm?)"),
    (0.01, "1/100 (a unit: cm vs m?)"),
)


def _near(a: np.ndarray, b: np.ndarray, rtol: float, atol: float) -> bool:
    """Return whether ``a`` is near ``b``: the exercise's tolerance, loosened to 1e-6 relative."""
    if a.shape != b.shape or not np.all(np.isfinite(a)):
        return False
    scale = float(np.max(np.abs(b))) if b.size else 0.0
    r = max(rtol, 1e-6)
    t = max(atol, 1e-6 * scale, 1e-12)
    return bool(np.all(np.abs(a - b) <= t + r * np.abs(b)))


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def _known_factor(s: float) -> str:
    for value, name in _KNOWN_FACTORS:
        if abs(s - value) <= 1e-6 * value:
            return name
    return ""


def _permutation(g: np.ndarray, e: np.ndarray, rtol: float, atol: float) -> list[int] | None:
    """Columns of ``g`` as a permutation of the columns of ``e`` (None if not one)."""
    n = e.shape[1]
    used: set[int] = set()
    perm = []
    for j in range(n):
        match = None
        for k in range(n):
            if k not in used and _near(g[:, j], e[:, k], rtol, atol):
                match = k
                break
        if match is None:
            return None
        used.add(match)
        perm.append(match)
    return perm


def _is_rotation(m: np.ndarray, tol: float = 1e-6) -> bool:
    n = m.shape[-1]
    return bool(
        np.allclose(np.swapaxes(m, -1, -2) @ m, np.eye(n), atol=tol)
        and np.all(np.linalg.det(m) > 0)
    )


def _findings(g: np.ndarray, e: np.ndarray, rtol: float, atol: float) -> list[_Finding]:
    """Every generic diagnosis that fits a failing numeric answer of the right shape."""
    out: list[_Finding] = []
    if e.size == 0:
        return out
    scalar = e.size == 1
    flat_g, flat_e = g.ravel(), e.ravel()
    square = e.ndim >= 2 and e.shape[-1] == e.shape[-2] and e.shape[-1] > 1

    # --- the same numbers, laid out differently
    if square:
        et = np.swapaxes(e, -1, -2)
        if not _near(e, et, rtol, atol):
            if _near(g, et, rtol, atol):
                rotation = e.shape[-2:] in ((2, 2), (3, 3)) and _is_rotation(e)
                out.append(
                    _Finding(
                        "transposed",
                        "Your result is the transpose of the expected one (rows and columns "
                        "swapped): "
                        + (
                            "R and R.T rotate in opposite directions (R.T is the inverse): "
                            "check which frame maps into which."
                            if rotation
                            else "check the layout (row i, column j) and whether you returned M.T."
                        ),
                    )
                )
                return out
            if _near(g, -et, rtol, atol):
                out.append(
                    _Finding(
                        "transposed",
                        "Your result is minus the transpose of the expected one: rows and "
                        "columns swapped and every sign flipped.",
                    )
                )
                return out
    if _near(g, -e, rtol, atol):
        out.append(
            _Finding(
                "negated",
                "Your result is the expected one with every sign flipped (x -1): a "
                "subtraction in the other order or the opposite sign convention (labkit's "
                "residuals are observed - predicted).",
            )
        )
        return out
    if _near(g, e * (180.0 / math.pi), rtol, atol):
        out.append(
            _Finding(
                "degrees",
                "Your result is in degrees where radians are expected (x 180/π ≈ 57.3): "
                "convert with np.deg2rad (NumPy's trigonometric functions take radians).",
            )
        )
        return out
    if _near(g, e * (math.pi / 180.0), rtol, atol):
        out.append(
            _Finding(
                "radians",
                "Your result is in radians where degrees are expected (x π/180 ≈ 1/57.3): "
                "convert with np.rad2deg.",
            )
        )
        return out
    if np.all(e > 0) and _near(g, e**2, rtol, atol):
        out.append(
            _Finding(
                "squared",
                "Your result is the square of the expected one: a mean square or variance "
                "where an RMS or standard deviation is expected (a missing np.sqrt?).",
            )
        )
        return out
    if np.all(e > 0) and np.all(g >= 0) and _near(g, np.sqrt(e), rtol, atol):
        out.append(
            _Finding(
                "square root",
                "Your result is the square root of the expected one (an extra np.sqrt, "
                "or a standard deviation where a variance is expected?).",
            )
        )
        return out
    denom = float(flat_e @ flat_e)
    if denom > 0:
        s = float(flat_g @ flat_e) / denom
        # any two numbers differ by a factor: for a scalar, only known factors are telling
        telling = not scalar or (s > 0 and bool(_known_factor(s)))
        if telling and s != 0 and abs(s - 1) > 1e-6 and _near(g, s * e, rtol, atol):
            if s > 0:
                name = _known_factor(s)
                known = f" = {name}" if name else ""
                if scalar:
                    text = hidden = (
                        f"Your value is {name} times the expected one: a missing or extra "
                        "factor (a division, a normalisation, a unit conversion)."
                    )
                else:
                    text = (
                        f"Your result is right up to a constant factor (yours = {_fmt(s)}{known}"
                        " x expected): a missing or extra normalisation, division or unit "
                        "conversion, or the scale the exercise fixes (e.g. H[2, 2] = 1, "
                        "||x|| = 1) not applied."
                    )
                    hidden = (
                        "Your result is right up to a constant factor"
                        + (f" ({name})" if name else "")
                        + ": a missing or extra normalisation, division or unit conversion, "
                        "or the scale the exercise fixes not applied."
                    )
                out.append(_Finding("scale", text, hidden))
            else:
                text = (
                    f"Your result is right up to a negative factor (yours = {_fmt(s)} x "
                    "expected): both the scale and the sign differ; apply the normalisation "
                    "and the sign the exercise asks for."
                )
                hidden = (
                    "Your result is right up to a negative factor: both the scale and the "
                    "sign differ; apply the normalisation and the sign the exercise asks for."
                )
                out.append(_Finding("negative scale", text, hidden))
            return out
    if scalar and float(flat_e[0]) != 0 and float(flat_g[0]) != 0:
        ratio = float(flat_g[0]) / float(flat_e[0])
        if _near(g, 1.0 / e, rtol, atol):
            out.append(
                _Finding(
                    "reciprocal",
                    "Your value is the reciprocal of the expected one (a division the other "
                    "way round?).",
                )
            )
        elif 0.9 < abs(ratio) < 1.1:
            out.append(
                _Finding(
                    "close",
                    f"Your value is {_fmt(ratio)} times the expected one: close, but outside "
                    "the tolerance; a slightly different formula (a divisor N instead of N - 1 "
                    "or m - n, an average over the wrong set, a fixed number of iterations)?",
                    "Your value is close to the expected one but outside the tolerance: a "
                    "slightly different formula (a divisor N instead of N - 1 or m - n, an "
                    "average over the wrong set, a fixed number of iterations)?",
                )
            )
        return out
    if scalar:
        return out
    if square:
        try:
            inv = np.linalg.inv(e)
        except np.linalg.LinAlgError:
            inv = None
        if inv is not None and np.all(np.isfinite(inv)) and _near(g, inv, rtol, atol):
            out.append(
                _Finding(
                    "inverse",
                    "Your result is the inverse of the expected matrix: the mapping goes the "
                    "other way (a -> b instead of b -> a).",
                )
            )
            return out
    if e.ndim == 2 and 2 <= e.shape[1] <= 12:
        perm = _permutation(g, e, rtol, atol)
        if perm is not None and perm != list(range(e.shape[1])):
            pairs = ", ".join(
                f"your column {j} is column {k}" for j, k in enumerate(perm) if j != k
            )
            out.append(
                _Finding(
                    "columns swapped",
                    f"Your columns are in another order ({pairs}): coordinates stacked in "
                    "another order, e.g. (v, u) instead of (u, v), or (z, y, x)?",
                )
            )
            return out
    if e.ndim == 2 and 2 <= e.shape[0] <= 2000 and e.shape[0] != 1:
        perm = _permutation(g.T, e.T, rtol, atol)
        if perm is not None and perm != list(range(e.shape[0])):
            text = (
                "Your rows are the expected rows in another order: return one row per "
                "input row, in the input's order (no sorting, no reordering)."
            )
            if all(perm[perm[i]] == i != perm[i] for i in range(len(perm))):
                # rows swapped in pairs: on points symmetric about a centre (a cube's corners)
                # a sign error gives exactly this, e.g. points behind the camera
                text += (
                    " If you reordered nothing, check a sign first: on points symmetric about "
                    "a centre (a cube's corners) a sign error swaps the rows in pairs, e.g. "
                    "points that end up behind the camera (negative depth, t subtracted "
                    "instead of added) project to the pixels of the opposite points."
                )
            out.append(_Finding("rows swapped", text))
            return out
    # --- a constant offset
    d = g - e
    if np.ptp(d) <= max(atol, 1e-6 * max(1.0, float(np.max(np.abs(e))))) and abs(d.flat[0]) > 0:
        c = float(np.mean(d))
        pixel = any(abs(abs(c) - v) < 1e-6 for v in (0.5, 1.0))
        text = f"Every value is off by the same constant ({c:+.4g})"
        hidden = "Every value is off by the same constant"
        if pixel:
            tail = (
                ": a pixel-origin convention? labkit's pixel (0, 0) is the centre of the "
                "top-left pixel (not its corner, not 1-based), so an image of width W has its "
                "centre at (W - 1) / 2."
            )
        else:
            tail = ": a term added or forgotten (an offset, the principal point, a translation)."
        out.append(_Finding("offset", text + tail, hidden + tail))
        return out
    if e.ndim == 2 and e.shape[0] > 1:
        col = np.ptp(d, axis=0) <= max(atol, 1e-6 * max(1.0, float(np.max(np.abs(e)))))
        if np.all(col):
            c = d[0]
            moved = np.flatnonzero(np.abs(c) > max(atol, 1e-12))
            if len(moved) == 1:
                k = int(moved[0])
                out.append(
                    _Finding(
                        "offset",
                        f"Only column {k} is wrong, off by {float(c[k]):+.4g} in every row: "
                        "a wrong constant in that column?",
                        f"Only column {k} is wrong, off by the same constant in every row: a "
                        "wrong constant in that column?",
                    )
                )
                return out
            pixel = e.shape[1] == 2 and bool(np.all(np.isin(np.round(np.abs(c), 9), (0.5, 1.0))))
            text = f"Every row is off by the same vector ({', '.join(f'{v:+.4g}' for v in c)})"
            hidden = "Every row is off by the same vector"
            if pixel:
                tail = (
                    ": a pixel-origin convention? labkit's pixel (0, 0) is the centre of "
                    "the top-left pixel (not its corner, not 1-based)."
                )
            else:
                tail = (
                    ": a translation or principal point added twice, forgotten, or with the "
                    "wrong sign?"
                )
            out.append(_Finding("offset", text + tail, hidden + tail))
            return out
    if (
        square
        and e.ndim == 2
        and np.all(e[-1, :-1] == 0)
        and e[-1, -1] == 1
        and _near(g[:-1], e[:-1], rtol, atol)
        and not _near(g[-1], e[-1], rtol, atol)
    ):
        row = ", ".join(["0"] * (e.shape[1] - 1) + ["1"])
        out.append(
            _Finding(
                "bottom row",
                f"Only the bottom row is wrong: it must be ({row}), the row that keeps the "
                "homogeneous 1 of a point (as in K, or a 4x4 rigid transform); no division "
                "is involved: check the last row you wrote.",
            )
        )
        return out
    if e.ndim == 2 and e.shape[0] > 1 and e.shape[1] >= 2:
        num = np.sum(g * e, axis=1)
        den = np.sum(e * e, axis=1)
        if np.all(den > 0):
            s_rows = num / den
            if (
                np.all(np.abs(s_rows) > 1e-9)  # a row of zeros is no missing division
                and np.ptp(s_rows) > 1e-6 * max(1.0, float(np.max(np.abs(s_rows))))
                and _near(g, s_rows[:, None] * e, rtol, atol)
            ):
                out.append(
                    _Finding(
                        "row scale",
                        "Each row of your result is the expected row times its own factor: "
                        "a division by the last (homogeneous) coordinate or by the depth, "
                        "row by row, is missing or wrong.",
                    )
                )
                return out
    bad_mask = ~(np.abs(d) <= atol + rtol * np.abs(e))
    dv = d[bad_mask]
    if (
        dv.size >= 2
        and np.ptp(dv) <= 1e-6
        and any(abs(abs(float(dv[0])) - v) < 1e-6 for v in (0.5, 1.0))
    ):
        c = float(dv[0])
        out.append(
            _Finding(
                "offset",
                f"The wrong values are all off by {c:+g}: a pixel-origin convention? labkit's "
                "pixel (0, 0) is the centre of the top-left pixel (not its corner, not "
                "1-based), so a principal point or pixel is not shifted by 0.5 or 1.",
            )
        )
        return out
    # --- rounded: whole numbers within 1 of expected values of which several are not whole
    if (
        np.all(g == np.round(g))
        and int(np.sum(e != np.round(e))) >= 2
        and np.any(g != 0)
        and np.all(np.abs(d) <= 1.0 + max(atol, 1e-9 * float(np.max(np.abs(e)))))
    ):
        out.append(
            _Finding(
                "rounded",
                "Your values are whole numbers where the expected ones are not: something "
                "rounds or truncates, e.g. integer division `//` instead of `/`, np.round or "
                "int(), or an integer array (np.zeros_like of an integer input, "
                ".astype(int)) that drops the fractions. Divide with `/` and build float "
                "arrays (dtype=float).",
            )
        )
        return out
    # --- structure of matrices
    if e.shape[-2:] in ((3, 3), (2, 2)) and _is_rotation(e):
        n = e.shape[-1]
        dev = float(np.max(np.abs(np.swapaxes(g, -1, -2) @ g - np.eye(n))))
        if dev < 1e-6 and np.any(np.linalg.det(g) < 0):
            out.append(
                _Finding(
                    "reflection",
                    "Your matrix is a reflection (det = -1), not a rotation (det = +1): if it "
                    "comes from an SVD, use U @ diag(1, 1, det(U @ Vt)) @ Vt so that the "
                    "determinant is +1.",
                )
            )
            return out
        if dev >= 1e-6:
            out.append(
                _Finding(
                    "not orthonormal",
                    f"Your matrix is not a rotation (R.T @ R differs from I by up to "
                    f"{dev:.2g}): orthonormalise it (e.g. through the SVD) or check how it is "
                    "built.",
                    "Your matrix is not a rotation (R.T @ R is not I): orthonormalise it "
                    "(e.g. through the SVD) or check how it is built.",
                )
            )
    # --- close, or only some of it wrong
    scale = float(np.max(np.abs(e)))
    err = float(np.max(np.abs(d)))
    if scale > 0 and err <= 1e-2 * scale:
        out.append(
            _Finding(
                "close",
                f"Your values are close (largest error {err / scale:.1g} of the largest "
                "value) but outside the tolerance: an approximation (a fixed number of "
                "iterations, float32, a rounded constant, a formula right only without noise "
                "or distortion) rather than a different formula?",
                "Your values are close but outside the tolerance: an approximation (a fixed "
                "number of iterations, float32, a rounded constant, a formula right only "
                "without noise or distortion) rather than a different formula?",
            )
        )
    elif e.ndim == 2 and e.shape[1] > 1 and e.shape[0] > 1:
        bad = ~(np.abs(d) <= atol + rtol * np.abs(e))
        cols = np.flatnonzero(bad.any(axis=0))
        rows = np.flatnonzero(bad.any(axis=1))
        if len(cols) == 1 and e.shape[1] > 1:
            out.append(
                _Finding(
                    "one column",
                    f"Only column {int(cols[0])} is wrong; the others are right.",
                )
            )
        elif len(rows) == 1:
            out.append(
                _Finding("one row", f"Only row {int(rows[0])} is wrong; the others are right.")
            )
    return out


def diagnose(
    got: Any, expected: Any, *, rtol: float = 1e-7, atol: float = 1e-9, hidden: bool = False
) -> tuple[str, ...]:
    """Say what a wrong numeric answer probably is: the generic diagnosis sentences.

    Use it in a custom ``compare`` to give the same diagnosis as :func:`compare_outputs`.

    Parameters
    ----------
    got, expected : array_like
        The student's answer and the expected one (same shape; otherwise nothing is said).
    rtol, atol : float, keyword-only
        The exercise's tolerances (the diagnosis loosens them to 1e-6 relative).
    hidden : bool, keyword-only
        Return the value-free forms (safe for hidden cases).

    Returns
    -------
    tuple of str
        Sentences, most telling first; empty if no pattern fits (or the answer passes).

    Examples
    --------
    >>> diagnose(np.array([0.5, 1.0]), np.rad2deg([0.5, 1.0]))
    ('Your result is in radians where degrees are expected (x π/180 ≈ 1/57.3): convert with np.rad2deg.',)
    >>> diagnose(np.array([[1.5, 2.5]]), np.array([[1.0, 2.0]]), hidden=True)[0][:46]
    'Every value is off by the same constant: a pix'
    """  # noqa: E501
    try:
        e = np.asarray(expected, dtype=np.float64)
        g = np.asarray(got, dtype=np.float64)
    except (TypeError, ValueError):
        return ()
    if g.shape != e.shape or not (np.all(np.isfinite(g)) and np.all(np.isfinite(e))):
        return ()
    if np.all(np.abs(g - e) <= atol + rtol * np.abs(e)):
        return ()
    return tuple(f.say(hidden) for f in _findings(g, e, rtol, atol))


# ----------------------------------------------------------------------- comparison


def _describe(x: Any) -> str:
    if x is None:
        return "None (did the function forget to `return`?)"
    if isinstance(x, np.ndarray):
        return f"array of shape {x.shape}"
    return type(x).__name__


def _shape_hint(g: tuple[int, ...], e: tuple[int, ...]) -> str:
    if len(g) == 2 and g == e[::-1]:
        return " (transposed? labkit stacks points as rows: use `.T`)"
    if e == () and int(np.prod(g)) == 1:
        return " (return a number, e.g. `float(x)`, not an array holding one)"
    if len(g) == len(e) == 2 and g[0] == e[0] and g[1] == e[1] + 1:
        return (
            " (one column too many: a homogeneous coordinate left in? divide by the last "
            "column and drop it)"
        )
    if len(g) == len(e) == 2 and g[0] == e[0] and g[1] + 1 == e[1]:
        return " (one column too few)"
    if len(g) == len(e) and len(g) >= 1 and g[0] != e[0] and g[1:] == e[1:]:
        return f" ({e[0]} rows expected, one per input row; yours has {g[0]})"
    if len(g) == 1 and len(e) >= 2:
        return (
            " (a flat array: `np.append` without `axis=` and `.ravel()` flatten; keep the "
            f"{len(e)}-D layout, e.g. with np.hstack or `.reshape{e}`)"
        )
    if len(g) == len(e) + 1 and g[-1] == 1 and g[:-1] == e:
        return " (an extra axis of length 1: use `.ravel()` or index `[:, 0]`)"
    if len(g) + 1 == len(e) and e[-1] == 1 and e[:-1] == g:
        return " (a column vector is expected: reshape to (-1, 1))"
    return ""


def _loc(idx: tuple[int, ...]) -> str:
    return f"[{', '.join(str(i) for i in idx)}]"


def _join(*parts: str) -> str:
    return " ".join(p for p in parts if p)


def _compare_sequence(
    got: Any, expected: Any, rtol: float, atol: float, path: str, where: str, explain: bool
) -> Outcome:
    if not isinstance(got, (tuple, list)) or len(got) != len(expected):
        return Outcome(
            False,
            f"{where}expected a tuple of {len(expected)} values, got {_describe(got)}"
            + (f" of length {len(got)}" if isinstance(got, (tuple, list)) else ""),
            kind="type",
        )
    for i, (g, e) in enumerate(zip(got, expected, strict=True)):
        out = compare_outputs(
            g,
            e,
            rtol=rtol,
            atol=atol,
            path=f"{path}[{i}]" if path else f"output [{i}]",
            explain=explain,
        )
        if not out.passed:
            if 1 < len(expected) <= 4:
                for perm in itertools.permutations(range(len(expected))):
                    if list(perm) == list(range(len(expected))):
                        continue
                    if all(
                        compare_outputs(got[p], expected[k], rtol=rtol, atol=atol).passed
                        for k, p in enumerate(perm)
                    ):
                        note = (
                            "Your outputs are the expected ones in another order: return "
                            "them in the order the exercise gives."
                        )
                        return Outcome(
                            False, _join(out.message, note), diagnosis=note, kind=out.kind
                        )
            return out
    return Outcome(True)


def compare_outputs(
    got: Any,
    expected: Any,
    *,
    rtol: float,
    atol: float,
    path: str = "",
    explain: bool = True,
) -> Outcome:
    """Default comparison: same structure, same shapes, values within tolerance.

    Tuples and lists are compared element by element, dicts key by key; numbers and arrays
    with ``|got - expected| <= atol + rtol * |expected|``. On a failure the message names
    the first failing element, the tolerance, how many elements differ and the largest
    error, then what the student probably did (:func:`diagnose`; ``explain=False`` leaves
    it out, e.g. when a catalogued mistake has been recognised); ``Outcome.diagnosis``
    holds the value-free part, for hidden cases.

    Examples
    --------
    >>> compare_outputs(np.array([1.0, 2.0]), np.array([1.0, 2.5]), rtol=0, atol=1e-9).message
    'element [1]: expected 2.5, got 2, off by 0.5 (tolerance atol=1e-09, rtol=0); only this element of 2 differs.'
    >>> out = compare_outputs(np.array([-1.0, 2.0]), np.array([1.0, -2.0]), rtol=0, atol=1e-9)
    >>> print(out.message)
    element [0]: expected 1, got -1, off by 2 (tolerance atol=1e-09, rtol=0); 2 of 2 elements differ, the largest by 4 at [1]. Your result is the expected one with every sign flipped (x -1): a subtraction in the other order or the opposite sign convention (labkit's residuals are observed - predicted).
    """  # noqa: E501
    where = f"{path}: " if path else ""
    if isinstance(expected, (tuple, list)):
        return _compare_sequence(got, expected, rtol, atol, path, where, explain)
    if isinstance(expected, Mapping):
        if not isinstance(got, Mapping) or set(got) != set(expected):
            return Outcome(
                False,
                f"{where}expected a dict with keys {sorted(expected)}, got {_describe(got)}",
                kind="type",
            )
        for k in expected:
            out = compare_outputs(
                got[k], expected[k], rtol=rtol, atol=atol, path=f"{path}[{k!r}]", explain=explain
            )
            if not out.passed:
                return out
        return Outcome(True)
    if isinstance(expected, str) or isinstance(expected, bool):
        ok = type(got) is type(expected) and got == expected
        return Outcome(
            ok,
            "" if ok else f"{where}expected {expected!r}, got {got!r}",
            kind="" if ok else "type",
        )
    exp = np.asarray(expected)
    if got is None:
        return Outcome(
            False,
            f"{where}expected {_describe(expected)}, got {_describe(got)}",
            diagnosis="The function returned None: did it forget to `return`?",
            kind="type",
        )
    try:
        g = np.asarray(got, dtype=np.float64) if exp.dtype.kind in "fiu" else np.asarray(got)
    except (TypeError, ValueError):
        return Outcome(
            False, f"{where}expected {_describe(expected)}, got {_describe(got)}", kind="type"
        )
    if g.shape != exp.shape:
        hint = _shape_hint(g.shape, exp.shape)
        return Outcome(
            False,
            f"{where}expected shape {exp.shape}, got shape {g.shape}{hint}",
            diagnosis=f"The result has the wrong shape{hint}.",
            kind="shape",
        )
    if exp.dtype.kind == "b":
        bad = np.argwhere(g != exp)
        if bad.size:
            idx = tuple(int(i) for i in bad[0])
            n_bad, n = len(bad), exp.size
            summary = (
                f"{n_bad} of {n} flags differ" if n > 1 and n_bad > 1 else "only this one differs"
            )
            diag = ""
            if n > 1 and n_bad == n:
                diag = (
                    "Every flag is inverted (True where False is expected): a comparison the "
                    "wrong way round (> instead of <?) or a missing `~`."
                )
            elif exp.ndim and np.any(exp) and not np.any(g):
                diag = "Your result is False everywhere: nothing was flagged."
            elif exp.ndim and not np.all(exp) and np.all(g):
                diag = "Your result is True everywhere: everything was flagged."
            return Outcome(
                False,
                _join(
                    f"{where}element {list(idx)}: expected {exp[idx]}, got {g[idx]}; {summary}.",
                    diag,
                ),
                diagnosis=diag,
                kind="values",
            )
        return Outcome(True)
    if not np.all(np.isfinite(g)):
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(g))[0]) if g.ndim else ()
        n_bad = int(np.sum(~np.isfinite(g)))
        count = f" ({n_bad} of {g.size} values)" if g.size > 1 else ""
        return Outcome(
            False,
            f"{where}output contains NaN or inf (first at {list(idx)}){count}",
            diagnosis="The result contains NaN or inf: a division by zero, or a step that "
            "diverged?",
            kind="nan",
        )
    close = np.abs(g - exp) <= atol + rtol * np.abs(exp)
    if np.all(close):
        return Outcome(True)
    idx = tuple(int(i) for i in np.argwhere(~close)[0]) if exp.ndim else ()
    e_v, g_v = (exp[idx], g[idx]) if exp.ndim else (exp, g)
    loc = f"element {list(idx)}" if exp.ndim else "value"
    diff = abs(float(g_v) - float(e_v))
    first = (
        f"{where}{loc}: expected {float(e_v):.10g}, got {float(g_v):.10g}, "
        f"off by {diff:.2g} (tolerance atol={atol:g}, rtol={rtol:g})"
    )
    summary = ""
    if exp.ndim and exp.size > 1:
        n_bad = int(np.sum(~close))
        if n_bad == 1:
            summary = f"; only this element of {exp.size} differs."
        else:
            err = np.abs(g - exp)
            worst = tuple(int(i) for i in np.unravel_index(int(np.argmax(err)), exp.shape))
            bad_err = err[~close]
            if np.ptp(bad_err) <= 1e-9 * max(1.0, float(bad_err.max())):
                largest = ", all by the same amount"
            elif err[idx] >= err[worst]:
                largest = ", this one by the most"
            else:
                largest = f", the largest by {float(err[worst]):.2g} at {_loc(worst)}"
            summary = f"; {n_bad} of {exp.size} elements differ{largest}."
    else:
        summary = "."
    findings = (
        _findings(g.astype(np.float64), exp.astype(np.float64), rtol, atol) if explain else []
    )
    return Outcome(
        False,
        _join(first + summary, *(f.say(False) for f in findings)),
        diagnosis=" ".join(f.say(True) for f in findings),
        kind="values",
    )


def accept_either_sign(
    *, rtol: float, atol: float, part: int | None = None
) -> Callable[[Any, Any, Any], Outcome]:
    """Return a ``compare`` that accepts residuals of either sign convention.

    The residual-sign decision of issue 14: labkit's residuals are observed - predicted
    (``docs/conventions.md``); exercises graded since 2026 with predicted - observed keep
    that reference, and both conventions pass, so no correct answer loses points and the
    library's convention is right everywhere. The passing message says which one was used.

    Parameters
    ----------
    rtol, atol : float, keyword-only
        Tolerances, as for :func:`compare_outputs`.
    part : int, keyword-only, optional
        For an exercise returning a tuple, the index of the residual array in it (the other
        parts are compared as they are, e.g. an RMS, which does not depend on the sign).

    Examples
    --------
    >>> cmp = accept_either_sign(rtol=0, atol=1e-12)
    >>> cmp(np.array([1.0, -2.0]), np.array([-1.0, 2.0]), None).message
    "your residuals have the opposite sign to the reference's (observed - predicted versus predicted - observed): both conventions are accepted"
    >>> cmp((np.zeros(2) + 3), np.array([-1.0, 2.0]), None).passed
    False
    >>> cmp2 = accept_either_sign(rtol=0, atol=1e-12, part=0)
    >>> cmp2((np.array([1.0]), 0.5), (np.array([-1.0]), 0.5), None).passed
    True
    """  # noqa: E501

    def flip(x: Any) -> Any:
        if part is None:
            return -np.asarray(x, dtype=np.float64)
        out = list(x)
        out[part] = -np.asarray(out[part], dtype=np.float64)
        return type(x)(out) if isinstance(x, tuple) else out

    def compare(got: Any, expected: Any, case: Any) -> Outcome:
        out = compare_outputs(got, expected, rtol=rtol, atol=atol)
        if out.passed:
            return out
        try:
            other = flip(expected)
        except (TypeError, ValueError, IndexError):
            return out
        if compare_outputs(got, other, rtol=rtol, atol=atol).passed:
            return Outcome(
                True,
                "your residuals have the opposite sign to the reference's (observed - "
                "predicted versus predicted - observed): both conventions are accepted",
            )
        return out

    return compare


# ----------------------------------------------------------------------- errors


_LIST_ADVICE = (
    "the argument is a Python list here, not a NumPy array (lists have no `.shape` and no "
    "`[:, j]` indexing): convert it first, `x = np.asarray(x, dtype=float)`"
)
_BROADCAST_COLUMN = (
    "shapes that do not line up: an (N,) array against an (N, d) one? Keep a column as "
    "(N, 1) with `x[:, -1:]` or `x[:, None]`"
)
_BROADCAST_ROW = (
    "shapes that do not line up: a (d, 1) column against (N, d) rows? With one point per "
    "row, a vector added to every row (such as t) keeps its shape (d,), or (1, d): do not "
    "reshape it into a column"
)
_BROADCAST_OTHER = (
    "shapes that do not line up: NumPy matches shapes from the last axis, so check the "
    "`.shape` of both operands (one point per row: (N, d))"
)


def _broadcast_advice(message: str) -> str:
    """Return the fixed sentence that fits the two shapes NumPy names (quoting neither)."""
    shapes = [
        tuple(int(v) for v in m.split(",") if v.strip())
        for m in re.findall(r"\(([\d,\s]*)\)", message.split("->")[0])
    ]
    if len(shapes) >= 2:
        for a, b in itertools.permutations(shapes[:2]):
            if len(a) == 2 and len(b) == 1 and b[0] == a[0] != a[1]:
                return _BROADCAST_COLUMN
            if len(a) == 2 and len(b) == 2 and b[1] == 1 and b[0] == a[1] != a[0]:
                return _BROADCAST_ROW
        return _BROADCAST_OTHER
    return _BROADCAST_COLUMN


_ERROR_ADVICE = (
    (
        "read-only",
        "your function writes into an input array, which is read-only here: work on a copy, "
        "e.g. `x = np.array(x, dtype=float)`",
    ),
    (
        "list indices must be integers or slices, not tuple",
        _LIST_ADVICE,
    ),
    (
        "'list' object has no attribute",
        _LIST_ADVICE,
    ),
    (
        "mismatch in its core dimension",
        "a matrix product whose inner sizes differ: with one point per row, R X is `X @ R.T`",
    ),
    (
        "too many indices",
        "two indices on a 1-D array: is the input the (N, d) array you expect?",
    ),
    (
        "invalid value encountered in scalar divide",
        "0 / 0: a sum over an empty selection? A slice `a[lo:hi]` whose `lo` is negative "
        "counts from the end and is often empty: clip the indices at the border, "
        "`max(lo, 0)` and `min(hi, len(a))`",
    ),
)


def error_advice(exc_type: str, message: str) -> str:
    """Return advice for a common error of a student's function (``""`` if none applies).

    Shared by ``labkit.check`` and the judge (which only has the error's type name and
    message, sent back by the student's kernel).

    Examples
    --------
    >>> error_advice("ValueError", "operands could not be broadcast together with shapes (2,3) (2,)")
    'shapes that do not line up: an (N,) array against an (N, d) one? Keep a column as (N, 1) with `x[:, -1:]` or `x[:, None]`'
    """  # noqa: E501
    if "could not be broadcast" in message:
        return _broadcast_advice(message)
    for needle, advice in _ERROR_ADVICE:
        if needle in message:
            return advice
    if exc_type == "NameError":
        return (
            "a name that is not defined: a helper or variable of a cell you have not run yet "
            "(or since the kernel restarted), or a typo?"
        )
    return ""


# ----------------------------------------------------------------------- inputs


def changed_values(before: Any, after: Any) -> tuple[int, int]:
    """Count the values of an argument that a call changed: ``(n_changed, n_values)``.

    Arrays are compared element by element (NaN equals NaN), lists/tuples/dicts item by
    item; any other object counts as one value compared with ``==``. A changed shape or
    type counts every value as changed.

    Examples
    --------
    >>> a = np.arange(6.0).reshape(3, 2)
    >>> b = a.copy(); b[:, 0] -= 1
    >>> changed_values(a, b)
    (3, 6)
    >>> changed_values([1, 2, [3, 4]], [1, 2, [3, 5]])
    (1, 4)
    """
    if isinstance(before, np.ndarray) or isinstance(after, np.ndarray):
        a, b = np.asarray(before), np.asarray(after)
        if a.shape != b.shape or a.dtype != b.dtype:
            return max(a.size, b.size, 1), max(a.size, 1)
        if a.dtype.kind in "fc":
            same = (a == b) | (np.isnan(a) & np.isnan(b))
        else:
            same = a == b
        return int(np.sum(~np.asarray(same, dtype=bool))), int(a.size)
    if isinstance(before, (list, tuple)) and isinstance(after, (list, tuple)):
        if len(before) != len(after):
            return max(len(before), 1), max(len(before), 1)
        n_c = n_t = 0
        for x, y in zip(before, after, strict=True):
            c, t = changed_values(x, y)
            n_c, n_t = n_c + c, n_t + t
        return n_c, n_t
    if isinstance(before, Mapping) and isinstance(after, Mapping):
        if set(before) != set(after):
            return max(len(before), 1), max(len(before), 1)
        n_c = n_t = 0
        for k in before:
            c, t = changed_values(before[k], after[k])
            n_c, n_t = n_c + c, n_t + t
        return n_c, n_t
    try:
        same = bool(before == after)
    except Exception:  # noqa: BLE001 - an object without a usable ==: assume unchanged
        same = True
    return (0 if same else 1), 1


def mutation_outcome(
    function: str, argument: str, position: int, n_changed: int, n_values: int
) -> Outcome:
    """Return the failed :class:`Outcome` of a call that changed its argument in place.

    Parameters
    ----------
    function : str
        The student's function name.
    argument : str
        The parameter's name in the student's function (or ``""`` if unknown).
    position : int
        1-based position of the argument (0 for a keyword argument).
    n_changed, n_values : int
        From :func:`changed_values`.

    Examples
    --------
    >>> print(mutation_outcome("f", "ph", 1, 2, 6).message)  # doctest: +ELLIPSIS
    `f` changed its argument `ph` (argument 1) in place: 2 of its 6 values differ after the call...
    """
    name = f"`{argument}`" if argument else f"number {position}"
    pos = f" (argument {position})" if argument and position else ""
    count = f": {n_changed} of its {n_values} values differ after the call" if n_values else ""
    var = argument or "x"
    why = (
        "The caller's array is not yours to change: later cells that pass the same data (the "
        "scene, the detected points) would see the changed values, and every result built on "
        f"them would be wrong. Work on a copy (`{var} = np.array({var}, dtype=float)`) or "
        "build a new array: `-=`, `*=`, `/=` and `x[...] = ...` write into the argument."
    )
    hidden = (
        f"`{function}` changed its argument {name} in place. The caller's array is not yours "
        f"to change: work on a copy (`{var} = np.array({var}, dtype=float)`) or build a new "
        "array."
    )
    return Outcome(
        False,
        f"`{function}` changed its argument {name}{pos} in place{count}. {why}",
        diagnosis=hidden,
        kind="mutated",
    )


def frozen(obj: Any) -> Any:
    """Return a deep copy of ``obj`` in which every NumPy array is read-only.

    For scene data handed to notebooks: a student's function that changes its input in
    place then raises ("assignment destination is read-only") in the student's own cell
    instead of silently corrupting every later cell. Dicts, lists, tuples and dataclass
    instances are copied recursively; anything else is deep-copied.

    Examples
    --------
    >>> scene = frozen({"corners": np.zeros((4, 2)), "size": 0.03})
    >>> scene["corners"].flags.writeable
    False
    >>> scene["corners"] -= 1
    Traceback (most recent call last):
    ...
    ValueError: output array is read-only
    """
    if isinstance(obj, np.ndarray):
        out = obj.copy()
        out.setflags(write=False)
        return out
    if isinstance(obj, dict):
        return type(obj)((k, frozen(v)) for k, v in obj.items())
    if isinstance(obj, tuple) and hasattr(obj, "_fields"):  # a namedtuple
        return type(obj)(*(frozen(v) for v in obj))
    if isinstance(obj, (list, tuple)):
        return type(obj)(frozen(v) for v in obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        changes = {f.name: frozen(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init}
        try:
            return dataclasses.replace(obj, **changes)
        except (TypeError, ValueError):
            return copy.deepcopy(obj)
    return copy.deepcopy(obj)
