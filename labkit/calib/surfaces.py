r"""Least-squares planes and spheres through 3-D points, and distances to them.

What a laser scanner's calibration and its accuracy tests fit to point clouds:

- :func:`fit_plane` the **total** least-squares plane (orthogonal distances, by SVD): a
  laser plane through stripe points, a gauge block's face;
- :func:`point_plane_distances` distances of points to a plane (Yang et al. 2018, Eq. 21);
- :func:`fit_sphere_algebraic` the linear (algebraic) sphere fit, and :func:`fit_sphere`
  the geometric one (orthogonal distances, Levenberg-Marquardt on the shared engine
  :mod:`labkit.calib.bundle`, started from the algebraic fit);
- :func:`gauge_thickness` the distance between two parallel faces, as the paper measures a
  gauge block.

A plane is ``(n, d)``: unit normal ``n`` and offset ``d`` with ``n . p = d`` for its points
(the paper's ``A x + B y + C z + D = 0`` is ``n = (A, B, C) / |(A, B, C)|``, ``d = -D / |(A,
B, C)|``). Residuals are observed minus predicted, as everywhere in labkit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_points, check_vector
from labkit.calib.bundle import BundleProblem, solve_bundle
from labkit.calib.result import CalibrationResult, format_array
from labkit.errors import DegenerateConfigurationError

__all__ = [
    "fit_plane",
    "point_plane_distances",
    "fit_sphere_algebraic",
    "fit_sphere",
    "SphereFit",
    "gauge_thickness",
]


def _orient(n: NDArray[np.float64], orient: ArrayLike | None) -> NDArray[np.float64]:
    if orient is None:
        return n if n[np.argmax(np.abs(n))] > 0 else -n
    o = check_vector(orient, 3, name="orient")
    return n if float(n @ o) >= 0 else -n


def fit_plane(
    points: ArrayLike, *, orient: ArrayLike | None = None
) -> tuple[NDArray[np.float64], float]:
    r"""Fit the plane ``n . p = d`` minimising the sum of squared orthogonal distances.

    Parameters
    ----------
    points : (N, 3) array_like
        At least 3 points, not all on one line.
    orient : (3,) array_like, optional, keyword-only
        Choose the sign of ``n`` so that ``n . orient >= 0``. Default: the largest
        component of ``n`` is positive (a deterministic choice; a plane has two normals).

    Returns
    -------
    n : (3,) ndarray of float64
        Unit normal.
    d : float
        Offset: ``n . p = d`` on the plane (``d`` is the signed distance of the origin's
        projection along ``n``).

    Raises
    ------
    DegenerateConfigurationError
        If the points are (nearly) collinear or coincide: no plane is defined.

    Notes
    -----
    The plane passes through the centroid :math:`\bar p`; its normal is the right singular
    vector of the centred points :math:`P - \bar p` with the smallest singular value (total
    least squares: the distance is measured orthogonally to the plane, so every orientation
    is treated alike; regressing :math:`z = a x + b y + c` fails for steep planes). Golub
    & Van Loan, *Matrix Computations*, 4th ed., sec. 6.3.

    Examples
    --------
    >>> n, d = fit_plane([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    >>> n, round(d, 12)
    (array([0., 0., 1.]), 1.0)
    """
    P = check_points(points, 3, name="points", min_n=3)
    c = P.mean(axis=0)
    _, s, Vt = np.linalg.svd(P - c, full_matrices=False)
    scale = max(float(s[0]), np.finfo(float).tiny)
    if s[1] <= 1e-10 * scale:
        raise DegenerateConfigurationError(
            f"the {P.shape[0]} points lie on one line (or one point): they do not define a "
            "plane; for a laser plane, capture stripes at two or more stage positions"
        )
    n = _orient(Vt[2].copy(), orient)
    return n, float(n @ c)


def point_plane_distances(
    points: ArrayLike, normal: ArrayLike, offset: float, *, signed: bool = True
) -> NDArray[np.float64]:
    r"""Distances of points to the plane ``n . p = d``: ``(n . p - d) / |n|``.

    Parameters
    ----------
    points : (N, 3) array_like
    normal : (3,) array_like
        The plane's normal (need not be unit length).
    offset : float
        ``d``.
    signed : bool, keyword-only
        Keep the sign (positive on the side ``normal`` points to); ``False`` gives the
        absolute distances of Yang et al. (2018), Eq. 21.

    Returns
    -------
    (N,) ndarray of float64

    Examples
    --------
    >>> point_plane_distances([[0.0, 0.0, 3.0], [1.0, 2.0, -1.0]], [0.0, 0.0, 2.0], 2.0)
    array([ 2., -2.])
    """
    P = check_points(points, 3, name="points", min_n=0)
    n = check_vector(normal, 3, name="normal")
    norm = float(np.linalg.norm(n))
    if norm == 0:
        raise ValueError("expected a non-zero plane `normal`")
    dist = (P @ n - float(offset)) / norm
    return dist if signed else np.abs(dist)


def fit_sphere_algebraic(points: ArrayLike) -> tuple[NDArray[np.float64], float]:
    r"""Fit a sphere linearly: ``|p|^2 = 2 c . p + k`` by least squares, ``r^2 = k + |c|^2``.

    Parameters
    ----------
    points : (N, 3) array_like
        At least 4 points, not all on one plane.

    Returns
    -------
    centre : (3,) ndarray of float64
    radius : float

    Raises
    ------
    DegenerateConfigurationError
        If the points are (nearly) coplanar: infinitely many spheres fit.

    Notes
    -----
    Each point gives one linear equation in ``(c, k)``; the points are first centred and
    scaled to unit RMS distance (conditioning). The algebraic fit minimises
    :math:`\sum (|p_i - c|^2 - r^2)^2`, not the geometric distances, so with noise on a
    partial cap (what a scanner sees of a ball) it is biased towards smaller spheres; use
    it as the start of :func:`fit_sphere`.

    Examples
    --------
    >>> pts = [[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0, 0, -1.0]]
    >>> c, r = fit_sphere_algebraic(np.array(pts) * 2.0 + 5.0)
    >>> c.round(12) + 0.0, round(r, 12)
    (array([5., 5., 5.]), 2.0)
    """
    P = check_points(points, 3, name="points", min_n=4)
    m = P.mean(axis=0)
    X = P - m
    s = float(np.sqrt(np.mean(np.sum(X**2, axis=1))))
    if s == 0:
        raise DegenerateConfigurationError("all points coincide: no sphere is defined")
    X = X / s
    A = np.column_stack([2.0 * X, np.ones(X.shape[0])])
    sv = np.linalg.svd(A, compute_uv=False)
    if sv[-1] <= 1e-10 * sv[0]:
        raise DegenerateConfigurationError(
            f"the {P.shape[0]} points lie on one plane (or circle): a sphere through them is "
            "not determined; scan more of the ball"
        )
    sol, *_ = np.linalg.lstsq(A, np.sum(X**2, axis=1), rcond=None)
    c = sol[:3]
    r2 = float(sol[3] + c @ c)
    if not r2 > 0:
        raise DegenerateConfigurationError("the algebraic fit gives no real sphere (r^2 <= 0)")
    return c * s + m, float(np.sqrt(r2) * s)


@dataclass(frozen=True, repr=False, kw_only=True)
class SphereFit(CalibrationResult):
    """Result of :func:`fit_sphere` (the contract of :mod:`labkit.calib.result`).

    Attributes
    ----------
    camera : None
        No camera is estimated.
    residuals : (N,) ndarray
        Observed minus predicted distance from the centre, ``|p_i - c| - r`` (mm).
    rms : float
        ``sqrt(mean residuals^2)`` (mm).
    param_names : tuple of str
        ``("cx", "cy", "cz", "r")``.
    params : (4,) ndarray
    covariance : (4, 4) ndarray
        ``sigma^2 (J^T J)^-1`` with ``sigma^2 = sum r^2 / (N - 4)``.
    poses : tuple
        Empty.
    centre : (3,) ndarray
    radius : float
    algebraic : tuple
        ``(centre, radius)`` of the algebraic start.
    iterations : int
    converged : bool
    """

    centre: NDArray[np.float64]
    radius: float
    algebraic: tuple[NDArray[np.float64], float]
    iterations: int
    converged: bool

    @property
    def diameter(self) -> float:
        """``2 r``."""
        return 2.0 * self.radius

    def __repr__(self) -> str:
        std = self.std
        return (
            f"SphereFit(centre={format_array(self.centre)}, radius={self.radius:.6g} "
            f"+- {std['r']:.2g}, points={self.residuals.size}, rms={self.rms:.4g})"
        )


def fit_sphere(points: ArrayLike, *, max_iter: int = 100) -> SphereFit:
    r"""Fit a sphere by orthogonal (geometric) least squares, from the algebraic fit.

    Parameters
    ----------
    points : (N, 3) array_like
        At least 5 points (4 parameters plus redundancy), not all on one plane.
    max_iter : int, keyword-only
        Levenberg-Marquardt budget.

    Returns
    -------
    SphereFit

    Raises
    ------
    DegenerateConfigurationError
        Coplanar points or too few of them.

    Notes
    -----
    Minimises :math:`\sum_i (|p_i - c| - r)^2` over :math:`(c, r)` with
    :func:`labkit.calib.bundle.solve_bundle` (one global block, no views). With
    :math:`u_i = (p_i - c)/|p_i - c|`, the residual :math:`e_i = |p_i - c| - r` changes by
    :math:`-(u_i^T, 1)` per unit of :math:`(c, r)`: the engine's Jacobian rows (of the
    prediction) are :math:`(u_i^T, 1)`. The same minimum as
    ``scipy.optimize.least_squares`` (a test checks it to 1e-9). Forbes, "Least-squares
    best fit geometric elements", NPL report DITC 140/89, 1989.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> u = rng.normal(size=(50, 3))
    >>> u /= np.linalg.norm(u, axis=1, keepdims=True)
    >>> fit = fit_sphere(u * 12.7 + [10.0, -5.0, 400.0])
    >>> fit.centre.round(9) + 0.0, round(fit.radius, 9), fit.converged
    (array([ 10.,  -5., 400.]), 12.7, True)
    """
    P = check_points(points, 3, name="points", min_n=5)
    c0, r0 = fit_sphere_algebraic(P)
    view = np.zeros(P.shape[0], dtype=np.intp)

    def evaluate(g, _local, jacobians):  # noqa: ANN001, ANN202 - engine callback
        diff = P - g[:3]
        dist = np.linalg.norm(diff, axis=1)
        r = dist - g[3]
        if not jacobians:
            return r, None, None
        u = diff / dist[:, None]
        return r, np.column_stack([u, np.ones(P.shape[0])]), None

    problem = BundleProblem(evaluate, view, global_names=("cx", "cy", "cz", "r"))
    sol = solve_bundle(
        problem, np.r_[c0, r0], np.zeros((1, 0)), max_iter=max_iter, ftol=1e-20, xtol=1e-15
    )
    g = sol.x_global
    return SphereFit(
        camera=None,
        residuals=sol.residuals.copy(),
        rms=float(np.sqrt(np.mean(sol.residuals**2))),
        param_names=("cx", "cy", "cz", "r"),
        params=g.copy(),
        covariance=sol.covariance,
        poses=(),
        centre=g[:3].copy(),
        radius=float(g[3]),
        algebraic=(c0, r0),
        iterations=sol.iterations,
        converged=sol.converged,
    )


def gauge_thickness(
    face_points: ArrayLike, step_points: ArrayLike
) -> tuple[float, NDArray[np.float64]]:
    r"""Thickness of a gauge block: mean distance of one face's points to the other face.

    The paper's method (Yang et al. 2018, sec. 4.2): fit a plane to the points of the
    reference face (plane 1, all scans together), then average the distances (Eq. 21) of
    the points of the parallel face (plane 2) to it.

    Parameters
    ----------
    face_points : (N, 3) array_like
        Points of the reference face (the plane is fitted to them).
    step_points : (M, 3) array_like
        Points of the parallel face.

    Returns
    -------
    thickness : float
        ``mean |n . q_j - d|`` over the step points.
    distances : (M,) ndarray
        Each step point's (absolute) distance.

    Examples
    --------
    >>> xy = np.array([[0.0, 0], [10, 0], [0, 10], [10, 10]])
    >>> face = np.column_stack([xy, np.zeros(4)])
    >>> step = np.column_stack([xy + 20, np.full(4, 9.0)])
    >>> round(gauge_thickness(face, step)[0], 12)
    9.0
    """
    n, d = fit_plane(face_points)
    dist = point_plane_distances(step_points, n, d, signed=False)
    if dist.size == 0:
        raise ValueError("expected at least one point of the parallel face (`step_points`)")
    return float(dist.mean()), dist
