r"""Single corners far off the model: robust per-corner flags, and the refit without them.

One corner that snapped onto the board's outer edge, 7.6 px from where the model puts it,
raises a whole calibration's RMS from 0.17 to 0.22 px and moves its parameters, while the
per-view RMS of its view hardly stands out. :func:`flag_corner_outliers` tests every corner:

- the noise scale is the robust standard deviation of all residual *components*
  (:math:`\hat\sigma = 1.4826\,\mathrm{MAD}`, :func:`labkit.robust.robust_sigma`), which a
  few outliers cannot inflate;
- a residual of length :math:`d` with Gaussian noise has :math:`P(d > k\hat\sigma) =
  e^{-k^2/2}` (a Rayleigh tail), so with :math:`N` corners the threshold
  :math:`k = \sqrt{2\ln(N/\alpha)}` flags a good corner anywhere in the calibration with
  probability :math:`\alpha` (1 % by default): :math:`k \approx 4.8` for 1000 corners;
- a corner is also only flagged when it is at least ``min_distance_px`` off (a perfect
  synthetic fit has residuals of 1e-13 px whose "outliers" mean nothing).

:func:`refit_without_outliers` removes flagged corners and calibrates again with the same
estimator, repeatedly: a gross outlier pulls the fit, so that innocent corners near it cross
the threshold too (swamping) while smaller outliers hide (masking). Each round therefore drops
only the flagged corners at least half as far off as the worst one, refits, and flags again,
until nothing is flagged (or ``max_rounds``). The first and last calibrations are kept, so
both can be reported.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit.robust import robust_sigma

__all__ = ["CornerOutlier", "flag_corner_outliers", "OutlierRefit", "refit_without_outliers"]


@dataclass(frozen=True)
class CornerOutlier:
    """One flagged corner.

    Attributes
    ----------
    view : int
        Index of its view (0-based, in the calibration's order).
    index : int
        Its index among the view's corners (OpenCV's corner order, 0-based).
    distance : float
        Length of its residual (observed minus predicted), px.
    sigmas : float
        ``distance`` in units of the robust noise scale.
    image : str
        Name of its image ("" if unknown).
    pixel : (float, float)
        Where it was detected.
    """

    view: int
    index: int
    distance: float
    sigmas: float
    image: str = ""
    pixel: tuple[float, float] = (float("nan"), float("nan"))

    def __str__(self) -> str:
        where = self.image or f"view {self.view + 1}"
        return (
            f"{where}: corner {self.index} at ({self.pixel[0]:.1f}, {self.pixel[1]:.1f}) is "
            f"{self.distance:.2f} px off the model ({self.sigmas:.1f} sigma)"
        )


def _threshold(n: int, alpha: float) -> float:
    return float(np.sqrt(2.0 * np.log(max(n, 1) / alpha)))


def flag_corner_outliers(
    residuals: Sequence[Any],
    *,
    image_points: Sequence[Any] | None = None,
    names: Sequence[str] | None = None,
    alpha: float = 0.01,
    threshold: float | None = None,
    min_distance_px: float = 0.3,
) -> tuple[list[CornerOutlier], float, float]:
    """Flag corners whose residual is far beyond the noise of all the others.

    Parameters
    ----------
    residuals : sequence of V (N_v, 2) array_like
        Observed minus predicted pixels per view (a calibration's ``residuals``).
    image_points : sequence of V (N_v, 2) array_like, optional, keyword-only
        The detected corners (only to say where a flagged one is).
    names : sequence of V str, optional, keyword-only
        Image names.
    alpha : float, keyword-only
        Chance of flagging a good corner anywhere in the calibration (sets the threshold).
    threshold : float, optional, keyword-only
        Use this many sigmas instead.
    min_distance_px : float, keyword-only
        Never flag a corner closer than this to the model.

    Returns
    -------
    outliers : list of CornerOutlier
        Worst first.
    sigma : float
        Robust noise scale per coordinate, px.
    k : float
        Threshold used, in sigmas.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> res = [rng.normal(0, 0.1, (54, 2)) for _ in range(10)]
    >>> res[3][17] = [5.0, -5.0]
    >>> flagged, sigma, k = flag_corner_outliers(res)
    >>> [(o.view, o.index, round(o.distance, 2)) for o in flagged]
    [(3, 17, 7.07)]
    >>> round(sigma, 2), round(k, 2)
    (0.1, 4.67)
    """
    views = [np.asarray(r, dtype=np.float64).reshape(-1, 2) for r in residuals]
    if not views:
        return [], float("nan"), float("nan")
    allr = np.vstack(views)
    n = allr.shape[0]
    sigma = robust_sigma(allr.ravel())
    k = float(threshold) if threshold is not None else _threshold(n, float(alpha))
    limit = max(k * sigma, float(min_distance_px))
    out: list[CornerOutlier] = []
    for v, r in enumerate(views):
        d = np.sqrt(np.sum(r * r, axis=1))
        for i in np.flatnonzero(d > limit):
            px = (
                tuple(float(x) for x in np.asarray(image_points[v])[i])
                if image_points is not None
                else (float("nan"), float("nan"))
            )
            out.append(
                CornerOutlier(
                    view=v,
                    index=int(i),
                    distance=float(d[i]),
                    sigmas=float(d[i] / sigma) if sigma > 0 else float("inf"),
                    image=str(names[v]) if names is not None else "",
                    pixel=px,  # type: ignore[arg-type]
                )
            )
    out.sort(key=lambda o: -o.distance)
    return out, float(sigma), k


@dataclass(frozen=True, repr=False)
class OutlierRefit:
    """Result of :func:`refit_without_outliers`.

    Attributes
    ----------
    before, after : calibration results
        With every corner, and without the dropped ones.
    dropped : tuple of CornerOutlier
        Every corner removed (indices refer to the original views).
    rounds : int
        Refits done.
    remaining : tuple of CornerOutlier
        Corners the last calibration still flags (after ``max_rounds``).
    views : tuple of int
        Original index of each view of ``after`` (a view left with too few corners is gone).
    """

    before: Any
    after: Any
    dropped: tuple[CornerOutlier, ...]
    rounds: int
    remaining: tuple[CornerOutlier, ...] = ()
    views: tuple[int, ...] = ()

    def table(self) -> str:
        """Before/after: the RMS and each parameter, with its change in sigmas."""
        b, a = self.before, self.after
        lines = [
            f"dropped {len(self.dropped)} corner(s) in {self.rounds} refit(s): "
            f"rms {b.rms:.4f} -> {a.rms:.4f} px",
            f"{'param':>8} {'before':>14} {'after':>14} {'change/sigma':>13}",
        ]
        for n, vb, va in zip(b.param_names, b.params, a.params, strict=True):
            s = a.std.get(n, float("nan"))
            lines.append(f"{n:>8} {vb:14.6g} {va:14.6g} {(va - vb) / s:13.2f}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"OutlierRefit(dropped={len(self.dropped)}, rounds={self.rounds}, "
            f"rms {self.before.rms:.4f} -> {self.after.rms:.4f} px)"
        )


def refit_without_outliers(
    result: Any,
    calibrate: Callable[[list[NDArray[np.float64]], list[NDArray[np.float64]]], Any],
    *,
    names: Sequence[str] | None = None,
    max_rounds: int = 10,
    min_points: int = 6,
    **flag_options: Any,
) -> OutlierRefit:
    """Drop the worst flagged corners and calibrate again, until none is flagged.

    Parameters
    ----------
    result : calibration result
        With ``residuals``, ``object_points`` and ``image_points`` per view.
    calibrate : callable ``(object_points, image_points) -> result``
        The estimator, with every option bound (same model as ``result``).
    names : sequence of str, optional, keyword-only
        Image names, for the flags.
    max_rounds : int, keyword-only
        Most refits.
    min_points : int, keyword-only
        A view left with fewer corners is dropped whole.
    **flag_options
        Passed to :func:`flag_corner_outliers`.

    Returns
    -------
    OutlierRefit

    Examples
    --------
    >>> from labkit.calib.zhang import calibrate_zhang
    >>> from labkit.synthetic import (make_camera, make_chessboard, make_board_poses,
    ...                               synthesize_views)
    >>> rng = np.random.default_rng(1)
    >>> cam = make_camera(rng, distortion="mild")
    >>> board = make_chessboard((9, 6), 25.0)
    >>> views = synthesize_views(cam, board, make_board_poses(rng, 8, board_points=board,
    ...                          camera=cam), noise_px=0.1, rng=rng)
    >>> views[2][10] += [6.0, 3.0]
    >>> cal = calibrate_zhang(board, views, (640, 480))
    >>> fit = refit_without_outliers(cal, lambda o, q: calibrate_zhang(o, q, (640, 480)))
    >>> [(o.view, o.index) for o in fit.dropped], bool(fit.after.rms < 0.5 * fit.before.rms)
    ([(2, 10)], True)
    """
    obj = [np.asarray(o, dtype=np.float64) for o in result.object_points]
    img = [np.asarray(q, dtype=np.float64) for q in result.image_points]
    keep = [np.ones(len(q), dtype=bool) for q in img]
    view_ids = list(range(len(img)))  # original index of each current view
    dropped: list[CornerOutlier] = []
    current = result
    rounds = 0
    remaining: list[CornerOutlier] = []
    for _ in range(max(1, int(max_rounds))):
        cur_names = [names[v] for v in view_ids] if names is not None else None
        cur_img = [img[v][keep[v]] for v in view_ids]
        flagged, _, _ = flag_corner_outliers(
            current.residuals, image_points=cur_img, names=cur_names, **flag_options
        )
        if not flagged:
            remaining = []
            break
        # a gross outlier pulls the fit and drags innocent corners over the threshold
        # (swamping): drop only the worst ones now, and judge the rest on the refit
        worst = flagged[0].distance
        now = [f for f in flagged if f.distance >= 0.5 * worst]
        originals = [int(np.flatnonzero(keep[view_ids[o.view]])[o.index]) for o in now]
        for o, original in zip(now, originals, strict=True):
            v = view_ids[o.view]
            keep[v][original] = False
            dropped.append(CornerOutlier(v, original, o.distance, o.sigmas, o.image, o.pixel))
        view_ids = [v for v in view_ids if keep[v].sum() >= min_points]
        current = calibrate(
            [obj[v][keep[v]] for v in view_ids], [img[v][keep[v]] for v in view_ids]
        )
        rounds += 1
        remaining, _, _ = flag_corner_outliers(current.residuals, **flag_options)
    return OutlierRefit(result, current, tuple(dropped), rounds, tuple(remaining), tuple(view_ids))
