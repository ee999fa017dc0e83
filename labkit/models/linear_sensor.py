r"""Linear (1-D) sensors behind a slit, and a motion-capture camera made of two of them.

A motion-capture camera of the PhaseSpace kind has no image: it has two *linear* sensors
(rows of pixels), each behind its own slit (a cylindrical lens, in the model a pinhole
stretched into a line). A beacon (an LED) lights up one spot on each sensor, so each sensor
reads one number :math:`\xi` per beacon, and a camera two. Lab 06.

- :class:`LinearSensor` - one sensor and its slit: the six intrinsics of the PhaseSpace
  calibration talk (:data:`SENSOR_PARAM_NAMES`), :meth:`~LinearSensor.measure` (the reading
  of points in the camera frame), the point and parameter Jacobians, and
  :meth:`~LinearSensor.reading_plane` (all points giving one reading form a plane).
- :class:`LinearSensorCamera` - sensors sharing a camera frame, with the camera's pose
  ``T_cam_world`` (or mounting point and Euler angles, as in the talk).

The projection is written out in :class:`LinearSensor`'s docstring and in
``docs/conventions.md`` (section "Linear sensors").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_points, check_vector
from labkit.geometry import R_from_euler, RigidTransform
from labkit.models._scalars import check_invalid_mode, raise_or_nan, real

__all__ = [
    "SENSOR_PARAM_NAMES",
    "LinearSensor",
    "LinearSensorCamera",
    "planes_to_world",
]

#: The six intrinsics of one sensor, in the order of :attr:`LinearSensor.params`.
SENSOR_PARAM_NAMES: tuple[str, ...] = ("alpha", "beta", "s_x", "s_z", "p_x", "p_z")

_DEG = np.pi / 180.0


@dataclass(frozen=True)
class LinearSensor:
    r"""One linear sensor behind a slit, in the camera frame (x right, y down, z forward).

    Parameters
    ----------
    alpha : float
        :math:`\alpha`, degrees: angle of the sensor's axis from the camera's x axis
        ("horizontal") in the ideal plane (the plane perpendicular to the optical axis z).
        The sensor axis is :math:`e = (\cos\alpha, \sin\alpha, 0)`; the slit runs along
        :math:`e_\perp = (-\sin\alpha, \cos\alpha, 0)`.
    beta : float
        :math:`\beta`, degrees: tilt of the sensor out of the ideal plane (towards +z),
        a rotation about the slit direction.
    s_x, s_z : float
        :math:`s_{x'}`, :math:`s_z`: the sensor centre :math:`S = s_{x'} e + s_z e_z`
        (distance from the mount along the sensor axis, and depth). Length unit of the
        points (inches in the talk).
    p_x, p_z : float
        :math:`p_{x'}`, :math:`p_z`: the slit ("pinhole") :math:`P = p_{x'} e + p_z e_z`.

    Notes
    -----
    **The projection, derived.** The slit is a line through :math:`P` along :math:`e_\perp`,
    so moving a point along :math:`e_\perp` changes nothing: everything happens in the
    sensor's *section*, the plane spanned by :math:`e` and :math:`e_z`, where a camera-frame
    point :math:`b` has coordinates :math:`(b_{x'}, b_z) = (b \cdot e, b \cdot e_z)`. There,

    - the slit is the point :math:`P = (p_{x'}, p_z)`;
    - the sensor is the line :math:`S + \xi d`, :math:`S = (s_{x'}, s_z)`,
      :math:`d = (\cos\beta, \sin\beta)`, and the reading :math:`\xi` is the signed
      distance from the sensor centre along :math:`d`;
    - the ray from the beacon through the slit is :math:`P - t\,g`, :math:`t > 0`, with
      :math:`g = (g_x, g_z) = (b_{x'} - p_{x'},\ b_z - p_z)`.

    Where the ray meets the sensor, :math:`S + \xi d = P - t g`, i.e.
    :math:`\xi d + t g = P - S = (\delta, f)`: two linear equations in :math:`\xi, t`.
    With the intermediate values of the talk, the four equations are

    .. math::

        b_0 = R\,(u - u_0), \qquad f = p_z - s_z, \qquad \delta = p_{x'} - s_{x'},

        \xi = \frac{\delta\, g_z - f\, g_x}{g_z \cos\beta - g_x \sin\beta},
        \qquad g_x = b_0 \cdot e - p_{x'},\quad g_z = b_0 \cdot e_z - p_z

    (Cramer's rule), where :math:`u` is the beacon and :math:`u_0` the mounting point in the
    world and :math:`R = R_{cam,world}` the camera's rotation (:class:`LinearSensorCamera`).
    For :math:`\beta = 0` it is the pinhole law :math:`\xi = \delta - f\, g_x / g_z`: a
    pinhole camera at :math:`P` with focal length :math:`f`, its (inverted) image projected
    onto the sensor axis. :math:`f` and :math:`\delta` are what the readings depend on most;
    :math:`p_z` and :math:`p_{x'}` separately enter only through the beacon's position
    relative to the slit, a small perspective effect (lab 06, section 4).

    A point is *valid* when it lies beyond the slit and the ray meets the sensor in front
    of it: :math:`g_z > 0` and :math:`D = g_z\cos\beta - g_x \sin\beta > 0`.

    Reference: the PhaseSpace calibration talk of Soto & Sunberg, "PhaseSpace Optical
    Navigation Development & Multi-UAV Closed-Loop Control Demonstration", Texas A&M
    University, 2009 (slides 7-8; the equations themselves are not in the text version).

    Examples
    --------
    >>> s = LinearSensor(alpha=45.0, beta=0.0, s_x=1.77, s_z=0.1, p_x=1.77, p_z=1.81)
    >>> round(s.f, 12), round(s.delta, 12)
    (1.71, 0.0)
    >>> b = s.pinhole + [0.0, 0.0, 50.0]           # straight ahead of the slit
    >>> s.measure([b])
    array([0.])
    >>> s.measure([s.pinhole + 50.0 * np.array([*s.axis[:2] * 0.1, 1.0])]).round(6)
    array([-0.171])
    """

    alpha: float
    beta: float
    s_x: float
    s_z: float
    p_x: float
    p_z: float

    PARAM_NAMES: ClassVar[tuple[str, ...]] = SENSOR_PARAM_NAMES

    def __post_init__(self) -> None:
        for name in SENSOR_PARAM_NAMES:
            object.__setattr__(self, name, real(getattr(self, name), name=name))
        if abs(self.beta) >= 80.0:
            raise ValueError(
                f"expected |beta| < 80 degrees (a sensor nearly along the optical axis "
                f"reads nothing useful), got {self.beta!r}"
            )
        if self.p_z <= self.s_z:
            raise ValueError(
                f"expected the slit in front of the sensor, p_z > s_z (f = p_z - s_z > 0), "
                f"got p_z = {self.p_z!r}, s_z = {self.s_z!r} (inside a calibration loop: the "
                "parameters ran away; check the step's sign, dy = measured - modelled and "
                "x = x + dx)"
            )

    # ------------------------------------------------------------------ parameters
    @property
    def params(self) -> NDArray[np.float64]:
        """``(6,)`` ``[alpha, beta, s_x, s_z, p_x, p_z]`` (degrees, length)."""
        return np.array([getattr(self, n) for n in SENSOR_PARAM_NAMES])

    @classmethod
    def from_params(cls, params: ArrayLike) -> LinearSensor:
        """Build from ``[alpha, beta, s_x, s_z, p_x, p_z]`` (see :attr:`params`).

        Examples
        --------
        >>> LinearSensor.from_params([45, 0, 1.77, 0.1, 1.77, 1.81]).f
        1.71
        """
        v = check_vector(params, 6, name="params")
        return cls(*(float(x) for x in v))

    def replace(self, **changes: float) -> LinearSensor:
        """Return a copy with some parameters changed, e.g. ``sensor.replace(beta=1.0)``."""
        return dataclasses.replace(self, **changes)

    @property
    def f(self) -> float:
        """Focal length ``f = p_z - s_z`` (slit-to-sensor distance along the optical axis)."""
        return self.p_z - self.s_z

    @property
    def delta(self) -> float:
        """Offset ``delta = p_x - s_x`` of the slit from the sensor centre along the axis."""
        return self.p_x - self.s_x

    @property
    def axis(self) -> NDArray[np.float64]:
        """``(3,)`` unit sensor axis ``e = (cos alpha, sin alpha, 0)`` in the camera frame."""
        a = self.alpha * _DEG
        return np.array([np.cos(a), np.sin(a), 0.0])

    @property
    def slit(self) -> NDArray[np.float64]:
        """``(3,)`` unit direction of the slit, ``(-sin alpha, cos alpha, 0)``."""
        a = self.alpha * _DEG
        return np.array([-np.sin(a), np.cos(a), 0.0])

    @property
    def direction(self) -> NDArray[np.float64]:
        """``(3,)`` unit direction ``d`` of increasing readings along the (tilted) sensor."""
        b = self.beta * _DEG
        return np.cos(b) * self.axis + np.array([0.0, 0.0, np.sin(b)])

    @property
    def pinhole(self) -> NDArray[np.float64]:
        """``(3,)`` the slit's point ``P = p_x e + p_z e_z`` in the camera frame."""
        return self.p_x * self.axis + np.array([0.0, 0.0, self.p_z])

    @property
    def centre(self) -> NDArray[np.float64]:
        """``(3,)`` the sensor centre ``S = s_x e + s_z e_z`` in the camera frame."""
        return self.s_x * self.axis + np.array([0.0, 0.0, self.s_z])

    # ------------------------------------------------------------------- geometry
    def section(self, points_cam: ArrayLike) -> NDArray[np.float64]:
        """``(N, 2)`` coordinates ``(b . e, b_z)`` of camera-frame points in the section.

        Examples
        --------
        >>> LinearSensor(90.0, 0.0, 0.0, 0.0, 0.0, 1.0).section([[3.0, 2.0, 5.0]]).round(12)
        array([[2., 5.]])
        """
        b = check_points(points_cam, 3, name="points_cam")
        return np.column_stack([b @ self.axis, b[:, 2]])

    def sensor_point(self, xi: ArrayLike) -> NDArray[np.float64]:
        """``(N, 3)`` camera-frame point of the sensor at reading ``xi``: ``S + xi d``."""
        x = as_float_array(xi, "xi").reshape(-1)
        return self.centre + x[:, None] * self.direction

    def _parts(
        self, points_cam: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        b = check_points(points_cam, 3, name="points_cam")
        gx = b @ self.axis - self.p_x
        gz = b[:, 2] - self.p_z
        return b, gx, gz

    def measure(self, points_cam: ArrayLike, *, invalid: str = "raise") -> NDArray[np.float64]:
        r"""Return the readings :math:`\xi` of camera-frame points, ``(N,)``.

        Parameters
        ----------
        points_cam : (N, 3) array_like
            Beacons in the camera frame.
        invalid : {"raise", "nan"}, keyword-only
            What to do with points not beyond the slit (:math:`g_z \le 0`) or whose ray
            misses the sensor's front (:math:`D \le 0`).

        Returns
        -------
        (N,) ndarray of float64
            In the length unit of the parameters, along :attr:`direction` from the centre.
        """
        mode = check_invalid_mode(invalid)
        _, gx, gz = self._parts(points_cam)
        cb, sb = np.cos(self.beta * _DEG), np.sin(self.beta * _DEG)
        D = gz * cb - gx * sb
        bad = (gz <= 0) | (D <= 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            xi = (self.delta * gz - self.f * gx) / D
        return raise_or_nan(
            xi,
            bad,
            mode,
            "are not in front of the sensor's slit (g_z <= 0 or the ray misses the sensor)",
            "only beacons beyond the slit (b_z > p_z) can be read; inside a calibration "
            "loop it means the parameters ran away: check the step's sign, dy = measured - "
            "modelled and x = x + dx",
        )

    def measure_jacobian(self, points_cam: ArrayLike) -> NDArray[np.float64]:
        r"""``(N, 3)`` derivative :math:`\partial\xi/\partial b` of the reading by the point.

        Notes
        -----
        :math:`\partial\xi/\partial b = \big((\xi\sin\beta - f)\,e
        + (\delta - \xi\cos\beta)\,e_z\big) / D`. It is normal to the plane of equal
        reading (:meth:`reading_plane`).
        """
        _, gx, gz = self._parts(points_cam)
        cb, sb = np.cos(self.beta * _DEG), np.sin(self.beta * _DEG)
        D = gz * cb - gx * sb
        xi = (self.delta * gz - self.f * gx) / D
        ca = ((xi * sb - self.f) / D)[:, None]
        cz = ((self.delta - xi * cb) / D)[:, None]
        return ca * self.axis + cz * np.array([0.0, 0.0, 1.0])

    def params_jacobian(self, points_cam: ArrayLike) -> NDArray[np.float64]:
        r"""``(N, 6)`` derivative of the readings by ``[alpha, beta, s_x, s_z, p_x, p_z]``.

        Angles per degree, lengths per length unit (the units of :attr:`params`).

        Notes
        -----
        With :math:`N = \delta g_z - f g_x`, :math:`D = g_z\cos\beta - g_x\sin\beta`,
        :math:`\xi = N/D` and :math:`\partial\xi = (\partial N - \xi\,\partial D)/D`:

        .. math::

            \frac{\partial\xi}{\partial\alpha} = \frac{(\xi\sin\beta - f)\,b_{y'}}{D},\quad
            \frac{\partial\xi}{\partial\beta} = \frac{\xi\,(g_z\sin\beta + g_x\cos\beta)}{D},
            \quad \frac{\partial\xi}{\partial s_{x'}} = -\frac{g_z}{D},\quad
            \frac{\partial\xi}{\partial s_z} = \frac{g_x}{D},

            \frac{\partial\xi}{\partial p_{x'}} = \frac{g_z + f - \xi\sin\beta}{D},\quad
            \frac{\partial\xi}{\partial p_z} = \frac{\xi\cos\beta - \delta - g_x}{D},

        with :math:`b_{y'} = b \cdot e_\perp` (angles in radians here; the columns for
        :math:`\alpha, \beta` are multiplied by :math:`\pi/180`).

        Examples
        --------
        >>> s = LinearSensor(45.0, 1.0, 1.77, 0.1, 1.77, 1.81)
        >>> s.params_jacobian([[5.0, -3.0, 60.0]]).shape
        (1, 6)
        """
        b, gx, gz = self._parts(points_cam)
        cb, sb = np.cos(self.beta * _DEG), np.sin(self.beta * _DEG)
        D = gz * cb - gx * sb
        xi = (self.delta * gz - self.f * gx) / D
        by = b @ self.slit
        J = np.empty((b.shape[0], 6))
        J[:, 0] = (xi * sb - self.f) * by / D * _DEG
        J[:, 1] = xi * (gz * sb + gx * cb) / D * _DEG
        J[:, 2] = -gz / D
        J[:, 3] = gx / D
        J[:, 4] = (gz + self.f - xi * sb) / D
        J[:, 5] = (xi * cb - self.delta - gx) / D
        return J

    def reading_plane(self, xi: ArrayLike) -> NDArray[np.float64]:
        r"""``(N, 4)`` planes ``[n, c]`` (camera frame) of all points that read ``xi``.

        A point :math:`x` reads :math:`\xi` exactly when :math:`n \cdot x + c = 0`: the plane
        through the slit line and the sensor point :math:`S + \xi d`. The normal is a unit
        vector pointing towards *larger* readings (the direction of
        :meth:`measure_jacobian`), so :math:`n \cdot x + c > 0` for points reading more.

        Notes
        -----
        :math:`n \propto (\xi\sin\beta - f)\,e + (\delta - \xi\cos\beta)\,e_z`
        (:math:`= e_\perp \times (S + \xi d - P)`), :math:`c = -n \cdot P`.

        Examples
        --------
        >>> s = LinearSensor(45.0, 1.0, 1.77, 0.1, 1.75, 1.81)
        >>> b = np.array([[4.0, -2.0, 50.0]])
        >>> plane = s.reading_plane(s.measure(b))
        >>> abs(float(plane[0, :3] @ b[0] + plane[0, 3])) < 1e-12
        True
        """
        x = as_float_array(xi, "xi").reshape(-1)
        if not np.all(np.isfinite(x)):
            raise ValueError("expected finite readings `xi`")
        cb, sb = np.cos(self.beta * _DEG), np.sin(self.beta * _DEG)
        ca = x * sb - self.f
        cz = self.delta - x * cb
        n = ca[:, None] * self.axis + cz[:, None] * np.array([0.0, 0.0, 1.0])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        return np.column_stack([n, -(n @ self.pinhole)])


def planes_to_world(planes_cam: ArrayLike, T_cam_world: RigidTransform) -> NDArray[np.float64]:
    r"""Express ``(N, 4)`` planes ``[n, c]`` given in the camera frame in the world frame.

    A world point :math:`x` is on the plane when :math:`n \cdot (R x + t) + c = 0`, so the
    world plane is :math:`[R^\top n,\ n \cdot t + c]` (the normal stays a unit vector).

    Examples
    --------
    >>> T = RigidTransform(np.eye(3), [0.0, 0.0, -2.0])
    >>> planes_to_world([[0.0, 0.0, 1.0, -5.0]], T)      # z_cam = 5  <=>  z_world = 7
    array([[ 0.,  0.,  1., -7.]])
    """
    P = as_float_array(planes_cam, "planes_cam")
    if P.ndim == 1:
        P = P[None, :]
    if P.ndim != 2 or P.shape[1] != 4:
        raise ValueError(f"expected `planes_cam` with shape (N, 4), got {P.shape}")
    n = P[:, :3]
    return np.column_stack([n @ T_cam_world.R, n @ T_cam_world.t + P[:, 3]])


@dataclass(frozen=True)
class LinearSensorCamera:
    r"""Linear sensors sharing one camera frame, and the camera's pose in the world.

    Parameters
    ----------
    sensors : sequence of LinearSensor
        Usually two, at :math:`\alpha \approx \mp 45^\circ` (PhaseSpace).
    T_cam_world : RigidTransform, optional
        Maps world points into the camera frame, :math:`b_0 = R (u - u_0) = R u + t` with
        :math:`t = -R u_0`. Identity by default.

    Examples
    --------
    >>> s1 = LinearSensor(-45.0, 0.0, 1.77, 0.1, 1.77, 1.81)
    >>> s2 = LinearSensor(45.0, 0.0, 1.77, 0.1, 1.77, 1.81)
    >>> cam = LinearSensorCamera.from_mount((s1, s2), mount=[0, 0, -60.0], euler_deg=[0, 0, 0])
    >>> cam.measure([[0.0, 0.0, 0.0]]).round(6)
    array([[0.052014, 0.052014]])
    >>> cam.param_names[:3]
    ('s1.alpha', 's1.beta', 's1.s_x')
    """

    sensors: tuple[LinearSensor, ...]
    T_cam_world: RigidTransform = field(default_factory=RigidTransform.identity)

    EULER_SEQ: ClassVar[str] = "xyz"

    def __post_init__(self) -> None:
        sensors = tuple(self.sensors)
        if not sensors or not all(isinstance(s, LinearSensor) for s in sensors):
            raise TypeError("expected `sensors` to be a non-empty sequence of LinearSensor")
        if not isinstance(self.T_cam_world, RigidTransform):
            raise TypeError(
                f"expected `T_cam_world` to be a RigidTransform, got "
                f"{type(self.T_cam_world).__name__}"
            )
        object.__setattr__(self, "sensors", sensors)

    @classmethod
    def from_mount(
        cls,
        sensors: Sequence[LinearSensor],
        *,
        mount: ArrayLike,
        euler_deg: ArrayLike,
        seq: str = "xyz",
    ) -> LinearSensorCamera:
        r"""Build from the mounting point :math:`u_0` and Euler angles, as in the talk.

        :math:`R = R_{cam,world}` is ``R_from_euler(seq, euler_deg, degrees=True)`` and
        :math:`b_0 = R (u - u_0)`.
        """
        R = R_from_euler(seq, euler_deg, degrees=True)
        u0 = check_vector(mount, 3, name="mount")
        return cls(tuple(sensors), RigidTransform(R, -R @ u0))

    @property
    def n_sensors(self) -> int:
        """Number of sensors (readings per beacon)."""
        return len(self.sensors)

    @property
    def mount(self) -> NDArray[np.float64]:
        """``(3,)`` the mounting point :math:`u_0` (camera-frame origin) in the world."""
        return -self.T_cam_world.R.T @ self.T_cam_world.t

    @property
    def param_names(self) -> tuple[str, ...]:
        """``s1.alpha, ..., s2.p_z``: the intrinsics, sensor by sensor."""
        return tuple(f"s{k + 1}.{n}" for k in range(len(self.sensors)) for n in SENSOR_PARAM_NAMES)

    @property
    def params(self) -> NDArray[np.float64]:
        """``(6 S,)`` the intrinsics of all sensors, in :attr:`param_names` order."""
        return np.concatenate([s.params for s in self.sensors])

    def with_params(self, params: ArrayLike) -> LinearSensorCamera:
        """Return a copy with new intrinsics (``(6 S,)``, :attr:`param_names` order), same pose."""
        v = check_vector(params, 6 * len(self.sensors), name="params")
        sensors = tuple(
            LinearSensor.from_params(v[6 * k : 6 * k + 6]) for k in range(len(self.sensors))
        )
        return LinearSensorCamera(sensors, self.T_cam_world)

    def with_pose(self, T_cam_world: RigidTransform) -> LinearSensorCamera:
        """Return a copy with another pose."""
        return LinearSensorCamera(self.sensors, T_cam_world)

    def to_camera(self, points_world: ArrayLike) -> NDArray[np.float64]:
        """``(N, 3)`` world points in the camera frame, :math:`b_0 = R u + t`."""
        return self.T_cam_world.apply(check_points(points_world, 3, name="points_world"))

    def measure(self, points_world: ArrayLike, *, invalid: str = "raise") -> NDArray[np.float64]:
        """``(N, S)`` readings of world points, one column per sensor."""
        b = self.to_camera(points_world)
        return np.column_stack([s.measure(b, invalid=invalid) for s in self.sensors])

    def params_jacobian(self, points_world: ArrayLike) -> NDArray[np.float64]:
        """``(N, S, 6 S)`` derivative of the readings by the intrinsics (block diagonal)."""
        b = self.to_camera(points_world)
        S = len(self.sensors)
        J = np.zeros((b.shape[0], S, 6 * S))
        for k, s in enumerate(self.sensors):
            J[:, k, 6 * k : 6 * k + 6] = s.params_jacobian(b)
        return J

    def points_jacobian(self, points_world: ArrayLike) -> NDArray[np.float64]:
        """``(N, S, 3)`` derivative of the readings by the world point."""
        b = self.to_camera(points_world)
        return np.stack([s.measure_jacobian(b) @ self.T_cam_world.R for s in self.sensors], axis=1)

    def camera_points_jacobian(self, points_world: ArrayLike) -> NDArray[np.float64]:
        """``(N, S, 3)`` derivative of the readings by the camera-frame point ``b_0``."""
        b = self.to_camera(points_world)
        return np.stack([s.measure_jacobian(b) for s in self.sensors], axis=1)

    def reading_planes(self, readings: ArrayLike) -> NDArray[np.float64]:
        """``(N, S, 4)`` world planes ``[n, c]`` of the readings ``(N, S)`` (NaN stays NaN).

        Examples
        --------
        >>> s1 = LinearSensor(-45.0, 0.5, 1.8, 0.1, 1.77, 1.81)
        >>> s2 = LinearSensor(45.0, -0.5, 1.74, 0.1, 1.8, 1.84)
        >>> cam = LinearSensorCamera.from_mount(
        ...     (s1, s2), mount=[1, 2, -60.0], euler_deg=[3, -2, 10])
        >>> u = np.array([[2.0, -1.0, 5.0]])
        >>> planes = cam.reading_planes(cam.measure(u))
        >>> bool(np.abs(planes[0, :, :3] @ u[0] + planes[0, :, 3]).max() < 1e-12)
        True
        """
        xi = as_float_array(readings, "readings")
        if xi.ndim == 1 and xi.shape[0] == len(self.sensors):
            xi = xi[None, :]
        if xi.ndim != 2 or xi.shape[1] != len(self.sensors):
            raise ValueError(
                f"expected `readings` with shape (N, {len(self.sensors)}), got {xi.shape}"
            )
        out = np.full((xi.shape[0], xi.shape[1], 4), np.nan)
        for k, s in enumerate(self.sensors):
            ok = np.isfinite(xi[:, k])
            if np.any(ok):
                out[ok, k] = planes_to_world(s.reading_plane(xi[ok, k]), self.T_cam_world)
        return out

    def __repr__(self) -> str:
        inner = ", ".join(
            "(" + ", ".join(f"{n}={getattr(s, n):.6g}" for n in SENSOR_PARAM_NAMES) + ")"
            for s in self.sensors
        )
        return f"LinearSensorCamera(sensors=[{inner}], mount={np.round(self.mount, 4)})"
