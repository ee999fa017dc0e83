"""Rotations, rigid transforms and homogeneous coordinates.

Conventions (see ``docs/conventions.md``):

- ``T_a_b`` maps coordinates in frame *b* into frame *a*: ``p_a = T_a_b(p_b)``, and
  transforms chain like the maths, ``T_a_c = T_a_b @ T_b_c``.
- Rotations are 3x3 matrices at the public API; rotation vectors (``rvec``, axis times
  angle in radians, as in OpenCV's Rodrigues) convert with :func:`R_from_rvec` and
  :func:`rvec_from_R`, written here in numpy term by term as
  :class:`scipy.spatial.transform.Rotation` computes them (through the unit quaternion;
  Shepperd's method from a matrix), with the same results (tested), so that importing
  labkit's estimators does not load ``scipy.spatial`` (half a second of CPU); Euler angles
  go through scipy.
- Homogeneous coordinates appear only through :func:`to_homogeneous` and
  :func:`from_homogeneous`.
- Derivatives with respect to a pose have one convention, written once in
  :func:`pose_jacobian`: a rotation is perturbed on the left, ``R <- exp([d]x) R``
  (:func:`rotate_left`); for parameters stored as a rotation vector the SO(3) left Jacobian
  (:func:`so3_left_jacobian`) converts that to the derivative by the rotation vector.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_matrix, check_points, check_vector

__all__ = [
    "to_homogeneous",
    "from_homogeneous",
    "R_from_rvec",
    "rvec_from_R",
    "R_from_euler",
    "check_rotation",
    "nearest_rotation",
    "skew",
    "rotation_angle_deg",
    "so3_left_jacobian",
    "pose_jacobian",
    "rotate_left",
    "RigidTransform",
]

#: Tolerance on ``R.T @ R - I`` and ``det R - 1`` for a matrix to count as a rotation.
ROTATION_TOL = 1e-6


def to_homogeneous(x: ArrayLike) -> NDArray[np.float64]:
    """Append a column of ones: ``(N, d) -> (N, d + 1)``.

    Parameters
    ----------
    x : (N, d) array_like
        Row-stacked points.

    Returns
    -------
    (N, d + 1) ndarray of float64

    Examples
    --------
    >>> to_homogeneous([[1.0, 2.0]])
    array([[1., 2., 1.]])
    """
    arr = as_float_array(x, "x")
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2:
        raise ValueError(f"expected `x` with shape (N, d), got {arr.shape}")
    return np.hstack([arr, np.ones((arr.shape[0], 1))])


def from_homogeneous(xh: ArrayLike, *, eps: float = 1e-12) -> NDArray[np.float64]:
    """Divide by the last coordinate: ``(N, d + 1) -> (N, d)``.

    Parameters
    ----------
    xh : (N, d + 1) array_like
        Homogeneous points.
    eps : float, optional
        Points whose last coordinate has magnitude below ``eps`` are at infinity; they
        raise rather than silently producing ``inf``.

    Returns
    -------
    (N, d) ndarray of float64

    Raises
    ------
    ValueError
        If a point lies at (or numerically at) infinity.

    Examples
    --------
    >>> from_homogeneous([[2.0, 4.0, 2.0]])
    array([[1., 2.]])
    """
    arr = as_float_array(xh, "xh")
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] < 2:
        raise ValueError(f"expected `xh` with shape (N, d + 1), d >= 1, got {arr.shape}")
    w = arr[:, -1:]
    bad = np.abs(w[:, 0]) < eps
    if np.any(bad):
        raise ValueError(
            f"{int(bad.sum())} homogeneous point(s) lie at infinity (last coordinate ~ 0), "
            f"first at row {int(np.argmax(bad))}; such points have no finite image"
        )
    return arr[:, :-1] / w


def skew(v: ArrayLike) -> NDArray[np.float64]:
    """Return the cross-product matrix ``[v]x`` with ``[v]x @ u == np.cross(v, u)``.

    Examples
    --------
    >>> skew([1.0, 2.0, 3.0]) @ np.array([0.0, 0.0, 1.0])
    array([ 2., -1.,  0.])
    """
    x, y, z = check_vector(v, 3, name="v")
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def check_rotation(
    R: ArrayLike, *, name: str = "R", tol: float = ROTATION_TOL
) -> NDArray[np.float64]:
    """Validate a rotation matrix (orthonormal, det = +1) and return it as float64.

    Raises
    ------
    ValueError
        If ``R`` is not 3x3, not orthonormal, or is a reflection (det = -1).

    Examples
    --------
    >>> check_rotation(np.diag([1.0, 1.0, -1.0]))
    Traceback (most recent call last):
    ...
    ValueError: `R` has det = -1.000: it is a reflection, not a rotation; ...
    """
    R = check_matrix(R, (3, 3), name=name)
    err = np.abs(R.T @ R - np.eye(3)).max()
    if err > tol:
        raise ValueError(
            f"`{name}` is not orthonormal (max |R^T R - I| = {err:.2e} > {tol:.0e}); "
            f"project it onto the rotations with nearest_rotation()"
        )
    d = np.linalg.det(R)
    if d < 0:
        raise ValueError(
            f"`{name}` has det = {d:.3f}: it is a reflection, not a rotation; flip the sign "
            f"of one column (or use nearest_rotation)"
        )
    return R


def nearest_rotation(M: ArrayLike) -> NDArray[np.float64]:
    """Return the rotation closest to ``M`` in the Frobenius norm (SVD, det fixed to +1).

    Notes
    -----
    With ``M = U S V^T``, the nearest rotation is ``U diag(1, 1, det(U V^T)) V^T``
    (Horn, Hilden & Negahdaripour 1988; Zhang 2000, Appendix C).

    Examples
    --------
    >>> R = nearest_rotation(2.0 * np.eye(3))
    >>> np.allclose(R, np.eye(3))
    True
    """
    M = check_matrix(M, (3, 3), name="M")
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt)) or 1.0])
    return U @ D @ Vt


def _matrices_from_rvecs(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """``exp([r]x)`` for ``(V, 3)`` rotation vectors, ``(V, 3, 3)``.

    Through the unit quaternion, term by term as scipy's
    ``Rotation.from_rotvec(r).as_matrix()`` (the same bits).
    """
    angle = np.sqrt(r[:, 0] * r[:, 0] + r[:, 1] * r[:, 1] + r[:, 2] * r[:, 2])
    small = angle <= 1e-3
    safe = np.where(small, 1.0, angle)
    a2 = angle * angle
    scale = np.where(small, 0.5 - a2 / 48.0 + a2 * a2 / 3840.0, np.sin(safe / 2) / safe)
    x, y, z = (scale * r[:, 0], scale * r[:, 1], scale * r[:, 2])
    w = np.cos(angle / 2)
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    out = np.empty((r.shape[0], 3, 3))
    out[:, 0, 0] = x2 - y2 - z2 + w2
    out[:, 1, 0] = 2 * (xy + zw)
    out[:, 2, 0] = 2 * (xz - yw)
    out[:, 0, 1] = 2 * (xy - zw)
    out[:, 1, 1] = -x2 + y2 - z2 + w2
    out[:, 2, 1] = 2 * (yz + xw)
    out[:, 0, 2] = 2 * (xz + yw)
    out[:, 1, 2] = 2 * (yz - xw)
    out[:, 2, 2] = -x2 - y2 + z2 + w2
    return out


def _rvec_from_matrix(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vector of one rotation matrix (angle in [0, pi]), via Shepperd's quaternion."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    choice = int(np.argmax([R[0, 0], R[1, 1], R[2, 2], tr]))
    q = np.empty(4)  # x, y, z, w
    if choice == 3:
        q[0] = R[2, 1] - R[1, 2]
        q[1] = R[0, 2] - R[2, 0]
        q[2] = R[1, 0] - R[0, 1]
        q[3] = 1.0 + tr
    else:
        i = choice
        j, k = (i + 1) % 3, (i + 2) % 3
        q[i] = 1.0 - tr + 2.0 * R[i, i]
        q[j] = R[j, i] + R[i, j]
        q[k] = R[k, i] + R[i, k]
        q[3] = R[k, j] - R[j, k]
    q /= np.sqrt(q @ q)
    if q[3] < 0:
        q = -q
    v = np.sqrt(q[:3] @ q[:3])
    angle = 2.0 * np.arctan2(v, q[3])
    if angle <= 1e-3:
        scale = 2.0 + angle**2 / 12.0 + 7.0 * angle**4 / 2880.0
    else:
        scale = angle / np.sin(angle / 2.0)
    return np.asarray(scale * q[:3], dtype=np.float64)


def R_from_rvec(rvec: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix from a rotation vector (axis * angle, radians; OpenCV's Rodrigues).

    Examples
    --------
    >>> np.round(R_from_rvec([0.0, 0.0, np.pi / 2]), 12)
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    r = check_vector(rvec, 3, name="rvec")
    return _matrices_from_rvecs(r.reshape(1, 3))[0]


def rvec_from_R(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation vector (axis * angle, radians, angle in [0, pi]) from a rotation matrix.

    Examples
    --------
    >>> rvec_from_R(np.eye(3))
    array([0., 0., 0.])
    """
    R = check_rotation(R)
    return _rvec_from_matrix(R)


def R_from_euler(seq: str, angles: ArrayLike, *, degrees: bool = False) -> NDArray[np.float64]:
    """Rotation matrix from Euler angles (scipy's ``seq`` convention, e.g. ``"xyz"``).

    Examples
    --------
    >>> np.allclose(R_from_euler("z", [90], degrees=True), R_from_rvec([0, 0, np.pi / 2]))
    True
    """
    from scipy.spatial.transform import Rotation

    a = as_float_array(angles, "angles").reshape(-1)
    return Rotation.from_euler(seq, a, degrees=degrees).as_matrix().reshape(3, 3)


def rotation_angle_deg(R_a: ArrayLike, R_b: ArrayLike | None = None) -> float:
    """Angle in degrees of ``R_a`` (or of ``R_a @ R_b.T``, the difference of two rotations).

    Examples
    --------
    >>> round(rotation_angle_deg(R_from_rvec([0, 0, 0.1])), 6)
    5.729578
    """
    Ra = check_rotation(R_a, name="R_a")
    if R_b is not None:
        Ra = Ra @ check_rotation(R_b, name="R_b").T
    return float(np.degrees(np.linalg.norm(_rvec_from_matrix(Ra))))


def so3_left_jacobian(rvec: ArrayLike) -> NDArray[np.float64]:
    r"""Left Jacobian :math:`J_l(r)` of SO(3): ``R(r + dr) = exp([J_l(r) dr]x) R(r)``.

    Parameters
    ----------
    rvec : (3,) array_like
        Rotation vector (axis times angle, radians).

    Returns
    -------
    (3, 3) ndarray of float64

    Notes
    -----
    With :math:`\theta = |r|` and :math:`W = [r]_\times`,

    .. math::

        J_l(r) = I + \frac{1 - \cos\theta}{\theta^2} W
                 + \frac{\theta - \sin\theta}{\theta^3} W^2

    (Barfoot, *State Estimation for Robotics*, 2017, eq. 7.77b; the same derivative as
    Gallego & Yezzi, "A compact formula for the derivative of a 3-D rotation in exponential
    coordinates", JMIV 2015). Below ``theta = 1e-4`` the series
    ``I + W / 2 + W^2 / 6`` is used (error ~ theta^3).

    Examples
    --------
    >>> so3_left_jacobian([0.0, 0.0, 0.0])
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    r = check_vector(rvec, 3, name="rvec")
    return _so3_left_jacobian(r)


def _so3_left_jacobian(r: NDArray[np.float64]) -> NDArray[np.float64]:
    th2 = float(r @ r)
    W = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    if th2 < 1e-8:
        a, b = 0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0
    else:
        th = np.sqrt(th2)
        a = (1.0 - np.cos(th)) / th2
        b = (th - np.sin(th)) / (th2 * th)
    return np.eye(3) + a * W + b * (W @ W)


def pose_jacobian(
    p_rotated: ArrayLike,
    *,
    rvec: ArrayLike | None = None,
    chain: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    r"""``(N, 3, 6)`` derivative of ``p' = R p + t`` by the pose, at the points ``R p``.

    The one pose derivative of labkit: every estimator that refines a pose (Zhang, stereo,
    the GLSDC camera refinement, star posture, board pose) chains its lens model's
    ``project_jacobian`` with this.

    Parameters
    ----------
    p_rotated : (N, 3) array_like
        The points already rotated, ``R @ p`` (not yet translated).
    rvec : (3,) array_like, optional, keyword-only
        If given, the rotation is parametrised by this rotation vector ``r`` (``R = R(r)``)
        and the first three columns are the derivative by ``r``; otherwise by a left
        perturbation ``R <- exp([d]x) R`` at ``d = 0`` (the update of :func:`rotate_left`).
    chain : (N, k, 3) ndarray, optional, keyword-only
        A derivative by the transformed point (e.g. a lens model's ``project_jacobian``);
        if given, ``chain @ J`` is returned, ``(N, k, 6)``, without forming ``J``. Not
        validated: it is the estimators' inner loop.

    Returns
    -------
    (N, 3, 6) ndarray of float64
        Columns ``(d or r, t)``: ``[-[R p]x J | I]`` with ``J = I`` for the left
        perturbation and ``J = so3_left_jacobian(r)`` for the rotation vector
        (``(N, k, 6)`` with ``chain``).

    Notes
    -----
    ``exp([d]x) R p ~ R p + d x (R p) = R p - [R p]x d``, so the rotation block is
    ``-[R p]x``; since ``R(r + dr) = exp([J_l(r) dr]x) R(r)``, the rotation-vector block is
    ``-[R p]x J_l(r)``.

    Examples
    --------
    >>> J = pose_jacobian([[1.0, 0.0, 0.0]])
    >>> J[0]
    array([[ 0.,  0., -0.,  1.,  0.,  0.],
           [-0.,  0.,  1.,  0.,  1.,  0.],
           [ 0., -1.,  0.,  0.,  0.,  1.]])
    """
    if chain is not None and isinstance(p_rotated, np.ndarray):
        P = p_rotated  # the estimators' inner loop: arrays straight from a kernel
    else:
        P = check_points(p_rotated, 3, name="p_rotated", min_n=0)
    n = P.shape[0]
    if chain is not None:
        # each row a of `chain` times -[p]x is the cross product p x a
        A = chain
        out = np.empty((n, A.shape[1], 6))
        px, py, pz = P[:, None, 0], P[:, None, 1], P[:, None, 2]
        out[:, :, 0] = py * A[:, :, 2] - pz * A[:, :, 1]
        out[:, :, 1] = pz * A[:, :, 0] - px * A[:, :, 2]
        out[:, :, 2] = px * A[:, :, 1] - py * A[:, :, 0]
        if rvec is not None:
            out[:, :, :3] = out[:, :, :3] @ so3_left_jacobian(rvec)
        out[:, :, 3:] = A
        return out
    J = np.zeros((n, 3, 6))
    x, y, z = P[:, 0], P[:, 1], P[:, 2]
    # -[p]x = [[0, z, -y], [-z, 0, x], [y, -x, 0]]
    J[:, 0, 1], J[:, 0, 2] = z, -y
    J[:, 1, 0], J[:, 1, 2] = -z, x
    J[:, 2, 0], J[:, 2, 1] = y, -x
    if rvec is not None:
        J[:, :, :3] = J[:, :, :3] @ so3_left_jacobian(rvec)
    J[:, 0, 3] = J[:, 1, 4] = J[:, 2, 5] = 1.0
    return J


def rotate_left(R: ArrayLike, delta: ArrayLike) -> NDArray[np.float64]:
    r"""Apply a left perturbation: ``exp([delta]x) @ R`` for one or many rotations.

    Parameters
    ----------
    R : (3, 3) or (V, 3, 3) array_like
        Rotation(s).
    delta : (3,) or (V, 3) array_like
        Rotation vector(s) of the perturbation (radians).

    Returns
    -------
    ndarray of float64
        Same shape as ``R``: the update :func:`pose_jacobian` differentiates.

    Examples
    --------
    >>> np.round(rotate_left(np.eye(3), [0.0, 0.0, np.pi / 2]), 12)
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    Rm = as_float_array(R, "R")
    d = as_float_array(delta, "delta")
    if Rm.shape == (3, 3) and d.shape == (3,):
        return _matrices_from_rvecs(d.reshape(1, 3))[0] @ Rm
    if Rm.ndim != 3 or Rm.shape[1:] != (3, 3) or d.shape != (Rm.shape[0], 3):
        raise ValueError(
            f"expected `R` (V, 3, 3) with `delta` (V, 3), got {Rm.shape} and {d.shape}"
        )
    return _matrices_from_rvecs(d) @ Rm


@dataclass(frozen=True)
class RigidTransform:
    """A rigid transform ``p_a = R @ p_b + t``, named ``T_a_b`` by the frames it joins.

    Parameters
    ----------
    R : (3, 3) array_like
        Rotation from frame *b* to frame *a*.
    t : (3,) array_like
        Origin of frame *b* expressed in frame *a*.

    Notes
    -----
    Composition follows the maths: ``T_a_c = T_a_b @ T_b_c``. Applying to points:
    ``T_a_b.apply(p_b)`` or ``T_a_b @ p_b`` for an ``(N, 3)`` array.

    Examples
    --------
    >>> T_cam_board = RigidTransform.from_rvec_tvec([0, 0, 0], [0, 0, 2.0])
    >>> T_cam_board.apply([[0.0, 0.0, 0.0]])
    array([[0., 0., 2.]])
    >>> (T_cam_board.inverse @ T_cam_board).t
    array([0., 0., 0.])
    """

    R: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))
    t: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        R = check_rotation(self.R)
        t = check_vector(self.t, 3, name="t")
        R.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "t", t)

    @classmethod
    def identity(cls) -> RigidTransform:
        """Return the identity transform."""
        return cls()

    @classmethod
    def from_rvec_tvec(cls, rvec: ArrayLike, tvec: ArrayLike) -> RigidTransform:
        """Build from OpenCV's ``rvec``, ``tvec`` (as returned by ``solvePnP``)."""
        return cls(R_from_rvec(rvec), check_vector(tvec, 3, name="tvec"))

    @classmethod
    def from_matrix(cls, T: ArrayLike) -> RigidTransform:
        """Build from a 4x4 homogeneous matrix (or a 3x4 ``[R | t]``)."""
        M = as_float_array(T, "T")
        if M.shape not in ((4, 4), (3, 4)):
            raise ValueError(f"expected `T` with shape (4, 4) or (3, 4), got {M.shape}")
        if M.shape == (4, 4) and not np.allclose(M[3], [0, 0, 0, 1]):
            raise ValueError(f"the last row of `T` must be [0, 0, 0, 1], got {M[3]}")
        return cls(M[:3, :3], M[:3, 3])

    @property
    def rvec(self) -> NDArray[np.float64]:
        """Rotation vector (radians), OpenCV's ``rvec``."""
        return rvec_from_R(self.R)

    @property
    def inverse(self) -> RigidTransform:
        """``T_b_a`` for ``T_a_b``."""
        return RigidTransform(self.R.T, -self.R.T @ self.t)

    def as_matrix(self) -> NDArray[np.float64]:
        """Return the 4x4 homogeneous matrix."""
        M = np.eye(4)
        M[:3, :3] = self.R
        M[:3, 3] = self.t
        return M

    def apply(self, p: ArrayLike) -> NDArray[np.float64]:
        """Map ``(N, 3)`` points from frame *b* to frame *a*."""
        pts = check_points(p, 3, name="p")
        return pts @ self.R.T + self.t

    def __matmul__(self, other: object) -> RigidTransform | NDArray[np.float64]:
        if isinstance(other, RigidTransform):
            return RigidTransform(self.R @ other.R, self.R @ other.t + self.t)
        if isinstance(other, (np.ndarray, list, tuple)):
            return self.apply(other)
        return NotImplemented

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RigidTransform):
            return NotImplemented
        return bool(np.array_equal(self.R, other.R) and np.array_equal(self.t, other.t))

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        r = np.array2string(self.rvec, precision=4, suppress_small=True)
        t = np.array2string(self.t, precision=4, suppress_small=True)
        return f"RigidTransform(rvec={r}, t={t})"
