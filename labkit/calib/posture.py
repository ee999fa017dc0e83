"""Camera posture from stars: joint posture + intrinsics refinement (lab 04).

A star gives a pair of unit vectors: its catalogue direction ``m`` in a reference frame
(e.g. east-north-up at the site and time, :mod:`labkit.sky`) and its pixel ``q``. The
posture ``R = R_cam_ref`` maps one to the other through the lens, ``q ~= pi(R m)``.

- :func:`calibrate_star_posture` starts from Wahba's solution (:mod:`labkit.calib.wahba`) on
  the pixels unprojected with rough intrinsics and refines rotation, focal length and image
  centre jointly with the shared engine (:mod:`labkit.calib.bundle`) on pixel residuals.
  ``fit=("rotation",)`` keeps the intrinsics fixed, as the seed paper did with its
  tentative intrinsics.
- :func:`equisolid_direction_from_pixel` and :func:`equisolid_star_residuals` are the lab's
  bricks, through :class:`labkit.models.Equisolid`.

Star identification followed by calibration is
:func:`labkit.sky.identify.identify_and_calibrate`; the range error of a two-station
triangulation is :func:`labkit.diagnostics.depth.depth_error`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_points, check_positive, check_vector
from labkit.calib.bundle import BundleProblem, BundleSolution, solve_bundle
from labkit.calib.result import CalibrationResult
from labkit.calib.wahba import (
    WAHBA_METHODS,
    angular_errors_deg,
    check_spread,
    check_weights,
    solve_wahba,
    unit_rows,
    wahba_loss,
)
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import (
    R_from_rvec,
    RigidTransform,
    check_rotation,
    nearest_rotation,
    pose_jacobian,
    rotate_left,
    rvec_from_R,
)
from labkit.models import Equisolid, fisheye_model

__all__ = [
    "WAHBA_METHODS",
    "solve_wahba",
    "wahba_loss",
    "angular_errors_deg",
    "equisolid_direction_from_pixel",
    "equisolid_star_residuals",
    "project_directions_clipped",
    "StarPostureResult",
    "posture_problem",
    "calibrate_star_posture",
]


# --------------------------------------------------------------------------------------
# the lab's bricks, through labkit.models.Equisolid


def equisolid_direction_from_pixel(
    q: ArrayLike, f: float, cx: float, cy: float
) -> NDArray[np.float64]:
    """Return unit ray directions (camera frame) of pixels, equisolid ``r = 2 f sin(theta/2)``.

    Notes
    -----
    :meth:`labkit.models.Equisolid.unproject` (the class docstring has the equation):
    ``r = |q - c|``, ``theta = 2 arcsin(r / 2f)``, azimuth ``phi = atan2(v - cy, u - cx)``,
    direction ``(sin theta cos phi, sin theta sin phi, cos theta)`` (x right, y down, z on
    the optical axis). Valid for ``r <= 2f`` (theta up to 180 deg).

    Examples
    --------
    >>> r90 = 2 * 50 * np.sin(np.pi / 4)  # the horizon of f = 50
    >>> equisolid_direction_from_pixel([[100.0, 100.0], [100.0 + r90, 100.0]],
    ...                                50.0, 100.0, 100.0).round(12) + 0.0
    array([[0., 0., 1.],
           [1., 0., 0.]])
    """
    p = check_points(q, 2, name="q")
    f = check_positive(f, name="f")
    c = np.array([float(cx), float(cy)])
    d = p - c
    r = np.hypot(d[:, 0], d[:, 1])
    s = r / (2.0 * f)
    if np.any(s > 1.0 + 1e-12):
        i = int(np.argmax(s))
        raise ValueError(
            f"pixel {i} is {r[i]:.1f} px from the centre, beyond the equisolid "
            f"limit 2f = {2 * f:.1f} px"
        )
    over = s > 1.0  # within rounding of the image circle: onto it
    if np.any(over):
        p[over] = c + d[over] / s[over, None]
    return Equisolid(f, c[0], c[1]).unproject(p)


def equisolid_star_residuals(
    params: ArrayLike, directions: ArrayLike, pixels: ArrayLike
) -> NDArray[np.float64]:
    """Pixel residuals of the joint posture + intrinsics model (equisolid), flattened.

    Parameters
    ----------
    params : (6,) array_like
        ``(rx, ry, rz, f, cx, cy)``: rotation vector of ``R = R_cam_ref`` (radians), focal
        length and image centre (pixels).
    directions : (N, 3) array_like
        Star directions in the reference frame (unit vectors).
    pixels : (N, 2) array_like
        Measured star centroids.

    Returns
    -------
    (2N,) ndarray of float64
        Observed minus predicted, ``(u_1 - u_1', v_1 - v_1', u_2 - u_2', ...)`` with
        ``q' = project(R m)`` (:meth:`labkit.models.Equisolid.project`).

    Examples
    --------
    >>> m = np.array([[0.0, 0.0, 1.0]])
    >>> equisolid_star_residuals([0, 0, 0, 300.0, 400.0, 300.0], m, [[401.0, 299.0]])
    array([ 1., -1.])
    """
    p = check_vector(params, 6, name="params")
    m = unit_rows(directions, "directions")
    q = check_points(pixels, 2, name="pixels")
    if m.shape[0] != q.shape[0]:
        raise ValueError(
            f"`pixels` and `directions` must have the same length, got {q.shape[0]} "
            f"and {m.shape[0]}"
        )
    R = R_from_rvec(p[:3])
    cam = Equisolid(p[3], p[4], p[5])
    return (q - cam.project(m @ R.T, invalid="nan")).reshape(-1)


def project_directions_clipped(
    camera: Any, directions: ArrayLike, R_cam_ref: ArrayLike
) -> NDArray[np.float64]:
    """Project directions, pulling those beyond ``max_theta`` back onto it.

    Keeps residuals continuous while a posture is refined (a star just outside a fisheye's
    field still has a pixel, on the image circle).

    Examples
    --------
    >>> cam = Equisolid(100.0, 0.0, 0.0)
    >>> project_directions_clipped(cam, [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]], np.eye(3)).round(3)
    array([[200.   ,   0.   ],
           [141.421,   0.   ]])
    """
    p = check_points(directions, 3, name="directions") @ check_rotation(R_cam_ref).T
    return _project_clipped(camera, p)


def _project_clipped(model: Any, p: NDArray[np.float64]) -> NDArray[np.float64]:
    rho = np.hypot(p[:, 0], p[:, 1])
    theta = np.arctan2(rho, p[:, 2])
    tmax = float(model.max_theta) - 1e-9
    if np.any(theta > tmax):
        phi = np.arctan2(p[:, 1], p[:, 0])
        tc = np.minimum(theta, tmax)
        p = np.column_stack([np.sin(tc) * np.cos(phi), np.sin(tc) * np.sin(phi), np.cos(tc)])
    return np.asarray(model.project(p))


# --------------------------------------------------------------------------------------
# joint posture + intrinsics


_RADIAL = ("equidistant", "equisolid", "stereographic", "orthographic")
_FIT_ITEMS = ("rotation", "f", "center")
_FIT_NAMES = {"rotation": ("rx", "ry", "rz"), "f": ("f",), "center": ("cx", "cy")}


def _radial_model(model: Any, f: float, cx: float, cy: float) -> Any:
    if isinstance(model, str):
        key = model.strip().lower()
        if key not in _RADIAL:
            raise ValueError(
                f"unknown fisheye model {model!r} for star posture; choose one of "
                f"{', '.join(_RADIAL)} (r = f g(theta))"
            )
        return fisheye_model(key, f=f, cx=cx, cy=cy)
    return dataclasses.replace(model, f=f, cx=cx, cy=cy)


def _model_name(model: Any) -> str:
    if isinstance(model, str):
        return model.strip().lower()
    name = type(model).__name__.lower()
    if name not in _RADIAL or not all(hasattr(model, a) for a in ("f", "cx", "cy")):
        raise TypeError(
            f"expected `model` as a name ({', '.join(_RADIAL)}) or one of those "
            f"labkit.models fisheye models, got {type(model).__name__}"
        )
    return name


@dataclass(frozen=True, repr=False, kw_only=True)
class StarPostureResult(CalibrationResult):
    """Posture (and intrinsics) of a fisheye camera fitted to stars (frozen).

    The contract of :mod:`labkit.calib.result`, plus the star-specific statistics.

    Attributes
    ----------
    camera : labkit.models fisheye model
        The fitted lens model (``f``, ``cx``, ``cy``).
    residuals : (N, 2) ndarray
        Observed minus predicted pixels.
    rms : float
        RMS pixel error (``sqrt(mean |r_k|^2)``).
    param_names, params, covariance, std
        The estimated subset of ``rx, ry, rz`` (rotation vector of ``R``; its uncertainty
        that of a small rotation, radians), ``f``, ``cx, cy``.
    poses : tuple of one RigidTransform
        ``T_cam_ref`` (rotation ``R``, zero translation).
    fit : tuple of str
        What was estimated (the rest was held fixed).
    pixel_errors : (N,) ndarray
        ``|residuals|`` per star, pixels.
    angular_errors_deg : (N,) ndarray
        Angle between the measured ray (pixel unprojected with the fitted intrinsics) and
        ``R @ v_ref``, degrees.
    rms_deg : float
        RMS angular error, degrees.
    R_initial : (3, 3) ndarray
        The Wahba start, from pixels unprojected with the initial intrinsics.
    iterations : int
        Linear solves of the refinement.
    converged : bool
        The refinement met its tolerance (rather than its iteration budget).
    """

    fit: tuple[str, ...]
    pixel_errors: NDArray[np.float64]
    angular_errors_deg: NDArray[np.float64]
    rms_deg: float
    R_initial: NDArray[np.float64]
    iterations: int = 0
    converged: bool = True

    @property
    def R(self) -> NDArray[np.float64]:
        """``R_cam_ref``: ``v_cam = R @ v_ref`` (reference frame of ``directions``)."""
        return np.asarray(self.poses[0].R)

    @property
    def f(self) -> float:
        """Focal length, pixels."""
        return float(self.camera.f)

    @property
    def center(self) -> NDArray[np.float64]:
        """Image centre ``(cx, cy)``, pixels."""
        return np.array([self.camera.cx, self.camera.cy])

    @property
    def mean_angular_error_deg(self) -> float:
        """Mean angular error, degrees (the paper's Table IV statistic)."""
        return float(np.mean(self.angular_errors_deg))

    @property
    def mean_pixel_error(self) -> float:
        """Mean pixel error (the paper's Table IV statistic)."""
        return float(np.mean(self.pixel_errors))

    @property
    def n_stars(self) -> int:
        """Number of stars used."""
        return int(self.pixel_errors.shape[0])

    def __repr__(self) -> str:
        return (
            f"StarPostureResult({type(self.camera).__name__}, {self.n_stars} stars, "
            f"fit={'+'.join(self.fit)}, f={self.f:.3f}, center=({self.center[0]:.2f}, "
            f"{self.center[1]:.2f}), rms={self.rms:.4g} px / {self.rms_deg:.4g} deg)"
        )


def _initial_from(initial: Any) -> dict[str, Any]:
    if initial is None:
        return {}
    if isinstance(initial, Mapping):
        out = dict(initial)
    else:
        out = {}
        for key in ("R", "f", "center"):
            if hasattr(initial, key):
                out[key] = getattr(initial, key)
        if hasattr(initial, "cx") and hasattr(initial, "cy") and "center" not in out:
            out["center"] = (initial.cx, initial.cy)
    unknown = set(out) - {"R", "f", "center"}
    if unknown:
        raise ValueError(f"`initial` has unknown keys {sorted(unknown)}; use R, f, center")
    return out


def _check_fit(fit: Sequence[str] | str) -> tuple[str, ...]:
    if isinstance(fit, str):
        fit = (fit,)
    fit_t = tuple(dict.fromkeys(str(x).lower() for x in fit))
    bad = set(fit_t) - set(_FIT_ITEMS)
    if bad or not fit_t:
        raise ValueError(f"expected `fit` as a non-empty subset of {_FIT_ITEMS}, got {tuple(fit)}")
    return tuple(x for x in _FIT_ITEMS if x in fit_t)


def _initial_intrinsics(
    model: Any, initial: Any, image_size: Any, q: NDArray[np.float64]
) -> tuple[float, NDArray[np.float64], dict[str, Any]]:
    """Start values of ``f`` and the centre (and the rest of ``initial``)."""
    init = {} if isinstance(model, str) else _initial_from(model)  # a model's own f, centre
    init.update(_initial_from(initial))
    g90 = float(_radial_model(model, 1.0, 0.0, 0.0).r_from_theta(np.pi / 2))
    if "center" in init:
        c0 = check_vector(init["center"], 2, name="initial center")
    elif image_size is not None:
        wd, ht = check_image_size(image_size)
        c0 = np.array([(wd - 1) / 2.0, (ht - 1) / 2.0])
    else:
        c0 = 0.5 * (q.min(axis=0) + q.max(axis=0))
    if "f" in init:
        f0 = check_positive(init["f"], name="initial f")
    elif image_size is not None:
        wd, ht = check_image_size(image_size)
        f0 = 0.5 * min(wd, ht) / g90
    else:
        rmax = float(np.max(np.hypot(*(q - c0).T)))
        if rmax <= 0:
            raise DegenerateConfigurationError(
                "all pixels coincide; the stars must be spread over the image"
            )
        f0 = rmax / g90
    return f0, c0, init


def _wahba_start(
    cam0: Any, q: NDArray[np.float64], m: NDArray[np.float64], w: NDArray[np.float64]
) -> NDArray[np.float64]:
    v0 = cam0.unproject(q, invalid="nan")
    ok = np.all(np.isfinite(v0), axis=1) & (w > 0)
    if np.count_nonzero(ok) < 2:
        raise DegenerateConfigurationError(
            "fewer than two pixels lie inside the initial image circle; give `initial` "
            "intrinsics or `image_size`"
        )
    return solve_wahba(v0[ok], m[ok], w[ok])


def posture_problem(
    model: Any,
    directions: NDArray[np.float64],
    pixels: NDArray[np.float64],
    weights: NDArray[np.float64],
    fit: tuple[str, ...],
    R0: NDArray[np.float64],
    f0: float,
    c0: NDArray[np.float64],
) -> BundleProblem:
    """Build the star-posture problem: the fitted subset of (rotation, f, centre), global only.

    The global vector is ``[rvec of R, f, cx, cy]`` restricted to ``fit`` (the rotation
    moved by left perturbation); residuals are observed minus predicted pixels times
    ``sqrt(weights)``.

    Examples
    --------
    >>> m = np.array([[0.0, 0, 1], [0.3, 0, 0.95], [0, 0.3, 0.95]])
    >>> prob = posture_problem("equisolid", m, np.zeros((3, 2)), np.ones(3), ("rotation", "f"),
    ...                        np.eye(3), 300.0, np.array([400.0, 400.0]))
    >>> prob.global_names
    ('rx', 'ry', 'rz', 'f')
    """
    names = tuple(n for item in fit for n in _FIT_NAMES[item])
    sw = np.sqrt(weights)
    sw2 = np.repeat(sw, 2)
    cls = type(_radial_model(model, f0, float(c0[0]), float(c0[1])))
    rot = "rotation" in fit
    cols = [cls.PARAM_NAMES.index(n) for n in names if n in cls.PARAM_NAMES]

    def unpack(g: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        vals = dict(zip(names, g, strict=True))
        R = R_from_rvec(g[:3]) if rot else R0
        intr = np.array([vals.get("f", f0), vals.get("cx", c0[0]), vals.get("cy", c0[1])])
        intr[0] = max(intr[0], 1e-9)
        return R, intr

    def evaluate(
        g: NDArray[np.float64], _loc: NDArray[np.float64], jacobians: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, None]:
        R, intr = unpack(g)
        cam = cls.from_params(intr)
        p = directions @ R.T
        r = ((pixels - _project_clipped(cam, p)) * sw[:, None]).reshape(-1)
        if not jacobians:
            return r, None, None
        _, J_p, J_t = cls.project_params(intr, p, jacobians=True, invalid="nan")
        parts = []
        if rot:
            parts.append(pose_jacobian(p, chain=J_p)[:, :, :3])
        if cols:
            parts.append(J_t[:, :, cols])
        H = np.concatenate(parts, axis=2).reshape(-1, len(names)) * sw2[:, None]
        return r, np.nan_to_num(H), None

    def retract(
        g: NDArray[np.float64],
        L: NDArray[np.float64],
        dg: NDArray[np.float64],
        dL: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        out = g + dg
        if rot:
            out[:3] = rvec_from_R(rotate_left(R_from_rvec(g[:3]), dg[:3]))
        return out, L

    return BundleProblem(
        evaluate, np.zeros(2 * pixels.shape[0], dtype=np.intp), retract=retract, global_names=names
    )


def _posture_result(
    sol: BundleSolution,
    problem_model: Any,
    m: NDArray[np.float64],
    q: NDArray[np.float64],
    fit: tuple[str, ...],
    R0: NDArray[np.float64],
    f0: float,
    c0: NDArray[np.float64],
) -> StarPostureResult:
    vals = dict(zip(sol.global_names, sol.x_global, strict=True))
    R = nearest_rotation(R_from_rvec(sol.x_global[:3])) if "rotation" in fit else R0
    cam = _radial_model(
        problem_model, vals.get("f", f0), vals.get("cx", c0[0]), vals.get("cy", c0[1])
    )
    res = q - _project_clipped(cam, m @ R.T)
    perr = np.hypot(res[:, 0], res[:, 1])
    v_meas = cam.unproject(q, invalid="nan")
    aerr = np.full(q.shape[0], np.nan)
    ok = np.all(np.isfinite(v_meas), axis=1)
    if np.any(ok):
        aerr[ok] = angular_errors_deg(v_meas[ok], m[ok] @ R.T)
    return StarPostureResult(
        camera=cam,
        residuals=res,
        rms=float(np.sqrt(np.mean(perr**2))),
        param_names=sol.global_names,
        params=sol.x_global.copy(),
        covariance=sol.covariance,
        poses=(RigidTransform(R, np.zeros(3)),),
        fit=fit,
        pixel_errors=perr,
        angular_errors_deg=aerr,
        rms_deg=float(np.sqrt(np.nanmean(aerr**2))),
        R_initial=R0,
        iterations=sol.iterations,
        converged=sol.converged,
    )


def calibrate_star_posture(
    directions: ArrayLike,
    pixels: ArrayLike,
    *,
    model: Any = "equisolid",
    image_size: tuple[int, int] | None = None,
    fit: Sequence[str] | str = ("rotation", "f", "center"),
    initial: Any = None,
    weights: ArrayLike | None = None,
) -> StarPostureResult:
    """Fit the posture ``R_cam_ref`` (and focal length and centre) of a fisheye camera to stars.

    Parameters
    ----------
    directions : (N, 3) array_like
        The stars' unit directions in the reference frame (e.g. ENU from
        :func:`labkit.sky.star_directions`).
    pixels : (N, 2) array_like
        Their measured centroids.
    model : str or fisheye model, optional
        ``"equisolid"`` (default), ``"equidistant"``, ``"stereographic"``,
        ``"orthographic"``, or an instance of one of those (its f, cx, cy then serve as
        the initial intrinsics).
    image_size : (width, height), optional
        Without ``initial`` intrinsics, the centre starts at the image centre and ``f`` puts
        the horizon (theta = 90 deg) on the inscribed image circle. Without it, both start
        from the extent of the data (bounding-box centre; farthest star at 90 deg).
    fit : sequence of {"rotation", "f", "center"}
        What to estimate. ``("rotation",)`` keeps the initial intrinsics fixed (the seed
        paper's setting with tentative intrinsics).
    initial : mapping or result, optional
        Start values ``R``, ``f``, ``center`` (any subset), or a previous result / model.
        No prior on the rotation is needed: it starts from Wahba's solution.
    weights : (N,) array_like, optional
        Per-star weights on the squared pixel residuals.

    Returns
    -------
    StarPostureResult

    Raises
    ------
    DegenerateConfigurationError
        Fewer than two non-parallel directions, or fewer residuals than unknowns.

    Notes
    -----
    Start: ``R_0 = solve_wahba(model_0.unproject(q), m)``. Refinement: minimise
    ``sum_k w_k |q_k - pi(R m_k; f, c)|^2`` over ``R = exp([delta]x) R_0`` (and ``f``, ``c``)
    with :func:`labkit.calib.bundle.solve_bundle` and the model's analytic Jacobian
    (:func:`posture_problem`), where ``pi`` places the ray at radius ``r = f g(theta)`` from
    ``c`` along its azimuth. Fitting the intrinsics removes the radially growing errors the
    seed paper saw with tentative intrinsics (Mori et al., "Calibration of fish-eye stereo
    camera for aurora observation", 2013).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> m = rng.normal(size=(30, 3))
    >>> m[:, 2] = np.abs(m[:, 2])
    >>> m /= np.linalg.norm(m, axis=1)[:, None]
    >>> R_true = R_from_rvec([0.02, -0.03, 1.0])
    >>> cam = Equisolid(f=250.0, cx=401.0, cy=398.0)
    >>> q = cam.project(m @ R_true.T)
    >>> res = calibrate_star_posture(m, q, image_size=(800, 800))
    >>> round(res.f, 6), res.center.round(6), bool(res.rms < 1e-6)
    (250.0, array([401., 398.]), True)
    """
    m = unit_rows(directions, "directions")
    q = check_points(pixels, 2, name="pixels", min_n=2)
    if m.shape[0] != q.shape[0]:
        raise ValueError(
            f"`pixels` and `directions` must have the same length, got "
            f"{q.shape[0]} and {m.shape[0]}"
        )
    w = check_weights(weights, q.shape[0])
    _model_name(model)  # validates
    fit_t = _check_fit(fit)
    n_par = 3 * ("rotation" in fit_t) + ("f" in fit_t) + 2 * ("center" in fit_t)
    if 2 * int(np.count_nonzero(w > 0)) < n_par:
        raise DegenerateConfigurationError(
            f"{q.shape[0]} star(s) give {2 * q.shape[0]} residuals for {n_par} unknowns; "
            f"identify more stars or fit fewer parameters (fit=('rotation',))"
        )
    check_spread(m, w, "directions")
    f0, c0, init = _initial_intrinsics(model, initial, image_size, q)
    cam0 = _radial_model(model, f0, c0[0], c0[1])
    if "R" in init:
        R0 = check_rotation(init["R"], name="initial R")
    else:
        R0 = _wahba_start(cam0, q, m, w)
    problem = posture_problem(model, m, q, w, fit_t, R0, f0, c0)
    g0 = np.concatenate(
        ([rvec_from_R(R0)] if "rotation" in fit_t else [])
        + ([[f0]] if "f" in fit_t else [])
        + ([c0] if "center" in fit_t else [])
    )
    sol = solve_bundle(problem, g0, max_iter=200)
    return _posture_result(sol, model, m, q, fit_t, R0, f0, c0)
