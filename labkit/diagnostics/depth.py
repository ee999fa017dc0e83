"""Range error of a two-station triangulation from an angular error (lab 04)."""

from __future__ import annotations

import numpy as np

from labkit._validate import check_positive

__all__ = ["depth_error"]


def depth_error(
    range_: float, baseline: float, angular_error_deg: float, *, kind: str = "linear"
) -> float:
    """Range error of a two-station triangulation caused by an angular error.

    Geometry: the target P is at range ``range_`` straight above station A; station B is
    ``baseline`` away horizontally, so B sees P at elevation ``alpha = atan(R / b)`` and the
    parallax at P is ``atan(b / R)``. A's ray is exact; B's ray is off by ``delta`` in the
    vertical plane through A, B and P, so the triangulated point slides along A's ray.

    Parameters
    ----------
    range_, baseline : float
        Range R of the target and baseline b (same unit; the result is in that unit).
    angular_error_deg : float
        Angular error ``delta`` of B's ray, degrees.
    kind : {"linear", "near", "far"}
        ``"linear"``: first order, ``dR = (R^2 + b^2) / b * delta`` (~ ``R^2 delta / b``).
        ``"near"``: exact, B's ray tilted down: ``R - b tan(alpha - delta)``.
        ``"far"``: exact, tilted up: ``b tan(alpha + delta) - R`` (``inf`` when
        ``delta`` reaches the parallax angle: the rays no longer meet).

    Returns
    -------
    float
        The (positive) range error.

    Notes
    -----
    ``R = b tan(alpha)`` so ``dR/d alpha = b / cos^2 alpha = (R^2 + b^2) / b``. The seed
    paper's Table IV (100 km, 3 km; 0.84 deg -> about 33 km, 0.57 deg -> about 25 km)
    matches ``kind="near"`` (32.9 and 24.9 km); the linear estimate gives 48.9 and 33.2 km,
    because delta is half the 1.7 deg parallax and the error is very asymmetric.

    Examples
    --------
    >>> round(depth_error(100.0, 3.0, 0.84, kind="near"), 1)
    32.9
    >>> round(depth_error(100.0, 3.0, 0.57, kind="near"), 1)
    24.9
    >>> round(depth_error(100.0, 3.0, 0.84), 1)
    48.9
    """
    R = check_positive(range_, name="range_")
    b = check_positive(baseline, name="baseline")
    d = np.radians(check_positive(angular_error_deg, name="angular_error_deg", allow_zero=True))
    alpha = np.arctan2(R, b)
    if kind == "linear":
        return float((R * R + b * b) / b * d)
    if kind == "near":
        return float(R - b * np.tan(alpha - d)) if d < alpha else float(R)
    if kind == "far":
        if alpha + d >= np.pi / 2:
            return float("inf")
        return float(b * np.tan(alpha + d) - R)
    raise ValueError(f"expected `kind` in ('linear', 'near', 'far'), got {kind!r}")
