r"""Robust spread: the median absolute deviation (MAD), written once.

The star detector (noise level of a sky image), the star identification (outlier pairs)
and the per-view diagnostics (outlier views) all measure spread with the MAD, because one
outlier cannot inflate it (unlike the standard deviation).

For Gaussian data :math:`\mathrm{MAD} = \Phi^{-1}(3/4)\,\sigma = 0.6745\,\sigma`, so
:math:`\hat\sigma = \mathrm{MAD} / 0.6745 = 1.4826\,\mathrm{MAD}` (Iglewicz & Hoaglin,
*How to Detect and Handle Outliers*, ASQC 1993).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["MAD_GAUSSIAN", "mad", "robust_sigma", "robust_z"]

#: ``Phi^-1(3/4)``: the MAD of a standard normal variable.
MAD_GAUSSIAN = 0.6744897501960817


def mad(x: ArrayLike) -> float:
    """Median absolute deviation ``median |x - median(x)|`` of the values (any shape).

    Examples
    --------
    >>> mad([1.0, 2.0, 3.0, 4.0, 100.0])
    1.0
    """
    a = np.asarray(x, dtype=np.float64).ravel()
    return float(np.median(np.abs(a - np.median(a))))


def robust_sigma(x: ArrayLike) -> float:
    """Estimate the standard deviation from the MAD, ``MAD / 0.6745`` (0 if the MAD is 0).

    Examples
    --------
    >>> round(robust_sigma(np.random.default_rng(0).normal(scale=2.0, size=100000)), 2)
    2.0
    """
    return mad(x) / MAD_GAUSSIAN


def robust_z(x: ArrayLike) -> NDArray[np.float64]:
    r"""Robust z-scores :math:`0.6745\,(x - \mathrm{median}) / \mathrm{MAD}`.

    If more than half the values are equal the MAD is 0; the mean absolute deviation
    (times :math:`\sqrt{\pi/2}`, to estimate sigma) is used instead, and if that is 0 too
    every score is 0.

    Examples
    --------
    >>> robust_z([1.0, 2.0, 3.0, 4.0, 100.0]).round(3)
    array([-1.349, -0.674,  0.   ,  0.674, 65.426])
    """
    a = np.asarray(x, dtype=np.float64)
    dev = a - np.median(a)
    m = np.median(np.abs(dev))
    if m > 0:
        return MAD_GAUSSIAN * dev / m
    meanad = np.mean(np.abs(dev))
    return dev / (meanad * np.sqrt(np.pi / 2)) if meanad > 0 else np.zeros_like(a)
