r"""Per-view statistics, robust outlier flags and the leave-one-out influence of each view.

A single overall RMS hides a bad view: with 13 views, one view at three times the error of
the others raises the overall RMS by less than a factor of two, and tools print it without a
flag. Two complementary checks:

- :func:`robust_outlier_flags` - a view whose RMS is far above the *median* of the views, in
  units of the median absolute deviation (MAD), which one outlier cannot inflate (unlike the
  mean and the standard deviation).
- :func:`leave_one_out` - recalibrate without each view in turn and see how much the
  parameters move, in units of their standard deviations: a view that moves ``fx`` by 2
  sigma matters whether or not its RMS is high.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_positive
from labkit.diagnostics.checks import check_residual_views, per_view_objects
from labkit.errors import DegenerateConfigurationError
from labkit.robust import robust_z

__all__ = ["PerViewStats", "per_view_stats", "robust_outlier_flags", "LeaveOneOut", "leave_one_out"]


@dataclass(frozen=True, repr=False)
class PerViewStats:
    """Statistics of the residual norms of each view (each ``(V,)``)."""

    rms: NDArray[np.float64]
    mean_norm: NDArray[np.float64]
    median_norm: NDArray[np.float64]
    max_norm: NDArray[np.float64]
    n_points: NDArray[np.int64]

    @property
    def n_views(self) -> int:
        """Number of views."""
        return int(self.rms.size)

    def __repr__(self) -> str:
        worst = int(np.argmax(self.rms))
        return (
            f"PerViewStats(views={self.n_views}, "
            f"rms {self.rms.min():.3g}..{self.rms.max():.3g} px, "
            f"worst view index {worst})"
        )


def per_view_stats(residuals: Sequence[ArrayLike] | ArrayLike) -> PerViewStats:
    """RMS, mean, median and largest residual norm of each view.

    Parameters
    ----------
    residuals : sequence of V (N_v, 2) array_like

    Returns
    -------
    PerViewStats
        ``rms`` is OpenCV's ``perViewErrors``: ``sqrt(mean_i ||e_i||^2)`` per view.

    Examples
    --------
    >>> s = per_view_stats([[[0.3, 0.4], [0.0, 0.0]], [[1.0, 0.0]]])
    >>> s.rms.round(6), s.max_norm
    (array([0.353553, 1.      ]), array([0.5, 1. ]))
    """
    views = check_residual_views(residuals)
    norms = [np.sqrt(np.sum(r**2, axis=1)) for r in views]
    return PerViewStats(
        rms=np.array([np.sqrt(np.mean(n**2)) for n in norms]),
        mean_norm=np.array([n.mean() for n in norms]),
        median_norm=np.array([np.median(n) for n in norms]),
        max_norm=np.array([n.max() for n in norms]),
        n_points=np.array([n.size for n in norms], dtype=np.int64),
    )


def robust_outlier_flags(
    values: ArrayLike, *, threshold: float = 3.5, two_sided: bool = False
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    r"""Flag values far above the median, in units of the MAD (Iglewicz & Hoaglin's test).

    Parameters
    ----------
    values : (V,) array_like
        One number per view, e.g. the per-view RMS.
    threshold : float, keyword-only
        Flag where the robust z-score exceeds it (3.5 is Iglewicz & Hoaglin's recommendation).
    two_sided : bool, keyword-only
        Also flag values far *below* the median (off by default: a view that fits too well is
        no problem for a calibration).

    Returns
    -------
    flags : (V,) ndarray of bool
    z : (V,) ndarray
        Robust z-scores :math:`0.6745\,(x - \mathrm{median}) / \mathrm{MAD}`.

    Raises
    ------
    ValueError
        Fewer than 3 values (a median and a spread need at least three).

    Notes
    -----
    :math:`\mathrm{MAD} = \mathrm{median}|x - \mathrm{median}(x)|`. If more than half the
    values are equal the MAD is 0; the mean absolute deviation (times
    :math:`\sqrt{\pi/2}` to estimate sigma) is used instead, and if that is 0 too nothing is
    flagged. B. Iglewicz and D. Hoaglin, *How to Detect and Handle Outliers*, ASQC 1993.

    Examples
    --------
    >>> flags, z = robust_outlier_flags([0.19, 1.18, 0.17, 0.19, 0.16, 0.18, 0.23])
    >>> flags
    array([False,  True, False, False, False, False, False])
    >>> float(z[1].round(1))
    33.4
    """
    x = as_float_array(values, "values")
    if x.ndim != 1:
        raise ValueError(f"expected `values` with shape (V,), got {x.shape}")
    if x.size < 3:
        raise ValueError(
            f"expected at least 3 values to estimate a median and a spread, got {x.size}"
        )
    if not np.all(np.isfinite(x)):
        raise ValueError("expected finite `values`; drop views whose error is NaN first")
    thr = check_positive(threshold, name="threshold")
    z = robust_z(x)
    flags = (np.abs(z) if two_sided else z) > thr
    return flags, z


@dataclass(frozen=True, repr=False)
class LeaveOneOut:
    """How much each view moves the chosen parameters (see :func:`leave_one_out`).

    Attributes
    ----------
    names : tuple of str
        The parameters followed.
    full : (P,) ndarray
        Their values with all views.
    std : (P,) ndarray
        Their 1 sigma with all views.
    without : (V, P) ndarray
        Their values with view ``v`` left out.
    """

    names: tuple[str, ...]
    full: NDArray[np.float64]
    std: NDArray[np.float64]
    without: NDArray[np.float64]

    @property
    def delta(self) -> NDArray[np.float64]:
        """``(V, P)`` change when a view is left out: ``without - full``."""
        return self.without - self.full

    @property
    def influence(self) -> NDArray[np.float64]:
        """``(V, P)`` change in units of the full calibration's 1 sigma."""
        return self.delta / self.std

    def table(self, labels: Sequence[str] | None = None) -> str:
        """One line per view: the change of each parameter in sigma."""
        labels = (
            list(labels) if labels is not None else [str(i + 1) for i in range(len(self.without))]
        )
        head = f"{'view':>8} " + " ".join(f"{'d' + n + '/sigma':>11}" for n in self.names)
        lines = [head] + [
            f"{lab:>8} " + " ".join(f"{v:11.2f}" for v in row)
            for lab, row in zip(labels, self.influence, strict=True)
        ]
        return "\n".join(lines)

    def __repr__(self) -> str:
        worst = np.abs(self.influence).max(axis=1)
        v = int(np.argmax(worst))
        return (
            f"LeaveOneOut(views={len(self.without)}, params={self.names}, "
            "most influential view index "
            f"{v} ({worst[v]:.2f} sigma))"
        )


def leave_one_out(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    distortion: str = "radial2",
    params: Sequence[str] = ("fx", "cx", "k1"),
    calibrate: Any = None,
) -> LeaveOneOut:
    """Recalibrate with each view left out and record chosen parameters.

    Parameters
    ----------
    object_points, image_points, image_size
        As for :func:`labkit.calib.zhang.calibrate_zhang`.
    distortion : str, keyword-only
        Lens model (:data:`labkit.calib.zhang.DISTORTION_MODELS`).
    params : sequence of str, keyword-only
        Free intrinsics to follow (default ``fx, cx, k1``).
    calibrate : callable, keyword-only
        Replacement for :func:`~labkit.calib.zhang.calibrate_zhang` (same signature).

    Returns
    -------
    LeaveOneOut

    Raises
    ------
    DegenerateConfigurationError
        If fewer than ``min_views + 1`` views are given.
    ValueError
        If a name in ``params`` is not a free parameter of the model.

    Notes
    -----
    ``V`` extra calibrations. The influence ``(theta_-v - theta) / sigma`` is a direct version
    of Cook's distance: values of about 1 are normal for ~10 views (each view carries about
    1/V of the information), several sigma means the calibration depends on that view.

    Examples
    --------
    >>> from labkit.synthetic import (make_camera, make_chessboard, make_board_poses,
    ...                               synthesize_views)
    >>> rng = np.random.default_rng(0)
    >>> cam = make_camera(rng, distortion="mild")
    >>> board = make_chessboard((7, 5), 30.0)
    >>> poses = make_board_poses(rng, 5, board_points=board, camera=cam)
    >>> views = synthesize_views(cam, board, poses, noise_px=0.2, rng=rng)
    >>> loo = leave_one_out(board, views, (640, 480))
    >>> loo.without.shape
    (5, 3)
    """
    from labkit.calib.zhang import calibrate_zhang, min_views

    cal_fn = calibrate if calibrate is not None else calibrate_zhang
    views = list(image_points)
    nv = len(views)
    if nv < min_views() + 1:
        raise DegenerateConfigurationError(
            f"leave-one-out needs at least {min_views() + 1} views (one more than a "
            f"calibration), got {nv}; "
            f"add views"
        )
    objs = per_view_objects(object_points, nv)
    full = cal_fn(objs, views, image_size, distortion=distortion)
    names = tuple(params)
    for n in names:
        if n not in full.param_names:
            raise ValueError(
                f"{n!r} is not a free parameter of the {distortion!r} model; "
                f"free: {full.param_names}"
            )
    idx = [full.param_names.index(n) for n in names]
    rows = []
    for v in range(nv):
        keep = [i for i in range(nv) if i != v]
        cal = cal_fn(
            [objs[i] for i in keep], [views[i] for i in keep], image_size, distortion=distortion
        )
        rows.append(np.asarray(cal.params)[idx])
    return LeaveOneOut(
        names, np.asarray(full.params)[idx], np.array([full.std[n] for n in names]), np.array(rows)
    )
