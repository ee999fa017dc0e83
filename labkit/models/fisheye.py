r"""Fisheye projections: radial models :math:`r = f\,g(\theta)` and Kannala–Brandt.

A direction making angle :math:`\theta` with the optical axis (+z) and azimuth
:math:`\varphi = \operatorname{atan2}(Y, X)` lands at radius :math:`r(\theta)` from the
principal point, along the azimuth. Each model's :math:`r(\theta)`, range and inverse are
written once, in its class docstring: :class:`Equidistant`, :class:`Equisolid`,
:class:`Stereographic`, :class:`Orthographic`, :class:`KannalaBrandt` (the pinhole,
:class:`~labkit.models.PinholeCamera`, is :math:`r = f\tan\theta`). All share one kernel,
:meth:`_Fisheye.project_params` (pixels with their derivatives by the point and by the
parameters).

References: K. Miyamoto, "Fish eye lens", JOSA 54, 1964; J. Kannala and S. S. Brandt,
"A generic camera model and calibration method for conventional, wide-angle, and
fish-eye lenses", IEEE TPAMI 28(8), 2006; OpenCV ``cv::fisheye``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_matrix, check_points, check_vector
from labkit.models._scalars import check_invalid_mode, positive, raise_or_nan, real

__all__ = [
    "Equidistant",
    "Equisolid",
    "Stereographic",
    "Orthographic",
    "KannalaBrandt",
    "fisheye_model",
    "FISHEYE_MODELS",
]

_EPS = np.finfo(np.float64).eps


def _check_T(T_cam_world: Any) -> None:
    if T_cam_world is not None and not hasattr(T_cam_world, "apply"):
        raise TypeError(
            "expected `T_cam_world` to be a labkit.geometry.RigidTransform, got "
            f"{type(T_cam_world).__name__}; build one with RigidTransform.from_rvec_tvec"
        )


class _Fisheye:
    """Shared project/unproject for models ``q = c + diag(sx, sy) g(theta) (X, Y)/rho``."""

    name: ClassVar[str]
    cx: float
    cy: float

    # subclasses provide ---------------------------------------------------------
    def _scale(self) -> tuple[float, float]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _g(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover
        raise NotImplementedError

    def _g_inv(self, rn: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover
        raise NotImplementedError

    def _dg(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover
        raise NotImplementedError

    @property
    def max_theta(self) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    # shared ---------------------------------------------------------------------
    def _gmax(self) -> float:
        return float(self._g(np.array([self.max_theta]))[0])

    def project(
        self, p_cam: ArrayLike, *, T_cam_world: Any = None, invalid: str = "raise"
    ) -> NDArray[np.float64]:
        """Project 3-D points to pixels.

        Parameters
        ----------
        p_cam : (N, 3) array_like
            Points in the camera frame (or world frame with ``T_cam_world``). Only the
            direction matters; points may lie behind the camera up to :attr:`max_theta`.
        T_cam_world : RigidTransform, optional, keyword-only
            Applied first.
        invalid : {'raise', 'nan'}, keyword-only
            Points at the camera centre, straight behind it, or beyond
            :attr:`max_theta`: raise `ValueError` (how many, first index) or NaN rows.

        Returns
        -------
        (N, 2) ndarray of float64
        """
        invalid = check_invalid_mode(invalid)
        _check_T(T_cam_world)
        p = check_points(p_cam, 3, name="p_cam", min_n=0)
        if T_cam_world is not None:
            p = T_cam_world.apply(p)
        rho = np.sqrt(p[:, 0] * p[:, 0] + p[:, 1] * p[:, 1])
        theta = np.arctan2(rho, p[:, 2])
        centre = (rho == 0) & ~(p[:, 2] > 0)  # origin or exactly backwards
        beyond = theta > self.max_theta
        safe = np.where(beyond, 0.0, theta)
        rn = self._g(safe)
        with np.errstate(invalid="ignore", divide="ignore"):
            k = np.where(rho > 0, rn / np.where(rho > 0, rho, 1.0), 0.0)
        sx, sy = self._scale()
        q = np.column_stack([self.cx + sx * k * p[:, 0], self.cy + sy * k * p[:, 1]])
        bad = centre | beyond | ~np.all(np.isfinite(q), axis=1)
        deg = np.degrees(self.max_theta)
        return raise_or_nan(
            q,
            bad,
            invalid,
            f"have no image in the {self.name} model (at the camera centre, straight "
            f"behind it, or more than max_theta = {deg:.6g} deg off the optical axis)",
            "drop them or pass invalid='nan' to mark them",
        )

    def unproject(self, q: ArrayLike, *, invalid: str = "raise") -> NDArray[np.float64]:
        """Back-project pixels to unit ray directions ``(N, 3)`` in the camera frame.

        Parameters
        ----------
        q : (N, 2) array_like
            Pixels.
        invalid : {'raise', 'nan'}, keyword-only
            Pixels outside the image circle ``r > r(max_theta)``: raise `ValueError`
            or return NaN rows.

        Returns
        -------
        (N, 3) ndarray of float64
            Unit vectors.
        """
        invalid = check_invalid_mode(invalid)
        qq = check_points(q, 2, name="q", min_n=0)
        sx, sy = self._scale()
        a = (qq[:, 0] - self.cx) / sx
        b = (qq[:, 1] - self.cy) / sy
        rn = np.sqrt(a * a + b * b)
        gmax = self._gmax()
        beyond = rn > gmax * (1 + 4 * _EPS)
        theta = self._g_inv(np.minimum(rn, gmax))
        s = np.sin(theta)
        with np.errstate(invalid="ignore", divide="ignore"):
            k = np.where(rn > 0, s / np.where(rn > 0, rn, 1.0), 0.0)
        v = np.column_stack([k * a, k * b, np.cos(theta)])
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        return raise_or_nan(
            v,
            beyond,
            invalid,
            f"lie outside the {self.name} image circle (normalised radius > "
            f"{gmax:.6g}, i.e. theta > max_theta)",
            "drop them or pass invalid='nan' to mark them",
        )

    def _angles(
        self, p_cam: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        p = check_points(p_cam, 3, name="p_cam", min_n=0)
        rho = np.sqrt(p[:, 0] * p[:, 0] + p[:, 1] * p[:, 1])
        theta = np.arctan2(rho, p[:, 2])
        bad = ((rho == 0) & ~(p[:, 2] > 0)) | (theta > self.max_theta)
        raise_or_nan(
            p,
            bad,
            "raise",
            f"have no image in the {self.name} model",
            "the projection has no derivative there",
        )
        return p, rho, theta

    def project_jacobian(self, p_cam: ArrayLike) -> NDArray[np.float64]:
        r"""``(N, 2, 3)`` Jacobian :math:`\partial q / \partial p` of :meth:`project`.

        With :math:`a = X/\rho`, :math:`b = Y/\rho`, :math:`\rho = \sqrt{X^2+Y^2}`:
        :math:`u = c_x + s_x\,g(\theta)\,a`, so
        :math:`\partial u/\partial p = s_x (g'(\theta)\,a\,\partial\theta/\partial p
        + g(\theta)\,\partial a/\partial p)`; on the optical axis the limit
        :math:`s\,g'(0)/Z` is used.
        """
        p, rho, theta = self._angles(p_cam)
        X, Y, Z = p[:, 0], p[:, 1], p[:, 2]
        n2 = rho * rho + Z * Z
        on_axis = rho == 0
        rs = np.where(on_axis, 1.0, rho)
        g, dg = self._g(theta), self._dg(theta)
        a, b = X / rs, Y / rs
        dth = np.column_stack([Z * a / n2, Z * b / n2, -rho / n2])  # d theta / d p
        da = np.column_stack([b * b / rs, -a * b / rs, np.zeros_like(X)])
        db = np.column_stack([-a * b / rs, a * a / rs, np.zeros_like(X)])
        sx, sy = self._scale()
        J = np.empty((p.shape[0], 2, 3))
        J[:, 0] = sx * (dg[:, None] * a[:, None] * dth + g[:, None] * da)
        J[:, 1] = sy * (dg[:, None] * b[:, None] * dth + g[:, None] * db)
        if np.any(on_axis):
            k = self._dg(np.zeros(1))[0] / Z[on_axis]
            J[on_axis] = 0.0
            J[on_axis, 0, 0] = sx * k
            J[on_axis, 1, 1] = sy * k
        return J

    @classmethod
    def project_params(
        cls,
        params: ArrayLike,
        p_cam: ArrayLike,
        *,
        jacobians: bool = False,
        invalid: str = "raise",
    ) -> Any:
        r"""Project with a parameter vector instead of an instance: the estimators' kernel.

        ``cls.project_params(m.params, p)`` is ``m.project(p)``; with ``jacobians=True`` it
        also returns :meth:`project_jacobian` ``(N, 2, 3)`` and :meth:`params_jacobian`
        ``(N, 2, n)`` (NaN rows where ``invalid="nan"`` marks a point).

        Examples
        --------
        >>> q, J_p, J_t = Equisolid.project_params([300.0, 320.0, 240.0], [[0.0, 0.0, 1.0]],
        ...                                        jacobians=True)
        >>> q, J_t[0]
        (array([[320., 240.]]), array([[0., 1., 0.],
               [0., 0., 1.]]))
        """
        model = cls.from_params(params)  # type: ignore[attr-defined]
        invalid = check_invalid_mode(invalid)
        q = model.project(p_cam, invalid=invalid)
        if not jacobians:
            return q
        p = check_points(p_cam, 3, name="p_cam", min_n=0)
        ok = np.all(np.isfinite(q), axis=1)
        J_p = np.full((p.shape[0], 2, 3), np.nan)
        J_t = np.full((p.shape[0], 2, len(cls.PARAM_NAMES)), np.nan)  # type: ignore[attr-defined]
        if np.any(ok):
            J_p[ok] = model.project_jacobian(p[ok])
            J_t[ok] = model.params_jacobian(p[ok])
        return q, J_p, J_t

    def _theta_array(self, theta: ArrayLike) -> NDArray[np.float64]:
        t = as_float_array(theta, "theta")
        bad = ~((t >= 0) & (t <= self.max_theta))
        if np.any(bad):
            first = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ValueError(
                f"{int(bad.sum())} value(s) of `theta` outside [0, max_theta = "
                f"{self.max_theta:.6g}] rad for the {self.name} model, first at index {first}"
            )
        return t

    def _r_array(self, r: ArrayLike, rmax: float) -> NDArray[np.float64]:
        rr = as_float_array(r, "r")
        bad = ~((rr >= 0) & (rr <= rmax * (1 + 4 * _EPS)))
        if np.any(bad):
            first = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ValueError(
                f"{int(bad.sum())} value(s) of `r` outside [0, {rmax:.6g}] (the image "
                f"circle of the {self.name} model), first at index {first}"
            )
        return np.minimum(rr, rmax)


@dataclass(frozen=True, repr=True)
class _Radial(_Fisheye):
    f: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "f", positive(self.f, name="f"))
        object.__setattr__(self, "cx", real(self.cx, name="cx"))
        object.__setattr__(self, "cy", real(self.cy, name="cy"))

    #: Parameter order of :attr:`params` and :meth:`params_jacobian`.
    PARAM_NAMES: ClassVar[tuple[str, ...]] = ("f", "cx", "cy")

    def _scale(self) -> tuple[float, float]:
        return self.f, self.f

    @property
    def params(self) -> NDArray[np.float64]:
        """``(3,)`` array ``(f, cx, cy)``."""
        return np.array([self.f, self.cx, self.cy])

    @classmethod
    def from_params(cls, params: ArrayLike) -> Any:
        """Build from ``(f, cx, cy)`` (the inverse of :attr:`params`)."""
        f, cx, cy = check_vector(params, 3, name="params")
        return cls(f, cx, cy)

    def params_jacobian(self, p_cam: ArrayLike) -> NDArray[np.float64]:
        """``(N, 2, 3)`` Jacobian of :meth:`project` w.r.t. ``(f, cx, cy)``."""
        p, rho, theta = self._angles(p_cam)
        rs = np.where(rho == 0, 1.0, rho)
        g = self._g(theta)
        J = np.zeros((p.shape[0], 2, 3))
        J[:, 0, 0] = g * p[:, 0] / rs
        J[:, 1, 0] = g * p[:, 1] / rs
        J[:, 0, 1] = 1.0
        J[:, 1, 2] = 1.0
        return J

    @property
    def K(self) -> NDArray[np.float64]:
        """``(3, 3)`` matrix ``[[f, 0, cx], [0, f, cy], [0, 0, 1]]``."""
        return np.array([[self.f, 0.0, self.cx], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])

    @property
    def max_r(self) -> float:
        """Radius of the image circle in pixels, ``r(max_theta)`` (may be ``inf``)."""
        return self.f * self._gmax()

    def r_from_theta(self, theta: ArrayLike) -> NDArray[np.float64]:
        """Radius in pixels from the principal point for incidence angle ``theta`` (rad).

        Accepts any shape; values must lie in ``[0, max_theta]``.
        """
        return self.f * self._g(self._theta_array(theta))

    def theta_from_r(self, r: ArrayLike) -> NDArray[np.float64]:
        """Incidence angle (rad) for radius ``r`` in pixels; inverse of :meth:`r_from_theta`."""
        return self._g_inv(self._r_array(r, self.max_r) / self.f)


@dataclass(frozen=True)
class Equidistant(_Radial):
    r"""Equidistant ("f-theta") fisheye: :math:`r = f\theta`.

    Parameters
    ----------
    f : float
        Focal length in pixels.
    cx, cy : float
        Principal point in pixels.

    Notes
    -----
    Valid for :math:`0 \le \theta \le \pi` (``max_theta = pi``); straight behind the
    camera is excluded (its azimuth is undefined). Kannala–Brandt with ``k = 0``.

    Examples
    --------
    >>> m = Equidistant(300.0, 320.0, 240.0)
    >>> m.project([[1.0, 0.0, 0.0]]).round(6)        # 90 deg off-axis
    array([[791.238898, 240.      ]])
    """

    name: ClassVar[str] = "equidistant"

    @property
    def max_theta(self) -> float:
        """Largest valid incidence angle in radians."""
        return float(np.pi)

    def _g(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        return theta

    def _g_inv(self, rn: NDArray[np.float64]) -> NDArray[np.float64]:
        return rn

    def _dg(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.ones_like(theta)


@dataclass(frozen=True)
class Equisolid(_Radial):
    r"""Equisolid-angle (equal-area) fisheye: :math:`r = 2f\sin(\theta/2)`.

    Parameters
    ----------
    f : float
        Focal length in pixels.
    cx, cy : float
        Principal point in pixels.

    Notes
    -----
    Preserves solid angle, the usual model of "180 degree" fisheye lenses (lab 04).
    :math:`\theta = 2\arcsin(r / 2f)`; valid for :math:`0 \le \theta \le \pi`, image
    circle radius ``2 f``.

    Examples
    --------
    >>> m = Equisolid(300.0, 320.0, 240.0)
    >>> float(m.r_from_theta(np.pi / 2).round(6))
    424.264069
    >>> v = m.unproject([[320.0, 240.0 + 424.264068712]])   # 90 deg: along +y
    >>> float(v[0, 1].round(9)), float(abs(v[0, 2]).round(9))
    (1.0, 0.0)
    """

    name: ClassVar[str] = "equisolid"

    @property
    def max_theta(self) -> float:
        """Largest valid incidence angle in radians."""
        return float(np.pi)

    def _g(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        return 2 * np.sin(theta / 2)

    def _g_inv(self, rn: NDArray[np.float64]) -> NDArray[np.float64]:
        return 2 * np.arcsin(np.clip(rn / 2, 0.0, 1.0))

    def _dg(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.cos(theta / 2)


@dataclass(frozen=True)
class Stereographic(_Radial):
    r"""Stereographic (conformal) fisheye: :math:`r = 2f\tan(\theta/2)`.

    Parameters
    ----------
    f : float
        Focal length in pixels.
    cx, cy : float
        Principal point in pixels.

    Notes
    -----
    Preserves angles locally (circles stay circles). :math:`\theta = 2\arctan(r/2f)`;
    valid for :math:`0 \le \theta < \pi`, unbounded image.

    Examples
    --------
    >>> float(Stereographic(300.0, 0.0, 0.0).r_from_theta(np.pi / 2).round(9))
    600.0
    """

    name: ClassVar[str] = "stereographic"

    @property
    def max_theta(self) -> float:
        """Largest valid incidence angle in radians."""
        return float(np.pi)

    def _g(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        with np.errstate(over="ignore", divide="ignore"):
            return np.where(theta >= np.pi, np.inf, 2 * np.tan(theta / 2))

    def _g_inv(self, rn: NDArray[np.float64]) -> NDArray[np.float64]:
        return 2 * np.arctan(rn / 2)

    def _dg(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        return 1 / np.cos(theta / 2) ** 2


@dataclass(frozen=True)
class Orthographic(_Radial):
    r"""Orthographic fisheye: :math:`r = f\sin\theta`.

    Parameters
    ----------
    f : float
        Focal length in pixels.
    cx, cy : float
        Principal point in pixels.

    Notes
    -----
    :math:`\theta = \arcsin(r/f)`; valid for :math:`0 \le \theta \le \pi/2` (a
    hemisphere), image circle radius ``f``. Strongly compresses the rim.

    Examples
    --------
    >>> Orthographic(300.0, 0.0, 0.0).max_r
    300.0
    """

    name: ClassVar[str] = "orthographic"

    @property
    def max_theta(self) -> float:
        """Largest valid incidence angle in radians."""
        return float(np.pi / 2)

    def _g(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.sin(theta)

    def _g_inv(self, rn: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.arcsin(np.clip(rn, 0.0, 1.0))

    def _dg(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.cos(theta)


@dataclass(frozen=True)
class KannalaBrandt(_Fisheye):
    r"""Kannala–Brandt fisheye, OpenCV's ``cv2.fisheye`` model (KB4).

    Parameters
    ----------
    fx, fy : float
        Focal lengths in pixels.
    cx, cy : float
        Principal point in pixels.
    k : sequence of 4 floats, optional
        ``(k1, k2, k3, k4)``, OpenCV's ``D`` for ``cv2.fisheye``.

    Notes
    -----
    .. math::

        \theta_d = \theta\,(1 + k_1\theta^2 + k_2\theta^4 + k_3\theta^6 + k_4\theta^8),
        \quad u = c_x + f_x\,\theta_d\cos\varphi,\quad v = c_y + f_y\,\theta_d\sin\varphi

    with :math:`\theta = \operatorname{atan2}(\sqrt{X^2+Y^2}, Z)`. For ``Z > 0`` this
    is exactly ``cv2.fisheye.projectPoints`` (which uses ``atan(r)`` and so cannot
    represent :math:`\theta \ge 90^\circ`; labkit's ``atan2`` extends it behind the
    camera). :attr:`max_theta` is the first angle where :math:`d\theta_d/d\theta` vanishes
    (capped at :math:`\pi`). Here :meth:`r_from_theta` returns :math:`\theta_d`, the radius
    in *normalised* units (pixels divided by ``fx``, ``fy``). :meth:`unproject` solves for
    :math:`\theta` by Newton's method safeguarded by bisection on ``[0, max_theta]``.
    Reference: Kannala & Brandt, IEEE TPAMI 28(8), 2006.

    Examples
    --------
    >>> m = KannalaBrandt(300.0, 300.0, 320.0, 240.0, k=(-0.02, 0.003, 0.0, 0.0))
    >>> q = m.project([[0.5, 0.2, 1.0]])
    >>> q.round(6)
    array([[456.948835, 294.779534]])
    >>> v = m.unproject(q)
    >>> (v / v[0, 2]).round(12)
    array([[0.5, 0.2, 1. ]])
    """

    fx: float
    fy: float
    cx: float
    cy: float
    k: tuple[float, float, float, float] = field(default=(0.0, 0.0, 0.0, 0.0))

    name: ClassVar[str] = "kannala_brandt"
    #: Parameter order of :attr:`params` and :meth:`params_jacobian`.
    PARAM_NAMES: ClassVar[tuple[str, ...]] = ("fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4")

    def __post_init__(self) -> None:
        object.__setattr__(self, "fx", positive(self.fx, name="fx"))
        object.__setattr__(self, "fy", positive(self.fy, name="fy"))
        object.__setattr__(self, "cx", real(self.cx, name="cx"))
        object.__setattr__(self, "cy", real(self.cy, name="cy"))
        kk = check_vector(self.k, 4, name="k")
        object.__setattr__(self, "k", tuple(float(v) for v in kk))

    @classmethod
    def from_K(cls, K: ArrayLike, D: ArrayLike) -> KannalaBrandt:
        """Build from OpenCV's fisheye ``K`` (3x3, no skew) and ``D`` (4 coefficients)."""
        Km = check_matrix(K, (3, 3), name="K")
        if Km[0, 1] != 0 or np.any(Km[2] != [0, 0, 1]) or Km[1, 0] != 0:
            raise ValueError(
                "expected `K` as [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]; labkit's "
                f"KannalaBrandt has no skew (got K = {Km.tolist()})"
            )
        return cls(Km[0, 0], Km[1, 1], Km[0, 2], Km[1, 2], tuple(check_vector(D, 4, name="D")))

    def _scale(self) -> tuple[float, float]:
        return self.fx, self.fy

    @property
    def params(self) -> NDArray[np.float64]:
        """``(8,)`` array in :attr:`PARAM_NAMES` order."""
        return np.array([self.fx, self.fy, self.cx, self.cy, *self.k])

    @classmethod
    def from_params(cls, params: ArrayLike) -> KannalaBrandt:
        """Build from ``(fx, fy, cx, cy, k1, k2, k3, k4)`` (the inverse of :attr:`params`)."""
        v = check_vector(params, 8, name="params")
        return cls(v[0], v[1], v[2], v[3], tuple(v[4:]))

    def params_jacobian(self, p_cam: ArrayLike) -> NDArray[np.float64]:
        """``(N, 2, 8)`` Jacobian of :meth:`project` w.r.t. :attr:`PARAM_NAMES`."""
        p, rho, theta = self._angles(p_cam)
        rs = np.where(rho == 0, 1.0, rho)
        a, b = p[:, 0] / rs, p[:, 1] / rs
        td = self._g(theta)
        J = np.zeros((p.shape[0], 2, 8))
        J[:, 0, 0] = td * a
        J[:, 1, 1] = td * b
        J[:, 0, 2] = 1.0
        J[:, 1, 3] = 1.0
        for i in range(4):
            t_pow = theta ** (2 * i + 3)
            J[:, 0, 4 + i] = self.fx * t_pow * a
            J[:, 1, 4 + i] = self.fy * t_pow * b
        return J

    @property
    def K(self) -> NDArray[np.float64]:
        """``(3, 3)`` matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def coeffs(self) -> NDArray[np.float64]:
        """``(4,)`` array ``(k1, k2, k3, k4)`` — OpenCV's fisheye ``D``."""
        return np.array(self.k)

    @property
    def max_theta(self) -> float:
        """Largest valid incidence angle (rad): first fold of θ_d(θ), capped at π."""
        k1, k2, k3, k4 = self.k
        c = np.array([1.0, 3 * k1, 5 * k2, 7 * k3, 9 * k4])  # d theta_d / d theta in s
        c = np.trim_zeros(c, "b")
        smax = np.inf
        if c.size > 1:
            roots = np.roots(c[::-1])
            re = roots[np.abs(roots.imag) <= 1e-12 * np.maximum(1, np.abs(roots))].real
            re = re[re > 0]
            if re.size:
                smax = float(re.min())
        return float(min(np.pi, np.sqrt(smax)))

    def _g(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        k1, k2, k3, k4 = self.k
        t2 = theta * theta
        return theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))

    def _dg(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        k1, k2, k3, k4 = self.k
        t2 = theta * theta
        return 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))

    def _g_inv(self, rn: NDArray[np.float64]) -> NDArray[np.float64]:
        tmax = self.max_theta
        lo = np.zeros_like(rn)
        hi = np.full_like(rn, tmax)
        th = np.clip(rn, 0.0, tmax)
        floor = 4 * _EPS * (1 + rn)
        for _ in range(100):
            F = self._g(th) - rn
            done = np.abs(F) <= floor
            if np.all(done):
                break
            lo = np.where(F < 0, th, lo)
            hi = np.where(F > 0, th, hi)
            d = self._dg(th)
            with np.errstate(divide="ignore", invalid="ignore"):
                tn = th - F / d
            use_bisect = ~((tn > lo) & (tn < hi)) | ~(d > 0)
            tn = np.where(use_bisect, 0.5 * (lo + hi), tn)
            th = np.where(done | (hi - lo <= 2 * _EPS * hi), th, tn)
        return th

    def r_from_theta(self, theta: ArrayLike) -> NDArray[np.float64]:
        r"""Normalised distorted radius :math:`\theta_d` for incidence angle ``theta`` (rad)."""
        return self._g(self._theta_array(theta))

    def theta_from_r(self, r: ArrayLike) -> NDArray[np.float64]:
        r"""Incidence angle (rad) for normalised radius :math:`\theta_d` (Newton on θ)."""
        return self._g_inv(self._r_array(r, self._gmax()))


#: Registry used by :func:`fisheye_model`; keys are lower-case names and aliases.
FISHEYE_MODELS: dict[str, type] = {
    "equidistant": Equidistant,
    "equisolid": Equisolid,
    "stereographic": Stereographic,
    "orthographic": Orthographic,
    "kannala_brandt": KannalaBrandt,
    "kb4": KannalaBrandt,
}


def fisheye_model(name: str, **params: Any) -> Any:
    """Build a fisheye model by name.

    Parameters
    ----------
    name : str
        ``equidistant``, ``equisolid``, ``stereographic``, ``orthographic`` (keywords
        ``f, cx, cy``) or ``kannala_brandt``/``kb4`` (``fx, fy, cx, cy, k``).
        Case-insensitive; ``-`` and spaces count as ``_``.
    **params
        The model's constructor arguments.

    Examples
    --------
    >>> fisheye_model("Equisolid", f=300.0, cx=320.0, cy=240.0)
    Equisolid(f=300.0, cx=320.0, cy=240.0)
    """
    if not isinstance(name, str):
        raise TypeError(f"expected `name` to be a str, got {type(name).__name__}")
    key = name.strip().lower().replace("-", "_").replace(" ", "_").replace("–", "_")
    try:
        cls = FISHEYE_MODELS[key]
    except KeyError:
        raise ValueError(
            f"unknown fisheye model {name!r}; choose one of {sorted(FISHEYE_MODELS)}"
        ) from None
    return cls(**params)
