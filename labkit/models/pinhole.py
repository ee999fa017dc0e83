"""The pinhole camera: intrinsic matrix ``K`` (optional skew) plus optional distortion."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_matrix, check_points, check_vector
from labkit.models._scalars import check_invalid_mode, positive, raise_or_nan, real
from labkit.models.distortion import (
    BrownConrady,
    coeff_columns,
    distort_xy,
    jacobian_xy,
)

__all__ = ["PinholeCamera", "pinhole_pixels"]


@dataclass(frozen=True)
class PinholeCamera:
    r"""A pinhole camera with optional Brown–Conrady distortion.

    Parameters
    ----------
    fx, fy : float
        Focal lengths in pixels (> 0).
    cx, cy : float
        Principal point in pixels; pixel (0, 0) is the centre of the top-left pixel.
    skew : float, optional
        ``K[0, 1]`` in pixels (0 for square-grid sensors; OpenCV always uses 0).
    distortion : BrownConrady or None, optional
        Lens distortion applied to normalised coordinates; ``None`` means none.
    image_size : (width, height) or None, optional
        Image size in pixels, used by diagnostics and renderers.

    Notes
    -----
    A point :math:`p = (X, Y, Z)` in the camera frame (x right, y down, z forward)
    projects as

    .. math::

        x_n = (X/Z,\ Y/Z), \qquad x_d = \mathrm{distort}(x_n), \qquad
        \begin{pmatrix} u \\ v \\ 1 \end{pmatrix} = K \begin{pmatrix} x_d \\ 1
        \end{pmatrix}, \qquad
        K = \begin{pmatrix} f_x & s & c_x \\ 0 & f_y & c_y \\ 0 & 0 & 1 \end{pmatrix}

    (Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §6.1; OpenCV ``calib3d``).
    With ``skew = 0`` this is exactly ``cv2.projectPoints``.

    Examples
    --------
    >>> cam = PinholeCamera(500.0, 500.0, 319.5, 239.5)
    >>> cam.project([[0.1, -0.2, 2.0]])
    array([[344.5, 189.5]])
    >>> cam.unproject([[319.5, 239.5]])
    array([[0., 0., 1.]])
    """

    fx: float
    fy: float
    cx: float
    cy: float
    skew: float = 0.0
    distortion: BrownConrady | None = None
    image_size: tuple[int, int] | None = None

    #: Parameter order of :meth:`params_jacobian` (and of :attr:`params`).
    PARAM_NAMES: ClassVar[tuple[str, ...]] = (
        "fx",
        "fy",
        "cx",
        "cy",
        "skew",
        "k1",
        "k2",
        "p1",
        "p2",
        "k3",
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "fx", positive(self.fx, name="fx"))
        object.__setattr__(self, "fy", positive(self.fy, name="fy"))
        for name in ("cx", "cy", "skew"):
            object.__setattr__(self, name, real(getattr(self, name), name=name))
        if self.distortion is not None and not isinstance(self.distortion, BrownConrady):
            raise TypeError(
                "expected `distortion` to be a BrownConrady or None, got "
                f"{type(self.distortion).__name__}; build one with "
                "BrownConrady.from_coeffs(dist_coeffs)"
            )
        if self.image_size is not None:
            object.__setattr__(self, "image_size", check_image_size(self.image_size))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_K(
        cls,
        K: ArrayLike,
        dist_coeffs: ArrayLike | BrownConrady | None = None,
        image_size: tuple[int, int] | None = None,
    ) -> PinholeCamera:
        """Build from a 3x3 intrinsic matrix and OpenCV-ordered distortion coefficients.

        ``K`` is divided by ``K[2, 2]`` if that is not 1 (a DLT's K is only defined up
        to scale). All-zero ``dist_coeffs`` give ``distortion=None``.

        Examples
        --------
        >>> PinholeCamera.from_K([[500, 0, 320], [0, 510, 240], [0, 0, 1]])
        PinholeCamera(fx=500.0, fy=510.0, cx=320.0, cy=240.0, skew=0.0, distortion=None,
                      image_size=None)
        """
        Km = check_matrix(K, (3, 3), name="K")
        if not Km[2, 2] > 0:
            raise ValueError(
                f"expected `K[2, 2]` > 0, got {Km[2, 2]!r}; an intrinsic matrix is "
                "[[fx, s, cx], [0, fy, cy], [0, 0, 1]] (flip the sign of K if it is -1)"
            )
        Km = Km / Km[2, 2]
        lower = np.abs([Km[1, 0], Km[2, 0], Km[2, 1]]).max()
        if lower > 1e-9 * max(1.0, np.abs(Km).max()):
            raise ValueError(
                "expected `K` upper triangular [[fx, s, cx], [0, fy, cy], [0, 0, 1]], "
                f"got K[1, 0], K[2, 0], K[2, 1] = {Km[1, 0]:.3g}, {Km[2, 0]:.3g}, "
                f"{Km[2, 1]:.3g}; decompose P with RQ, not QR"
            )
        if isinstance(dist_coeffs, BrownConrady):
            dist: BrownConrady | None = dist_coeffs
        elif dist_coeffs is None:
            dist = None
        else:
            dist = BrownConrady.from_coeffs(dist_coeffs)
        if dist is not None and dist.is_zero:
            dist = None
        return cls(Km[0, 0], Km[1, 1], Km[0, 2], Km[1, 2], Km[0, 1], dist, image_size)

    @property
    def K(self) -> NDArray[np.float64]:
        """``(3, 3)`` intrinsic matrix ``[[fx, skew, cx], [0, fy, cy], [0, 0, 1]]``."""
        return np.array([[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist_coeffs(self) -> NDArray[np.float64]:
        """``(5,)`` OpenCV-ordered ``(k1, k2, p1, p2, k3)``; zeros without distortion."""
        return np.zeros(5) if self.distortion is None else self.distortion.coeffs

    @property
    def params(self) -> NDArray[np.float64]:
        """``(10,)`` vector in :attr:`PARAM_NAMES` order (intrinsics then distortion)."""
        return np.concatenate([[self.fx, self.fy, self.cx, self.cy, self.skew], self.dist_coeffs])

    @classmethod
    def from_params(
        cls, params: ArrayLike, *, image_size: tuple[int, int] | None = None
    ) -> PinholeCamera:
        """Build from a ``(5,)`` or ``(10,)`` vector in :attr:`PARAM_NAMES` order.

        The inverse of :attr:`params`; handy inside least-squares residual functions.
        All-zero distortion gives ``distortion=None``.

        Examples
        --------
        >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0, distortion=BrownConrady(k1=-0.1))
        >>> PinholeCamera.from_params(cam.params) == cam
        True
        """
        v = check_vector(params, (5, 10), name="params")
        dist = None
        if v.size == 10 and np.any(v[5:]):
            dist = BrownConrady.from_coeffs(v[5:])
        return cls(v[0], v[1], v[2], v[3], v[4], dist, image_size)

    # ------------------------------------------------------------------ K alone
    def pixels_from_normalized(self, x_n: ArrayLike) -> NDArray[np.float64]:
        """Apply ``K`` only (no distortion): ``(N, 2)`` normalised -> ``(N, 2)`` pixels.

        Examples
        --------
        >>> PinholeCamera(500.0, 500.0, 320.0, 240.0).pixels_from_normalized([[0.1, 0.2]])
        array([[370., 340.]])
        """
        x = check_points(x_n, 2, name="x_n", min_n=0)
        return self._pixels(x)

    def normalized_from_pixels(self, q: ArrayLike) -> NDArray[np.float64]:
        """Apply ``K^{-1}`` only (no undistortion): ``(N, 2)`` pixels -> normalised.

        Examples
        --------
        >>> PinholeCamera(500.0, 500.0, 320.0, 240.0).normalized_from_pixels([[370, 340]])
        array([[0.1, 0.2]])
        """
        qq = check_points(q, 2, name="q", min_n=0)
        return self._normalized(qq)

    def _pixels(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        K_only = np.concatenate([self.params[:5], np.zeros(5)])
        return pinhole_pixels(K_only, np.column_stack([x, np.ones(x.shape[0])]))[0]

    def _normalized(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.empty_like(q)
        out[:, 1] = (q[:, 1] - self.cy) / self.fy
        out[:, 0] = (q[:, 0] - self.cx - self.skew * out[:, 1]) / self.fx
        return out

    # ------------------------------------------------------------------ projection
    def _camera_points(self, p: ArrayLike, T_cam_world: Any, name: str) -> NDArray[np.float64]:
        pts = check_points(p, 3, name=name, min_n=0)
        if T_cam_world is not None:
            if not hasattr(T_cam_world, "apply"):
                raise TypeError(
                    "expected `T_cam_world` to be a labkit.geometry.RigidTransform, got "
                    f"{type(T_cam_world).__name__}; build one with "
                    "RigidTransform.from_rvec_tvec(rvec, tvec)"
                )
            pts = T_cam_world.apply(pts)
        return pts

    def project(
        self, p_cam: ArrayLike, *, T_cam_world: Any = None, invalid: str = "raise"
    ) -> NDArray[np.float64]:
        """Project 3-D points to pixels (distortion included).

        Parameters
        ----------
        p_cam : (N, 3) array_like
            Points in the camera frame, or in the world frame if ``T_cam_world`` is given.
        T_cam_world : RigidTransform, optional, keyword-only
            Applied first: ``p_cam = T_cam_world.apply(p)``.
        invalid : {'raise', 'nan'}, keyword-only
            Points with ``Z <= 0`` (behind or on the plane of the camera) have no image:
            raise `ValueError` naming how many and the first index, or return NaN rows.

        Returns
        -------
        (N, 2) ndarray of float64
            Pixels. Beyond :attr:`BrownConrady.max_radius` strong barrel distortion
            folds back (as in OpenCV); such points are returned as computed.
        """
        invalid = check_invalid_mode(invalid)
        p = self._camera_points(p_cam, T_cam_world, "p_cam")
        return pinhole_pixels(self._full_params(), p, invalid=invalid)[0]

    def unproject(self, q: ArrayLike, *, invalid: str = "raise") -> NDArray[np.float64]:
        """Back-project pixels to unit ray directions in the camera frame.

        Parameters
        ----------
        q : (N, 2) array_like
            Pixels.
        invalid : {'raise', 'nan'}, keyword-only
            For pixels outside the invertible region of the distortion
            (see :meth:`BrownConrady.undistort`).

        Returns
        -------
        (N, 3) ndarray of float64
            Unit vectors ``v`` with ``v_z > 0``.
        """
        invalid = check_invalid_mode(invalid)
        x = self._normalized(check_points(q, 2, name="q", min_n=0))
        if self.distortion is not None:
            x = self.distortion.undistort(x, invalid=invalid)
        v = np.column_stack([x, np.ones(x.shape[0])])
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    # ------------------------------------------------------------------ Jacobians
    def project_jacobian(self, p_cam: ArrayLike) -> NDArray[np.float64]:
        r"""``(N, 2, 3)`` Jacobian :math:`\partial q / \partial p` of :meth:`project`.

        Chain rule: :math:`A\, J_d\, \partial x_n/\partial p` with
        :math:`A = [[f_x, s], [0, f_y]]` and :math:`J_d` from
        :meth:`BrownConrady.jacobian`. Points must have ``Z > 0``.

        Examples
        --------
        >>> PinholeCamera(500.0, 500.0, 0.0, 0.0).project_jacobian([[0.0, 0.0, 2.0]])[0]
        array([[250.,   0.,  -0.],
               [  0., 250.,  -0.]])
        """
        p = check_points(p_cam, 3, name="p_cam", min_n=0)
        return pinhole_pixels(self._full_params(), p, invalid="raise", jacobians=True)[1]

    def params_jacobian(self, p_cam: ArrayLike) -> NDArray[np.float64]:
        r"""``(N, 2, 10)`` Jacobian of :meth:`project` w.r.t. :attr:`PARAM_NAMES`.

        Columns ``(fx, fy, cx, cy, skew, k1, k2, p1, p2, k3)``; the distortion columns
        are defined (and nonzero) even when ``distortion`` is ``None``, so estimators
        can free them.

        Examples
        --------
        >>> J = PinholeCamera(500.0, 500.0, 0.0, 0.0).params_jacobian([[0.2, 0.0, 2.0]])
        >>> J[0, 0, :5]
        array([0.1, 0. , 1. , 0. , 0. ])
        """
        p = check_points(p_cam, 3, name="p_cam", min_n=0)
        return pinhole_pixels(self._full_params(), p, invalid="raise", jacobians=True)[2]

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

        ``PinholeCamera.project_params(cam.params, p)`` is ``cam.project(p)``; with
        ``jacobians=True`` it also returns :meth:`project_jacobian` and
        :meth:`params_jacobian` from the same pass. Zhang's method, stereo, the GLSDC
        refinement and the diagnostics all project through here.

        Parameters
        ----------
        params : (10,) or (5,) array_like
            :attr:`PARAM_NAMES` order (5 entries: no distortion).
        p_cam : (N, 3) array_like
            Points in the camera frame.
        jacobians : bool, keyword-only
        invalid : {'raise', 'nan'}, keyword-only
            Points with ``Z <= 0``: raise, or NaN rows (pixels and Jacobians).

        Returns
        -------
        q : (N, 2) ndarray of float64
        J_point : (N, 2, 3) ndarray of float64
            Only with ``jacobians``: :math:`\partial q / \partial p`.
        J_params : (N, 2, 10) ndarray of float64
            Only with ``jacobians``: :math:`\partial q / \partial \theta`.

        Examples
        --------
        >>> q, J_p, J_t = PinholeCamera.project_params(
        ...     [500.0, 500.0, 320.0, 240.0, 0.0], [[0.2, 0.0, 2.0]], jacobians=True)
        >>> q, J_t.shape
        (array([[370., 240.]]), (1, 2, 10))
        """
        v = check_vector(params, (5, 10), name="params")
        if v.size == 5:
            v = np.concatenate([v, np.zeros(5)])
        p = check_points(p_cam, 3, name="p_cam", min_n=0)
        out = pinhole_pixels(v, p, invalid=check_invalid_mode(invalid), jacobians=jacobians)
        return out if jacobians else out[0]

    def _full_params(self) -> NDArray[np.float64]:
        return self.params


def pinhole_pixels(
    params: NDArray[np.float64],
    p: NDArray[np.float64],
    *,
    invalid: str = "raise",
    jacobians: bool = False,
) -> tuple[NDArray[np.float64], ...]:
    """Unvalidated kernel of :meth:`PinholeCamera.project_params` (the class Notes).

    ``params`` a ``(10,)`` float64 array in :attr:`PinholeCamera.PARAM_NAMES` order, ``p``
    ``(N, 3)`` float64 camera-frame points. Returns ``(q,)`` or ``(q, J_point, J_params)``.
    ``invalid`` is ``"raise"`` or ``"nan"`` for points with ``Z <= 0``.
    """
    fx, fy, cx, cy, s = (float(c) for c in params[:5])
    coeffs = params[5:10]
    z = p[:, 2]
    behind = ~(z > 0)
    if np.any(behind):
        if invalid == "raise":
            raise_or_nan(
                p,
                behind,
                "raise",
                "are behind or on the plane of the camera (Z <= 0)",
                "check the pose direction (T_cam_world, not T_world_cam) or pass "
                "invalid='nan' to mark them",
            )
        z = np.where(behind, 1.0, z)
    xx, yy = p[:, 0] / z, p[:, 1] / z
    k1, k2, p1, p2, k3 = (float(c) for c in coeffs)
    if jacobians or k1 or k2 or p1 or p2 or k3:
        xd, yd = distort_xy(xx, yy, k1, k2, p1, p2, k3)
    else:
        xd, yd = xx, yy
    n = p.shape[0]
    q = np.empty((n, 2))
    q[:, 0] = fx * xd + s * yd + cx
    q[:, 1] = fy * yd + cy
    if not jacobians:
        if np.any(behind):
            q[behind] = np.nan
        return (q,)
    j00, j01, j10, j11 = jacobian_xy(xx, yy, k1, k2, p1, p2, k3)
    iz = 1.0 / z
    # d q / d x_d = A = [[fx, s], [0, fy]];  d x / d p = [[1, 0, -x], [0, 1, -y]] / Z
    a00, a01 = (fx * j00 + s * j10) * iz, (fx * j01 + s * j11) * iz
    a10, a11 = fy * j10 * iz, fy * j11 * iz
    J_point = np.empty((n, 2, 3))
    J_point[:, 0, 0], J_point[:, 0, 1], J_point[:, 0, 2] = a00, a01, -(a00 * xx + a01 * yy)
    J_point[:, 1, 0], J_point[:, 1, 1], J_point[:, 1, 2] = a10, a11, -(a10 * xx + a11 * yy)
    J_params = np.zeros((n, 2, 10))
    J_params[:, 0, 0] = xd
    J_params[:, 1, 1] = yd
    J_params[:, 0, 2] = 1.0
    J_params[:, 1, 3] = 1.0
    J_params[:, 0, 4] = yd
    cols = coeff_columns(xx, yy)
    for k in range(5):
        cu, cv = cols[2 * k], cols[2 * k + 1]
        J_params[:, 0, 5 + k] = fx * cu + s * cv
        J_params[:, 1, 5 + k] = fy * cv
    if np.any(behind):
        q[behind] = np.nan
        J_point[behind] = np.nan
        J_params[behind] = np.nan
    return q, J_point, J_params
