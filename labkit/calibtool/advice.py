r"""Warnings with a fix: what is wrong with a calibration, in numbers, and what to do.

Each check returns a list of :class:`Advice` (empty when all is well):

- :func:`check_model` - the model is too weak for the lens: a stronger model fits the same
  corners far better, while the residuals of neighbouring corners agree and grow with the
  distance from the principal point (a systematic error, not noise); a field of view
  beyond what the model can represent (a pinhole cannot reach 90 degrees; the orthographic
  fisheye stops at 90); or a fitted lens polynomial that folds back inside the image.
- :func:`check_one_camera` - the images come from more than one camera: images whose
  names form groups (``left*``, ``right*``) whose intrinsics disagree far beyond their
  sigma, or, without names to go by, two clusters of views found by alternating
  calibration and reassignment (each view goes to the camera that predicts it better).
- :func:`check_image_sizes` - images of different sizes.
- :func:`check_coverage` - the capture coach's rules (:class:`labkit.capture.coach.CaptureCoach`)
  applied to the finished collection with the calibrated poses: image corners never
  covered, too little of the image covered, tilt directions missing, no close-up.
- :func:`check_views` - too few views.
- :func:`check_determined` - parameters the data leave undetermined (a large relative sigma
  of the focal length, coefficients the data cannot tell apart).

:func:`advise` runs them all.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit.robust import robust_sigma

__all__ = [
    "Advice",
    "check_model",
    "check_one_camera",
    "check_image_sizes",
    "check_coverage",
    "check_views",
    "check_determined",
    "advise",
    "name_groups",
    "RECOMMENDED_VIEWS",
]

#: Fewer views than this draw a "too few views" warning.
RECOMMENDED_VIEWS = 10
_PINHOLE = ("none", "radial2", "radial3", "brown4", "brown5")


@dataclass(frozen=True)
class Advice:
    """One warning: ``code`` (stable, for scripts), ``message`` (what, with numbers), ``fix``."""

    code: str
    message: str
    fix: str

    def __str__(self) -> str:
        return f"{self.message}\n    fix: {self.fix}"


def _model_name(result: Any) -> str:
    return str(getattr(result, "model", None) or getattr(result, "distortion", ""))


def _stack(result: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    q = np.vstack([np.asarray(v, dtype=np.float64) for v in result.image_points])
    e = np.vstack([np.asarray(r, dtype=np.float64) for r in result.residuals])
    return q, e


def incidence_angles_deg(result: Any) -> NDArray[np.float64]:
    """Angle (deg) between the optical axis and the ray to every observed corner."""
    out = []
    for T, o in zip(result.poses, result.object_points, strict=True):
        o = np.asarray(o, dtype=np.float64)
        P = o if o.shape[1] == 3 else np.column_stack([o, np.zeros(len(o))])
        p = T.apply(P)
        out.append(np.degrees(np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])))
    return np.concatenate(out) if out else np.zeros(0)


# --------------------------------------------------------------------------- the model


def radial_structure(
    result: Any, *, bins: int = 4
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Residuals against the distance from the principal point, in equal-count bins.

    Returns
    -------
    radius : (bins,) ndarray
        Median radius of each bin, px.
    rms : (bins,) ndarray
        RMS residual length in each bin, px.
    radial_mean : (bins,) ndarray
        Mean radial component (positive: observed farther out than predicted), px.
    radial_z : (bins,) ndarray
        ``radial_mean`` over its standard error (robust sigma / sqrt(n)).
    """
    q, e = _stack(result)
    cam = result.camera
    c = np.array([cam.cx, cam.cy])
    d = q - c
    rho = np.hypot(d[:, 0], d[:, 1])
    u = d / np.where(rho > 0, rho, 1.0)[:, None]
    er = np.sum(e * u, axis=1)
    order = np.argsort(rho)
    parts = np.array_split(order, bins)
    radius, rms, mean, z = (np.zeros(bins) for _ in range(4))
    for b, idx in enumerate(parts):
        radius[b] = np.median(rho[idx])
        rms[b] = np.sqrt(np.mean(np.sum(e[idx] ** 2, axis=1)))
        mean[b] = er[idx].mean()
        se = robust_sigma(er[idx]) / np.sqrt(len(idx))
        z[b] = mean[b] / se if se > 0 else 0.0
    return radius, rms, mean, z


def neighbour_correlation(result: Any) -> float:
    """How alike the residuals of neighbouring corners are (1: identical, 0: independent).

    ``sum_i e_i . e_j(i) / sum_i |e_i|^2`` with ``j(i)`` the nearest corner of the same
    view. Detection noise gives about 0 (real detections 0.3-0.4: blur and lighting are
    shared by neighbours); a model that cannot follow the lens gives 0.6-0.9.

    Examples
    --------
    >>> q = [np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0], [6.0, 5.0]])]
    >>> class R: image_points, residuals = q, [np.array([[1.0, 0], [1, 0], [0, 1], [0, 1]])]
    >>> neighbour_correlation(R)
    1.0
    """
    num = den = 0.0
    for e, q in zip(result.residuals, result.image_points, strict=True):
        e = np.asarray(e, dtype=np.float64)
        q = np.asarray(q, dtype=np.float64)
        if len(q) < 2:
            continue
        d = np.linalg.norm(q[:, None, :] - q[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        j = np.argmin(d, axis=1)
        num += float(np.sum(e * e[j]))
        den += float(np.sum(e * e))
    return num / den if den > 0 else 0.0


#: Stronger models tried by :func:`check_model` for each model (none for ``kb4``).
STRONGER: dict[str, tuple[str, ...]] = {
    "none": ("brown5", "kb4"),
    "radial2": ("brown5", "kb4"),
    "radial3": ("brown5", "kb4"),
    "brown4": ("brown5", "kb4"),
    "brown5": ("kb4",),
    "kb1": ("kb4",),
    "kb2": ("kb4",),
    "kb3": ("kb4",),
    "equidistant": ("kb4",),
    "equisolid": ("kb4",),
    "stereographic": ("kb4",),
    "orthographic": ("kb4",),
}


def check_model(result: Any, *, refit: Callable[[str], Any] | None = None) -> list[Advice]:
    """Check that the lens model is strong enough for the lens (see the module docstring).

    Parameters
    ----------
    result : calibration result
    refit : callable ``model name -> result``, optional, keyword-only
        Calibrates the same views with another model. With it, the test is direct: a
        stronger model (:data:`STRONGER`; Kannala-Brandt only for corners seen more than 45
        degrees off the axis) that fits the same corners with an RMS below 70 % of this
        one's shows this one is too weak. Without it, the residuals' structure
        decides: neighbours alike (:func:`neighbour_correlation` above 0.6) and growing
        with the radius (outer RMS 1.5 times the inner one, above 0.1 px).

    Examples
    --------
    >>> from labkit.calib.zhang import calibrate_zhang
    >>> from labkit.synthetic import (make_camera, make_chessboard, make_board_poses,
    ...                               synthesize_views)
    >>> rng = np.random.default_rng(0)
    >>> cam = make_camera(rng, fov_deg=90.0, distortion="strong")
    >>> board = make_chessboard((9, 6), 25.0)
    >>> views = synthesize_views(cam, board, make_board_poses(rng, 12, board_points=board,
    ...                          camera=cam), noise_px=0.1, rng=rng)
    >>> def refit(m): return calibrate_zhang(board, views, (640, 480), distortion=m)
    >>> [a.code for a in check_model(refit("none"), refit=refit)]
    ['model-too-weak']
    >>> check_model(refit("radial2"), refit=refit)
    []
    """
    out: list[Advice] = []
    model = _model_name(result)
    pinhole = model in _PINHOLE
    radius, rms, mean, z = radial_structure(result)
    corr = neighbour_correlation(result)
    shape = (
        f"the residuals of neighbouring corners agree (correlation {corr:.2f}) and measure "
        f"{rms[0]:.3g} px near the principal point, {rms[-1]:.3g} px at {radius[-1]:.0f} px "
        "from it: a systematic error of the model, not detection noise"
    )
    theta = incidence_angles_deg(result)
    tmax = float(theta.max()) if theta.size else 0.0
    better = None
    if refit is not None:
        for alt in STRONGER.get(model, ()):
            if pinhole and alt.startswith("kb") and tmax < 45.0:
                continue  # a narrow lens: brown5 is the stronger model worth trying
            if alt == model:
                continue
            try:
                other = refit(alt)
            except (ValueError, RuntimeError):
                continue
            if other.rms < 0.7 * result.rms and result.rms - other.rms > 0.05:
                if better is None or other.rms < better[1]:
                    better = (alt, float(other.rms))
        if better is not None:
            out.append(
                Advice(
                    "model-too-weak",
                    f"the {model} model is too weak for this lens: {better[0]} fits the same "
                    f"corners with an RMS of {better[1]:.3g} px instead of {result.rms:.3g} "
                    f"px; {shape}",
                    f"use --model {better[0]}, or --model auto to compare the models by "
                    "their error on views they were not fitted to",
                )
            )
    elif corr > 0.6 and rms[-1] > 1.5 * rms[0] and rms[-1] > 0.1:
        out.append(
            Advice(
                "model-too-weak",
                f"the {model} model looks too weak for this lens: {shape}",
                "try a stronger model ("
                + ("--model brown5, or --model kb4 for a wide lens" if pinhole else "--model kb4")
                + "), or --model auto",
            )
        )
    cam = result.camera
    if pinhole and tmax > 60.0:
        out.append(
            Advice(
                "fov-beyond-model",
                f"corners are seen up to {tmax:.0f} degrees off the optical axis: a pinhole "
                "model (with polynomial distortion) cannot represent 90 degrees and bends "
                "badly long before",
                "calibrate with a fisheye model: --model kb4 (OpenCV's cv2.fisheye model), "
                "--model equisolid, or --model auto",
            )
        )
    elif pinhole and getattr(cam, "distortion", None) is not None:
        rmax_ok = float(cam.distortion.max_radius)
        q, _ = _stack(result)
        x = cam.distortion.undistort(cam.normalized_from_pixels(q), invalid="nan")
        r = np.hypot(x[:, 0], x[:, 1])
        r = np.where(np.isfinite(r), r, np.inf)  # no pre-image: beyond the fold
        if np.isfinite(rmax_ok) and r.max() > 0.95 * rmax_ok:
            out.append(
                Advice(
                    "model-folds",
                    f"the fitted distortion polynomial turns back at a normalised radius of "
                    f"{rmax_ok:.3g}, inside the calibrated area ("
                    + (
                        f"corners reach {r.max():.3g}"
                        if np.isfinite(r.max())
                        else f"{int(np.sum(~np.isfinite(r)))} corners lie beyond it"
                    )
                    + "): points beyond it cannot be undistorted",
                    "use fewer coefficients (--model radial2), add views covering the image "
                    "corners, or a fisheye model (--model kb4)",
                )
            )
    if not pinhole:
        fold = float(getattr(cam, "max_theta", np.pi))
        if np.degrees(fold) < tmax * 1.02:
            what = (
                "the orthographic model reaches at most 90 degrees"
                if model == "orthographic"
                else f"the fitted {model} polynomial folds back at {np.degrees(fold):.0f} degrees"
            )
            out.append(
                Advice(
                    "fov-beyond-model",
                    f"corners are seen up to {tmax:.0f} degrees off the axis but {what}",
                    "use --model equisolid, --model equidistant or --model kb4",
                )
            )
    return out


# --------------------------------------------------------------------------- one camera?


def name_groups(names: Sequence[str], *, min_views: int = 4) -> dict[str, list[int]]:
    """Group image names by their stem without the trailing number (``left07.jpg`` -> ``left``).

    Only groups with at least ``min_views`` views count; one group means no grouping.

    Examples
    --------
    >>> name_groups(["left01.jpg", "left02.jpg", "right01.jpg", "right02.jpg"], min_views=2)
    {'left': [0, 1], 'right': [2, 3]}
    >>> name_groups(["img1.png", "img2.png", "img3.png"], min_views=2)
    {'img': [0, 1, 2]}
    """
    groups: dict[str, list[int]] = {}
    for i, n in enumerate(names):
        stem = re.sub(r"\.[A-Za-z0-9]+$", "", str(n).replace("\\", "/").split("/")[-1])
        key = re.sub(r"[\s_\-.]*\d+$", "", stem) or "#"
        groups.setdefault(key, []).append(i)
    return {k: v for k, v in groups.items() if len(v) >= min_views}


def _intrinsic_distance(a: Any, b: Any) -> tuple[float, str]:
    """Largest |difference| / combined sigma over the focal lengths and principal point."""
    worst, text = 0.0, ""
    for n in ("fx", "fy", "f", "cx", "cy"):
        if n in a.param_names and n in b.param_names:
            va = float(a.params[a.param_names.index(n)])
            vb = float(b.params[b.param_names.index(n)])
            s = float(np.hypot(a.std[n], b.std[n]))
            d = abs(va - vb) / s if s > 0 else float("inf")
            if d > worst:
                worst = d
                text = (
                    f"{n} = {va:.2f} +- {a.std[n]:.2f} vs {vb:.2f} +- {b.std[n]:.2f} "
                    f"({d:.0f} sigma apart)"
                )
    return worst, text


def _pooled_rms(cals: Sequence[Any]) -> float:
    sq = np.concatenate([np.sum(np.vstack(c.residuals) ** 2, axis=1) for c in cals])
    return float(np.sqrt(sq.mean()))


def check_one_camera(
    result: Any,
    calibrate: Callable[[list[Any], list[Any]], Any],
    fit_poses: Callable[[Any, Any, Any], Any],
    *,
    names: Sequence[str] | None = None,
    names_sigma: float = 8.0,
    cluster_sigma: float = 15.0,
    cluster_gain: float = 0.9,
    max_iter: int = 6,
    clean: Any = None,
) -> list[Advice]:
    """Check that the views come from one camera.

    Parameters
    ----------
    result : calibration result
        Of all views together (``object_points``, ``image_points``, ``rms``).
    calibrate : callable ``(object_points, image_points) -> result``
        The same estimator with the same options, for a subset of the views.
    fit_poses : callable ``(camera, object_points, image_points) -> (poses, per_view_rms)``
        Every view's pose with the intrinsics held (:func:`labkit.calib.fisheye.fit_poses`).
    names : sequence of str, optional, keyword-only
        Image names: groups of names (:func:`name_groups`) are compared first.
    names_sigma : float, keyword-only
        Name groups whose focal length or principal point differ by more sigmas warn.
    cluster_sigma, cluster_gain : float, keyword-only
        Without name groups: two clusters of views warn if their intrinsics differ by more
        than ``cluster_sigma`` sigmas *and* fitting them apart lowers the RMS below
        ``cluster_gain`` times the joint RMS (the split is chosen to differ, so it must
        clear a higher bar).
    max_iter : int, keyword-only
        Reassignment rounds of the clustering.
    clean : OutlierRefit, optional, keyword-only
        ``refit_without_outliers(result, calibrate)`` if the caller has it already (it is
        not computed twice).

    Returns
    -------
    list of Advice

    Notes
    -----
    The corners :func:`labkit.calibtool.outliers.refit_without_outliers` flags are left
    out first: a few corners far off the model blur the difference between the cameras.
    """
    from labkit.calibtool.outliers import refit_without_outliers

    # single corners far off the model blur the views' differences: judge without them
    if clean is None:
        clean = refit_without_outliers(result, calibrate)
    if clean.dropped:
        result = clean.after
        if names is not None:
            names = [names[i] for i in clean.views]
    obj = [np.asarray(o, dtype=np.float64) for o in result.object_points]
    img = [np.asarray(q, dtype=np.float64) for q in result.image_points]
    nv = len(img)
    if names is not None:
        groups = name_groups(names)
        if len(groups) >= 2:
            cals = {}
            for g, idx in groups.items():
                try:
                    cals[g] = calibrate([obj[i] for i in idx], [img[i] for i in idx])
                except (ValueError, RuntimeError):
                    continue
            keys = list(cals)
            for i in range(len(keys)):
                for j in range(i + 1, len(keys)):
                    d, text = _intrinsic_distance(cals[keys[i]], cals[keys[j]])
                    if d > names_sigma:
                        a, b = keys[i], keys[j]
                        return [
                            Advice(
                                "several-cameras",
                                f"the images look like they come from more than one camera: "
                                f"{a}* ({len(groups[a])} views) and {b}* ({len(groups[b])} "
                                f"views) give {text}",
                                f"calibrate each camera from its own images, e.g. --images "
                                f"'{a}*' and --images '{b}*' (or two folders)",
                            )
                        ]
            return []
    if nv < 12:
        return []
    # no names to go by: two clusters, each view to the camera that predicts it better
    assign = (result.per_view_rms > np.median(result.per_view_rms)).astype(int)
    cals2: list[Any] = []
    for _ in range(max_iter):
        if min(assign.sum(), (1 - assign).sum()) < 6:
            return []
        try:
            cals2 = [
                calibrate(
                    [obj[i] for i in range(nv) if assign[i] == g],
                    [img[i] for i in range(nv) if assign[i] == g],
                )
                for g in (0, 1)
            ]
            err = np.column_stack([fit_poses(c.camera, obj, img)[1] for c in cals2])
        except (ValueError, RuntimeError):
            return []
        new = np.argmin(err, axis=1)
        if np.array_equal(new, assign):
            break
        assign = new
    if len(cals2) != 2 or min(assign.sum(), (1 - assign).sum()) < 6:
        return []
    d, text = _intrinsic_distance(cals2[0], cals2[1])
    pooled = _pooled_rms(cals2)
    if d > cluster_sigma and pooled < cluster_gain * result.rms:
        ga = [i + 1 for i in range(nv) if assign[i] == 0]
        gb = [i + 1 for i in range(nv) if assign[i] == 1]

        def label(ix: list[int]) -> str:
            shown = [names[i - 1] for i in ix[:6]] if names is not None else list(map(str, ix[:6]))
            return ", ".join(shown) + (" ..." if len(ix) > 6 else "")

        return [
            Advice(
                "several-cameras",
                f"the views fall into two groups that look like two cameras: {len(ga)} views "
                f"({label(ga)}) and {len(gb)} views ({label(gb)}) give {text}; calibrated "
                f"apart their RMS is {pooled:.3g} px instead of {result.rms:.3g} px together",
                "check that every image comes from the same camera (and the same zoom and "
                "focus); calibrate each camera from its own images",
            )
        ]
    return []


def check_image_sizes(sizes: dict[tuple[int, int], list[str]]) -> list[Advice]:
    """Warn about images of more than one size (more than one camera, or a changed setting).

    Examples
    --------
    >>> adv = check_image_sizes({(640, 480): ["a.png", "b.png"], (1280, 720): ["c.png"]})
    >>> adv[0].message[:72]
    'the images have 2 sizes: 640x480 (2 images: a.png, b.png), 1280x720 (1 i'
    """
    if len(sizes) <= 1:
        return []
    order = sorted(sizes, key=lambda s: -len(sizes[s]))
    parts = []
    for s in order:
        n = len(sizes[s])
        names = "" if n > 3 else ": " + ", ".join(sizes[s])
        parts.append(f"{s[0]}x{s[1]} ({n} image{'s' if n != 1 else ''}{names})")
    main = order[0]
    return [
        Advice(
            "image-sizes",
            f"the images have {len(sizes)} sizes: {', '.join(parts)}; they cannot all come from "
            "one camera setting",
            "put each camera's (or each resolution's) images in its own folder and calibrate "
            f"them apart; labkit calibrated the {len(sizes[main])} images of "
            f"{main[0]}x{main[1]}",
        )
    ]


# --------------------------------------------------------------------------- the collection


def check_views(n_views: int, *, recommended: int = RECOMMENDED_VIEWS) -> list[Advice]:
    """Warn when there are too few views for a reliable calibration.

    Examples
    --------
    >>> [a.code for a in check_views(5)], check_views(15)
    (['few-views'], [])
    """
    if n_views >= recommended:
        return []
    return [
        Advice(
            "few-views",
            f"only {n_views} views: a calibration from fewer than {recommended} views depends "
            "heavily on each of them (compare the sigmas)",
            "take 15-20 views: the board in every part of the image, tilted about 45 degrees "
            "in four directions, and a few close-ups (labkit capture camera coaches you)",
        )
    ]


def check_coverage(
    result: Any,
    corners: Sequence[Any],
    pattern_size: tuple[int, int],
    *,
    square_size: float = 1.0,
) -> list[Advice]:
    """Apply the capture coach's rules to the finished collection, with the calibrated poses.

    Parameters
    ----------
    result : calibration result
        ``poses`` (one per view, the order of ``corners``), ``camera``, ``image_size``.
    corners : sequence of V (N, 2) array_like
        Every view's detected corners (all of the board's).
    pattern_size : (columns, rows)
    square_size : float, keyword-only
    """
    from labkit.capture.coach import TILT_DIRECTIONS, CaptureCoach

    size = tuple(int(v) for v in result.image_size)
    coach = CaptureCoach(pattern_size, square_size=square_size)
    for c, T in zip(corners, result.poses, strict=True):
        coach.remember(c, size, T_cam_board=T)  # type: ignore[arg-type]
    missing = coach.missing()
    out: list[Advice] = []
    w, h = size
    where = {
        "top-left": (0.0, 0.0),
        "top-right": (w - 1.0, 0.0),
        "bottom-left": (0.0, h - 1.0),
        "bottom-right": (w - 1.0, h - 1.0),
    }
    corners_missing = []
    for m in missing:
        hit = re.match(r"cover the ([a-z\-]+) corner of the image", m)
        if hit and hit.group(1) in where:
            ray = result.camera.unproject(np.array([where[hit.group(1)]]), invalid="nan")
            if np.all(np.isfinite(ray)):  # a circular fisheye never sees its image corners
                corners_missing.append(hit.group(1))
    cov = coach.coverage
    if corners_missing or cov < coach.target_coverage:
        bits = []
        if corners_missing:
            bits.append(
                f"no board corner was seen in the {', '.join(corners_missing)} corner(s) of "
                "the image, where the distortion is largest"
            )
        if cov < coach.target_coverage:
            bits.append(
                f"the views cover {cov:.0%} of the image (of a {coach.grid[0]}x{coach.grid[1]} "
                f"grid; aim for {coach.target_coverage:.0%})"
            )
        out.append(
            Advice(
                "coverage",
                "poor coverage: " + "; ".join(bits) + ", so the model is extrapolated there",
                "add views with the board near the image's edges and corners (labkit capture "
                "camera shows a live coverage map)",
            )
        )
    tilts = [
        d for d in TILT_DIRECTIONS if f"tilt the board about 45 degrees with its {d}" in missing
    ]
    if len(tilts) >= 2:
        out.append(
            Advice(
                "tilt",
                f"too little tilt: no view is tilted {coach.tilt_min_deg:.0f} degrees or more "
                f"with its {', '.join(tilts)}; views facing the camera leave the focal length "
                "and the principal point poorly determined",
                "add views with the board tilted about 45 degrees in those directions",
            )
        )
    if any(m.startswith("a close-up") for m in missing):
        out.append(
            Advice(
                "close-up",
                f"no close-up: no view fills {coach.close_up_fraction:.0%} of the image",
                "add a few views with the board close to the camera (all of it still in view)",
            )
        )
    return out


def check_determined(result: Any) -> list[Advice]:
    """Parameters the data leave undetermined (relative sigma, correlations)."""
    out: list[Advice] = []
    std = result.std
    for n in ("fx", "f"):
        if n in result.param_names:
            v = float(result.params[result.param_names.index(n)])
            if v and std[n] / abs(v) > 0.02:
                out.append(
                    Advice(
                        "undetermined",
                        f"the focal length is determined only to +-{100 * std[n] / abs(v):.1f} "
                        f"% ({n} = {v:.1f} +- {std[n]:.1f} px, 1 sigma)",
                        "add views tilted 20-45 degrees in different directions and at "
                        "different distances",
                    )
                )
            break
    names = list(result.param_names)
    C = np.asarray(result.covariance, dtype=np.float64)
    d = np.sqrt(np.abs(np.diag(C)))
    if C.size and np.all(d > 0):
        R = C / np.outer(d, d)
        coeffs = [i for i, n in enumerate(names) if n.startswith("k")]
        worst = (0.0, "", "")
        for a in coeffs:
            for b in coeffs:
                if a < b and abs(R[a, b]) > abs(worst[0]):
                    worst = (float(R[a, b]), names[a], names[b])
        if abs(worst[0]) > 0.995:
            out.append(
                Advice(
                    "correlated",
                    f"{worst[1]} and {worst[2]} are nearly indistinguishable in these views "
                    f"(correlation {worst[0]:+.3f}): their values mean little one by one",
                    "use a model with fewer coefficients unless --model auto chose this one, "
                    "or add views covering the image corners",
                )
            )
    return out


def advise(
    result: Any,
    *,
    refit: Callable[[str], Any] | None = None,
    corners: Sequence[Any] | None = None,
    pattern_size: tuple[int, int] | None = None,
    square_size: float = 1.0,
    names: Sequence[str] | None = None,
    calibrate: Callable[[list[Any], list[Any]], Any] | None = None,
    fit_poses: Callable[[Any, Any, Any], Any] | None = None,
    sizes: dict[tuple[int, int], list[str]] | None = None,
    clean: Any = None,
) -> list[Advice]:
    """Run every check that the arguments allow; the list is empty when all is well.

    ``clean``: the outlier refit of ``result`` with ``calibrate``, if already computed
    (passed to :func:`check_one_camera`).
    """
    out: list[Advice] = []
    if sizes:
        out += check_image_sizes(sizes)
    out += check_views(len(result.poses))
    out += check_model(result, refit=refit)
    out += check_determined(result)
    if corners is not None and pattern_size is not None:
        out += check_coverage(result, corners, pattern_size, square_size=square_size)
    if calibrate is not None and fit_poses is not None:
        out += check_one_camera(result, calibrate, fit_poses, names=names, clean=clean)
    return out
