"""Star identification and posture, alternated: from a few bright stars to all of them.

:func:`identify_and_calibrate` matches detections (:mod:`labkit.sky.detect`) with the
catalogue under an approximate posture, fits the posture (and intrinsics) with
:func:`labkit.calib.posture.calibrate_star_posture`, rejects outlier pairs and repeats with
fainter stars and a tighter search radius.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from labkit._validate import as_float_array, check_image_size, check_points
from labkit.calib.posture import (
    StarPostureResult,
    calibrate_star_posture,
    project_directions_clipped,
)
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_rvec, check_rotation
from labkit.robust import robust_sigma
from labkit.sky.detect import StarMatches, match_catalog
from labkit.sky.projection import project_directions

__all__ = ["identify_and_calibrate"]


def identify_and_calibrate(
    directions: ArrayLike,
    vmag: ArrayLike,
    detected: Any,
    *,
    camera_initial: Any,
    R_initial: ArrayLike,
    image_size: tuple[int, int] | None = None,
    stages: Sequence[tuple[float, float]] = ((2.5, 30.0), (4.0, 6.0), (99.0, 3.0)),
    fit: Sequence[str] = ("rotation", "f", "center"),
    min_altitude_deg: float = 5.0,
    outlier_sigma: float = 4.0,
    roll_search_deg: float | None = None,
    roll_step_deg: float = 1.0,
) -> tuple[StarPostureResult, StarMatches]:
    """Identify stars and solve the posture, from bright stars with a wide search to faint ones.

    Parameters
    ----------
    directions : (N, 3) array_like or StarDirections
        Catalogue directions (reference frame, ENU).
    vmag : (N,) array_like
        Catalogue magnitudes.
    detected : StarDetections or (K, 2) array_like
        Detections, brightest first (as :func:`labkit.sky.detect.detect_stars` returns).
    camera_initial, R_initial : keyword-only
        Approximate intrinsics (a radial fisheye model) and posture ``R_cam_ref`` (e.g.
        "pointing at the zenith, north up", nominal focal length and centre); a few degrees
        and pixels off is fine.
    image_size : (width, height), optional
    stages : sequence of (max_magnitude, max_distance_px)
        Each stage matches catalogue stars up to that magnitude within that distance of
        their predictions, then refits (``fit``). The first stage should use few, bright,
        well-separated stars and a radius larger than the initial error.
    fit : sequence of str
        Passed to :func:`labkit.calib.posture.calibrate_star_posture` (``("rotation",)``
        keeps intrinsics fixed).
    min_altitude_deg : float
        Ignore catalogue stars lower than this (refraction models fail below about 5 deg;
        extinction, horizon clutter).
    outlier_sigma : float
        After each fit, drop pairs with a pixel error above ``outlier_sigma`` robust
        sigmas (:func:`labkit.robust.robust_sigma`, the MAD) and refit.
    roll_search_deg : float, optional
        If given, first try turns of the camera about its optical axis within
        ``+-roll_search_deg`` (step ``roll_step_deg``) and start from the one that puts the
        most first-stage stars within reach of a detection: use 180 when the camera's
        azimuth is unknown. A turn about the axis only rotates the image about the centre,
        so this search is cheap.

    Returns
    -------
    result : StarPostureResult
    matches : labkit.sky.detect.StarMatches
        The final pairs (indices into ``detected`` and ``directions``).
    """
    pix = (
        detected.pixels
        if hasattr(detected, "pixels")
        else check_points(detected, 2, name="detected")
    )
    if hasattr(directions, "enu"):
        directions = directions.enu
    v = check_points(directions, 3, name="directions")
    mags = as_float_array(vmag, "vmag").reshape(-1)
    if mags.shape[0] != v.shape[0]:
        raise ValueError(f"expected `vmag` with shape ({v.shape[0]},), got {mags.shape}")
    R = check_rotation(R_initial, name="R_initial")
    cam = camera_initial
    if roll_search_deg is not None and len(stages):
        R = _search_roll(
            pix,
            v,
            mags,
            R,
            cam,
            image_size,
            stages[0],
            min_altitude_deg,
            float(roll_search_deg),
            float(roll_step_deg),
        )
    result: StarPostureResult | None = None
    matches: StarMatches | None = None
    for max_mag, radius in stages:
        sel = np.flatnonzero(mags <= max_mag)
        _, vis = project_directions(
            cam, v[sel], R, image_size=image_size, min_altitude_deg=min_altitude_deg
        )
        n_pred = int(np.count_nonzero(vis))
        if n_pred < 3:
            continue
        k = min(pix.shape[0], max(2 * n_pred, 10))
        mm = match_catalog(
            cam,
            v[sel],
            pix[:k],
            R,
            image_size=image_size,
            min_altitude_deg=min_altitude_deg,
            max_distance_px=radius,
        )
        if len(mm) < 3:
            continue
        det_i, cat_i = mm.detection_index, sel[mm.catalog_index]
        stage_fit = fit if result is not None or len(mm) >= 4 else ("rotation",)
        result, keep, e = _fit_without_outliers(
            v[cat_i], pix[det_i], cam, R, stage_fit, outlier_sigma
        )
        R, cam = result.R, result.camera
        matches = StarMatches(
            det_i[keep],
            cat_i[keep],
            e[keep],
            pix[det_i[keep]],
            v[cat_i[keep]],
            mm.n_ambiguous,
            mm.n_unmatched + int((~keep).sum()),
        )
    if result is None or matches is None:
        raise DegenerateConfigurationError(
            "no stage matched three stars: the initial posture or intrinsics are too far off; "
            "widen the first stage's search radius or improve the initial guess"
        )
    return result, matches


def _fit_without_outliers(
    v: NDArray[np.float64],
    q: NDArray[np.float64],
    cam: Any,
    R: NDArray[np.float64],
    fit: Sequence[str],
    outlier_sigma: float,
) -> tuple[StarPostureResult, NDArray[np.bool_], NDArray[np.float64]]:
    """Fit matched pairs, drop those beyond ``outlier_sigma`` robust sigmas, refit (4 times)."""
    init = {"R": R, "f": cam.f, "center": (cam.cx, cam.cy)}
    keep = np.ones(q.shape[0], dtype=bool)
    for attempt in range(5):
        result = calibrate_star_posture(v[keep], q[keep], model=cam, fit=fit, initial=init)
        e = np.hypot(*(project_directions_clipped(result.camera, v, result.R) - q).T)
        if attempt == 4:
            break
        med = float(np.median(e[keep]))
        new_keep = e <= med + outlier_sigma * max(robust_sigma(e[keep]), 1e-9)
        if np.array_equal(new_keep, keep) or np.count_nonzero(new_keep) < 3:
            break
        keep = new_keep
    return result, keep, e


def _search_roll(
    pix: NDArray[np.float64],
    v: NDArray[np.float64],
    mags: NDArray[np.float64],
    R: NDArray[np.float64],
    cam: Any,
    image_size: Any,
    stage: tuple[float, float],
    min_alt: float,
    span: float,
    step: float,
) -> NDArray[np.float64]:
    max_mag, radius = stage
    sel = mags <= max_mag
    # predictions without the image-size cut: a turned camera brings other stars in
    q, vis = project_directions(cam, v[sel], R, min_altitude_deg=min_alt)
    q = q[vis]
    if q.shape[0] < 3 or pix.shape[0] < 3:
        return R
    k = min(pix.shape[0], max(2 * q.shape[0], 10))
    tree = cKDTree(pix[:k])
    c = np.array([cam.cx, cam.cy])
    d = q - c
    # a tight radius: with the first stage's wide one, chance coincidences among the many
    # detections would swamp the true hits
    reach = radius / 3.0
    wh = check_image_size(image_size) if image_size is not None else None

    def score(psi: float) -> tuple[int, float]:
        cs, sn = np.cos(psi), np.sin(psi)
        qr = c + d @ np.array([[cs, sn], [-sn, cs]])
        if wh is not None:
            inside = (qr[:, 0] > -0.5) & (qr[:, 0] < wh[0] - 0.5)
            inside &= (qr[:, 1] > -0.5) & (qr[:, 1] < wh[1] - 0.5)
            qr = qr[inside]
        dist, _ = tree.query(qr, distance_upper_bound=reach)
        hit = np.isfinite(dist)
        return int(hit.sum()), -float(np.sum(dist[hit]))

    coarse = np.radians(np.arange(-span, span + 0.5 * step, step))
    psi0 = float(max(coarse, key=score))
    fine = psi0 + np.radians(np.linspace(-step, step, 9))
    best = float(max(fine, key=score))
    return R_from_rvec([0.0, 0.0, best]) @ R
