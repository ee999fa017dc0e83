r"""Calibrating a motion-capture system: many linear-sensor cameras and a circular beacon rig.

The talk's calibration software (slides 15-17): the cameras watch a rig - a circle of
beacons - carried through the room; from the readings alone it estimates every camera's
intrinsics and pose, and the rig's pose in every frame ("of no use to us"). Lab 06, part 3.

- :class:`CircularRig`, :class:`MocapSystem` - the rig and the whole system (cameras, rig
  geometry, one rig pose ``T_world_rig`` per frame); :meth:`MocapSystem.measure` gives the
  ``(C, F, K, S)`` readings (camera, frame, beacon, sensor).
- :func:`system_param_names`, :func:`system_from_params`, :func:`system_jacobian` - the
  parameter vector (per camera: 12 intrinsics, rotation increment, mounting point; per
  frame: rotation increment and position of the rig) and the analytic Jacobian.
- :func:`gauge_null_space` - the directions the readings cannot see, predicted from the
  geometry: moving the whole world rigidly (6), and, per camera, moving its origin with its
  sensor positions (3) or turning it about its optical axis with both alphas (1).
  :func:`gauge_names` lists parameters whose fixing removes them.
- :func:`initialize_system` - the talk's initialisation: typical intrinsics, rig state 0 =
  world, camera states from frame 0, rig states from the cameras.
- :func:`calibrate_system` - GLSDC on everything with the gauge fixed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_points, check_positive, check_vector
from labkit.calib.glsdc import GLSDCResult, glsdc
from labkit.calib.linear_sensor import (
    POSE_PARAM_NAMES,
    estimate_linear_camera_pose,
    left_jacobian_so3,
    triangulate_planes,
)
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_rvec, RigidTransform, nearest_rotation, skew
from labkit.models.linear_sensor import SENSOR_PARAM_NAMES, LinearSensorCamera

__all__ = [
    "RIG_PARAM_NAMES",
    "CircularRig",
    "MocapSystem",
    "SystemCalibration",
    "system_param_names",
    "system_params",
    "system_from_params",
    "system_jacobian",
    "system_residuals",
    "gauge_null_space",
    "gauge_names",
    "fit_rigid_transform",
    "initialize_system",
    "calibrate_system",
]

#: Pose parameters of the rig in one frame: rotation increment (radians) and position.
RIG_PARAM_NAMES: tuple[str, ...] = ("rot.x", "rot.y", "rot.z", "t.x", "t.y", "t.z")
_DEG = 180.0 / np.pi


def _compose(a: RigidTransform, b: RigidTransform) -> RigidTransform:
    return RigidTransform(a.R @ b.R, a.R @ b.t + a.t)


@dataclass(frozen=True)
class CircularRig:
    """A circle of ``n_beacons`` beacons, radius ``radius``, in the rig's xy plane.

    Examples
    --------
    >>> CircularRig(10.0, 4).points.round(12)
    array([[ 10.,   0.,   0.],
           [  0.,  10.,   0.],
           [-10.,   0.,   0.],
           [ -0., -10.,   0.]])
    """

    radius: float
    n_beacons: int = 8

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", check_positive(self.radius, name="radius"))
        if not (isinstance(self.n_beacons, (int, np.integer)) and self.n_beacons >= 3):
            raise ValueError(f"expected `n_beacons` >= 3, got {self.n_beacons!r}")

    @property
    def points(self) -> NDArray[np.float64]:
        """``(K, 3)`` beacon positions in the rig frame."""
        th = 2 * np.pi * np.arange(self.n_beacons) / self.n_beacons
        return np.column_stack(
            [self.radius * np.cos(th), self.radius * np.sin(th), np.zeros(self.n_beacons)]
        )


@dataclass(frozen=True)
class MocapSystem:
    """Cameras, the rig's beacons (rig frame) and the rig's pose in each frame.

    Parameters
    ----------
    cameras : sequence of LinearSensorCamera
        All with the same number of sensors ``S``.
    rig_points : (K, 3) array_like
    rig_poses : sequence of RigidTransform
        ``T_world_rig`` per frame.
    """

    cameras: tuple[LinearSensorCamera, ...]
    rig_points: NDArray[np.float64]
    rig_poses: tuple[RigidTransform, ...] = field(default=())

    def __post_init__(self) -> None:
        cams = tuple(self.cameras)
        if not cams or not all(isinstance(c, LinearSensorCamera) for c in cams):
            raise TypeError("expected `cameras` to be a non-empty sequence of LinearSensorCamera")
        if len({c.n_sensors for c in cams}) != 1:
            raise ValueError("all cameras must have the same number of sensors")
        pts = check_points(self.rig_points, 3, name="rig_points", min_n=3)
        pts.setflags(write=False)
        poses = tuple(self.rig_poses)
        if not poses or not all(isinstance(T, RigidTransform) for T in poses):
            raise TypeError("expected `rig_poses` to be a non-empty sequence of RigidTransform")
        object.__setattr__(self, "cameras", cams)
        object.__setattr__(self, "rig_points", pts)
        object.__setattr__(self, "rig_poses", poses)

    @property
    def shape(self) -> tuple[int, int, int, int]:
        """``(C, F, K, S)``: cameras, frames, beacons, sensors per camera."""
        return (
            len(self.cameras),
            len(self.rig_poses),
            self.rig_points.shape[0],
            self.cameras[0].n_sensors,
        )

    def beacons_world(self) -> NDArray[np.float64]:
        """``(F, K, 3)`` the beacons in the world, frame by frame."""
        return np.stack([T.apply(self.rig_points) for T in self.rig_poses])

    def measure(self, *, invalid: str = "raise") -> NDArray[np.float64]:
        """``(C, F, K, S)`` readings of every beacon by every sensor in every frame."""
        C, F, K, S = self.shape
        u = self.beacons_world().reshape(F * K, 3)
        return np.stack([c.measure(u, invalid=invalid).reshape(F, K, S) for c in self.cameras])

    def in_frame_of(self, T_new_world: RigidTransform) -> MocapSystem:
        """Re-express the world by ``T_new_world`` (every reading stays the same)."""
        inv = T_new_world.inverse
        cams = tuple(c.with_pose(_compose(c.T_cam_world, inv)) for c in self.cameras)
        poses = tuple(_compose(T_new_world, T) for T in self.rig_poses)
        return MocapSystem(cams, self.rig_points, poses)


# ----------------------------------------------------------------------- parameters
def system_param_names(system: MocapSystem) -> tuple[str, ...]:
    """``cam0.s1.alpha, ..., cam0.mount.z, ..., rig0.rot.x, ..., rig<F-1>.t.z``.

    Examples
    --------
    >>> from labkit.models.linear_sensor import LinearSensor
    >>> s = LinearSensor(45, 0, 1.77, 0.1, 1.77, 1.81)
    >>> cam = LinearSensorCamera((s, s))
    >>> sys_ = MocapSystem((cam,), CircularRig(5.0).points, (RigidTransform(),))
    >>> names = system_param_names(sys_)
    >>> len(names), names[0], names[12], names[-1]
    (24, 'cam0.s1.alpha', 'cam0.rot.x', 'rig0.t.z')
    """
    C, F, _, _ = system.shape
    out: list[str] = []
    for c, cam in enumerate(system.cameras):
        out += [f"cam{c}.{n}" for n in cam.param_names + POSE_PARAM_NAMES]
    for f in range(F):
        out += [f"rig{f}.{n}" for n in RIG_PARAM_NAMES]
    return tuple(out)


def system_params(system: MocapSystem) -> NDArray[np.float64]:
    """Return the parameter vector of ``system`` about itself (all rotation increments 0)."""
    parts = []
    for cam in system.cameras:
        parts += [cam.params, np.zeros(3), cam.mount]
    for T in system.rig_poses:
        parts += [np.zeros(3), T.t]
    return np.concatenate(parts)


def _n_cam(system: MocapSystem) -> int:
    return 6 * system.shape[3] + 6


def system_from_params(reference: MocapSystem, x: ArrayLike) -> MocapSystem:
    """Return the system of parameters ``x``; rotations are increments on ``reference``'s."""
    C, F, _, S = reference.shape
    nc = _n_cam(reference)
    v = check_vector(x, C * nc + 6 * F, name="x")
    cams = []
    for c, cam in enumerate(reference.cameras):
        xc = v[c * nc : (c + 1) * nc]
        R = R_from_rvec(xc[6 * S : 6 * S + 3]) @ cam.T_cam_world.R
        u0 = xc[6 * S + 3 :]
        cams.append(cam.with_params(xc[: 6 * S]).with_pose(RigidTransform(R, -R @ u0)))
    poses = []
    for f, T in enumerate(reference.rig_poses):
        xf = v[C * nc + 6 * f : C * nc + 6 * f + 6]
        poses.append(RigidTransform(R_from_rvec(xf[:3]) @ T.R, xf[3:]))
    return MocapSystem(tuple(cams), reference.rig_points, tuple(poses))


def system_jacobian(reference: MocapSystem, x: ArrayLike | None = None) -> NDArray[np.float64]:
    """``(C F K S, n)`` derivative of the flattened readings by the parameters at ``x``.

    Rows in :meth:`MocapSystem.measure` order (``reshape(-1)``); ``x`` defaults to
    :func:`system_params` of ``reference``.
    """
    C, F, K, S = reference.shape
    nc = _n_cam(reference)
    v = system_params(reference) if x is None else check_vector(x, C * nc + 6 * F, name="x")
    sysx = system_from_params(reference, v)
    p = sysx.rig_points
    J = np.zeros((C, F, K, S, C * nc + 6 * F))
    for f, T in enumerate(sysx.rig_poses):
        Jlf = left_jacobian_so3(v[C * nc + 6 * f : C * nc + 6 * f + 3])
        Rp = p @ T.R.T  # (K, 3)
        u = Rp + T.t
        du_drot = -np.einsum("kij,jl->kil", np.stack([skew(r) for r in Rp]), Jlf)  # (K,3,3)
        for c, cam in enumerate(sysx.cameras):
            o = c * nc
            Jlc = left_jacobian_so3(v[o + 6 * S : o + 6 * S + 3])
            b = cam.to_camera(u)
            dxi_db = cam.camera_points_jacobian(u)  # (K, S, 3)
            J[c, f, :, :, o : o + 6 * S] = cam.params_jacobian(u)
            db_drot = -np.einsum("kij,jl->kil", np.stack([skew(bb) for bb in b]), Jlc)
            J[c, f, :, :, o + 6 * S : o + 6 * S + 3] = np.einsum("ksi,kij->ksj", dxi_db, db_drot)
            dxi_du = dxi_db @ cam.T_cam_world.R  # (K, S, 3)
            J[c, f, :, :, o + 6 * S + 3 : o + nc] = -dxi_du
            r0 = C * nc + 6 * f
            J[c, f, :, :, r0 : r0 + 3] = np.einsum("ksi,kij->ksj", dxi_du, du_drot)
            J[c, f, :, :, r0 + 3 : r0 + 6] = dxi_du
    return J.reshape(C * F * K * S, -1)


def system_residuals(system: MocapSystem, readings: ArrayLike) -> NDArray[np.float64]:
    """``(C, F, K, S)`` observed minus predicted readings (NaN where nothing was read)."""
    y = _check_system_readings(system, readings)
    return y - system.measure(invalid="nan")


def _check_system_readings(system: MocapSystem, readings: ArrayLike) -> NDArray[np.float64]:
    y = as_float_array(readings, "readings")
    if y.shape != system.shape:
        raise ValueError(
            f"expected `readings` with shape {system.shape} (cameras, frames, beacons, "
            f"sensors), got {y.shape}"
        )
    return y


# ---------------------------------------------------------------------------- gauge
def gauge_null_space(system: MocapSystem) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """Return the predicted unobservable directions at ``system`` (all parameters free).

    Returns
    -------
    basis : (n, 6 + 4 C) ndarray
        One column per direction, in :func:`system_param_names` order (not orthonormal).
    labels : tuple of str
        What each column moves.

    Notes
    -----
    A rigid motion of the whole world (3 translations, 3 rotations) moves cameras and rig
    together. And each camera is only known through its slits and sensors: moving its
    origin by ``v`` (camera axes) while every sensor's ``p_x, s_x`` drop by ``v . e_k`` and
    ``p_z, s_z`` by ``v_z`` changes nothing (3 directions; shifts along a slit do not
    matter), nor does turning the camera about its optical axis while both alphas turn
    back (1 direction).
    """
    C, F, _, S = system.shape
    nc = _n_cam(system)
    n = C * nc + 6 * F
    cols: list[NDArray[np.float64]] = []
    labels: list[str] = []
    E = np.eye(3)
    for j, ax in enumerate("xyz"):
        v = np.zeros(n)
        for c in range(C):
            v[c * nc + 6 * S + 3 + j] = 1.0
        for f in range(F):
            v[C * nc + 6 * f + 3 + j] = 1.0
        cols.append(v)
        labels.append(f"world translation along {ax}")
    for j, ax in enumerate("xyz"):
        v = np.zeros(n)
        for c, cam in enumerate(system.cameras):
            o = c * nc + 6 * S
            v[o : o + 3] = -cam.T_cam_world.R @ E[j]
            v[o + 3 : o + 6] = np.cross(E[j], cam.mount)
        for f, T in enumerate(system.rig_poses):
            o = C * nc + 6 * f
            v[o : o + 3] = E[j]
            v[o + 3 : o + 6] = np.cross(E[j], T.t)
        cols.append(v)
        labels.append(f"world rotation about {ax}")
    for c, cam in enumerate(system.cameras):
        o = c * nc
        for j, ax in enumerate("xyz"):
            v = np.zeros(n)
            v[o + 6 * S + 3 : o + 6 * S + 6] = cam.T_cam_world.R.T @ E[j]
            for k, s in enumerate(cam.sensors):
                ex = float(s.axis @ E[j])
                ez = float(E[j][2])
                base = o + 6 * k
                v[base + SENSOR_PARAM_NAMES.index("s_x")] = -ex
                v[base + SENSOR_PARAM_NAMES.index("p_x")] = -ex
                v[base + SENSOR_PARAM_NAMES.index("s_z")] = -ez
                v[base + SENSOR_PARAM_NAMES.index("p_z")] = -ez
            cols.append(v)
            labels.append(f"cam{c}: origin along its {ax} axis, sensor positions following")
        v = np.zeros(n)
        v[o + 6 * S + 2] = -1.0  # rot.z (camera axes), radians
        for k in range(S):
            v[o + 6 * k + SENSOR_PARAM_NAMES.index("alpha")] = -_DEG
        cols.append(v)
        labels.append(f"cam{c}: turn about its optical axis, every alpha turning back")
    return np.column_stack(cols), tuple(labels)


def gauge_names(system: MocapSystem, *, anchor: str = "rig") -> tuple[str, ...]:
    """Parameters whose fixing removes every predicted null direction.

    Parameters
    ----------
    anchor : {"rig", "camera"}
        Fix the rig's pose in frame 0 (the talk's "initial rig state is zero") or camera
        0's pose; in both cases also, per camera, ``s1.alpha, s1.p_x, s2.p_x, s1.p_z``
        (the camera frame is defined by its sensors).

    Examples
    --------
    >>> from labkit.models.linear_sensor import LinearSensor
    >>> s = LinearSensor(45, 0, 1.77, 0.1, 1.77, 1.81)
    >>> cam = LinearSensorCamera((s, s))
    >>> sys_ = MocapSystem((cam,), CircularRig(5.0).points, (RigidTransform(),))
    >>> gauge_names(sys_)[:2], len(gauge_names(sys_))
    (('rig0.rot.x', 'rig0.rot.y'), 10)
    """
    C, F, _, S = system.shape
    if anchor == "rig":
        out = [f"rig0.{n}" for n in RIG_PARAM_NAMES]
    elif anchor == "camera":
        out = [f"cam0.{n}" for n in POSE_PARAM_NAMES]
    else:
        raise ValueError(f"expected `anchor` 'rig' or 'camera', got {anchor!r}")
    inner = ["s1.alpha", "s1.p_x", "s1.p_z"] + (["s2.p_x"] if S >= 2 else [])
    for c in range(C):
        out += [f"cam{c}.{n}" for n in inner]
    return tuple(out)


def _restricted_null(basis: NDArray[np.float64], free_idx: NDArray[np.int_]) -> NDArray[np.float64]:
    """Null directions with zero change on the fixed parameters, in the free coordinates."""
    n = basis.shape[0]
    fixed = np.setdiff1d(np.arange(n), free_idx)
    if fixed.size == 0:
        return basis
    Bf = basis[fixed]
    _, s, Vt = np.linalg.svd(Bf)
    rank = int(np.sum(s > 1e-10 * max(s.max(initial=0.0), 1.0)))
    coeffs = Vt[rank:].T
    return (basis @ coeffs)[free_idx]


# ---------------------------------------------------------------------- initialise
def fit_rigid_transform(points_from: ArrayLike, points_to: ArrayLike) -> RigidTransform:
    """``T`` minimising ``sum ||T(a_i) - b_i||^2`` (Kabsch / Umeyama without scale).

    Examples
    --------
    >>> a = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> T = RigidTransform.from_rvec_tvec([0.1, 0.2, 0.3], [1.0, 2.0, 3.0])
    >>> bool(np.allclose(fit_rigid_transform(a, T.apply(a)).as_matrix(), T.as_matrix()))
    True
    """
    A = check_points(points_from, 3, name="points_from", min_n=3)
    B = check_points(points_to, 3, name="points_to", min_n=3)
    if A.shape != B.shape:
        raise ValueError(f"expected two point sets of the same shape, got {A.shape} and {B.shape}")
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    R = nearest_rotation((B - cb).T @ (A - ca))
    return RigidTransform(R, cb - R @ ca)


def initialize_system(
    typical: LinearSensorCamera | Sequence[LinearSensorCamera],
    rig_points: ArrayLike,
    readings: ArrayLike,
) -> MocapSystem:
    """Initialise the system from the readings alone, as the talk does (slide 16).

    1. Load typical intrinsics for every camera; 2. assume the initial rig state is zero
    (``T_world_rig[0]`` = identity: the world *is* the rig in frame 0); 3. estimate each
    camera's state from its frame-0 readings (:func:`estimate_linear_camera_pose`);
    4. estimate the rig states from the camera states (each beacon triangulated from all
    cameras' planes, then :func:`fit_rigid_transform`).

    Parameters
    ----------
    typical : LinearSensorCamera or sequence of them
        Typical intrinsics (one camera for all, or one per camera); poses ignored.
    rig_points : (K, 3) array_like
    readings : (C, F, K, S) array_like
        NaN where a beacon was not read. Frame 0 must be read by every camera.

    Returns
    -------
    MocapSystem
    """
    pts = check_points(rig_points, 3, name="rig_points", min_n=3)
    y = as_float_array(readings, "readings")
    if y.ndim != 4 or y.shape[2] != pts.shape[0]:
        raise ValueError(f"expected `readings` with shape (C, F, {pts.shape[0]}, S), got {y.shape}")
    C, F, K, S = y.shape
    typ = [typical] * C if isinstance(typical, LinearSensorCamera) else list(typical)
    if len(typ) != C:
        raise ValueError(f"expected 1 or {C} typical cameras, got {len(typ)}")
    cams = []
    for c in range(C):
        seen = np.all(np.isfinite(y[c, 0]), axis=1)
        if seen.sum() < 4:
            raise DegenerateConfigurationError(
                f"camera {c} reads only {int(seen.sum())} beacons in frame 0; every camera needs "
                f"at least 4 of them to find its pose (rig state 0 defines the world)"
            )
        T = estimate_linear_camera_pose(typ[c], pts[seen], y[c, 0][seen])
        cams.append(typ[c].with_pose(T))
    poses = [RigidTransform()]
    for f in range(1, F):
        u, idx = [], []
        for k in range(K):
            planes = np.concatenate([cams[c].reading_planes(y[c, f, k][None])[0] for c in range(C)])
            try:
                u.append(triangulate_planes(planes))
                idx.append(k)
            except DegenerateConfigurationError:
                continue
        if len(idx) < 3:
            raise DegenerateConfigurationError(
                f"frame {f}: only {len(idx)} beacons are read by two cameras; the rig's pose "
                f"needs 3"
            )
        poses.append(fit_rigid_transform(pts[idx], np.array(u)))
    return MocapSystem(tuple(cams), pts, tuple(poses))


# ------------------------------------------------------------------------ calibrate
@dataclass(frozen=True, repr=False)
class SystemCalibration:
    """Result of :func:`calibrate_system` (labkit's result contract, several cameras).

    Attributes
    ----------
    system : MocapSystem
        Calibrated cameras and rig poses (in the gauge that was fixed).
    residuals : list of (F K, S) ndarray
        Observed minus predicted readings, one array per camera (NaN where unread).
    rms : float
        ``sqrt(mean ||e_i||^2)`` over every (camera, frame, beacon) read.
    param_names, params : tuple of str, (n,) ndarray
        The free parameters and their values.
    covariance : (n, n) ndarray
    std : dict of str to float
    fixed : tuple of str
        The parameters held (the gauge and any others).
    poses : list of RigidTransform
        ``T_cam_world`` per camera.
    fit : GLSDCResult
    """

    system: MocapSystem
    residuals: list[NDArray[np.float64]]
    rms: float
    param_names: tuple[str, ...]
    params: NDArray[np.float64]
    covariance: NDArray[np.float64]
    std: dict[str, float]
    fixed: tuple[str, ...]
    poses: list[RigidTransform]
    fit: GLSDCResult

    @property
    def camera(self) -> LinearSensorCamera:
        """Camera 0 (``cameras`` has them all)."""
        return self.system.cameras[0]

    @property
    def cameras(self) -> tuple[LinearSensorCamera, ...]:
        """All calibrated cameras."""
        return self.system.cameras

    @property
    def rig_poses(self) -> tuple[RigidTransform, ...]:
        """``T_world_rig`` per frame."""
        return self.system.rig_poses

    def __repr__(self) -> str:
        C, F, K, S = self.system.shape
        return (
            f"SystemCalibration(cameras={C}, frames={F}, beacons={K}, "
            f"n_params={len(self.param_names)}, rms={self.rms:.3g}, "
            f"iterations={self.fit.iterations}, converged={self.fit.converged})"
        )


def calibrate_system(
    start: MocapSystem,
    readings: ArrayLike,
    *,
    anchor: str | None = "rig",
    fixed: Sequence[str] = (),
    intrinsics: bool = True,
    sigma: float | None = None,
    tol: float = 1e-10,
    max_iter: int = 100,
) -> SystemCalibration:
    r"""Calibrate every camera (intrinsics and pose) and every rig pose by GLSDC.

    Parameters
    ----------
    start : MocapSystem
        Initial guess (:func:`initialize_system`); fixed parameters keep its values.
    readings : (C, F, K, S) array_like
        NaN where a beacon was not read.
    anchor : {"rig", "camera", None}, keyword-only
        Which gauge to fix (:func:`gauge_names`); ``None`` fixes only ``fixed``.
    fixed : sequence of str, keyword-only
        Further parameters to hold (:func:`system_param_names`).
    intrinsics : bool, keyword-only
        ``False`` holds every camera's intrinsics (poses only).
    sigma : float, keyword-only
        Reading noise, for an absolute covariance.
    tol, max_iter
        See :func:`labkit.calib.glsdc.glsdc`.

    Returns
    -------
    SystemCalibration

    Raises
    ------
    DegenerateConfigurationError
        When the free parameters still contain an unobservable direction (the message
        names them), e.g. ``anchor=None`` with nothing fixed.

    Notes
    -----
    Each correction is :math:`\Delta x = (H^\top W H)^{-1} H^\top W \Delta y` (slide 17 of
    the talk prints :math:`(H^\top W H)^{-1} W H^\top \Delta y`, whose factors do not even
    multiply: :math:`W` is :math:`m \times m`, :math:`(H^\top W H)^{-1}` is
    :math:`n \times n`).
    """
    y = _check_system_readings(start, readings)
    names = system_param_names(start)
    C, F, K, S = start.shape
    hold = list(gauge_names(start, anchor=anchor)) if anchor is not None else []
    hold += list(fixed)
    if not intrinsics:
        hold += [f"cam{c}.{n}" for c, cam in enumerate(start.cameras) for n in cam.param_names]
    unknown = sorted(set(hold) - set(names))
    if unknown:
        raise ValueError(f"unknown parameter name(s) {unknown}; see system_param_names()")
    hold_set = set(hold)
    free_idx = np.array([i for i, n in enumerate(names) if n not in hold_set], dtype=int)
    basis, labels = gauge_null_space(start)
    rest = _restricted_null(basis, free_idx)
    if rest.shape[1] > 0:
        raise DegenerateConfigurationError(
            f"{rest.shape[1]} direction(s) of the free parameters are unobservable (the "
            f"Jacobian's null space): moves of {', '.join(labels[:6])} and per camera its "
            f"origin and roll about the optical axis; fix a gauge, e.g. anchor='rig' "
            f"(gauge_names lists the parameters)"
        )
    x0 = system_params(start)
    mask = np.isfinite(y).reshape(-1)
    yv = y.reshape(-1)[mask]
    if yv.size <= free_idx.size:
        raise DegenerateConfigurationError(
            f"{yv.size} readings for {free_idx.size} free parameters; add frames or cameras"
        )

    def full(xf: NDArray[np.float64]) -> NDArray[np.float64]:
        xa = x0.copy()
        xa[free_idx] = xf
        return xa

    def residual(xf: NDArray[np.float64]) -> NDArray[np.float64]:
        pred = system_from_params(start, full(xf)).measure(invalid="nan").reshape(-1)[mask]
        return yv - pred  # observed - predicted (labkit.calib.glsdc's dy = y - f(x))

    def jacobian(xf: NDArray[np.float64]) -> NDArray[np.float64]:
        return system_jacobian(start, full(xf))[mask][:, free_idx]

    fit = glsdc(
        residual,
        x0[free_idx],
        jacobian=jacobian,
        weights=None if sigma is None else np.full(yv.size, 1.0 / float(sigma) ** 2),
        tol=tol,
        max_iter=max_iter,
        absolute_sigma=sigma is not None,
    )
    est = system_from_params(start, full(fit.x))
    res = system_residuals(est, y)
    e2 = np.nansum(res**2, axis=3)
    seen = np.any(np.isfinite(res), axis=3)
    pnames = tuple(names[i] for i in free_idx)
    return SystemCalibration(
        system=est,
        residuals=[res[c].reshape(F * K, S) for c in range(C)],
        rms=float(np.sqrt(np.mean(e2[seen]))),
        param_names=pnames,
        params=fit.x.copy(),
        covariance=fit.covariance,
        std={n: float(s) for n, s in zip(pnames, fit.std, strict=True)},
        fixed=tuple(names[i] for i in range(len(names)) if names[i] in hold_set),
        poses=[c.T_cam_world for c in est.cameras],
        fit=fit,
    )
