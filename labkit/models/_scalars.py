"""Scalar parameter checks shared by the model dataclasses (private)."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit._validate import check_positive

__all__ = ["real", "positive", "check_invalid_mode", "raise_or_nan"]


def real(x: Any, *, name: str) -> float:
    """Return ``x`` as a finite Python ``float``; `TypeError`/`ValueError` otherwise."""
    if isinstance(x, bool) or not isinstance(x, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"expected `{name}` to be a real number, got {type(x).__name__}")
    v = float(x)
    if not np.isfinite(v):
        raise ValueError(f"expected `{name}` finite, got {v!r}")
    return v


def positive(x: Any, *, name: str) -> float:
    """Return ``x`` as a finite, strictly positive Python ``float``."""
    return check_positive(x, name=name)


def check_invalid_mode(invalid: Any) -> str:
    """Validate the ``invalid=`` keyword shared by project/unproject/undistort."""
    if invalid not in ("raise", "nan"):
        raise ValueError(f"expected `invalid` to be 'raise' or 'nan', got {invalid!r}")
    return str(invalid)


def raise_or_nan(
    out: NDArray[np.float64], bad: NDArray[np.bool_], invalid: str, what: str, fix: str
) -> NDArray[np.float64]:
    """Raise naming how many rows are ``bad`` and the first one, or set them to NaN."""
    if np.any(bad):
        if invalid == "raise":
            idx = np.flatnonzero(bad)
            raise ValueError(f"{idx.size} point(s) {what}, first at index {int(idx[0])}; {fix}")
        out[bad] = np.nan
    return out
