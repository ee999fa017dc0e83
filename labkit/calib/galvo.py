r"""Calibrating a one-mirror galvanometric laser scanner: laser planes, galvo frame, scale factor.

The method of Yang, Yang, Zhang, Wang & Yang, "Modeling and Calibration of the
Galvanometric Laser Scanning Three-Dimensional Measurement System", *Nanomanufacturing and
Metrology* (2018), with the points where the paper is loose made precise (each is marked
**reading** below).

The setup. A camera (calibrated by Zhang's method; the *world* frame W is the chessboard
target standing on a motorised linear stage) watches a laser line that a galvanometer
mirror sweeps across the scene. The stage moves the target along its normal, so a stripe
captured at stage position :math:`s_i` lies on the plane :math:`Z_W = z_i` (the paper's
Eq. 12, :math:`Z_{W i} = Z_i - Z_0`).

1. **Stripe points.** The stripe's centre pixels (:mod:`labkit.stripes`) are
   back-projected onto that plane (:func:`backproject_to_plane`).
2. **Laser planes** (Eq. 13). All stripes taken at one control voltage :math:`U_j` lie on
   one laser plane :math:`n_j \cdot p = d_j`: :func:`~labkit.calib.surfaces.fit_plane`.
3. **Shaft** (Eqs. 14-16). The planes all contain the galvo shaft, so its direction
   :math:`n_y` is perpendicular to every normal: it minimises :math:`\sum_j (n_y\cdot
   n_j)^2` with :math:`|n_y| = 1` (**reading**: the paper's Eq. 16 leaves out the unit
   constraint, without which :math:`n_y = 0` is the minimum, and the sign; :math:`Y_G`
   points "up", so :math:`n_y \cdot \mathrm{up} > 0`): :func:`shaft_direction`.
4. **Origin** (Eqs. 17-18). :math:`O_G` is where the shaft meets the plane
   :math:`Y_W = 0`: the point of that plane closest, in least squares, to all laser
   planes (:func:`galvo_origin`).
5. **Frame** (Eq. 19). :math:`X_G = n_1`, the normal at the initial voltage :math:`U_0`,
   :math:`Z_G = X_G \times Y_G`, :math:`R_2 = [X_G\ Y_G\ Z_G]` (**reading**: with noise
   :math:`n_1` is not exactly perpendicular to :math:`n_y`, so :math:`n_1` is
   orthogonalised against :math:`n_y`, which all planes determine): :func:`galvo_frame`.
6. **Scale factor** (Eqs. 9, 20). The plane angles :math:`\theta_j` against :math:`U_j`
   give :math:`a` by a straight-line fit (**reading**: Eq. 20's
   :math:`\arccos(n_1\cdot n_j)` is unsigned and loses half the digits near
   :math:`\theta = 0`; the signed :math:`\theta_j = \operatorname{atan2}(n_j\cdot Z_G,
   n_j\cdot X_G)` about :math:`n_y` is exact; and **reading**: :math:`a` is in volts per
   degree, :math:`\theta = (U - U_0)/a`, as the paper's text has it — its Eq. 9 writes
   :math:`\Delta\theta = a\,\Delta U`, which would need degrees per volt):
   :func:`plane_angles_deg`, :func:`fit_scale_factor`.
7. **Refinement** (labkit's addition). Steps 2-6 estimate each quantity from the previous
   one; :func:`calibrate_galvo_scanner` then fits the one model of all planes,
   :math:`n(U) = R_2 (\cos\theta, 0, \sin\theta)` through :math:`O_G`,
   :math:`\theta = (U - U_0)/a`, to all stripe points at once on the shared engine
   (:mod:`labkit.calib.bundle`).
8. **Triangulation** (Eqs. 6-11). A pixel seen at voltage :math:`U` is the intersection of
   its camera ray with the laser plane at :math:`U`: :func:`triangulate_galvo`, or
   :meth:`GalvoCalibration.triangulate`.

Frames: ``T_cam_world`` maps world points into the camera (the paper's :math:`R, T`);
``T_world_galvo`` maps galvo points into the world (its :math:`R_2, T_2`: the columns of
:math:`R_2` are :math:`X_G, Y_G, Z_G` in the world frame and :math:`T_2 = O_G`).

Physics the model leaves out (see :mod:`labkit.synthetic.galvo`): a mirror turns the
reflected plane by **twice** its own angle, so a galvo specified in volts per
*mechanical* degree has half that scale factor in volts per degree of the plane; and a
mirror surface offset from the shaft makes the planes miss a common line by a little.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_points, check_vector
from labkit.calib.bundle import BundleProblem, solve_bundle
from labkit.calib.result import CalibrationResult, format_array
from labkit.calib.surfaces import fit_plane
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import RigidTransform, rotate_left, rvec_from_R

__all__ = [
    "backproject_to_plane",
    "stage_sign",
    "shaft_direction",
    "galvo_origin",
    "galvo_frame",
    "plane_angles_deg",
    "ScaleFactorFit",
    "fit_scale_factor",
    "GalvoCalibration",
    "calibrate_galvo_scanner",
    "laser_plane_world",
    "triangulate_galvo",
]


def _pose(T: Any, name: str) -> RigidTransform:
    if not isinstance(T, RigidTransform):
        raise TypeError(
            f"expected `{name}` to be a labkit.geometry.RigidTransform, got {type(T).__name__}"
            "; build one with RigidTransform.from_rvec_tvec(rvec, tvec) or .from_matrix(T)"
        )
    return T


def _vector(x: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise ValueError(f"expected `{name}` as a 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` holds NaN or inf")
    return arr


def _unit_rows(v: ArrayLike, name: str, min_n: int) -> NDArray[np.float64]:
    N = check_points(v, 3, name=name, min_n=min_n)
    norms = np.linalg.norm(N, axis=1)
    if np.any(norms == 0):
        raise ValueError(f"`{name}` has a zero row {int(np.argmax(norms == 0))}: not a normal")
    return N / norms[:, None]


# ----------------------------------------------------------------------- stripe points
def backproject_to_plane(
    camera: Any, pixels: ArrayLike, T_cam_world: RigidTransform, *, z_world: float = 0.0
) -> NDArray[np.float64]:
    r"""Back-project pixels onto the world plane ``Z_W = z_world``: ``(N, 3)`` world points.

    Parameters
    ----------
    camera : labkit camera model
        Anything with ``unproject`` (distortion is undone there), e.g. a
        :class:`~labkit.models.PinholeCamera`.
    pixels : (N, 2) array_like
        Pixels (e.g. stripe centres).
    T_cam_world : RigidTransform
        World frame in the camera: ``p_cam = R p_world + t``.
    z_world : float, keyword-only
        The plane's height ``Z_W`` (e.g. the stage offset of the target, Eq. 12).

    Returns
    -------
    (N, 3) ndarray of float64
        World points; their third column equals ``z_world``.

    Raises
    ------
    ValueError
        If a ray is parallel to the plane or meets it behind the camera.

    Notes
    -----
    The camera centre in the world is :math:`C = -R^T t` and the ray of a pixel is
    :math:`C + \lambda R^T v` with :math:`v` the unit ray in the camera frame (undistorted
    by the model, to machine precision). It meets :math:`Z_W = z` at
    :math:`\lambda = (z - C_z) / (R^T v)_z`. The same as ``cv2.undistortPoints`` (with
    enough iterations) followed by this ray-plane intersection (a test checks it to 1e-9).

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    >>> T = RigidTransform(np.eye(3), [0.0, 0.0, 400.0])
    >>> backproject_to_plane(cam, [[320.0, 240.0], [370.0, 240.0]], T, z_world=100.0)
    array([[  0.,   0., 100.],
           [ 50.,   0., 100.]])
    """
    T = _pose(T_cam_world, "T_cam_world")
    q = check_points(pixels, 2, name="pixels", min_n=0)
    return _rays_to_planes(camera, q, T, np.full(q.shape[0], float(z_world)))


def _rays_to_planes(
    camera: Any, q: NDArray[np.float64], T: RigidTransform, z: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Intersect each pixel's ray with its own plane ``Z_W = z_i`` (see backproject_to_plane)."""
    v_world = camera.unproject(q) @ T.R  # rows: R^T v
    C = -T.R.T @ T.t
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (z - C[2]) / v_world[:, 2]
    bad = ~np.isfinite(lam) | (lam <= 0)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(
            f"{int(bad.sum())} pixel ray(s) miss the plane Z_W = {z[i]:g} (parallel to it or "
            f"meeting it behind the camera), first pixels[{i}] = {q[i].tolist()}"
        )
    out = C + lam[:, None] * v_world
    out[:, 2] = z  # exactly on the plane
    return out


def stage_sign(T_cam_world: RigidTransform, *, moves: str = "away") -> float:
    r"""Sign of :math:`Z_W` per unit of stage travel, from the extrinsics of the stage view.

    The paper's Eq. 12 writes :math:`Z_W = Z_i - Z_0`, true when :math:`Z_W` points the way
    the stage moves. :math:`Z_W` is the target's normal, fixed by its corner order and the
    right-hand rule, so whether moving the stage by +5 mm moves the target to
    :math:`Z_W = +5` or :math:`-5` depends on how it stands. The camera tells: it sits on
    the side of the target where :math:`Z_W` has the sign of :math:`n \cdot (C - O_W)`.

    Parameters
    ----------
    T_cam_world : RigidTransform
        Pose of the target (world frame) in the stage view.
    moves : {"away", "toward"}, keyword-only
        Whether increasing the stage reading moves the target away from the camera or
        toward it.

    Returns
    -------
    float
        ``+1.0`` or ``-1.0``: multiply stage travel by it to get :math:`Z_W`.

    Examples
    --------
    A target facing the camera with its z axis pointing away (labkit's boards do):

    >>> T = RigidTransform(np.eye(3), [0.0, 0.0, 400.0])
    >>> stage_sign(T), stage_sign(T, moves="toward")
    (1.0, -1.0)
    """
    T = _pose(T_cam_world, "T_cam_world")
    if moves not in ("away", "toward"):
        raise ValueError(f"expected moves='away' or 'toward', got {moves!r}")
    C_world = -T.R.T @ T.t  # camera centre in the world frame
    if abs(C_world[2]) < 1e-9 * max(1.0, float(np.linalg.norm(C_world))):
        raise DegenerateConfigurationError(
            "the camera lies in the target's plane: the stage direction cannot be told"
        )
    away = -1.0 if C_world[2] > 0 else 1.0  # moving away from the camera = away from C
    return away if moves == "away" else -away


# ----------------------------------------------------------------------- galvo frame
def shaft_direction(normals: ArrayLike, *, up: ArrayLike) -> NDArray[np.float64]:
    r"""Find the shaft direction :math:`n_y`: the unit vector most perpendicular to all normals.

    Parameters
    ----------
    normals : (m, 3) array_like
        Laser-plane normals (any length and sign), ``m >= 2``.
    up : (3,) array_like, keyword-only
        A direction roughly "up" along the shaft; the result has ``n_y . up > 0``
        (the paper's :math:`Y_G` points upward along the shaft).

    Returns
    -------
    (3,) ndarray of float64
        Unit vector.

    Raises
    ------
    DegenerateConfigurationError
        If the normals are (nearly) parallel (one plane: the shaft is undetermined), or
        ``up`` is perpendicular to the shaft.

    Notes
    -----
    Minimises :math:`\sum_i (n_y \cdot \hat n_i)^2` subject to :math:`|n_y| = 1`: the right
    singular vector of the stacked unit normals with the smallest singular value (the
    paper's Eq. 16 with its constraint made explicit). Two normals alone give
    :math:`n_1 \times n_2`; more average the noise.

    Examples
    --------
    >>> th = np.radians([0.0, 5.0, 10.0])
    >>> N = np.column_stack([np.cos(th), np.zeros(3), np.sin(th)])
    >>> shaft_direction(N, up=[0.0, 1.0, 0.0])
    array([0., 1., 0.])
    """
    N = _unit_rows(normals, "normals", 2)
    u = check_vector(up, 3, name="up")
    _, s, Vt = np.linalg.svd(N, full_matrices=True)
    if s.size < 2 or s[1] <= 1e-9 * s[0]:
        raise DegenerateConfigurationError(
            "the laser planes are all parallel: their common line (the shaft) is not "
            "determined; scan at two or more different voltages"
        )
    n_y = Vt[-1]
    c = float(n_y @ u)
    if abs(c) <= 1e-6 * float(np.linalg.norm(u)):
        raise DegenerateConfigurationError(
            "`up` is perpendicular to the shaft: give a direction along the shaft"
        )
    return n_y if c > 0 else -n_y


def galvo_origin(normals: ArrayLike, offsets: ArrayLike) -> NDArray[np.float64]:
    r"""Find the galvo origin :math:`O_G`: the point of :math:`Y_W = 0` nearest all laser planes.

    Parameters
    ----------
    normals : (m, 3) array_like
        Plane normals :math:`n_i` (unit length), ``m >= 2``.
    offsets : (m,) array_like
        :math:`d_i` of :math:`n_i \cdot p = d_i` (the paper's :math:`-D`).

    Returns
    -------
    (3,) ndarray of float64
        ``(x, 0, z)``.

    Raises
    ------
    DegenerateConfigurationError
        If the planes do not pin a point of :math:`Y_W = 0` (parallel planes, or a shaft
        lying in that plane).

    Notes
    -----
    :math:`O_G = (x, 0, z)` minimises :math:`\sum_i (n_i \cdot O_G - d_i)^2`: a two-column
    least-squares problem in :math:`(x, z)`. Without noise every plane contains the shaft
    and this is exactly where the shaft crosses :math:`Y_W = 0` (the paper's Eqs. 17-18,
    which first fit a point on the shaft and then slide along it).

    Examples
    --------
    Planes through the line ``x = 10, z = 20`` (parallel to Y):

    >>> th = np.radians([0.0, 30.0, 60.0])
    >>> N = np.column_stack([np.cos(th), np.zeros(3), np.sin(th)])
    >>> galvo_origin(N, N @ [10.0, 0.0, 20.0]).round(12) + 0.0
    array([10.,  0., 20.])
    """
    N = check_points(normals, 3, name="normals", min_n=2)
    d = check_vector(offsets, N.shape[0], name="offsets")
    A = N[:, [0, 2]]
    sv = np.linalg.svd(A, compute_uv=False)
    if sv[-1] <= 1e-9 * sv[0]:
        raise DegenerateConfigurationError(
            "the laser planes do not cross the plane Y_W = 0 in one point (they are "
            "parallel, or the shaft lies in that plane); scan at more voltages"
        )
    (x, z), *_ = np.linalg.lstsq(A, d, rcond=None)
    return np.array([x, 0.0, z])


def galvo_frame(n_first: ArrayLike, n_shaft: ArrayLike) -> NDArray[np.float64]:
    r"""Build the galvo frame's rotation :math:`R_2 = [X_G\ Y_G\ Z_G]` (columns) in the world.

    Parameters
    ----------
    n_first : (3,) array_like
        Normal of the laser plane at the initial voltage :math:`U_0` (the paper's
        :math:`n_1`).
    n_shaft : (3,) array_like
        The shaft direction :math:`n_y` (:func:`shaft_direction`).

    Returns
    -------
    (3, 3) ndarray of float64
        A rotation: ``Y_G = n_y / |n_y|``; ``X_G`` = ``n_first`` made perpendicular to
        ``Y_G`` (Gram-Schmidt) and normalised; ``Z_G = X_G x Y_G``.

    Raises
    ------
    DegenerateConfigurationError
        If ``n_first`` is (nearly) parallel to the shaft.

    Notes
    -----
    The paper sets :math:`X_G = n_1` and :math:`Z_G = n_x \times n_y`, which is a rotation
    only if :math:`n_1 \perp n_y`. With measured planes it is not quite, so the frame
    would be skewed; removing :math:`n_1`'s component along :math:`n_y` (the better
    determined axis: all planes fix it, one plane fixes :math:`n_1`) makes it orthonormal
    and right-handed.

    Examples
    --------
    >>> galvo_frame([1.0, 0.1, 0.0], [0.0, 1.0, 0.0])
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    y = check_vector(n_shaft, 3, name="n_shaft")
    x = check_vector(n_first, 3, name="n_first")
    y = y / np.linalg.norm(y)
    x_perp = x - (x @ y) * y
    nx = float(np.linalg.norm(x_perp))
    if nx <= 1e-9 * float(np.linalg.norm(x)):
        raise DegenerateConfigurationError(
            "the first plane's normal is parallel to the shaft: it cannot define X_G"
        )
    x = x_perp / nx
    return np.column_stack([x, y, np.cross(x, y)])


def plane_angles_deg(normals: ArrayLike, R_world_galvo: ArrayLike) -> NDArray[np.float64]:
    r"""Signed rotation angles of laser planes about the shaft, in degrees.

    Parameters
    ----------
    normals : (m, 3) array_like
        Plane normals in the world frame, oriented consistently (all within 90° of
        :math:`X_G`).
    R_world_galvo : (3, 3) array_like
        :math:`R_2 = [X_G\ Y_G\ Z_G]`.

    Returns
    -------
    (m,) ndarray of float64
        :math:`\theta_i = \operatorname{atan2}(n_i \cdot Z_G,\ n_i \cdot X_G)` in degrees:
        the plane :math:`X_G \cos\theta + Z_G \sin\theta = 0` of the paper's Eq. 8.

    Notes
    -----
    The paper's Eq. 20, :math:`\theta_i = \arccos(n_1\cdot n_i)`, has no sign (planes on
    both sides of :math:`n_1` get positive angles) and, near :math:`\theta = 0`, loses
    half the digits: :math:`\arccos(1 - \epsilon) \approx \sqrt{2\epsilon}`, so rounding
    at :math:`10^{-16}` becomes an angle of :math:`10^{-8}` rad. ``atan2`` is exact at all
    angles and signed about :math:`n_y`.

    Examples
    --------
    >>> th = np.radians([-5.0, 0.0, 5.0])
    >>> N = np.column_stack([np.cos(th), np.zeros(3), np.sin(th)])
    >>> plane_angles_deg(N, np.eye(3)).round(12) + 0.0
    array([-5.,  0.,  5.])
    """
    N = check_points(normals, 3, name="normals", min_n=1)
    R = np.asarray(R_world_galvo, dtype=np.float64)
    if R.shape != (3, 3):
        raise ValueError(f"expected `R_world_galvo` with shape (3, 3), got {R.shape}")
    local = N @ R  # rows: (n . X_G, n . Y_G, n . Z_G)
    return np.degrees(np.arctan2(local[:, 2], local[:, 0]))


@dataclass(frozen=True, repr=False)
class ScaleFactorFit:
    r"""Straight-line fit of plane angle against control voltage (:func:`fit_scale_factor`).

    Attributes
    ----------
    volts_per_deg : float
        The scale factor :math:`a` (V/°): :math:`\theta = c + (U - U_0)/a`.
    sigma : float
        1 sigma of :math:`a` (V/°), from the scatter about the line (NaN with 2 points).
    deg_per_volt : float
        The slope :math:`1/a` (°/V), the unit of the paper's Eq. 9.
    sigma_slope : float
        1 sigma of the slope.
    intercept_deg : float
        :math:`c`, the fitted angle at :math:`U_0` (0 up to the error of :math:`n_1`).
    u0 : float
        The voltage the angles are measured from.
    residuals_deg : (m,) ndarray
        Observed minus fitted angle.
    """

    volts_per_deg: float
    sigma: float
    deg_per_volt: float
    sigma_slope: float
    intercept_deg: float
    u0: float
    residuals_deg: NDArray[np.float64]

    def __repr__(self) -> str:
        return (
            f"ScaleFactorFit(a={self.volts_per_deg:.6g} +- {self.sigma:.2g} V/deg, "
            f"slope={self.deg_per_volt:.6g} deg/V, intercept={self.intercept_deg:.3g} deg)"
        )


def fit_scale_factor(
    volts: ArrayLike, angles_deg: ArrayLike, *, u0: float | None = None
) -> ScaleFactorFit:
    r"""Fit :math:`\theta = c + (U - U_0)/a`: the galvo scale factor :math:`a` in V/°, with σ.

    Parameters
    ----------
    volts : (m,) array_like
        Control voltages :math:`U_i` (at least 2 different).
    angles_deg : (m,) array_like
        Plane angles :math:`\theta_i` (degrees; :func:`plane_angles_deg`).
    u0 : float, optional, keyword-only
        Reference voltage (default ``volts[0]``); only the intercept depends on it.

    Returns
    -------
    ScaleFactorFit

    Raises
    ------
    DegenerateConfigurationError
        Fewer than two distinct voltages, or a zero slope (the planes do not turn).

    Notes
    -----
    Ordinary least squares of :math:`\theta` on :math:`U` (the voltages are set exactly;
    the angles carry the noise), with free intercept (the first plane's own error shifts
    all angles alike). The slope :math:`s = 1/a` has
    :math:`\sigma_s^2 = \hat\sigma^2/\sum_i (U_i - \bar U)^2`,
    :math:`\hat\sigma^2 = \sum_i e_i^2/(m - 2)`, and to first order
    :math:`\sigma_a = \sigma_s / s^2`.

    Examples
    --------
    >>> U = np.array([-5.0, -3.0, -1.0, 1.0, 3.0, 5.0])
    >>> fit = fit_scale_factor(U, (U + 5.0) / 0.958)
    >>> round(fit.volts_per_deg, 12), round(fit.intercept_deg, 12) + 0.0
    (0.958, 0.0)
    """
    U = _vector(volts, "volts")
    th = check_vector(angles_deg, U.shape[0], name="angles_deg")
    ref = float(U[0]) if u0 is None else float(u0)
    if np.unique(U).size < 2:
        raise DegenerateConfigurationError(
            "the angles were measured at fewer than two different voltages: no slope"
        )
    Ub = U.mean()
    X = U - Ub
    sxx = float(X @ X)
    slope = float(X @ (th - th.mean())) / sxx
    at_mean = float(th.mean())
    if slope == 0:
        raise DegenerateConfigurationError("the planes do not turn with the voltage (slope 0)")
    resid = th - (at_mean + slope * X)
    m = U.shape[0]
    if m > 2:
        s2 = float(resid @ resid) / (m - 2)
        sig_s = float(np.sqrt(s2 / sxx))
    else:
        sig_s = float("nan")
    return ScaleFactorFit(
        volts_per_deg=1.0 / slope,
        sigma=sig_s / slope**2,
        deg_per_volt=slope,
        sigma_slope=sig_s,
        intercept_deg=float(at_mean + slope * (ref - Ub)),
        u0=ref,
        residuals_deg=resid,
    )


# ----------------------------------------------------------------------- the model
def laser_plane_world(
    T_world_galvo: RigidTransform, volts: ArrayLike, *, volts_per_deg: float, u0: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Laser planes ``n . p = d`` in the world frame at control voltages ``volts``.

    The paper's Eq. 10: :math:`X_G\cos\theta + Z_G\sin\theta = 0`,
    :math:`\theta = (U - U_0)/a` (degrees), so :math:`n = R_2 (\cos\theta, 0,
    \sin\theta)` and :math:`d = n\cdot O_G`.

    Returns
    -------
    normals : (m, 3) ndarray
    offsets : (m,) ndarray

    Examples
    --------
    >>> n, d = laser_plane_world(RigidTransform(np.eye(3), [5.0, 0, 0]), [0.0, 9.0],
    ...                          volts_per_deg=1.0, u0=0.0)
    >>> n.round(6) + 0.0, d.round(6) + 0.0
    (array([[1.      , 0.      , 0.      ],
           [0.987688, 0.      , 0.156434]]), array([5.      , 4.938442]))
    """
    T = _pose(T_world_galvo, "T_world_galvo")
    U = np.atleast_1d(np.asarray(volts, dtype=np.float64)).reshape(-1)
    th = np.radians((U - float(u0)) / float(volts_per_deg))
    local = np.column_stack([np.cos(th), np.zeros_like(th), np.sin(th)])
    n = local @ T.R.T
    return n, n @ T.t


def triangulate_galvo(
    camera: Any,
    pixels: ArrayLike,
    volts: ArrayLike,
    T_cam_world: RigidTransform,
    T_world_galvo: RigidTransform,
    *,
    volts_per_deg: float,
    u0: float,
    frame: str = "galvo",
    invalid: str = "raise",
) -> NDArray[np.float64]:
    r"""3-D points of stripe pixels: the camera ray meets the laser plane at the voltage.

    Parameters
    ----------
    camera : labkit camera model
    pixels : (N, 2) array_like
    volts : float or (N,) array_like
        Control voltage of each pixel's stripe.
    T_cam_world, T_world_galvo : RigidTransform
    volts_per_deg, u0 : float, keyword-only
        The scale factor :math:`a` (V/°) and the initial voltage :math:`U_0`.
    frame : {"galvo", "world", "camera"}, keyword-only
        Frame of the returned points (the paper's Eq. 11 gives galvo coordinates).
    invalid : {"raise", "nan"}, keyword-only
        Rays parallel to the plane or meeting it behind the camera: raise, or NaN rows.

    Returns
    -------
    (N, 3) ndarray of float64

    Notes
    -----
    In the world frame the ray is :math:`C + \lambda w`, :math:`C = -R^T t`,
    :math:`w = R^T v`; the plane is :math:`n\cdot p = n\cdot O_G`, so
    :math:`\lambda = n\cdot(O_G - C)/(n\cdot w)` (the paper solves the same three linear
    equations, its Eq. 11, by elimination).

    Examples
    --------
    The camera is the world frame; at ``U = U_0`` the plane is ``X_G = 0``, here the
    world plane ``x = 50``. The pixel 50 px right of the centre looks along ``(0.1, 0, 1)``:

    >>> from labkit.models import PinholeCamera
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    >>> T_cw = RigidTransform()
    >>> T_wg = RigidTransform(np.eye(3), [50.0, 0.0, 0.0])
    >>> triangulate_galvo(cam, [[370.0, 240.0]], 0.0, T_cw, T_wg, volts_per_deg=1.0, u0=0.0,
    ...                   frame="world")
    array([[ 50.,   0., 500.]])
    >>> triangulate_galvo(cam, [[370.0, 240.0]], 0.0, T_cw, T_wg, volts_per_deg=1.0, u0=0.0)
    array([[  0.,   0., 500.]])
    """
    T_cw = _pose(T_cam_world, "T_cam_world")
    T_wg = _pose(T_world_galvo, "T_world_galvo")
    if frame not in ("galvo", "world", "camera"):
        raise ValueError(f"expected frame='galvo', 'world' or 'camera', got {frame!r}")
    if invalid not in ("raise", "nan"):
        raise ValueError(f"expected invalid='raise' or 'nan', got {invalid!r}")
    q = check_points(pixels, 2, name="pixels", min_n=0)
    U = np.broadcast_to(np.asarray(volts, dtype=np.float64), (q.shape[0],))
    n, d = laser_plane_world(T_wg, U, volts_per_deg=volts_per_deg, u0=u0)
    w = camera.unproject(q) @ T_cw.R
    C = -T_cw.R.T @ T_cw.t
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (d - n @ C) / np.sum(n * w, axis=1)
    bad = ~np.isfinite(lam) | (lam <= 0)
    if np.any(bad) and invalid == "raise":
        i = int(np.argmax(bad))
        raise ValueError(
            f"{int(bad.sum())} ray(s) miss their laser plane (parallel, or behind the "
            f"camera), first pixels[{i}] = {q[i].tolist()} at {U[i]:g} V; pass "
            "invalid='nan' to get NaN rows instead"
        )
    p_w = C + lam[:, None] * w
    p_w[bad] = np.nan
    if frame == "world":
        return p_w
    if frame == "camera":
        return T_cw.apply(p_w)
    return (p_w - T_wg.t) @ T_wg.R


# ----------------------------------------------------------------------- calibration
@dataclass(frozen=True, repr=False, kw_only=True)
class GalvoCalibration(CalibrationResult):
    r"""Result of :func:`calibrate_galvo_scanner` (frozen; :mod:`labkit.calib.result` contract).

    Attributes
    ----------
    camera : labkit camera model
        The camera the stripes were seen with (not estimated here).
    residuals : tuple of (N_i,) ndarray
        Per stripe, the signed distance (mm) of each stripe point from its laser plane of
        the fitted model: the observed offset ``n . p`` minus the predicted ``d``. (A laser
        plane is fitted to 3-D points, so its residuals are distances, not pixels.)
    rms : float
        ``sqrt(mean e^2)`` over all stripe points, mm.
    param_names : tuple of str
        ``("rx", "ry", "rz", "ox", "oz", "a")``: the rotation vector of :math:`R_2`, the
        origin's :math:`X_W, Z_W` (its :math:`Y_W` is 0 by definition) and :math:`a`.
    params : (6,) ndarray
    covariance : (6, 6) ndarray
        From the refinement (rotation entries as small rotations about the world axes,
        rad); the closed form alone (``refine=False``) gives NaN except for ``a`` (the
        straight-line fit's variance).
    poses : tuple of RigidTransform
        ``(T_cam_world,)``.
    T_world_galvo : RigidTransform
        :math:`R_2, T_2`.
    volts_per_deg : float
        :math:`a` (V/°).
    u0 : float
        :math:`U_0`, the voltage whose plane defines :math:`X_G`.
    plane_volts : (m,) ndarray
        The distinct voltages, in order of first appearance.
    plane_normals, plane_offsets : (m, 3), (m,) ndarray
        The planes fitted one voltage at a time (normals oriented like :math:`X_G`).
    plane_angles_deg : (m,) ndarray
        Their signed angles about the shaft in the closed-form frame.
    scale_fit : ScaleFactorFit
        The closed form's straight-line fit of angle against voltage.
    closed_form : dict
        ``n_y``, ``origin``, ``R_world_galvo``, ``a`` of steps 3-6 (before refinement).
    stripe_points : tuple of (N_i, 3) ndarray
        The back-projected stripe points (world frame).
    refined : bool
    iterations : int
    converged : bool
    """

    T_world_galvo: RigidTransform
    volts_per_deg: float
    u0: float
    plane_volts: NDArray[np.float64]
    plane_normals: NDArray[np.float64]
    plane_offsets: NDArray[np.float64]
    plane_angles_deg: NDArray[np.float64]
    scale_fit: ScaleFactorFit
    closed_form: dict[str, Any] = field(default_factory=dict)
    stripe_points: tuple[NDArray[np.float64], ...] = ()
    refined: bool = True
    iterations: int = 0
    converged: bool = True

    @property
    def T_cam_world(self) -> RigidTransform:
        """The world frame in the camera (the stage view's extrinsics)."""
        return self.poses[0]

    @property
    def T_cam_galvo(self) -> RigidTransform:
        """The galvo frame in the camera."""
        T = self.T_cam_world @ self.T_world_galvo
        assert isinstance(T, RigidTransform)  # noqa: S101 - type narrowing only
        return T

    @property
    def origin(self) -> NDArray[np.float64]:
        """:math:`O_G` in the world frame."""
        return np.asarray(self.T_world_galvo.t)

    @property
    def shaft(self) -> NDArray[np.float64]:
        """:math:`n_y` (unit, world frame)."""
        return np.asarray(self.T_world_galvo.R[:, 1])

    def plane_world(self, volts: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Model laser planes ``(normals (m, 3), offsets (m,))`` at ``volts`` (world frame)."""
        return laser_plane_world(
            self.T_world_galvo, volts, volts_per_deg=self.volts_per_deg, u0=self.u0
        )

    def triangulate(
        self,
        pixels: ArrayLike,
        volts: ArrayLike,
        *,
        frame: str = "galvo",
        invalid: str = "raise",
    ) -> NDArray[np.float64]:
        """3-D points of stripe pixels seen at ``volts`` (see :func:`triangulate_galvo`)."""
        return triangulate_galvo(
            self.camera,
            pixels,
            volts,
            self.T_cam_world,
            self.T_world_galvo,
            volts_per_deg=self.volts_per_deg,
            u0=self.u0,
            frame=frame,
            invalid=invalid,
        )

    def summary(self) -> str:
        """Return a short table: each parameter with its 1 sigma, then the RMS (mm)."""
        std = self.std
        units = {"rx": "rad", "ry": "rad", "rz": "rad", "ox": "mm", "oz": "mm", "a": "V/deg"}
        lines = [
            f"{n:>8} = {v:12.6f} +- {std[n]:.6f} {units.get(n, '')} (1 sigma)"
            for n, v in zip(self.param_names, self.params, strict=True)
        ]
        lines.append(f"     rms = {self.rms:.6f} mm (stripe points to their laser planes)")
        return "\n".join(lines)

    def __repr__(self) -> str:
        sa = self.std.get("a", float("nan"))
        return (
            f"GalvoCalibration(a={self.volts_per_deg:.6f} +- {sa:.2g} V/deg, "
            f"u0={self.u0:g} V, origin={format_array(self.origin)} mm, "
            f"shaft={format_array(self.shaft)}, planes={self.plane_volts.size}, "
            f"stripes={len(self.residuals)}, rms={self.rms:.4g} mm, refined={self.refined})"
        )


def _group_volts(
    U: NDArray[np.float64], tol: float
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    levels: list[float] = []
    idx = np.empty(U.size, dtype=np.intp)
    for i, u in enumerate(U):
        for j, lv in enumerate(levels):
            if abs(u - lv) <= tol:
                idx[i] = j
                break
        else:
            levels.append(float(u))
            idx[i] = len(levels) - 1
    return np.array(levels), idx


def _refine(
    points: NDArray[np.float64],
    U: NDArray[np.float64],
    R0: NDArray[np.float64],
    o0: NDArray[np.float64],
    a0: float,
    u0: float,
    max_iter: int,
) -> tuple[Any, NDArray[np.float64]]:
    """Fit (R_2, O_G x/z, a) to all stripe points on the shared engine."""
    k = np.pi / 180.0
    dU = U - u0
    view = np.zeros(points.shape[0], dtype=np.intp)

    def parts(g):  # noqa: ANN001, ANN202 - local helper
        R = rotate_left(R0, g[:3])
        th = k * dU / g[5]
        c, s = np.cos(th), np.sin(th)
        n = np.outer(c, R[:, 0]) + np.outer(s, R[:, 2])
        dn_dth = np.outer(-s, R[:, 0]) + np.outer(c, R[:, 2])
        O = np.array([g[3], 0.0, g[4]])
        return R, n, dn_dth, points - O

    def evaluate(g, _local, jacobians):  # noqa: ANN001, ANN202 - engine callback
        _, n, dn_dth, q = parts(g)
        r = np.sum(n * q, axis=1)  # observed offset n.p minus predicted n.O
        if not jacobians:
            return r, None, None
        # derivative of the prediction (= -dr): rotation (left), O_x, O_z, a
        H = np.empty((r.size, 6))
        H[:, :3] = -np.cross(n, q)
        H[:, 3] = n[:, 0]
        H[:, 4] = n[:, 2]
        dth_da = -k * dU / g[5] ** 2
        H[:, 5] = -np.sum(dn_dth * q, axis=1) * dth_da
        return r, H, None

    def retract(g, loc, dg, dl):  # noqa: ANN001, ANN202 - engine callback
        R = rotate_left(rotate_left(R0, g[:3]), dg[:3])
        w = rvec_from_R(R @ R0.T)
        return np.r_[w, g[3:] + dg[3:]], loc

    problem = BundleProblem(
        evaluate, view, retract=retract, global_names=("rx", "ry", "rz", "ox", "oz", "a")
    )
    sol = solve_bundle(
        problem, np.r_[0.0, 0.0, 0.0, o0[0], o0[2], a0], np.zeros((1, 0)), max_iter=max_iter
    )
    R = rotate_left(R0, sol.x_global[:3])
    return sol, R


def calibrate_galvo_scanner(
    camera: Any,
    stripe_pixels: Sequence[ArrayLike],
    volts: ArrayLike,
    stage_positions: ArrayLike,
    T_cam_world: RigidTransform,
    *,
    stage_axis_world: ArrayLike = (0.0, 0.0, 1.0),
    reference_position: float = 0.0,
    u0: float | None = None,
    up_world: ArrayLike | None = None,
    refine: bool = True,
    volts_tol: float = 1e-6,
    max_iter: int = 100,
) -> GalvoCalibration:
    r"""Calibrate a galvo laser scanner from stripes on a target moved by a linear stage.

    Parameters
    ----------
    camera : labkit camera model
        The calibrated camera (e.g. ``calibrate_zhang(...).camera``).
    stripe_pixels : sequence of S (N_i, 2) array_like
        Stripe centre pixels of each image (:func:`labkit.stripes.stripe_centres`).
    volts : (S,) array_like
        Control voltage of each image (use the voltage the galvo reports as applied).
    stage_positions : (S,) array_like
        Stage reading of each image (mm).
    T_cam_world : RigidTransform
        Pose of the target at ``reference_position`` (the last view of the camera
        calibration): the world frame.
    stage_axis_world : (3,) array_like, keyword-only
        Unit direction the target moves per unit of stage reading, in the world frame.
        The paper assumes the target normal, ``(0, 0, 1)`` (``(0, 0, -1)`` when the stage
        moves the other way: :func:`stage_sign`). Only its :math:`Z_W` component
        matters (the target plane at reading :math:`s` is
        :math:`Z_W = (s - s_0)\,\mathrm{axis}_z`); a misaligned stage biases the result.
    reference_position : float, keyword-only
        The stage reading :math:`s_0` of the world-frame view.
    u0 : float, optional, keyword-only
        :math:`U_0`, the voltage whose plane is :math:`X_G` (one of ``volts``; default the
        first).
    up_world : (3,) array_like, optional, keyword-only
        "Up" along the shaft, to sign :math:`Y_G`; default the camera's up (its
        :math:`-y` axis) in the world frame.
    refine : bool, keyword-only
        After the closed form, fit the one model to all stripe points (recommended).
    volts_tol : float, keyword-only
        Voltages closer than this belong to the same plane.
    max_iter : int, keyword-only
        Refinement budget.

    Returns
    -------
    GalvoCalibration

    Raises
    ------
    ValueError
        Mismatched counts, an unknown ``u0``.
    DegenerateConfigurationError
        Fewer than 3 voltages, a voltage seen at only one stage position (its stripes are
        collinear: no plane), parallel planes.

    Notes
    -----
    Steps 1-7 of the module docstring. The refinement minimises the squared distances of
    all stripe points to the model planes over :math:`R_2` (3), :math:`O_G`'s
    :math:`X_W, Z_W` and :math:`a`, with :math:`U_0` fixed (a rotation about the shaft and
    a shift of :math:`U_0` are the same thing).

    Examples
    --------
    >>> from labkit.synthetic.galvo import make_galvo_bench
    >>> bench = make_galvo_bench("ideal")
    >>> U, s = np.meshgrid([-5.0, -3.0, -1.0, 1.0, 3.0, 5.0], np.arange(6) * 5.0)
    >>> px = [bench.stripe_pixels(u, p) for u, p in zip(U.ravel(), s.ravel())]
    >>> cal = calibrate_galvo_scanner(bench.camera, px, U.ravel(), s.ravel(), bench.T_cam_world)
    >>> round(cal.volts_per_deg / bench.volts_per_deg - 1, 9) + 0.0
    0.0
    """
    T_cw = _pose(T_cam_world, "T_cam_world")
    U = _vector(volts, "volts")
    S = len(stripe_pixels)
    if U.shape[0] != S:
        raise ValueError(f"expected one voltage per stripe image ({S}), got {U.shape[0]}")
    pos = check_vector(stage_positions, S, name="stage_positions")
    axis = check_vector(stage_axis_world, 3, name="stage_axis_world")
    axis = axis / np.linalg.norm(axis)
    z = (pos - float(reference_position)) * axis[2]
    qs = [
        check_points(px, 2, name=f"stripe_pixels[{i}]", min_n=0)
        for i, px in enumerate(stripe_pixels)
    ]
    counts = [q.shape[0] for q in qs]
    # one unprojection for all stripes (undistortion is the costly part), then per plane
    z_rows = np.repeat(z, counts)
    all_pts = _rays_to_planes(camera, np.vstack(qs) if qs else np.empty((0, 2)), T_cw, z_rows)
    pts = np.split(all_pts, np.cumsum(counts)[:-1])
    levels, which = _group_volts(U, float(volts_tol))
    m = levels.size
    if m < 3:
        raise DegenerateConfigurationError(
            f"stripes at {m} voltage(s): the shaft, origin and scale factor need planes at 3 "
            "or more voltages (the paper uses 6)"
        )
    normals = np.empty((m, 3))
    offsets = np.empty(m)
    for j in range(m):
        members = np.flatnonzero(which == j)
        if np.unique(np.round(z[members], 9)).size < 2:
            raise DegenerateConfigurationError(
                f"the stripes at {levels[j]:g} V were all seen at one stage position: they "
                "lie on one line and do not define a laser plane; move the stage to 2 or "
                "more positions"
            )
        P = np.vstack([pts[i] for i in members])
        normals[j], offsets[j] = fit_plane(P)
    j0 = 0 if u0 is None else int(np.argmin(np.abs(levels - float(u0))))
    if u0 is not None and abs(levels[j0] - float(u0)) > volts_tol:
        raise ValueError(
            f"u0 = {u0:g} V is not one of the scanned voltages {levels.tolist()}: X_G is "
            "the normal of the plane at U_0"
        )
    C_world = -T_cw.R.T @ T_cw.t
    if normals[j0] @ C_world - offsets[j0] < 0:  # X_G faces the camera
        normals[j0], offsets[j0] = -normals[j0], -offsets[j0]
    flip = normals @ normals[j0] < 0
    normals[flip], offsets[flip] = -normals[flip], -offsets[flip]
    up = T_cw.R.T @ np.array([0.0, -1.0, 0.0]) if up_world is None else up_world
    n_y = shaft_direction(normals, up=up)
    origin = galvo_origin(normals, offsets)
    R2 = galvo_frame(normals[j0], n_y)
    angles = plane_angles_deg(normals, R2)
    u_ref = float(levels[j0])
    sfit = fit_scale_factor(levels, angles, u0=u_ref)
    closed = {"n_y": n_y, "origin": origin, "R_world_galvo": R2, "a": sfit.volts_per_deg}
    all_pts = np.vstack(pts)
    all_U = np.concatenate([np.full(p.shape[0], levels[which[i]]) for i, p in enumerate(pts)])
    names = ("rx", "ry", "rz", "ox", "oz", "a")
    if refine:
        sol, R = _refine(all_pts, all_U, R2, origin, sfit.volts_per_deg, u_ref, max_iter)
        a = float(sol.x_global[5])
        O = np.array([sol.x_global[3], 0.0, sol.x_global[4]])
        cov = sol.covariance
        iterations, converged = sol.iterations, sol.converged
    else:
        R, O, a = R2, origin, sfit.volts_per_deg
        cov = np.full((6, 6), np.nan)
        cov[5, 5] = sfit.sigma**2
        iterations, converged = 0, True
    T_wg = RigidTransform(R, O)
    n_all, d_all = laser_plane_world(T_wg, all_U, volts_per_deg=a, u0=u_ref)
    e = np.sum(n_all * all_pts, axis=1) - d_all
    splits = np.cumsum([p.shape[0] for p in pts])[:-1]
    return GalvoCalibration(
        camera=camera,
        residuals=tuple(np.split(e, splits)),
        rms=float(np.sqrt(np.mean(e**2))) if e.size else float("nan"),
        param_names=names,
        params=np.r_[rvec_from_R(R), O[0], O[2], a],
        covariance=cov,
        poses=(T_cw,),
        T_world_galvo=T_wg,
        volts_per_deg=a,
        u0=u_ref,
        plane_volts=levels,
        plane_normals=normals,
        plane_offsets=offsets,
        plane_angles_deg=angles,
        scale_fit=sfit,
        closed_form=closed,
        stripe_points=tuple(pts),
        refined=bool(refine),
        iterations=iterations,
        converged=converged,
    )
