r"""Calibrating a linear-sensor camera, and locating beacons with calibrated ones (lab 06).

- :func:`calibrate_linear_camera` - GLSDC (:func:`labkit.calib.glsdc.glsdc`) on the readings
  of beacons at known positions: the intrinsics of every sensor (and, if asked, the pose),
  with standard deviations and correlations. Residuals are observed minus predicted.
- :func:`estimate_linear_camera_pose` - the camera's pose from beacons at known positions
  with the intrinsics held: linear in ``(R, t)`` through the reading planes, then GLSDC.
- :func:`triangulate_planes`, :func:`triangulate_beacons` - a beacon from the planes of its
  readings (each reading of a linear sensor says "the beacon is on this plane"; three
  planes meet in a point, so two cameras are needed).
- :func:`simulation_study` - the talk's noise study: calibrate from noisy readings many
  times and report percent errors against the truth.

Pose parameters
---------------
A pose is varied by a rotation increment ``rot = (rot.x, rot.y, rot.z)`` (radians, about the
camera axes: ``R_cam_world = exp([rot]x) R_start``) and the mounting point
``mount = u_0`` in the world. Increments rather than absolute angles keep the parameters
regular for any orientation (Euler angles lock, rotation vectors wrap at 180 degrees);
:func:`left_jacobian_so3` gives the exact derivative away from ``rot = 0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_points, check_rng, check_vector
from labkit.calib.glsdc import GLSDCResult, glsdc
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_rvec, RigidTransform, nearest_rotation, skew
from labkit.models.linear_sensor import LinearSensor, LinearSensorCamera

__all__ = [
    "POSE_PARAM_NAMES",
    "LinearCameraCalibration",
    "left_jacobian_so3",
    "camera_param_names",
    "camera_with_params",
    "camera_jacobian",
    "calibrate_linear_camera",
    "estimate_linear_camera_pose",
    "triangulate_planes",
    "triangulate_beacons",
    "simulation_study",
]

#: Pose parameters of a camera: rotation increment (radians) and mounting point.
POSE_PARAM_NAMES: tuple[str, ...] = ("rot.x", "rot.y", "rot.z", "mount.x", "mount.y", "mount.z")


# ------------------------------------------------------------------------- rotations
def left_jacobian_so3(w: ArrayLike) -> NDArray[np.float64]:
    r"""Return the left Jacobian of SO(3), ``exp([w + dw]x) ~= exp([J(w) dw]x) exp([w]x)``.

    .. math::

        J(w) = I + \frac{1 - \cos\theta}{\theta^2}[w]_\times
        + \frac{\theta - \sin\theta}{\theta^3}[w]_\times^2, \qquad \theta = \|w\|

    (Barfoot, *State Estimation for Robotics*, 2017, sec. 7.1.3).

    Examples
    --------
    >>> np.allclose(left_jacobian_so3([0.0, 0.0, 0.0]), np.eye(3))
    True
    """
    v = check_vector(w, 3, name="w")
    th = float(np.linalg.norm(v))
    W = skew(v)
    if th < 1e-6:
        return np.eye(3) + 0.5 * W + W @ W / 6.0
    return np.eye(3) + (1 - np.cos(th)) / th**2 * W + (th - np.sin(th)) / th**3 * (W @ W)


def camera_param_names(camera: LinearSensorCamera) -> tuple[str, ...]:
    """Intrinsic names of ``camera`` followed by :data:`POSE_PARAM_NAMES`.

    Examples
    --------
    >>> from labkit.models.linear_sensor import LinearSensor
    >>> cam = LinearSensorCamera((LinearSensor(45.0, 0.0, 1.77, 0.1, 1.77, 1.81),))
    >>> camera_param_names(cam)[-3:]
    ('mount.x', 'mount.y', 'mount.z')
    """
    return camera.param_names + POSE_PARAM_NAMES


def camera_with_params(start: LinearSensorCamera, x: ArrayLike) -> LinearSensorCamera:
    """Return the camera of the full parameter vector ``x`` (:func:`camera_param_names` order).

    The rotation part is an increment on ``start``'s orientation (see the module notes).
    """
    n_in = 6 * start.n_sensors
    v = check_vector(x, n_in + 6, name="x")
    R = R_from_rvec(v[n_in : n_in + 3]) @ start.T_cam_world.R
    u0 = v[n_in + 3 :]
    return start.with_params(v[:n_in]).with_pose(RigidTransform(R, -R @ u0))


def _full_params(camera: LinearSensorCamera) -> NDArray[np.float64]:
    return np.concatenate([camera.params, np.zeros(3), camera.mount])


def camera_jacobian(
    cam: LinearSensorCamera, rot: NDArray[np.float64], points_world: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``(N S, 6 S + 6)`` derivative of the readings by intrinsics and pose parameters.

    ``cam`` is the camera at the parameters, ``rot`` its rotation increment (for the left
    Jacobian of SO(3)); columns in :func:`camera_param_names` order.
    """
    N, S = points_world.shape[0], cam.n_sensors
    b = cam.to_camera(points_world)
    J = np.zeros((N, S, 6 * S + 6))
    J[:, :, : 6 * S] = cam.params_jacobian(points_world)
    db = cam.camera_points_jacobian(points_world)  # (N, S, 3)
    Jl = left_jacobian_so3(rot)
    # b = exp([rot]) R0 (u - u0): db = -[b]x Jl drot ; db = -R du0
    for i in range(N):
        J[i, :, 6 * S : 6 * S + 3] = db[i] @ (-skew(b[i]) @ Jl)
    J[:, :, 6 * S + 3 :] = -db @ cam.T_cam_world.R
    return J.reshape(N * S, -1)


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, repr=False)
class LinearCameraCalibration:
    """Result of :func:`calibrate_linear_camera` (labkit's result contract).

    Attributes
    ----------
    camera : LinearSensorCamera
        The calibrated camera (intrinsics and pose).
    residuals : (N, S) ndarray
        Observed minus predicted readings.
    rms : float
        ``sqrt(mean_i ||e_i||^2)`` over beacons (``e_i`` holds the ``S`` readings of one).
    param_names : tuple of str
        The estimated parameters.
    params : (n,) ndarray
        Their values (pose rotations are increments on the start, see the module notes).
    covariance : (n, n) ndarray
    std : dict of str to float
    correlation : (n, n) ndarray
    poses : list of RigidTransform
        ``[T_cam_world]``.
    sigma2 : float
        Variance factor (1 when ``sigma`` was given).
    fit : GLSDCResult
        The solver's output (history, Jacobian, convergence).
    """

    camera: LinearSensorCamera
    residuals: NDArray[np.float64]
    rms: float
    param_names: tuple[str, ...]
    params: NDArray[np.float64]
    covariance: NDArray[np.float64]
    std: dict[str, float]
    correlation: NDArray[np.float64]
    poses: list[RigidTransform]
    sigma2: float
    fit: GLSDCResult

    @property
    def converged(self) -> bool:
        """Whether GLSDC met its tolerance."""
        return self.fit.converged

    @property
    def iterations(self) -> int:
        """GLSDC corrections applied."""
        return self.fit.iterations

    def corr(self, a: str, b: str) -> float:
        """Correlation of two estimated parameters by name, e.g. ``corr("s1.s_z", "s1.p_z")``."""
        i, j = self.param_names.index(a), self.param_names.index(b)
        return float(self.correlation[i, j])

    def __repr__(self) -> str:
        return (
            f"LinearCameraCalibration(n_params={len(self.param_names)}, "
            f"n_beacons={self.residuals.shape[0]}, rms={self.rms:.3g}, "
            f"iterations={self.iterations}, converged={self.converged})"
        )


def _check_readings(
    readings: ArrayLike, n: int, s: int, name: str = "readings"
) -> NDArray[np.float64]:
    y = as_float_array(readings, name)
    if y.ndim == 1 and s == 1:
        y = y[:, None]
    if y.shape != (n, s):
        raise ValueError(
            f"expected `{name}` with shape ({n}, {s}) (beacons x sensors), got {y.shape}"
        )
    if not np.all(np.isfinite(y)):
        raise ValueError(f"`{name}` must be finite; drop beacons a sensor did not see")
    return y


def _weights(sigma: Any, m: int) -> NDArray[np.float64] | None:
    if sigma is None:
        return None
    s = as_float_array(sigma, "sigma").reshape(-1)
    if s.size == 1:
        s = np.full(m, float(s[0]))
    if s.shape != (m,) or np.any(~np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"expected `sigma` > 0, a number or one per reading ({m}), got {s.shape}")
    return 1.0 / s**2


def _correlation(cov: NDArray[np.float64]) -> NDArray[np.float64]:
    d = np.sqrt(np.abs(np.diag(cov)))
    d[d == 0] = 1.0
    return cov / np.outer(d, d)


def _null_message(H: NDArray[np.float64], names: Sequence[str]) -> str:
    Hs = H / np.maximum(np.linalg.norm(H, axis=0), 1e-300)
    _, s, Vt = np.linalg.svd(Hs, full_matrices=False)
    k = int(np.sum(s <= s[0] * 1e-9))
    parts = []
    for v in Vt[len(s) - k :]:
        top = np.argsort(-np.abs(v))[:4]
        parts.append(" + ".join(f"{v[j]:+.2f} {names[j]}" for j in top if abs(v[j]) > 0.05))
    return "; ".join(parts)


# ------------------------------------------------------------------------ calibrate
def calibrate_linear_camera(
    start: LinearSensorCamera,
    points_world: ArrayLike,
    readings: ArrayLike,
    *,
    free: Sequence[str] | None = None,
    sigma: ArrayLike | float | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
) -> LinearCameraCalibration:
    r"""Calibrate a linear-sensor camera from beacons at known positions by GLSDC.

    Parameters
    ----------
    start : LinearSensorCamera
        Starting guess (the "ideal" camera of the talk) and its pose.
    points_world : (N, 3) array_like
        Beacon positions.
    readings : (N, S) array_like
        Their readings, one column per sensor.
    free : sequence of str, keyword-only
        Parameters to estimate, from :func:`camera_param_names` (``"s1.alpha"``, ...,
        ``"mount.z"``). Default: every intrinsic, the pose held (the talk's set-up: the
        camera sits on a known mount).
    sigma : float or (N * S,) array_like, keyword-only
        Reading noise (1 sigma). Given, the covariance is absolute; otherwise it is scaled
        by the variance factor ``r^T r / (m - n)``.
    tol, max_iter
        See :func:`labkit.calib.glsdc.glsdc`.

    Returns
    -------
    LinearCameraCalibration

    Raises
    ------
    DegenerateConfigurationError
        Fewer readings than parameters, or parameters the readings cannot tell apart (the
        message names the combinations: the Jacobian's null space).

    Notes
    -----
    GLSDC (Crassidis & Junkins, *Optimal Estimation of Dynamic Systems*, sec. 1.4): simulate
    ``y_hat(x)``, form ``dy = y - y_hat``, linearise ``H = d y_hat / dx`` and correct
    :math:`\Delta x = (H^\top W H)^{-1} H^\top W \Delta y` until ``y_hat`` stops changing.

    Examples
    --------
    >>> from labkit.models.linear_sensor import LinearSensor
    >>> ideal = LinearSensorCamera((LinearSensor(-45, 0, 1.77, 0.1, 1.77, 1.81),
    ...                             LinearSensor(45, 0, 1.77, 0.1, 1.77, 1.81)))
    >>> true = LinearSensorCamera((LinearSensor(-47.5, 1.5, 1.81, 0.105, 1.76, 1.80),
    ...                            LinearSensor(42, 1.5, 1.74, 0.095, 1.80, 1.84)))
    >>> B = np.array([[x * z, y * z, z] for z in (40.0, 80.0)
    ...               for x, y in ((-.2, -.2), (.2, -.2), (.2, .2), (-.2, .2))])
    >>> res = calibrate_linear_camera(ideal, B, true.measure(B))
    >>> bool(np.allclose(res.camera.params, true.params, rtol=1e-9))
    True
    """
    if not isinstance(start, LinearSensorCamera):
        raise TypeError(f"expected `start` to be a LinearSensorCamera, got {type(start).__name__}")
    U = check_points(points_world, 3, name="points_world")
    S = start.n_sensors
    y = _check_readings(readings, U.shape[0], S)
    all_names = camera_param_names(start)
    names = tuple(start.param_names) if free is None else tuple(free)
    unknown = [n for n in names if n not in all_names]
    if unknown or len(set(names)) != len(names):
        raise ValueError(
            f"unknown or repeated parameter name(s) {unknown or names} in `free`; choose from "
            f"{list(all_names)}"
        )
    idx = np.array([all_names.index(n) for n in names], dtype=int)
    x_all = _full_params(start)
    m = U.shape[0] * S
    if m < idx.size:
        raise DegenerateConfigurationError(
            f"{U.shape[0]} beacons give {m} readings for {idx.size} free parameters; add "
            f"beacons or fix parameters"
        )
    w = _weights(sigma, m)
    yv = y.ravel()

    def cam_of(xf: NDArray[np.float64]) -> LinearSensorCamera:
        xa = x_all.copy()
        xa[idx] = xf
        return camera_with_params(start, xa)

    pose_free = bool(np.any(idx >= 6 * S))
    b_fixed = start.to_camera(U)  # the beacons in the camera frame, while the pose is held

    def residual(xf: NDArray[np.float64]) -> NDArray[np.float64]:
        # observed - predicted (labkit.calib.glsdc's dy = y - f(x))
        if pose_free:
            return yv - cam_of(xf).measure(U, invalid="nan").ravel()
        xa = x_all.copy()
        xa[idx] = xf
        sensors = [LinearSensor.from_params(xa[6 * k : 6 * k + 6]) for k in range(S)]
        return yv - np.column_stack([s.measure(b_fixed, invalid="nan") for s in sensors]).ravel()

    def jacobian(xf: NDArray[np.float64]) -> NDArray[np.float64]:
        xa = x_all.copy()
        xa[idx] = xf
        if pose_free:
            cam = camera_with_params(start, xa)
            return camera_jacobian(cam, xa[6 * S : 6 * S + 3], U)[:, idx]
        J = np.zeros((U.shape[0], S, 6 * S + 6))
        for k in range(S):
            sensor = LinearSensor.from_params(xa[6 * k : 6 * k + 6])
            J[:, k, 6 * k : 6 * k + 6] = sensor.params_jacobian(b_fixed)
        return J.reshape(U.shape[0] * S, -1)[:, idx]

    H0 = jacobian(x_all[idx])
    if (
        np.linalg.matrix_rank(H0 / np.maximum(np.linalg.norm(H0, axis=0), 1e-300), tol=1e-9)
        < idx.size
    ):
        raise DegenerateConfigurationError(
            "these readings cannot tell some free parameters apart (the Jacobian has a null "
            f"space: {_null_message(H0, names)}); with the pose free, fix the mount or "
            "s1.p_x, s2.p_x, s1.p_z and s1.alpha (see labkit.calib.mocap_system)"
        )
    fit = glsdc(
        residual,
        x_all[idx],
        jacobian=jacobian,
        weights=w,
        tol=tol,
        max_iter=max_iter,
        absolute_sigma=sigma is not None,
    )
    cam = cam_of(fit.x)
    res = fit.residuals.reshape(U.shape[0], S)  # observed - predicted
    return LinearCameraCalibration(
        camera=cam,
        residuals=res,
        rms=float(np.sqrt(np.mean(np.sum(res**2, axis=1)))),
        param_names=names,
        params=fit.x.copy(),
        covariance=fit.covariance,
        std={n: float(s) for n, s in zip(names, fit.std, strict=True)},
        correlation=_correlation(fit.covariance),
        poses=[cam.T_cam_world],
        sigma2=fit.sigma2,
        fit=fit,
    )


# --------------------------------------------------------------------------- pose
def estimate_linear_camera_pose(
    camera: LinearSensorCamera,
    points_world: ArrayLike,
    readings: ArrayLike,
    *,
    refine: bool = True,
) -> RigidTransform:
    r"""Estimate the pose ``T_cam_world`` of a camera with known intrinsics from beacons.

    Each reading's plane in the camera frame, :math:`n \cdot b + c = 0` with
    :math:`b = R u + t`, is linear in :math:`(R, t)`. All planes of one sensor contain its
    slit line, so measured from the point :math:`Q` nearest to the slit lines they read
    :math:`n \cdot (R u + t - Q) \approx 0` (exactly when the slit lines meet): a
    homogeneous system in :math:`(R, t - Q)` (12 unknowns; 9 for coplanar beacons, the
    third column then being the cross product), solved by the SVD and scaled so that the
    columns of :math:`R` have unit length. :math:`R` is projected onto the rotations,
    :math:`t` re-solved with :math:`R` held, and GLSDC polishes the pose.

    Parameters
    ----------
    camera : LinearSensorCamera
        Intrinsics (its pose is ignored, except as nothing).
    points_world : (N, 3) array_like
    readings : (N, S) array_like
    refine : bool, keyword-only
        Polish by GLSDC on the readings (default).

    Returns
    -------
    RigidTransform

    Raises
    ------
    DegenerateConfigurationError
        Too few readings or collinear beacons.

    Examples
    --------
    >>> from labkit.models.linear_sensor import LinearSensor
    >>> sens = (LinearSensor(-45, 1, 1.8, 0.1, 1.77, 1.81),
    ...         LinearSensor(45, 0, 1.74, 0.1, 1.8, 1.84))
    >>> cam = LinearSensorCamera.from_mount(sens, mount=[5, -3, -70.0], euler_deg=[4, -6, 20])
    >>> th = np.arange(8) * np.pi / 4
    >>> rig = np.column_stack([10 * np.cos(th), 10 * np.sin(th), np.zeros(8)])
    >>> T = estimate_linear_camera_pose(cam.with_pose(RigidTransform()), rig, cam.measure(rig))
    >>> bool(np.allclose(T.as_matrix(), cam.T_cam_world.as_matrix(), atol=1e-9))
    True
    """
    U = check_points(points_world, 3, name="points_world", min_n=3)
    S = camera.n_sensors
    y = _check_readings(readings, U.shape[0], S)
    local = camera.with_pose(RigidTransform())
    planes = local.reading_planes(y).reshape(-1, 4)
    P = np.repeat(U, S, axis=0)
    c0 = U.mean(axis=0)
    _, sv, Vt = np.linalg.svd(U - c0)
    if sv[1] <= 1e-9 * max(sv[0], 1e-300):
        raise DegenerateConfigurationError(
            "the beacons are collinear: rotation about their line is undetermined; use "
            "beacons spread in a plane or in space"
        )
    planar = sv[2] <= 1e-9 * sv[0]
    # Every plane of sensor k contains its slit line, so R = 0 with b = a point on all slit
    # lines solves the inhomogeneous equations exactly. Measured from the point Q nearest to
    # the slit lines (c = -n . Q) the equations are homogeneous, n . (R a + t - Q) = 0, and
    # the rig's known size fixes the scale instead (|r_1| = 1): a DLT-like null vector, in
    # which the unknown t - Q absorbs Q.
    A_pts = (P - c0) @ Vt.T  # beacon coordinates in their principal frame
    cols = 2 if planar else 3
    n = planes[:, :3]
    rows = np.hstack([np.einsum("ij,ik->ijk", n, A_pts[:, :cols]).reshape(n.shape[0], -1), n])
    if rows.shape[0] < rows.shape[1]:
        raise DegenerateConfigurationError(
            f"{rows.shape[0]} readings for {rows.shape[1]} unknowns of the linear pose; add beacons"
        )
    z = np.linalg.svd(rows)[2][-1]
    M = z[: 3 * cols].reshape(3, cols)  # R_cam_principal columns, up to scale
    tq = z[3 * cols :]
    scale = float(np.mean(np.linalg.norm(M, axis=0)))
    M, tq = M / scale, tq / scale
    if np.mean((A_pts[:, :cols] @ M.T + tq)[:, 2]) < 0:  # beacons must be in front
        M, tq = -M, -tq
    if planar:
        r1, r2 = M[:, 0], M[:, 1]
        M = np.column_stack([r1, r2, np.cross(r1, r2)])
    R_cp = nearest_rotation(M)
    R = R_cp @ Vt  # R_cam_world
    # t from the planes with R fixed: n . t = -c - n . R u
    t, *_ = np.linalg.lstsq(n, -planes[:, 3] - np.einsum("ij,ij->i", n, P @ R.T), rcond=None)
    T = RigidTransform(R, t)
    if refine:
        res = calibrate_linear_camera(
            camera.with_pose(T), U, y, free=POSE_PARAM_NAMES, tol=1e-12, max_iter=50
        )
        T = res.camera.T_cam_world
    return T


# ---------------------------------------------------------------------- triangulate
def triangulate_planes(planes: ArrayLike) -> NDArray[np.float64]:
    r"""Return the point closest to ``M >= 3`` planes ``[n, c]`` (unit normals), in least squares.

    Minimises :math:`\sum_i (n_i \cdot x + c_i)^2`, the sum of squared distances to the
    planes: ``x = lstsq(N, -c)``. Rows with NaN (readings not made) are skipped.

    Raises
    ------
    DegenerateConfigurationError
        Fewer than 3 planes, or planes that do not meet in one point (their normals span
        fewer than 3 directions, e.g. the two planes of one camera: they meet in a line).

    Examples
    --------
    >>> triangulate_planes([[1, 0, 0, -1.0], [0, 1, 0, -2.0], [0, 0, 1, -3.0]])
    array([1., 2., 3.])
    """
    P = as_float_array(planes, "planes")
    if P.ndim != 2 or P.shape[1] != 4:
        raise ValueError(f"expected `planes` with shape (M, 4), got {P.shape}")
    P = P[np.all(np.isfinite(P), axis=1)]
    if P.shape[0] < 3:
        raise DegenerateConfigurationError(
            f"{P.shape[0]} plane(s) cannot fix a point (a line at best); a beacon needs readings "
            f"from at least two cameras (three planes)"
        )
    n = P[:, :3] / np.linalg.norm(P[:, :3], axis=1, keepdims=True)
    c = P[:, 3] / np.linalg.norm(P[:, :3], axis=1)
    s = np.linalg.svd(n, compute_uv=False)
    if s[2] <= 1e-6 * s[0]:
        raise DegenerateConfigurationError(
            "the planes meet in a line, not a point (their normals span only two directions): "
            "add a reading from another camera"
        )
    x, *_ = np.linalg.lstsq(n, -c, rcond=None)
    return x


def triangulate_beacons(
    cameras: Sequence[LinearSensorCamera], readings: Sequence[ArrayLike]
) -> NDArray[np.float64]:
    """``(N, 3)`` beacons from the readings ``(N, S_c)`` of each camera (NaN = not seen).

    Examples
    --------
    >>> from labkit.models.linear_sensor import LinearSensor
    >>> sens = (LinearSensor(-45, 0, 1.77, 0.1, 1.77, 1.81),
    ...         LinearSensor(45, 0, 1.77, 0.1, 1.77, 1.81))
    >>> c1 = LinearSensorCamera.from_mount(sens, mount=[-30, 0, -80.0], euler_deg=[0, 20, 0])
    >>> c2 = LinearSensorCamera.from_mount(sens, mount=[30, 0, -80.0], euler_deg=[0, -20, 0])
    >>> u = np.array([[1.0, 2.0, 3.0], [-4.0, 0.5, 10.0]])
    >>> triangulate_beacons([c1, c2], [c1.measure(u), c2.measure(u)]).round(9)
    array([[ 1. ,  2. ,  3. ],
           [-4. ,  0.5, 10. ]])
    """
    cams = list(cameras)
    ys = [as_float_array(r, "readings") for r in readings]
    if len(cams) != len(ys) or not cams:
        raise ValueError(
            f"got {len(cams)} cameras and {len(ys)} reading arrays; pass one per camera"
        )
    N = ys[0].shape[0]
    planes = []
    for cam, y in zip(cams, ys, strict=True):
        if y.shape != (N, cam.n_sensors):
            raise ValueError(f"expected readings with shape ({N}, {cam.n_sensors}), got {y.shape}")
        planes.append(cam.reading_planes(y))
    allp = np.concatenate(planes, axis=1)  # (N, sum S, 4)
    return np.array([triangulate_planes(allp[i]) for i in range(N)]).reshape(N, 3)


# --------------------------------------------------------------------------- study
def simulation_study(
    true: LinearSensorCamera,
    start: LinearSensorCamera,
    points_world: ArrayLike,
    *,
    sigma: float,
    trials: int,
    rng: Any,
    tol: float = 1e-10,
) -> NDArray[np.float64]:
    """Percent error of every intrinsic in ``trials`` calibrations from noisy readings.

    Each trial adds Gaussian noise (``sigma``) to the true camera's readings of the beacons
    and calibrates from ``start`` (intrinsics free, pose held), as in the talk's table of
    "average and max % errors from a set of 5 trials".

    Returns
    -------
    (trials, S, 6) ndarray
        ``100 |estimate - true| / |true|`` per trial, sensor and parameter
        (:data:`~labkit.models.linear_sensor.SENSOR_PARAM_NAMES` order).

    Examples
    --------
    >>> from labkit.models.linear_sensor import LinearSensor
    >>> ideal = LinearSensorCamera((LinearSensor(-45, 0, 1.77, 0.1, 1.77, 1.81),
    ...                             LinearSensor(45, 0, 1.77, 0.1, 1.77, 1.81)))
    >>> true = LinearSensorCamera((LinearSensor(-47.5, 1.5, 1.81, 0.105, 1.76, 1.80),
    ...                            LinearSensor(42, 1.5, 1.74, 0.095, 1.80, 1.84)))
    >>> B = np.array([[x * z, y * z, z] for z in (40.0, 80.0)
    ...               for x, y in ((-.2, -.2), (.2, -.2), (.2, .2), (-.2, .2))])
    >>> e = simulation_study(true, ideal, B, sigma=2.4e-5, trials=5, rng=1)
    >>> e.shape, bool(e[..., 3].mean() > e[..., 5].mean())     # s_z worse than p_z
    ((5, 2, 6), True)
    """
    if not (isinstance(trials, (int, np.integer)) and trials >= 1):
        raise ValueError(f"expected `trials` >= 1, got {trials!r}")
    g = check_rng(rng)
    U = check_points(points_world, 3, name="points_world")
    y0 = true.measure(U)
    truth = true.params.reshape(-1, 6)
    out = np.empty((int(trials), true.n_sensors, 6))
    for k in range(int(trials)):
        y = y0 + g.normal(scale=float(sigma), size=y0.shape)
        res = calibrate_linear_camera(start, U, y, tol=tol)
        est = res.camera.params.reshape(-1, 6)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[k] = 100.0 * np.abs(est - truth) / np.abs(truth)
    return out
