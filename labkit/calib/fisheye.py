r"""Fisheye calibration from a planar board, with no user guess, on the shared engine.

:func:`calibrate_fisheye` fits any labkit fisheye model to chessboard corners:
Kannala-Brandt (``"kb4"``, OpenCV's ``cv2.fisheye`` model; ``"kb1"``..``"kb3"`` keep the
higher coefficients at zero), ``"equidistant"`` :math:`r = f\theta`, ``"equisolid"``
:math:`r = 2f\sin(\theta/2)`, ``"stereographic"`` :math:`r = 2f\tan(\theta/2)` and
``"orthographic"`` :math:`r = f\sin\theta` (the equations are in :mod:`labkit.models.fisheye`).
It works on lenses of 180 degrees and more: boards seen more than 90 degrees off the axis
are projected with ``atan2``, which ``cv2.fisheye`` (``atan``) cannot represent.

How it starts without a guess (``cv2.fisheye.calibrate`` fails from a zero ``K`` with "Too
few image points can be undistorted to estimate the initial pose"):

1. **A closed form on the rays** (Scaramuzza, Martinelli & Siegwart, "A toolbox for easily
   calibrating omnidirectional cameras", IROS 2006). With the principal point at the image
   centre, a pixel ``(u, v)`` relative to it sees the ray :math:`(u, v, a(\rho))`,
   :math:`a(\rho) = a_0 + a_2\rho^2 + a_3\rho^3 + a_4\rho^4`, :math:`\rho = \sqrt{u^2+v^2}`.
   That ray is parallel to :math:`X r_1 + Y r_2 + t` for the board point ``(X, Y, 0)``;
   the third component of their cross product, :math:`u (r_{21}X + r_{22}Y + t_2) -
   v (r_{11}X + r_{12}Y + t_1) = 0`, does not involve :math:`a` and gives, per view, six
   pose entries up to scale by SVD. Orthonormality gives :math:`r_{31}, r_{32}` up to one
   sign per view (a tilt towards or away from the camera, which one view cannot tell); the
   signs are chosen jointly (each view against the most tilted one, then any single switch
   that lowers the joint residual), and the other two cross-product components give
   :math:`a_0, a_2, a_3, a_4` and every :math:`t_3` by linear least squares. The mirror
   image of the scene through the camera centre fits as well; it is the one whose axis ray
   points backwards (:math:`a_0 < 0`), and is flipped.
2. **The model from the rays**: :math:`\theta(\rho) = \operatorname{atan2}(\rho,
   a(\rho))` at the observed radii, and the model's :math:`r(\theta)` fitted to it by linear
   least squares (``f``, or ``f`` and ``f k_i`` for Kannala-Brandt).
3. **Poses from the rays** (:func:`pose_from_rays`): the rays of each view's corners and its
   board points give ``[r1 r2 t]`` up to scale by a linear fit valid at any incidence angle.
4. **Refinement** of the intrinsics and every pose with the shared sparse
   Levenberg-Marquardt engine (:func:`labkit.calib.bundle.solve_bundle` on
   :func:`labkit.calib.zhang.planar_problem` with the fisheye model's kernel), with the
   covariance of the intrinsics (Schur complement, poses marginalised): :math:`\sigma` for
   every parameter.

The optimum is ``cv2.fisheye.calibrate``'s (flags ``CALIB_RECOMPUTE_EXTRINSIC |
CALIB_FIX_SKEW`` and a good guess) for ``"kb4"``. :func:`calibrate_fisheye_stereo` does the
same for a pair of fisheye cameras (``cv2.fisheye.stereoCalibrate``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size
from labkit.calib.bundle import (
    BundleProblem,
    BundleSolution,
    local_from_poses,
    poses_from_local,
    retract_poses,
    solve_bundle,
)
from labkit.calib.result import CalibrationResult, format_array
from labkit.calib.views import check_inside, check_views, stack_views
from labkit.calib.zhang import planar_problem
from labkit.errors import ConvergenceError, DegenerateConfigurationError
from labkit.geometry import (
    RigidTransform,
    nearest_rotation,
    pose_jacobian,
    rotate_left,
    rvec_from_R,
)
from labkit.models import Equidistant, Equisolid, KannalaBrandt, Orthographic, Stereographic

__all__ = [
    "FISHEYE_CALIBRATION_MODELS",
    "RayPolynomial",
    "ray_polynomial_from_views",
    "pose_from_rays",
    "initial_fisheye",
    "FisheyeCalibration",
    "calibrate_fisheye",
    "fit_fisheye_pose",
    "fit_poses",
    "FisheyeStereoCalibration",
    "calibrate_fisheye_stereo",
]

_KB = ("fx", "fy", "cx", "cy")
#: Lens models :func:`calibrate_fisheye` fits: name -> (labkit.models class, free parameters).
#: The parameters of the class not listed are held at zero (``k2..k4`` of ``"kb1"``).
FISHEYE_CALIBRATION_MODELS: dict[str, tuple[type, tuple[str, ...]]] = {
    "kb4": (KannalaBrandt, (*_KB, "k1", "k2", "k3", "k4")),
    "kb3": (KannalaBrandt, (*_KB, "k1", "k2", "k3")),
    "kb2": (KannalaBrandt, (*_KB, "k1", "k2")),
    "kb1": (KannalaBrandt, (*_KB, "k1")),
    "equidistant": (Equidistant, ("f", "cx", "cy")),
    "equisolid": (Equisolid, ("f", "cx", "cy")),
    "stereographic": (Stereographic, ("f", "cx", "cy")),
    "orthographic": (Orthographic, ("f", "cx", "cy")),
}

_POSE_NAMES = ("rx", "ry", "rz", "tx", "ty", "tz")
#: Boards whose normals all agree within this many degrees are "parallel": no calibration.
_PARALLEL_DEG = 1.0


def _model_entry(model: str) -> tuple[type, tuple[str, ...]]:
    if not isinstance(model, str):
        raise TypeError(f"expected `model` as a str, got {type(model).__name__}")
    key = model.strip().lower().replace("-", "_")
    if key == "kannala_brandt":
        key = "kb4"
    if key not in FISHEYE_CALIBRATION_MODELS:
        raise ValueError(
            f"unknown fisheye model {model!r}; choose one of {sorted(FISHEYE_CALIBRATION_MODELS)}"
        )
    return FISHEYE_CALIBRATION_MODELS[key]


def _canonical_name(model: str) -> str:
    key = model.strip().lower().replace("-", "_")
    return "kb4" if key == "kannala_brandt" else key


# --------------------------------------------------------------------------- closed form


@dataclass(frozen=True, repr=False)
class RayPolynomial:
    r"""The closed-form start of :func:`ray_polynomial_from_views`.

    Attributes
    ----------
    centre : (2,) ndarray
        Pixel the radii are measured from (the image centre).
    coeffs : (4,) ndarray
        :math:`a_0, a_2, a_3, a_4` of :math:`a(\rho)`; a pixel at radius :math:`\rho` sees
        the ray :math:`(u, v, a(\rho))`.
    poses : tuple of RigidTransform
        ``T_cam_board`` of every view from the linear step (rough).
    residual : float
        RMS of the linear system (a scale-free quality hint).
    max_radius : float
        Largest observed radius (px) from ``centre``.
    """

    centre: NDArray[np.float64]
    coeffs: NDArray[np.float64]
    poses: tuple[RigidTransform, ...]
    residual: float
    max_radius: float

    def a(self, rho: ArrayLike) -> NDArray[np.float64]:
        r""":math:`a(\rho)` at radii ``rho`` (px)."""
        r = np.asarray(rho, dtype=np.float64)
        a0, a2, a3, a4 = self.coeffs
        return a0 + r * r * (a2 + r * (a3 + r * a4))

    def theta(self, rho: ArrayLike) -> NDArray[np.float64]:
        r"""Incidence angle (rad) of the ray seen at radius ``rho``: atan2(rho, a(rho))."""
        r = np.asarray(rho, dtype=np.float64)
        return np.arctan2(r, self.a(r))

    def __repr__(self) -> str:
        th = float(np.degrees(self.theta(self.max_radius)))
        return (
            f"RayPolynomial(centre={format_array(self.centre)}, a={format_array(self.coeffs)}, "
            f"views={len(self.poses)}, theta(max radius)={th:.1f} deg)"
        )


def _view_candidates(
    X: NDArray[np.float64], Y: NDArray[np.float64], u: NDArray[np.float64], v: NDArray[np.float64]
) -> list[NDArray[np.float64]]:
    """Both solutions ``[r11 r12 r21 r22 t1 t2 r31 r32]`` of one view's linear step."""
    A = np.column_stack([-v * X, -v * Y, u * X, u * Y, -v, u])
    s = np.linalg.norm(A, axis=0)
    s[s == 0] = 1.0
    _, sv, Vt = np.linalg.svd(A / s, full_matrices=False)
    h = Vt[-1] / s
    r11, r12, r21, r22, t1, t2 = h
    B = -(r11 * r12 + r21 * r22)  # r31 r32
    D = (r12 * r12 + r22 * r22) - (r11 * r11 + r21 * r21)  # r31^2 - r32^2
    x = 0.5 * (D + np.sqrt(D * D + 4 * B * B))  # r31^2
    out = []
    for sgn in (1.0, -1.0):
        r31 = sgn * np.sqrt(max(x, 0.0))
        if abs(r31) > 1e-9 * np.linalg.norm(h[:4]):
            r32 = B / r31
        else:
            r32 = sgn * np.sqrt(max(x - D, 0.0))
        lam = 1.0 / np.sqrt(r11 * r11 + r21 * r21 + r31 * r31)
        sol = lam * np.array([r11, r12, r21, r22, t1, t2, r31, r32])
        xc = sol[0] * X + sol[1] * Y + sol[4]
        yc = sol[2] * X + sol[3] * Y + sol[5]
        if np.sum(u * xc + v * yc) < 0:  # (u, v) must be a positive multiple of (x, y)
            sol = -sol
        out.append(sol)
    return out


_POWERS = (0, 2, 3, 4)


@dataclass(frozen=True)
class _RayBlock:
    """One view's share of the joint linear system, its ``t3`` eliminated (Schur).

    For ``cost(a, t3) = ||M a + m t3 - b||^2`` (``a`` the scaled polynomial): ``A = M^T P M``,
    ``g = M^T P b``, ``c = b^T P b`` with ``P = I - m m^T / m^T m``; ``t3`` is recovered
    from ``mb = m^T b``, ``mM = m^T M``, ``mm = m^T m``.
    """

    A: NDArray[np.float64]
    g: NDArray[np.float64]
    c: float
    mb: float
    mM: NDArray[np.float64]
    mm: float
    rows: int


def _ray_block(
    sol: NDArray[np.float64],
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    u: NDArray[np.float64],
    v: NDArray[np.float64],
    scale: float,
) -> _RayBlock:
    r11, r12, r21, r22, t1, t2, r31, r32 = sol
    A = r21 * X + r22 * Y + t2
    B = r11 * X + r12 * Y + t1
    C = r31 * X + r32 * Y
    rho = np.hypot(u, v) / scale
    Pw = np.column_stack([rho**p for p in _POWERS])
    # -A a(rho) + v t3 = -v C  and  B a(rho) - u t3 = u C
    M = np.vstack([-A[:, None] * Pw, B[:, None] * Pw])
    m = np.concatenate([v, -u])
    b = np.concatenate([-v * C, u * C])
    mm = float(m @ m)
    mM = m @ M
    mb = float(m @ b)
    return _RayBlock(
        A=M.T @ M - np.outer(mM, mM) / mm,
        g=M.T @ b - mM * mb / mm,
        c=float(b @ b) - mb * mb / mm,
        mb=mb,
        mM=mM,
        mm=mm,
        rows=len(b),
    )


def _ray_solve(
    blocks: Sequence[_RayBlock], scale: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Solve for ``a0 a2 a3 a4`` and every ``t3``; returns (a, t3, rms of the system)."""
    A = sum(b.A for b in blocks)
    g = sum(b.g for b in blocks)
    d = np.sqrt(np.abs(np.diag(A)))
    d[d == 0] = 1.0
    try:
        a_s = np.linalg.solve(A / np.outer(d, d), g / d) / d
    except np.linalg.LinAlgError:
        return np.full(4, np.nan), np.full(len(blocks), np.nan), float("inf")
    cost = sum(b.c for b in blocks) - float(g @ a_s)
    t3 = np.array([(b.mb - b.mM @ a_s) / b.mm for b in blocks])
    rows = sum(b.rows for b in blocks)
    a = a_s / scale ** np.array(_POWERS, dtype=np.float64)
    return a, t3, float(np.sqrt(max(cost, 0.0) / rows))


def ray_polynomial_from_views(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    centre: ArrayLike | None = None,
) -> RayPolynomial:
    r"""Closed-form rays of a central camera from planar views, with no guess (step 1).

    Parameters
    ----------
    object_points : sequence of V (N_v, 3) array_like, or one (N, 3) array
        Board points (z = 0).
    image_points : sequence of V (N_v, 2) array_like
        Their pixels.
    image_size : (width, height)
    centre : (2,) array_like, optional
        Pixel to measure radii from; default the image centre ``((w-1)/2, (h-1)/2)``.

    Returns
    -------
    RayPolynomial

    Raises
    ------
    DegenerateConfigurationError
        Fewer than 2 views, or views that do not determine the rays (all boards parallel
        to the image: tilt the board).

    Notes
    -----
    See the module docstring (Scaramuzza et al. 2006). Each view's share of the joint linear
    system is reduced to a 4x4 block with its ``t3`` eliminated (Schur complement), so the
    choice of the tilt signs (each view paired with the most tilted one, then single
    switches while the joint residual drops) costs a few hundred 4x4 solves.

    Examples
    --------
    >>> from labkit.models import Equisolid
    >>> from labkit.synthetic import make_chessboard
    >>> cam = Equisolid(300.0, 639.5, 479.5)
    >>> board = make_chessboard((7, 5), 30.0) - [90.0, 60.0, 0.0]
    >>> poses = [RigidTransform.from_rvec_tvec(r, t) for r, t in [
    ...     ([0.5, 0.1, 0.0], [0.0, 0.0, 300.0]), ([-0.2, 0.6, 0.1], [150.0, 50.0, 250.0]),
    ...     ([0.3, -0.5, 0.0], [-200.0, -80.0, 200.0])]]
    >>> views = [cam.project(T.apply(board)) for T in poses]
    >>> rp = ray_polynomial_from_views(board, views, (1280, 960))
    >>> bool(abs(np.degrees(rp.theta(400.0)) - np.degrees(cam.theta_from_r(400.0))) < 1.0)
    True
    """
    size = check_image_size(image_size)
    obj, img = check_views(object_points, image_points, min_points=6)
    if len(obj) < 2:
        raise DegenerateConfigurationError(
            f"got {len(obj)} view(s); a fisheye calibration needs at least 2 (10-20 views at "
            "varied tilts and positions, out to the edge of the image, give a reliable one)"
        )
    w, h = size
    c = (
        np.array([(w - 1) / 2.0, (h - 1) / 2.0])
        if centre is None
        else np.asarray(centre, dtype=np.float64).reshape(2)
    )
    scale = float(max(np.hypot(*(q - c).T).max() for q in img)) or 1.0
    views = []
    for o, q in zip(obj, img, strict=True):
        u, v = (q - c).T
        cands = _view_candidates(o[:, 0], o[:, 1], u, v)
        blocks = [_ray_block(sol, o[:, 0], o[:, 1], u, v, scale) for sol in cands]
        views.append((cands, blocks))

    def solve(choice: list[int]) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        return _ray_solve(
            [blocks[ch] for (_, blocks), ch in zip(views, choice, strict=True)], scale
        )

    # one view's tilt sign is free (no view alone tells it); the others are chosen relative
    # to the most tilted view, pair by pair, then polished by single switches
    tilt = [float(np.hypot(c_[0][6], c_[0][7])) for c_, _ in views]
    ref = int(np.argmax(tilt))
    choice = [0] * len(views)
    for j in range(len(views)):
        if j != ref:
            pair = [views[ref][1][0]]
            r0 = _ray_solve([*pair, views[j][1][0]], scale)[2]
            r1 = _ray_solve([*pair, views[j][1][1]], scale)[2]
            choice[j] = int(r1 < r0)
    best = solve(choice)[2]
    for _ in range(2 * len(views)):  # sweeps until no single switch helps
        improved = False
        for k in range(len(views)):
            trial = list(choice)
            trial[k] ^= 1
            res = solve(trial)[2]
            if res < best * (1.0 - 1e-9):
                choice, best, improved = trial, res, True
        if not improved:
            break
    a, t3, res = solve(choice)
    if a[0] < 0:  # the mirror image of the scene (the axis ray points backwards): flip it
        choice = [1 - ch for ch in choice]
        a, t3, res = solve(choice)
    if not (np.all(np.isfinite(a)) and a[0] > 0 and np.all(np.isfinite(t3))):
        raise DegenerateConfigurationError(
            "the views do not determine the camera's rays (closed form failed): tilt the board "
            "20-45 degrees in different directions and show it at several places in the image"
        )
    poses = []
    for (cands, _), ch, tz in zip(views, choice, t3, strict=True):
        h8 = cands[ch]
        col1, col2 = h8[[0, 2, 6]], h8[[1, 3, 7]]
        R = nearest_rotation(np.column_stack([col1, col2, np.cross(col1, col2)]))
        poses.append(RigidTransform(R, np.array([h8[4], h8[5], tz])))
    return RayPolynomial(c, a, tuple(poses), res, scale)


def pose_from_rays(board_points: ArrayLike, rays: ArrayLike) -> RigidTransform:
    r"""Pose ``T_cam_board`` of a planar board from the rays that see its points (linear).

    Parameters
    ----------
    board_points : (N, 2) or (N, 3) array_like
        Board points (z = 0), ``N >= 4``, not all on a line.
    rays : (N, 3) array_like
        Directions (any length) from the camera centre to each point, e.g. a model's
        ``unproject``; any incidence angle, behind the image plane too.

    Returns
    -------
    RigidTransform

    Notes
    -----
    :math:`d_i \times (X_i r_1 + Y_i r_2 + t) = 0` is linear in ``[r1 r2 t]``; its null
    vector (SVD, board points normalised) is scaled so that ``|r1|`` and ``|r2|`` average 1,
    signed so the points lie along their rays (not opposite), and ``[r1 r2 r1 x r2]`` is
    made a rotation (nearest in the Frobenius norm). A start for a refinement.

    Examples
    --------
    >>> P = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.2, 0]])
    >>> T = RigidTransform.from_rvec_tvec([0.3, -2.0, 0.1], [1.0, 0.0, -0.5])  # behind: z < 0
    >>> est = pose_from_rays(P, T.apply(P))
    >>> np.round(est.t, 9) + 0.0, bool(np.allclose(est.R, T.R))
    (array([ 1. ,  0. , -0.5]), True)
    """
    P = np.asarray(board_points, dtype=np.float64)
    d = np.asarray(rays, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] not in (2, 3) or d.shape != (P.shape[0], 3) or P.shape[0] < 4:
        raise ValueError(
            f"expected (N, 2|3) board points and (N, 3) rays with N >= 4, got {P.shape} and "
            f"{d.shape}"
        )
    XY = P[:, :2]
    m = XY.mean(axis=0)
    s = float(np.sqrt(np.mean(np.sum((XY - m) ** 2, axis=1)))) or 1.0
    Xn = (XY - m) / s
    dn = d / np.linalg.norm(d, axis=1, keepdims=True)
    S = np.zeros((len(dn), 3, 3))  # [d]x for every ray
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -dn[:, 2], dn[:, 1], -dn[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = dn[:, 2], -dn[:, 1], dn[:, 0]
    Mx = np.concatenate([Xn[:, :1, None] * np.eye(3), Xn[:, 1:2, None] * np.eye(3)], axis=2)
    blocks = np.concatenate([Mx, np.broadcast_to(np.eye(3), (len(dn), 3, 3))], axis=2)
    A = (S @ blocks).reshape(-1, 9)
    _, sv, Vt = np.linalg.svd(A, full_matrices=False)
    if sv[-2] <= 1e-9 * sv[0]:
        raise DegenerateConfigurationError(
            "the board points do not determine a pose (collinear points, or rays from a "
            "degenerate view); use a view with the whole board"
        )
    hv = Vt[-1]
    a1, a2, b = hv[:3], hv[3:6], hv[6:]
    mu_s = 0.5 * (np.linalg.norm(a1) + np.linalg.norm(a2))
    if float(np.sum(dn @ b)) < 0:  # the points must lie along their rays
        a1, a2, b = -a1, -a2, -b
    R = nearest_rotation(np.column_stack([a1, a2, np.cross(a1, a2) / mu_s]) / mu_s)
    mu = mu_s / s
    t = b / mu - R[:, :2] @ m
    return RigidTransform(R, t)


def initial_fisheye(
    model: str,
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points: Sequence[ArrayLike],
    image_size: tuple[int, int],
) -> tuple[Any, tuple[RigidTransform, ...]]:
    """Start a fisheye calibration without a guess (steps 1-3 of the module docstring).

    Parameters
    ----------
    model : str
        A key of :data:`FISHEYE_CALIBRATION_MODELS`.
    object_points, image_points, image_size
        As for :func:`calibrate_fisheye`.

    Returns
    -------
    camera : labkit.models fisheye model
        Principal point at the image centre, the focal length (and Kannala-Brandt
        coefficients) fitted to the closed-form rays.
    poses : tuple of RigidTransform
        ``T_cam_board`` of every view, from the rays of that camera.

    Examples
    --------
    >>> from labkit.models import Equidistant
    >>> from labkit.synthetic import make_chessboard
    >>> cam = Equidistant(350.0, 640.0, 480.0)
    >>> board = make_chessboard((7, 5), 30.0) - [90.0, 60.0, 0.0]
    >>> poses = [RigidTransform.from_rvec_tvec(r, t) for r, t in [
    ...     ([0.5, 0.1, 0.0], [0.0, 0.0, 300.0]), ([-0.2, 0.6, 0.1], [150.0, 50.0, 250.0]),
    ...     ([0.3, -0.5, 0.0], [-200.0, -80.0, 200.0])]]
    >>> views = [cam.project(T.apply(board)) for T in poses]
    >>> start, _ = initial_fisheye("equidistant", board, views, (1280, 960))
    >>> bool(abs(start.f - 350.0) < 10.0)
    True
    """
    cls, free = _model_entry(model)
    size = check_image_size(image_size)
    obj, img = check_views(object_points, image_points, min_points=6)
    rp = ray_polynomial_from_views(obj, img, size)
    rho = np.concatenate([np.hypot(*(q - rp.centre).T) for q in img])
    theta = rp.theta(rho)
    ok = np.isfinite(theta) & (theta > 1e-6)
    rho, theta = rho[ok], theta[ok]
    cx, cy = rp.centre
    if cls is KannalaBrandt:
        nk = sum(1 for n in free if n.startswith("k"))
        G = np.column_stack([theta ** (2 * i + 1) for i in range(nk + 1)])
        coef, *_ = np.linalg.lstsq(G, rho, rcond=None)
        f = float(coef[0])
        k = np.zeros(4)
        if f > 0:
            k[:nk] = coef[1:] / f
        cam = None
        if f > 0 and np.all(np.isfinite(k)):
            try:
                trial = KannalaBrandt(f, f, cx, cy, k=(k[0], k[1], k[2], k[3]))
                if trial.max_theta >= theta.max():
                    cam = trial
            except ValueError:
                cam = None
        if cam is None:  # the polynomial folds inside the data: start from equidistant
            f = float(rho @ theta / (theta @ theta))
            cam = KannalaBrandt(f, f, cx, cy)
    else:
        unit = cls(1.0, 0.0, 0.0)
        g = np.asarray(unit.r_from_theta(np.minimum(theta, unit.max_theta)))
        f = float(rho @ g / (g @ g))
        if not f > 0:
            raise DegenerateConfigurationError(
                f"the {model} model does not fit the closed-form rays at all; try --model kb4"
            )
        if np.isfinite(unit.max_r):  # every observed corner inside the image circle
            f = max(f, 1.02 * float(rho.max()) / unit.max_r)
        cam = cls(f, cx, cy)
    poses: list[RigidTransform] = []
    for o, q in zip(obj, img, strict=True):
        P3 = np.column_stack([o, np.zeros(len(o))])
        rays = cam.unproject(q, invalid="nan")
        good = np.all(np.isfinite(rays), axis=1)
        candidates = [rp.poses[len(poses)]]
        if good.sum() >= 6:
            try:
                candidates.insert(0, pose_from_rays(o[good], rays[good]))
            except DegenerateConfigurationError:
                pass
        for T0 in candidates:  # the first whose corners all have an image
            if np.all(np.isfinite(cam.project(T0.apply(P3), invalid="nan"))):
                break
        poses.append(T0)
    return cam, tuple(poses)


# --------------------------------------------------------------------------- result


@dataclass(frozen=True, repr=False, kw_only=True)
class FisheyeCalibration(CalibrationResult):
    """Result of :func:`calibrate_fisheye` (frozen; the contract of :mod:`labkit.calib.result`).

    Attributes
    ----------
    camera : KannalaBrandt, Equidistant, Equisolid, Stereographic or Orthographic
        The calibrated model (:mod:`labkit.models.fisheye`).
    residuals : tuple of (N_v, 2) ndarray
        Observed minus predicted pixels per view.
    rms : float
        ``sqrt(sum of squared residuals / number of points)``, px (OpenCV's definition).
    param_names, params, covariance, std
        The free intrinsics, their values, covariance (poses marginalised) and 1 sigma.
    poses : tuple of RigidTransform
        ``T_cam_board`` of every view.
    per_view_rms : (V,) ndarray
    image_size : (width, height)
    model : str
        The key of :data:`FISHEYE_CALIBRATION_MODELS` (``"kb4"``, ``"equisolid"``, ...).
    object_points, image_points : tuple of (N_v, 2) ndarray
    iterations : int
    converged : bool
    """

    per_view_rms: NDArray[np.float64]
    image_size: tuple[int, int]
    model: str
    object_points: tuple[NDArray[np.float64], ...] = field(default=())
    image_points: tuple[NDArray[np.float64], ...] = field(default=())
    iterations: int = 0
    converged: bool = True

    @property
    def K(self) -> NDArray[np.float64]:
        """``(3, 3)`` camera matrix (``fx = fy = f`` for the one-focal-length models)."""
        return np.asarray(self.camera.K)

    @property
    def D(self) -> NDArray[np.float64]:
        """``(4,)`` ``cv2.fisheye`` coefficients ``k1..k4`` (zeros for the other models)."""
        return np.asarray(getattr(self.camera, "coeffs", np.zeros(4)), dtype=np.float64)

    @property
    def rvecs(self) -> NDArray[np.float64]:
        """``(V, 3)`` rotation vectors of ``poses``."""
        return np.array([T.rvec for T in self.poses]).reshape(-1, 3)

    @property
    def tvecs(self) -> NDArray[np.float64]:
        """``(V, 3)`` translations of ``poses``."""
        return np.array([T.t for T in self.poses]).reshape(-1, 3)

    @property
    def n_views(self) -> int:
        """Number of views."""
        return len(self.poses)

    @property
    def max_incidence_deg(self) -> float:
        """Largest angle (degrees) between the optical axis and a ray to an observed corner."""
        worst = 0.0
        for T, o in zip(self.poses, self.object_points, strict=True):
            p = T.apply(np.column_stack([o, np.zeros(len(o))]))
            th = np.degrees(np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2]))
            worst = max(worst, float(th.max()))
        return worst

    def summary(self) -> str:
        """Return a short table: each free intrinsic with its 1 sigma, then the RMS."""
        std = self.std
        lines = [
            f"{n:>5} = {v:12.6f} +- {std[n]:.6f} (1 sigma)"
            for n, v in zip(self.param_names, self.params, strict=True)
        ]
        lines.append(
            f"  rms = {self.rms:.6f} px over {self.n_views} views (up to "
            f"{self.max_incidence_deg:.1f} deg off the axis)"
        )
        return "\n".join(lines)

    def __repr__(self) -> str:
        body = ", ".join(f"{n}={v:.4g}" for n, v in zip(self.param_names, self.params, strict=True))
        return (
            f"FisheyeCalibration(model={self.model!r}, views={self.n_views}, "
            f"rms={self.rms:.4f} px, {body})"
        )


# --------------------------------------------------------------------------- calibration


def _full_params(cam: Any) -> NDArray[np.float64]:
    return np.asarray(cam.params, dtype=np.float64).copy()


def _free_index(cls: type, free: Sequence[str]) -> NDArray[np.intp]:
    names = cls.PARAM_NAMES  # type: ignore[attr-defined]
    return np.array([names.index(n) for n in free], dtype=np.intp)


def _check_fix(fix: Sequence[str], free: tuple[str, ...], model: str) -> tuple[str, ...]:
    fixed = tuple(fix)
    bad = [n for n in fixed if n not in free]
    if bad:
        raise ValueError(
            f"cannot fix {bad}: the free parameters of {model!r} are {free}; name some of those"
        )
    out = tuple(n for n in free if n not in fixed)
    if not out:
        raise ValueError(f"`fix` holds every parameter of {model!r}: nothing is left to fit")
    return out


def _solve_planar(
    cls: type,
    full0: NDArray[np.float64],
    free: tuple[str, ...],
    poses0: Sequence[RigidTransform],
    P: NDArray[np.float64],
    Q: NDArray[np.float64],
    view: NDArray[np.intp],
    max_iter: int,
) -> BundleSolution:
    problem = planar_problem(P, Q, view, full0, free, model=cls)
    idx = _free_index(cls, free)
    try:
        sol = solve_bundle(problem, full0[idx], local_from_poses(poses0), max_iter=max_iter)
    except ConvergenceError:
        raise ConvergenceError(
            "the fisheye refinement could not start (a corner projects outside the model's "
            "field of view from the closed-form start); check that --board matches the board "
            "and that the images come from one camera"
        ) from None
    if not np.isfinite(sol.cost):
        raise ConvergenceError(
            "the fisheye refinement diverged (non-finite reprojection error); check the "
            "corner detections and try model='kb4'"
        )
    return sol


def calibrate_fisheye(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    model: str = "kb4",
    fix: Sequence[str] = (),
    initial: Any = None,
    max_iter: int = 200,
) -> FisheyeCalibration:
    """Calibrate a fisheye camera from V views of a planar board (no guess needed).

    Parameters
    ----------
    object_points : sequence of V (N_v, 3) array_like, or one (N, 3) array
        Board points in the board frame, z = 0 (one array: the same board in every view).
    image_points : sequence of V (N_v, 2) array_like
        Their pixels.
    image_size : (width, height)
    model : str, keyword-only
        ``"kb4"`` (Kannala-Brandt, ``cv2.fisheye``; default), ``"kb3"``, ``"kb2"``,
        ``"kb1"``, ``"equidistant"``, ``"equisolid"``, ``"stereographic"`` or
        ``"orthographic"`` (:data:`FISHEYE_CALIBRATION_MODELS`).
    fix : sequence of str, keyword-only
        Free parameters to hold at their start (e.g. ``("cx", "cy")`` with ``initial``).
    initial : labkit.models fisheye model, optional, keyword-only
        Start from this camera instead of the closed form (poses from its rays).
    max_iter : int, keyword-only
        Levenberg-Marquardt linear solves.

    Returns
    -------
    FisheyeCalibration

    Raises
    ------
    ValueError
        Mismatched counts, points outside the image, unknown model or fixed names.
    DegenerateConfigurationError
        Too few views or points, views that do not determine the rays, or parameters the
        data cannot separate (e.g. ``k3, k4`` of a narrow field of view: use ``"kb2"``).
    ConvergenceError
        The refinement could not start or diverged.

    Notes
    -----
    Minimises ``sum_v sum_i ||q_vi - pi(theta, T_v P_i)||^2`` over the free intrinsics and
    every pose with :func:`labkit.calib.bundle.solve_bundle` (the module docstring says how
    it starts). ``std`` is ``sqrt(diag(sigma^2 S^-1))``, ``S`` the Schur complement onto the
    intrinsics and ``sigma^2 = sum r^2 / (2N - n)``: 1 sigma.

    Examples
    --------
    >>> from labkit.models import KannalaBrandt
    >>> from labkit.synthetic import make_chessboard
    >>> cam = KannalaBrandt(320.0, 321.0, 645.0, 478.0, k=(0.05, -0.01, 0.002, 0.0))
    >>> board = make_chessboard((9, 6), 30.0) - [120.0, 75.0, 0.0]
    >>> poses = [RigidTransform.from_rvec_tvec(r, t) for r, t in [
    ...     ([0.5, 0.1, 0.0], [0.0, 0.0, 300.0]), ([-0.2, 0.6, 0.1], [250.0, 50.0, 250.0]),
    ...     ([0.3, -0.5, 0.0], [-260.0, -80.0, 200.0]), ([0.0, 0.4, -0.2], [0.0, 200.0, 220.0]),
    ...     ([-0.5, -0.3, 0.2], [-100.0, -220.0, 260.0]),
    ...     ([0.2, 0.2, 1.0], [200.0, -150.0, 300.0])]]
    >>> views = [cam.project(T.apply(board)) for T in poses]
    >>> cal = calibrate_fisheye(board, views, (1280, 960))
    >>> np.round(cal.params, 6)
    array([ 3.20e+02,  3.21e+02,  6.45e+02,  4.78e+02,  5.00e-02, -1.00e-02,
            2.00e-03,  0.00e+00])
    >>> cal.rms < 1e-9
    True
    """
    size = check_image_size(image_size)
    name = _canonical_name(model) if isinstance(model, str) else model
    cls, all_free = _model_entry(model)
    free = _check_fix(fix, all_free, name)
    obj, img = check_views(object_points, image_points)
    nv = len(obj)
    if nv < 2:
        raise DegenerateConfigurationError(
            f"got {nv} view(s); a fisheye calibration needs at least 2 views of the board "
            "(10-20 at varied tilts, out to the edge of the image, give a reliable one)"
        )
    n_points = sum(len(q) for q in img)
    n_params = len(free) + 6 * nv
    if 2 * n_points <= n_params:
        raise DegenerateConfigurationError(
            f"{n_points} points give {2 * n_points} equations for {n_params} unknowns; add "
            "views or use a board with more corners"
        )
    check_inside(img, size)
    cam0: Any
    if initial is None:
        cam0, poses0 = initial_fisheye(name, obj, img, size)
    else:
        if not isinstance(initial, cls):
            raise TypeError(
                f"expected `initial` to be a {cls.__name__} for model {name!r}, got "
                f"{type(initial).__name__}"
            )
        cam0 = initial
        poses0 = tuple(
            pose_from_rays(o, cam0.unproject(q, invalid="nan"))
            for o, q in zip(obj, img, strict=True)
        )
    full0 = _full_params(cam0)
    names = cls.PARAM_NAMES  # type: ignore[attr-defined]
    for i, n in enumerate(names):  # the coefficients beyond the model's order stay zero
        if n.startswith("k") and n not in all_free:
            full0[i] = 0.0
    P, Q, view = stack_views(obj, img)
    sol = _solve_planar(cls, full0, free, poses0, P, Q, view, max_iter)
    full = full0.copy()
    full[_free_index(cls, free)] = sol.x_global
    resid = sol.residuals.reshape(-1, 2)
    Rs, ts = poses_from_local(sol.x_local)
    normals = Rs[:, :, 2]
    spread = float(np.degrees(np.arccos(np.clip(np.abs(normals @ normals.T), 0.0, 1.0))).max())
    if spread < _PARALLEL_DEG:
        raise DegenerateConfigurationError(
            f"all {nv} boards are parallel (their normals agree within {spread:.2g} degrees): "
            "the focal length and the lens coefficients are then not determined; retake "
            "views with the board tilted 20-45 degrees about different axes"
        )
    counts = [len(q) for q in img]
    return FisheyeCalibration(
        camera=cls.from_params(full),  # type: ignore[attr-defined]
        residuals=tuple(np.split(resid, np.cumsum(counts)[:-1])),
        rms=sol.rms(),
        param_names=sol.global_names,
        params=sol.x_global.copy(),
        covariance=sol.covariance,
        poses=tuple(RigidTransform(R, t) for R, t in zip(Rs, ts, strict=True)),
        per_view_rms=sol.per_view_rms(),
        image_size=size,
        model=name,
        object_points=tuple(o.copy() for o in obj),
        image_points=tuple(q.copy() for q in img),
        iterations=sol.iterations,
        converged=sol.converged,
    )


def fit_fisheye_pose(camera: Any, board_points: ArrayLike, q: ArrayLike) -> RigidTransform:
    """Pose ``T_cam_board`` of one view with the intrinsics held fixed (any incidence angle).

    The held-out test of :mod:`labkit.calibtool.model_choice` gives a test view its own pose
    with this: :func:`pose_from_rays` on the camera's rays, then the shared engine over the
    pose alone.

    Parameters
    ----------
    camera : labkit.models camera (pinhole or fisheye), or a calibration result
    board_points : (N, 2) or (N, 3) array_like
    q : (N, 2) array_like

    Returns
    -------
    RigidTransform

    Examples
    --------
    >>> from labkit.models import Equisolid
    >>> cam = Equisolid(300.0, 320.0, 240.0)
    >>> P = np.array([[x, y, 0.0] for x in range(4) for y in range(3)]) * 30.0
    >>> T = RigidTransform.from_rvec_tvec([0.0, 2.2, 0.0], [0.0, 0.0, 60.0])  # beyond 90 deg
    >>> est = fit_fisheye_pose(cam, P, cam.project(T.apply(P)))
    >>> bool(np.allclose(est.t, T.t, atol=1e-6))
    True
    """
    cam = camera
    if hasattr(camera, "camera") and not hasattr(camera, "project"):  # a result
        cam = camera.camera
    P = np.asarray(board_points, dtype=np.float64)
    if P.ndim == 2 and P.shape[1] == 2:
        P = np.column_stack([P, np.zeros(len(P))])
    qq = np.asarray(q, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or qq.shape != (P.shape[0], 2) or P.shape[0] < 4:
        raise ValueError(
            f"expected (N, 3) board points and (N, 2) pixels with N >= 4, got {P.shape} and "
            f"{qq.shape}"
        )
    rays = cam.unproject(qq, invalid="nan")
    good = np.all(np.isfinite(rays), axis=1)
    if good.sum() < 4:
        raise DegenerateConfigurationError(
            "fewer than 4 of the view's pixels lie inside the camera's field of view: the "
            "camera does not fit this view"
        )
    T0 = pose_from_rays(P[good], rays[good])
    params = np.asarray(cam.params, dtype=np.float64)
    kernel = type(cam).project_params

    def evaluate(
        g: NDArray[np.float64], _loc: NDArray[np.float64], jacobians: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, None]:
        T = RigidTransform.from_rvec_tvec(g[:3], g[3:])
        Rp = P @ T.R.T
        out = kernel(params, Rp + T.t, jacobians=jacobians, invalid="nan")
        if not jacobians:
            return (qq - out).ravel(), None, None
        return (qq - out[0]).ravel(), pose_jacobian(Rp, chain=out[1]).reshape(-1, 6), None

    def retract(
        g: NDArray[np.float64],
        L: NDArray[np.float64],
        dg: NDArray[np.float64],
        dL: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        R = rotate_left(RigidTransform.from_rvec_tvec(g[:3], g[3:]).R, dg[:3])
        return np.concatenate([rvec_from_R(R), g[3:] + dg[3:]]), L

    problem = BundleProblem(
        evaluate,
        np.zeros(2 * P.shape[0], dtype=np.intp),
        retract=retract,
        global_names=_POSE_NAMES,
    )
    try:
        sol = solve_bundle(problem, np.concatenate([T0.rvec, T0.t]), max_iter=100)
    except ConvergenceError:
        return T0
    return RigidTransform.from_rvec_tvec(sol.x_global[:3], sol.x_global[3:])


def fit_poses(
    camera: Any, object_points: Sequence[ArrayLike] | ArrayLike, image_points: Sequence[ArrayLike]
) -> tuple[tuple[RigidTransform, ...], NDArray[np.float64]]:
    """Every view's pose with the intrinsics held fixed, in one sparse solve (any model).

    The held-out tests (:mod:`labkit.calibtool.model_choice`, the one-camera check of
    :mod:`labkit.calibtool.advice`) give each test view its own pose with this: the views'
    poses are independent local blocks of one :func:`labkit.calib.bundle.solve_bundle`
    problem with no global parameter, started by :func:`pose_from_rays`.

    Parameters
    ----------
    camera : labkit.models camera (pinhole or fisheye), or a calibration result
    object_points : sequence of V (N_v, 3) array_like, or one (N, 3) array
    image_points : sequence of V (N_v, 2) array_like

    Returns
    -------
    poses : tuple of RigidTransform
        ``T_cam_board`` of each view.
    per_view_rms : (V,) ndarray
        Reprojection RMS of each view at its pose, px (``inf`` if the camera cannot see a
        view at all).

    Examples
    --------
    >>> from labkit.models import Equisolid
    >>> cam = Equisolid(300.0, 320.0, 240.0)
    >>> P = np.array([[x, y, 0.0] for x in range(4) for y in range(3)]) * 30.0
    >>> Ts = [RigidTransform.from_rvec_tvec([0.0, a, 0.0], [0.0, 0.0, 60.0]) for a in (0.5, 2.2)]
    >>> poses, rms = fit_poses(cam, P, [cam.project(T.apply(P)) for T in Ts])
    >>> bool(np.allclose(poses[1].t, Ts[1].t, atol=1e-6)), bool(rms.max() < 1e-9)
    (True, True)
    """
    cam = camera
    if hasattr(camera, "camera") and not hasattr(camera, "project"):  # a result
        cam = camera.camera
    obj, img = check_views(object_points, image_points)
    counts = [len(q) for q in img]
    cuts = np.cumsum(counts)[:-1]
    all_rays = np.split(cam.unproject(np.vstack(img), invalid="nan"), cuts)  # one call
    starts: list[RigidTransform | None] = []
    for o, rays in zip(obj, all_rays, strict=True):
        good = np.all(np.isfinite(rays), axis=1)
        if good.sum() < 4:
            starts.append(None)
            continue
        try:
            starts.append(pose_from_rays(o[good], rays[good]))
        except DegenerateConfigurationError:
            starts.append(None)
    rms = np.full(len(img), np.inf)
    poses: list[RigidTransform] = [RigidTransform(np.eye(3), np.zeros(3))] * len(img)
    # a view whose start pose puts a corner outside the field of view cannot start the solve
    cand = [i for i, T in enumerate(starts) if T is not None]
    ok: list[int] = []
    if cand:
        placed = [
            starts[i].apply(np.column_stack([obj[i], np.zeros(len(obj[i]))]))  # type: ignore[union-attr]
            for i in cand
        ]
        vis = cam.project(np.vstack(placed), invalid="nan")
        seen = np.split(np.all(np.isfinite(vis), axis=1), np.cumsum([len(x) for x in placed])[:-1])
        ok = [i for i, s_ in zip(cand, seen, strict=True) if bool(np.all(s_))]
    if not ok:
        return tuple(poses), rms
    P, Q, view = stack_views([obj[i] for i in ok], [img[i] for i in ok])
    params = _full_params(cam)
    kernel = type(cam).project_params

    def evaluate(
        g: NDArray[np.float64], L: NDArray[np.float64], jacobians: bool
    ) -> tuple[NDArray[np.float64], None, NDArray[np.float64] | None]:
        Rs, ts = poses_from_local(L)
        Rp = np.einsum("nij,nj->ni", Rs[view], P)
        out = kernel(params, Rp + ts[view], jacobians=jacobians, invalid="nan")
        if not jacobians:
            return (Q - out).ravel(), None, None
        return (Q - out[0]).ravel(), None, pose_jacobian(Rp, chain=out[1]).reshape(-1, 6)

    problem = BundleProblem(
        evaluate,
        np.repeat(view, 2),
        retract=lambda g, L, dg, dL: (g, retract_poses(L, dL)),
        local_names=_POSE_NAMES,
        local_dim=6,
    )
    try:
        sol = solve_bundle(
            problem, np.zeros(0), local_from_poses([starts[i] for i in ok]), max_iter=100
        )
    except (ConvergenceError, DegenerateConfigurationError):
        return tuple(poses), rms
    Rs, ts = poses_from_local(sol.x_local)
    pv = sol.per_view_rms()
    for k, i in enumerate(ok):
        poses[i] = RigidTransform(Rs[k], ts[k])
        rms[i] = pv[k]
    return tuple(poses), rms


# --------------------------------------------------------------------------- stereo


@dataclass(frozen=True, repr=False, kw_only=True)
class FisheyeStereoCalibration(CalibrationResult):
    """Result of :func:`calibrate_fisheye_stereo` (the contract of :mod:`labkit.calib.result`).

    Attributes
    ----------
    camera, camera_right : fisheye models
        Left (reference) and right camera.
    T_right_left : RigidTransform
        ``p_right = T_right_left.apply(p_left)`` (OpenCV's ``R, T``), board units.
    residuals : tuple of (2 N_v, 2) ndarray
        Observed minus predicted per view: left points, then right points.
    residuals_left, residuals_right : tuple of (N_v, 2) ndarray
    rms : float
        Over the points of both cameras (``cv2.fisheye.stereoCalibrate``'s value).
    param_names, params, covariance, std
        ``left.<name>``, ``right.<name>`` for the free intrinsics (unless fixed), then
        ``rx ry rz tx ty tz`` of ``T_right_left``.
    poses : tuple of RigidTransform
        ``T_left_board`` of every view.
    per_view_rms : (V, 2) ndarray
    left, right : FisheyeCalibration
        The mono calibrations used to start.
    image_size : (width, height)
    model : str
    fix_intrinsics : bool
    iterations : int
    converged : bool
    """

    camera_right: Any
    T_right_left: RigidTransform
    residuals_left: tuple[NDArray[np.float64], ...]
    residuals_right: tuple[NDArray[np.float64], ...]
    per_view_rms: NDArray[np.float64]
    left: FisheyeCalibration
    right: FisheyeCalibration
    image_size: tuple[int, int]
    model: str
    fix_intrinsics: bool
    iterations: int = 0
    converged: bool = True

    @property
    def baseline(self) -> float:
        """Distance between the two optical centres, ``||T_right_left.t||``."""
        return float(np.linalg.norm(self.T_right_left.t))

    def __repr__(self) -> str:
        T = self.T_right_left
        return (
            f"FisheyeStereoCalibration(model={self.model!r}, views={len(self.poses)}, "
            f"rms={self.rms:.4f} px, om={format_array(T.rvec)}, t={format_array(T.t)}, "
            f"baseline={self.baseline:.4f}, fix_intrinsics={self.fix_intrinsics})"
        )


def _stereo_problem(
    cls: type,
    P: NDArray[np.float64],
    QL: NDArray[np.float64],
    QR: NDArray[np.float64],
    view: NDArray[np.intp],
    full_l: NDArray[np.float64],
    full_r: NDArray[np.float64],
    free: tuple[str, ...],
    fix_intrinsics: bool,
) -> tuple[BundleProblem, Any]:
    idx = _free_index(cls, free)
    ni = 0 if fix_intrinsics else idx.size
    k = 2 * ni
    ng = k + 6
    row_view = np.concatenate([np.repeat(view, 2), np.repeat(view, 2)])
    order = np.argsort(row_view, kind="stable")
    kernel = cls.project_params  # type: ignore[attr-defined]

    def unpack(g: NDArray[np.float64]) -> tuple[Any, Any, RigidTransform]:
        fl, fr = full_l.copy(), full_r.copy()
        if ni:
            fl[idx] = g[:ni]
            fr[idx] = g[ni:k]
        return fl, fr, RigidTransform.from_rvec_tvec(g[k : k + 3], g[k + 3 : k + 6])

    def evaluate(
        g: NDArray[np.float64], L: NDArray[np.float64], jacobians: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, NDArray[np.float64] | None]:
        fl, fr, T_rl = unpack(g)
        Rs, ts = poses_from_local(L)
        RP = np.einsum("nij,nj->ni", Rs[view], P)
        p_l = RP + ts[view]
        p_r = p_l @ T_rl.R.T + T_rl.t
        outL = kernel(fl, p_l, invalid="nan", jacobians=jacobians)
        outR = kernel(fr, p_r, invalid="nan", jacobians=jacobians)
        qL = outL[0] if jacobians else outL
        qR = outR[0] if jacobians else outR
        r = np.concatenate([(QL - qL).ravel(), (QR - qR).ravel()])[order]
        if not jacobians:
            return r, None, None
        n = P.shape[0]
        HgL = np.zeros((n, 2, ng))
        HgR = np.zeros((n, 2, ng))
        if ni:
            HgL[:, :, :ni] = outL[2][:, :, idx]
            HgR[:, :, ni:k] = outR[2][:, :, idx]
        HgR[:, :, k:] = pose_jacobian(p_r - T_rl.t, chain=outR[1])
        HlL = pose_jacobian(RP, chain=outL[1])
        HlR = pose_jacobian(RP, chain=outR[1] @ T_rl.R)
        Hg = np.concatenate([HgL.reshape(-1, ng), HgR.reshape(-1, ng)])[order]
        Hl = np.concatenate([HlL.reshape(-1, 6), HlR.reshape(-1, 6)])[order]
        return r, Hg, Hl

    def retract(
        g: NDArray[np.float64],
        L: NDArray[np.float64],
        dg: NDArray[np.float64],
        dL: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        out = g + dg
        R_rel = rotate_left(RigidTransform.from_rvec_tvec(g[k : k + 3], [0, 0, 0]).R, dg[k : k + 3])
        out[k : k + 3] = rvec_from_R(R_rel)
        return out, retract_poses(L, dL)

    names = [] if fix_intrinsics else [f"left.{n}" for n in free] + [f"right.{n}" for n in free]
    problem = BundleProblem(
        evaluate,
        row_view[order],
        retract=retract,
        global_names=(*names, *_POSE_NAMES),
        local_names=_POSE_NAMES,
        local_dim=6,
    )
    return problem, unpack


def calibrate_fisheye_stereo(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points_left: Sequence[ArrayLike],
    image_points_right: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    model: str = "kb4",
    fix_intrinsics: bool = False,
    max_iter: int = 200,
) -> FisheyeStereoCalibration:
    """Calibrate a pair of fisheye cameras from V views of a board seen by both.

    Parameters
    ----------
    object_points : sequence of V (N_v, 3) array_like, or one (N, 3) array
        Board points (z = 0), the same corners in both images of a view.
    image_points_left, image_points_right : sequence of V (N_v, 2) array_like
    image_size : (width, height)
        Of both cameras.
    model : str, keyword-only
        As :func:`calibrate_fisheye` (both cameras).
    fix_intrinsics : bool, keyword-only
        Hold the mono intrinsics and refine the relative pose and board poses only
        (``cv2.fisheye.CALIB_FIX_INTRINSIC``).
    max_iter : int, keyword-only

    Returns
    -------
    FisheyeStereoCalibration

    Raises
    ------
    ValueError, DegenerateConfigurationError, ConvergenceError
        As :func:`calibrate_fisheye`, or if the cameras saw different numbers of views or
        points.

    Notes
    -----
    Each camera is calibrated alone first (:func:`calibrate_fisheye`); the median of the
    per-view relative poses ``T_right_board T_left_board^-1`` starts ``T_right_left``; then
    ``sum_v ||q^L_v - pi_L(T_v P)||^2 + ||q^R_v - pi_R(T_RL T_v P)||^2`` is minimised with
    the shared engine over both cameras' intrinsics, ``T_RL`` and the board poses in the
    left camera.

    Examples
    --------
    >>> from labkit.models import KannalaBrandt
    >>> from labkit.synthetic import make_chessboard
    >>> camL = KannalaBrandt(320.0, 321.0, 645.0, 478.0, k=(0.05, -0.01, 0.002, 0.0))
    >>> camR = KannalaBrandt(318.0, 318.5, 640.0, 482.0, k=(0.04, -0.008, 0.001, 0.0))
    >>> T_rl = RigidTransform.from_rvec_tvec([0.02, -0.05, 0.01], [-100.0, 2.0, 1.0])
    >>> board = make_chessboard((9, 6), 30.0) - [120.0, 75.0, 0.0]
    >>> poses = [RigidTransform.from_rvec_tvec(r, t) for r, t in [
    ...     ([0.5, 0.1, 0.0], [0.0, 0.0, 300.0]), ([-0.2, 0.6, 0.1], [250.0, 50.0, 250.0]),
    ...     ([0.3, -0.5, 0.0], [-260.0, -80.0, 200.0]), ([0.0, 0.4, -0.2], [0.0, 200.0, 220.0]),
    ...     ([-0.5, -0.3, 0.2], [-100.0, -220.0, 260.0]),
    ...     ([0.2, 0.2, 1.0], [200.0, -150.0, 300.0])]]
    >>> left = [camL.project(T.apply(board)) for T in poses]
    >>> right = [camR.project((T_rl @ T).apply(board)) for T in poses]
    >>> st = calibrate_fisheye_stereo(board, left, right, (1280, 960))
    >>> np.round(st.T_right_left.t, 6) + 0.0
    array([-100.,    2.,    1.])
    """
    size = check_image_size(image_size)
    name = _canonical_name(model) if isinstance(model, str) else model
    cls, free = _model_entry(model)
    obj, img_l = check_views(object_points, image_points_left)
    _, img_r = check_views(object_points, image_points_right)
    if len(img_l) != len(img_r):
        raise ValueError(
            f"the left camera has {len(img_l)} views but the right has {len(img_r)}; keep only "
            "the views where the board was found in both images"
        )
    for i, (a, b) in enumerate(zip(img_l, img_r, strict=True)):
        if len(a) != len(b):
            raise ValueError(
                f"view {i}: {len(a)} left points but {len(b)} right points; the same corners "
                "must be seen by both cameras"
            )
    left = calibrate_fisheye(obj, img_l, size, model=name, max_iter=max_iter)
    right = calibrate_fisheye(obj, img_r, size, model=name, max_iter=max_iter)
    rel = [Tr @ Tl.inverse for Tl, Tr in zip(left.poses, right.poses, strict=True)]
    ts = np.array([T.t for T in rel])
    rv = np.array([T.rvec for T in rel])
    med = int(np.argmin(np.sum(np.abs(rv - np.median(rv, axis=0)), axis=1)))
    T0 = RigidTransform(rel[med].R, np.median(ts, axis=0))
    P, QL, view = stack_views(obj, img_l)
    QR = np.vstack(img_r)
    full_l, full_r = _full_params(left.camera), _full_params(right.camera)
    problem, unpack = _stereo_problem(cls, P, QL, QR, view, full_l, full_r, free, fix_intrinsics)
    idx = _free_index(cls, free)
    parts = [] if fix_intrinsics else [full_l[idx], full_r[idx]]
    g0 = np.concatenate([*parts, T0.rvec, T0.t])
    sol = solve_bundle(problem, g0, local_from_poses(left.poses), max_iter=max_iter)
    fl, fr, T_rl = unpack(sol.x_global)
    per_view = sol.split(sol.residuals.reshape(-1, 2), point_dim=2)
    res_l = tuple(r[: len(r) // 2] for r in per_view)
    res_r = tuple(r[len(r) // 2 :] for r in per_view)
    rms_l = np.array([np.sqrt(np.mean(np.sum(r**2, axis=1))) for r in res_l])
    rms_r = np.array([np.sqrt(np.mean(np.sum(r**2, axis=1))) for r in res_r])
    Rs, ts_ = poses_from_local(sol.x_local)
    return FisheyeStereoCalibration(
        camera=cls.from_params(fl),  # type: ignore[attr-defined]
        camera_right=cls.from_params(fr),  # type: ignore[attr-defined]
        T_right_left=T_rl,
        residuals=tuple(per_view),
        residuals_left=res_l,
        residuals_right=res_r,
        rms=sol.rms(),
        param_names=sol.global_names,
        params=sol.x_global.copy(),
        covariance=sol.covariance,
        poses=tuple(RigidTransform(R, t) for R, t in zip(Rs, ts_, strict=True)),
        per_view_rms=np.column_stack([rms_l, rms_r]),
        left=left,
        right=right,
        image_size=size,
        model=name,
        fix_intrinsics=fix_intrinsics,
        iterations=sol.iterations,
        converged=sol.converged,
    )
