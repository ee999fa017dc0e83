"""Wahba's problem: the rotation that best maps one set of directions onto another.

A star seen by a camera gives a pair of unit vectors: ``v_cam`` (from the pixel, through
the lens model) and ``v_ref`` (from the catalogue, at the site and time, e.g. in the local
east-north-up frame). The posture ``R = R_cam_ref`` maps one to the other,
``v_cam ~= R @ v_ref``. :func:`solve_wahba` finds ``R`` minimising
``sum_k w_k |b_k - R r_k|^2`` with four classic solvers: SVD (Markley 1988), Davenport's
q-method (1968), QUEST (Shuster & Oh 1981) and TRIAD (two vectors).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_points
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import check_rotation, skew

__all__ = [
    "WAHBA_METHODS",
    "solve_wahba",
    "wahba_loss",
    "angular_errors_deg",
    "unit_rows",
    "check_weights",
    "check_spread",
]

WAHBA_METHODS = ("svd", "davenport", "quest", "triad")


def unit_rows(v: ArrayLike, name: str) -> NDArray[np.float64]:
    """Validate ``(N, 3)`` directions and return them normalised to unit length.

    Examples
    --------
    >>> unit_rows([[0.0, 0.0, 2.0]], "v")
    array([[0., 0., 1.]])
    """
    a = check_points(v, 3, name=name)
    n = np.linalg.norm(a, axis=1)
    if np.any(n < 1e-300):
        i = int(np.argmin(n))
        raise ValueError(f"`{name}` row {i} is a zero vector; directions must be non-zero")
    return a / n[:, None]


def check_weights(weights: ArrayLike | None, n: int) -> NDArray[np.float64]:
    """Validate ``(n,)`` non-negative weights (ones if ``None``).

    Examples
    --------
    >>> check_weights(None, 2)
    array([1., 1.])
    """
    if weights is None:
        return np.ones(n)
    w = as_float_array(weights, "weights").reshape(-1)
    if w.shape != (n,):
        raise ValueError(f"expected `weights` with shape ({n},), got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("expected `weights` finite and >= 0")
    if w.sum() <= 0:
        raise ValueError("all `weights` are zero: give at least two directions a positive weight")
    return w


def check_spread(v: NDArray[np.float64], w: NDArray[np.float64], name: str) -> None:
    """Raise if fewer than two non-parallel directions carry a positive weight.

    Examples
    --------
    >>> check_spread(np.array([[0.0, 0, 1], [0, 0, 2.0]]), np.ones(2), "v")
    Traceback (most recent call last):
    ...
    labkit.errors.DegenerateConfigurationError: `v` has fewer than two non-parallel ...
    """
    use = v[w > 0]
    if use.shape[0] >= 2:
        s = np.linalg.svd(use, compute_uv=False)
        if s[1] > 1e-10 * s[0]:
            return
    raise DegenerateConfigurationError(
        f"`{name}` has fewer than two non-parallel directions (with positive weight): the "
        f"rotation about their common axis is undetermined; add a star in another direction"
    )


def _prepare(
    v_cam: ArrayLike, v_ref: ArrayLike, weights: ArrayLike | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    b = unit_rows(v_cam, "v_cam")
    r = unit_rows(v_ref, "v_ref")
    if b.shape != r.shape:
        raise ValueError(
            f"`v_cam` and `v_ref` must have the same shape, got {b.shape} and {r.shape}"
        )
    w = check_weights(weights, b.shape[0])
    check_spread(b, w, "v_cam")
    check_spread(r, w, "v_ref")
    return b, r, w / w.sum()


# --------------------------------------------------------------------------------------
# Wahba solvers


def _R_from_quat(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Attitude matrix of the quaternion ``q = (q1, q2, q3, q4)``, scalar last (Shuster)."""
    q = q / np.linalg.norm(q)
    qv, q4 = q[:3], q[3]
    return (q4 * q4 - qv @ qv) * np.eye(3) + 2.0 * np.outer(qv, qv) - 2.0 * q4 * skew(qv)


def _davenport_K(B: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    S = B + B.T
    sigma = float(np.trace(B))
    z = np.array([B[1, 2] - B[2, 1], B[2, 0] - B[0, 2], B[0, 1] - B[1, 0]])
    K = np.zeros((4, 4))
    K[:3, :3] = S - sigma * np.eye(3)
    K[:3, 3] = z
    K[3, :3] = z
    K[3, 3] = sigma
    return K, z, sigma


def _wahba_svd(B: NDArray[np.float64]) -> NDArray[np.float64]:
    U, _, Vt = np.linalg.svd(B)
    d = np.linalg.det(U) * np.linalg.det(Vt)
    return U @ np.diag([1.0, 1.0, d]) @ Vt


def _wahba_davenport(B: NDArray[np.float64]) -> NDArray[np.float64]:
    K, _, _ = _davenport_K(B)
    vals, vecs = np.linalg.eigh(K)
    return _R_from_quat(vecs[:, int(np.argmax(vals))])


def _quest_once(B: NDArray[np.float64], lam0: float) -> tuple[NDArray[np.float64], float]:
    """QUEST on profile matrix ``B``: (unnormalised quaternion, |gamma|)."""
    S = B + B.T
    sigma = float(np.trace(B))
    z = np.array([B[1, 2] - B[2, 1], B[2, 0] - B[0, 2], B[0, 1] - B[1, 0]])
    adjS = np.linalg.det(S) * np.linalg.inv(S) if abs(np.linalg.det(S)) > 1e-300 else _adjugate(S)
    kappa = float(np.trace(adjS))
    delta = float(np.linalg.det(S))
    a = sigma * sigma - kappa
    b = sigma * sigma + z @ z
    c = delta + z @ S @ z
    d = z @ S @ S @ z
    # characteristic polynomial of K: l^4 - (a + b) l^2 - c l + (a b + c sigma - d) = 0
    lam = lam0
    for _ in range(50):
        f = lam**4 - (a + b) * lam**2 - c * lam + (a * b + c * sigma - d)
        fp = 4 * lam**3 - 2 * (a + b) * lam - c
        if fp == 0:
            break
        step = f / fp
        lam -= step
        if abs(step) < 1e-15 * max(1.0, abs(lam)):
            break
    alpha = lam * lam - sigma * sigma + kappa
    beta = lam - sigma
    gamma = (lam + sigma) * alpha - delta
    x = (alpha * np.eye(3) + beta * S + S @ S) @ z
    return np.append(x, gamma), abs(gamma)


def _adjugate(S: NDArray[np.float64]) -> NDArray[np.float64]:
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            minor = np.delete(np.delete(S, i, 0), j, 1)
            C[i, j] = (-1) ** (i + j) * np.linalg.det(minor)
    return C.T


_FLIPS = (
    np.eye(3),
    np.diag([1.0, -1.0, -1.0]),
    np.diag([-1.0, 1.0, -1.0]),
    np.diag([-1.0, -1.0, 1.0]),
)


def _wahba_quest(B: NDArray[np.float64], lam0: float) -> NDArray[np.float64]:
    # Shuster's method of sequential rotations: QUEST's quaternion formula is singular for a
    # 180 deg rotation (the unnormalised quaternion (x, gamma) -> 0), so solve for R' = R T with
    # the reference frame turned by 180 deg about each axis (T) and keep the best-conditioned
    # one (largest |gamma|), then undo the turn.
    q, gamma = _quest_once(B, lam0)
    nq = float(np.linalg.norm(q))
    if nq > 1e-8 and gamma >= 0.5 * nq:  # rotation angle below 120 deg: no turn needed
        return _R_from_quat(q)
    best = max((_quest_once(B @ T, lam0) + (T,) for T in _FLIPS), key=lambda t: t[1])
    q, _, T = best
    return _R_from_quat(q) @ T


def _wahba_triad(b: NDArray[np.float64], r: NDArray[np.float64]) -> NDArray[np.float64]:
    def frame(v1: NDArray[np.float64], v2: NDArray[np.float64], name: str) -> NDArray[np.float64]:
        c = np.cross(v1, v2)
        nc = np.linalg.norm(c)
        if nc < 1e-10:
            raise DegenerateConfigurationError(
                f"TRIAD uses the first two directions of `{name}`, and they are parallel; put "
                f"two well-separated stars first, or use method='svd'"
            )
        t2 = c / nc
        return np.column_stack([v1, t2, np.cross(v1, t2)])

    return frame(b[0], b[1], "v_cam") @ frame(r[0], r[1], "v_ref").T


def solve_wahba(
    v_cam: ArrayLike, v_ref: ArrayLike, weights: ArrayLike | None = None, *, method: str = "svd"
) -> NDArray[np.float64]:
    """Rotation ``R`` with ``v_cam ~= R @ v_ref`` (Wahba's problem).

    Parameters
    ----------
    v_cam : (N, 3) array_like
        Directions measured in the camera (body) frame; normalised internally.
    v_ref : (N, 3) array_like
        The same directions in the reference frame (e.g. ENU from the catalogue).
    weights : (N,) array_like, optional
        Non-negative weights (e.g. ``1 / sigma_k^2``); equal by default.
    method : {"svd", "davenport", "quest", "triad"}
        Solver. TRIAD uses only the first two pairs (the first exactly) and ignores weights.

    Returns
    -------
    (3, 3) ndarray of float64
        A proper rotation (det = +1).

    Raises
    ------
    DegenerateConfigurationError
        Fewer than two non-parallel directions.

    Notes
    -----
    Loss ``L(R) = 1/2 sum_k w_k |b_k - R r_k|^2 = sum_k w_k - tr(R B^T)`` with the attitude
    profile matrix ``B = sum_k w_k b_k r_k^T``.

    - SVD (Markley 1988): ``B = U S V^T``, ``R = U diag(1, 1, det U det V) V^T``; the
      determinant factor keeps ``R`` a rotation when ``U V^T`` would be a reflection.
    - Davenport's q-method: ``R`` from the eigenvector of the 4x4 matrix
      ``K = [[S - sigma I, z], [z^T, sigma]]`` (``S = B + B^T``, ``sigma = tr B``,
      ``z = (B23 - B32, B31 - B13, B12 - B21)``) with the largest eigenvalue.
    - QUEST (Shuster & Oh 1981): the largest eigenvalue by Newton's method on the
      characteristic polynomial of ``K`` from ``lambda_0 = sum w``; the quaternion in
      closed form; sequential rotations avoid its 180 deg singularity.
    - TRIAD (Black 1964): orthonormal triads from the first two vectors.

    References: G. Wahba, SIAM Review 7 (1965) 409; F. L. Markley, J. Astronaut. Sci. 36
    (1988) 245; M. D. Shuster, S. D. Oh, J. Guidance Control 4 (1981) 70.

    Examples
    --------
    >>> from labkit.geometry import R_from_rvec
    >>> R_true = R_from_rvec([0.1, -0.2, 0.3])
    >>> v_ref = np.eye(3)
    >>> R = solve_wahba(v_ref @ R_true.T, v_ref)
    >>> bool(np.allclose(R, R_true)), round(float(np.linalg.det(R)), 12)
    (True, 1.0)
    """
    if not isinstance(method, str) or method.lower() not in WAHBA_METHODS:
        raise ValueError(
            f"unknown Wahba method {method!r}; choose one of {', '.join(WAHBA_METHODS)}"
        )
    method = method.lower()
    b, r, w = _prepare(v_cam, v_ref, weights)
    if method == "triad":
        if b.shape[0] < 2:
            raise DegenerateConfigurationError("TRIAD needs two directions; add a second star")
        return _wahba_triad(b, r)
    B = (w[:, None] * b).T @ r
    if method == "svd":
        R = _wahba_svd(B)
    elif method == "davenport":
        R = _wahba_davenport(B)
    else:
        R = _wahba_quest(B, 1.0)
    return R


def wahba_loss(
    R: ArrayLike, v_cam: ArrayLike, v_ref: ArrayLike, weights: ArrayLike | None = None
) -> float:
    """Evaluate the paper's criterion ``E = sum_k w_k |n_k - R m_k|^2 / sum_k w_k``.

    Examples
    --------
    >>> wahba_loss(np.eye(3), np.eye(3), np.eye(3))
    0.0
    """
    Rm = check_rotation(R)
    b = unit_rows(v_cam, "v_cam")
    r = unit_rows(v_ref, "v_ref")
    w = check_weights(weights, b.shape[0])
    res = b - r @ Rm.T
    return float((w * (res * res).sum(axis=1)).sum() / w.sum())


def angular_errors_deg(v_a: ArrayLike, v_b: ArrayLike) -> NDArray[np.float64]:
    """Angle in degrees between corresponding directions (rows), accurate at all angles.

    Notes
    -----
    ``atan2(|a x b|, a . b)``: unlike ``arccos(a . b)`` it keeps full precision for tiny
    angles (``arccos`` of a number within 1e-16 of 1 loses half the digits).

    Examples
    --------
    >>> angular_errors_deg([[1, 0, 0], [0, 1, 0]], [[1, 0, 0], [0, 0, 1]])
    array([ 0., 90.])
    >>> float(angular_errors_deg([[1, 0, 0]], [[1, 1e-9, 0]])[0])  # arccos would give 0.0
    5.729577951308232e-08
    """
    a = check_points(v_a, 3, name="v_a")
    b = check_points(v_b, 3, name="v_b")
    if a.shape != b.shape:
        raise ValueError(f"`v_a` and `v_b` must have the same shape, got {a.shape} and {b.shape}")
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), (a * b).sum(axis=1)))
