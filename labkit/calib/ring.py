r"""Ring alignment: all the affine maps of a 360 degree camera ring at once, zero drift.

``n`` cameras stand on a ring; camera ``k`` overlaps camera ``k + 1`` and the last overlaps
the first. Each camera's cylinder image goes into the strip (panorama) through an affine
map :math:`A_k`; camera 0 defines the strip's frame (:math:`A_0 = I`). Chaining the pairwise
registrations :math:`A_{k+1} = A_k \circ G_k` (:math:`G_k` maps camera ``k + 1``'s points to
camera ``k``'s) accumulates their errors: after a full turn camera 0 comes back shifted
vertically, the **drift** (Yebes et al., 2011, sec. III.B).

The paper's remedy, which it calls a "global bundle adjustment", re-estimates all the
pairwise maps together by Levenberg-Marquardt with the constraint that the drift is zero.
No camera or scene point is estimated, so it is a *ring alignment* of affine maps (loop
closure), not a bundle adjustment in the photogrammetric sense. Here the constraint is built
into the parameters: after a full turn camera 0 must reappear shifted by exactly one period
:math:`W` horizontally and not at all vertically,

.. math::

    A_n = \begin{pmatrix} 1 & 0 & W \\ 0 & 1 & 0 \end{pmatrix} A_0, \qquad
    e_{k,m} = A_{k+1}(q_{k,m}) - A_k(p_{k,m}) \quad (k = 0 \dots n-1),

for the correspondences :math:`p_{k,m}` (camera ``k``) :math:`\leftrightarrow q_{k,m}`
(camera ``k + 1``), and the unknowns :math:`A_1 \dots A_{n-1}` (six numbers each) and the
period :math:`W` (one turn in strip pixels, :math:`2\pi f` for cameras that only turn) are
fitted by minimising :math:`\sum \|e\|^2`. The residuals are linear in the unknowns, so
Levenberg-Marquardt converges in a step or two; it runs on labkit's shared estimator engine
(:func:`labkit.calib.bundle.solve_bundle`, a dense problem: every map is a global
parameter, no per-view block) with an analytic Jacobian and gives the parameters'
covariance.

- :func:`ring_residuals` the residual vector (the lab's exercise), :func:`ring_jacobian`;
- :func:`align_ring` the adjustment; :func:`chain_affines` the naive chain and
  :func:`ring_drift` its drift.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_points
from labkit.calib.affine import (
    MOTION_MODELS,
    affine_from_model_params,
    apply_affine,
    check_model,
    compose_affines,
    fit_affine,
    model_basis,
    model_params_from_affine,
)
from labkit.calib.bundle import BundleProblem, solve_bundle
from labkit.errors import DegenerateConfigurationError

__all__ = [
    "RingAlignment",
    "check_ring_matches",
    "ring_param_names",
    "ring_params",
    "affines_from_ring_params",
    "ring_residuals",
    "ring_jacobian",
    "chain_affines",
    "ring_drift",
    "align_ring",
]

Matches = Sequence[tuple[ArrayLike, ArrayLike]]


def check_ring_matches(
    matches: Matches,
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Validate the correspondences of a ring: one ``(p_k, q_k)`` pair of arrays per overlap.

    Pair ``k`` holds ``(N_k, 2)`` points in camera ``k`` and the same scene points in camera
    ``(k + 1) mod n``; ``n = len(matches) >= 2``.

    Examples
    --------
    >>> len(check_ring_matches([([[0, 0]], [[1, 0]]), ([[0, 0]], [[1, 0]])]))
    2
    """
    if isinstance(matches, np.ndarray) or not isinstance(matches, (list, tuple)):
        raise TypeError(
            "expected `matches` as a list with one (p_k, q_k) pair per overlap, got "
            f"{type(matches).__name__}"
        )
    if len(matches) < 2:
        raise ValueError(
            f"a ring needs at least 2 cameras (2 overlaps), got {len(matches)} pair(s)"
        )
    out = []
    for k, pair in enumerate(matches):
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise ValueError(f"matches[{k}] must be a (p, q) pair of (N, 2) arrays")
        p = check_points(pair[0], 2, name=f"matches[{k}][0]")
        q = check_points(pair[1], 2, name=f"matches[{k}][1]")
        if p.shape != q.shape:
            raise ValueError(
                f"matches[{k}]: {p.shape[0]} points in camera {k} but {q.shape[0]} in the "
                "next camera; row i of each must be the same scene point"
            )
        out.append((p, q))
    return out


def ring_param_names(n_cameras: int, model: str = "affine") -> tuple[str, ...]:
    """Names of the ring's parameters: camera 1's, ..., camera n-1's, then ``W``.

    Examples
    --------
    >>> ring_param_names(2)
    ('A1.a11', 'A1.a12', 'A1.a13', 'A1.a21', 'A1.a22', 'A1.a23', 'W')
    >>> ring_param_names(3, "translation")
    ('A1.tx', 'A1.ty', 'A2.tx', 'A2.ty', 'W')
    """
    names = MOTION_MODELS[check_model(model)][0]
    return tuple(f"A{k}.{a}" for k in range(1, n_cameras) for a in names) + ("W",)


def ring_params(
    affines: Sequence[ArrayLike], period: float, model: str = "affine"
) -> NDArray[np.float64]:
    """Pack ``A_1 ... A_{n-1}`` (each ``(2, 3)``; ``affines[0]`` must be the identity) and ``W``.

    Examples
    --------
    >>> ring_params([np.eye(2, 3), [[1, 0, 5], [0, 1, 0]]], 10.0)
    array([ 1.,  0.,  5.,  0.,  1.,  0., 10.])
    >>> ring_params([np.eye(2, 3), [[1, 0, 5], [0, 1, 0]]], 10.0, "translation")
    array([ 5.,  0., 10.])
    """
    A = [np.asarray(a, dtype=float).reshape(2, 3) for a in affines]
    if not np.allclose(A[0], np.eye(2, 3), atol=1e-12):
        raise ValueError("affines[0] must be the identity: camera 0 defines the strip's frame")
    theta = [model_params_from_affine(a, model) for a in A[1:]]
    return np.concatenate([*theta, [float(period)]])


def affines_from_ring_params(
    params: ArrayLike, n_cameras: int, model: str = "affine"
) -> tuple[list[NDArray[np.float64]], float]:
    """Unpack :func:`ring_params`: ``[A_0 = I, A_1, ..., A_{n-1}]`` and the period ``W``.

    Examples
    --------
    >>> A, W = affines_from_ring_params([1, 0, 5, 0, 1, 0, 10.0], 2)
    >>> float(A[1][0, 2]), W
    (5.0, 10.0)
    """
    x = as_float_array(params, "params").reshape(-1)
    k = len(MOTION_MODELS[check_model(model)][0])
    want = k * (n_cameras - 1) + 1
    if x.shape[0] != want:
        raise ValueError(
            f"expected {want} ring parameters for {n_cameras} cameras ({k} per camera after "
            f"the first, then W), got {x.shape[0]}"
        )
    affines = [np.eye(2, 3)] + [
        affine_from_model_params(x[k * i : k * i + k], model) for i in range(n_cameras - 1)
    ]
    return affines, float(x[-1])


def _closing(affines: list[NDArray[np.float64]], period: float) -> NDArray[np.float64]:
    return compose_affines([[1.0, 0.0, period], [0.0, 1.0, 0.0]], affines[0])


def ring_residuals(
    params: ArrayLike, matches: Matches, *, model: str = "affine"
) -> NDArray[np.float64]:
    r"""Residuals of the ring alignment, pair after pair: ``(sum N_k, 2)``, strip pixels.

    Parameters
    ----------
    params : (6 (n - 1) + 1,) array_like
        :math:`A_1 \dots A_{n-1}` row by row, then the period :math:`W`
        (:func:`ring_params`).
    matches : list of n (p_k, q_k) pairs
        Pair ``k``: ``(N_k, 2)`` points in camera ``k`` and in camera ``(k + 1) mod n``.
    model : str, keyword-only
        Motion model of every :math:`A_k` (:data:`~labkit.calib.affine.MOTION_MODELS`);
        ``params`` then holds that model's parameters per camera.

    Returns
    -------
    (sum N_k, 2) ndarray of float64
        :math:`e = A_{k+1}(q) - A_k(p)`, with :math:`A_0 = I` and the closing map
        :math:`A_n = [I \mid (W, 0)]`: zero vertical drift.

    Examples
    --------
    Two cameras facing opposite ways, f = 100 px: half a turn is a shift of 314.16 px. A
    point 90 degrees to the right of camera 0 is 90 degrees to the left of camera 1, and
    the other overlap is the mirror image:

    >>> W = 2 * np.pi * 100.0
    >>> p, q = np.array([[W / 4, 3.0]]), np.array([[-W / 4, 3.0]])
    >>> params = ring_params([np.eye(2, 3), [[1, 0, W / 2], [0, 1, 0]]], W)
    >>> ring_residuals(params, [(p, q), (p, q)]).round(9) + 0.0
    array([[0., 0.],
           [0., 0.]])
    """
    pairs = check_ring_matches(matches)
    affines, W = affines_from_ring_params(params, len(pairs), model)
    closing = _closing(affines, W)
    out = []
    for k, (p, q) in enumerate(pairs):
        nxt = closing if k + 1 == len(pairs) else affines[k + 1]
        out.append(apply_affine(nxt, q) - apply_affine(affines[k], p))
    return np.vstack(out)


def ring_jacobian(
    params: ArrayLike, matches: Matches, *, model: str = "affine"
) -> NDArray[np.float64]:
    r"""``(2 sum N_k, k (n - 1) + 1)`` derivative of ``ring_residuals(...).ravel()``.

    ``k`` parameters per camera (6 for the affine model); the residuals are linear in them,
    :math:`\partial (A q) / \partial \theta_i = B_i [q; 1]`
    (:func:`~labkit.calib.affine.model_basis`).

    Examples
    --------
    >>> p = np.array([[1.0, 2.0]])
    >>> J = ring_jacobian(ring_params([np.eye(2, 3), np.eye(2, 3)], 0.0), [(p, p), (p, p)])
    >>> J.shape, J[0].tolist()
    ((4, 7), [1.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    """
    pairs = check_ring_matches(matches)
    n = len(pairs)
    affines_from_ring_params(params, n, model)  # validates the length
    _, B = model_basis(model)
    k = B.shape[0]
    m = sum(p.shape[0] for p, _ in pairs)
    J = np.zeros((2 * m, k * (n - 1) + 1))
    row = 0
    for pair, (p, q) in enumerate(pairs):
        N = p.shape[0]
        rows = slice(2 * row, 2 * (row + N))
        for cam, pts, sign in ((pair + 1, q, 1.0), (pair, p, -1.0)):
            if cam == n:
                J[2 * row : 2 * (row + N) : 2, -1] += sign  # the closing map's W
                continue
            if cam == 0:
                continue  # A_0 is fixed
            h = np.column_stack([pts, np.ones(N)])
            for i in range(k):
                J[rows, k * (cam - 1) + i] += sign * (h @ B[i].T).reshape(-1)
        row += N
    return J


def chain_affines(
    pairwise: Sequence[ArrayLike],
) -> tuple[list[NDArray[np.float64]], NDArray[np.float64]]:
    r"""Chain pairwise maps into the strip: :math:`A_0 = I`, :math:`A_{k+1} = A_k \circ G_k`.

    Parameters
    ----------
    pairwise : list of n (2, 3) array_like
        :math:`G_k` maps camera ``k + 1``'s points onto camera ``k``'s (fit it with
        ``fit_affine(q_k, p_k)``); the last maps camera 0 onto camera ``n - 1``.

    Returns
    -------
    affines : list of n (2, 3) ndarray
        :math:`A_0 \dots A_{n-1}`.
    closing : (2, 3) ndarray
        :math:`A_n = A_{n-1} \circ G_{n-1}`, where camera 0 lands after a full turn; without
        errors :math:`[I \mid (W, 0)]`.

    Examples
    --------
    >>> G = [[[1, 0, 50], [0, 1, 1.0]]] * 4
    >>> A, closing = chain_affines(G)
    >>> A[2], closing[:, 2]
    (array([[  1.,   0., 100.],
           [  0.,   1.,   2.]]), array([200.,   4.]))
    """
    G = [np.asarray(g, dtype=float).reshape(2, 3) for g in pairwise]
    if len(G) < 2:
        raise ValueError(f"a ring needs at least 2 pairwise maps, got {len(G)}")
    A = [np.eye(2, 3)]
    for g in G[:-1]:
        A.append(compose_affines(A[-1], g))
    return A, compose_affines(A[-1], G[-1])


def ring_drift(closing: ArrayLike, at: ArrayLike = (0.0, 0.0)) -> tuple[float, float]:
    """Where a point of camera 0 lands after a full turn: ``(period, vertical drift)``.

    Parameters
    ----------
    closing : (2, 3) array_like
        The closing map :math:`A_n` (:func:`chain_affines`).
    at : (2,) array_like
        The point of camera 0 (default its cylinder image's centre).

    Returns
    -------
    (float, float)
        Horizontal displacement (the strip's period :math:`W`) and vertical displacement
        (the drift; 0 for a closed ring), pixels.

    Examples
    --------
    >>> ring_drift([[1.0, 0.0, 628.3], [0.002, 1.0, 4.0]], at=(100.0, 0.0))
    (628.3, 4.2)
    """
    c = np.asarray(at, dtype=float).reshape(1, 2)
    d = apply_affine(closing, c)[0] - c[0]
    return float(d[0]), float(d[1])


@dataclass(frozen=True, repr=False, kw_only=True)
class RingAlignment:
    """Result of :func:`align_ring` (labkit's estimator contract).

    Attributes
    ----------
    affines : tuple of n (2, 3) ndarray
        :math:`A_k`: camera ``k``'s cylinder coordinates -> strip coordinates
        (``affines[0]`` is the identity).
    period : float
        :math:`W`, one full turn in strip pixels.
    residuals : tuple of n (N_k, 2) ndarray
        Per overlap, :math:`A_{k+1}(q) - A_k(p)` (camera ``k + 1``'s position minus camera
        ``k``'s: observed minus predicted), strip pixels.
    rms : float
        ``sqrt(mean ||e||^2)`` over all correspondences, pixels.
    per_pair_rms : (n,) ndarray
    drift : (float, float)
        :func:`ring_drift` of the adjusted ring: ``(period, 0)`` by construction.
    param_names, params, covariance, std
        The ``6 (n - 1) + 1`` unknowns (:func:`ring_param_names`).
    camera, poses
        ``None`` and ``()``: no camera model or pose is estimated.
    iterations : int
    converged : bool
    model : str
        The motion model of the maps.
    """

    affines: tuple[NDArray[np.float64], ...]
    period: float
    residuals: tuple[NDArray[np.float64], ...]
    rms: float
    per_pair_rms: NDArray[np.float64]
    drift: tuple[float, float]
    param_names: tuple[str, ...]
    params: NDArray[np.float64]
    covariance: NDArray[np.float64]
    iterations: int
    converged: bool
    camera: Any = None
    poses: tuple[Any, ...] = ()
    model: str = "affine"

    @property
    def std(self) -> dict[str, float]:
        """``{name: 1 sigma}`` of the parameters."""
        s = np.sqrt(np.abs(np.diag(self.covariance)))
        return {n: float(v) for n, v in zip(self.param_names, s, strict=True)}

    @property
    def n_cameras(self) -> int:
        """Number of cameras on the ring."""
        return len(self.affines)

    def __repr__(self) -> str:
        return (
            f"RingAlignment(n_cameras={self.n_cameras}, period={self.period:.4f} px, "
            f"rms={self.rms:.4g} px, drift={self.drift[1]:.3g} px, converged={self.converged})"
        )


def align_ring(
    matches: Matches,
    *,
    model: str = "affine",
    initial: tuple[Sequence[ArrayLike], float] | None = None,
    max_iter: int = 100,
) -> RingAlignment:
    r"""Fit all the maps of a camera ring together, with zero vertical drift.

    Parameters
    ----------
    matches : list of n (p_k, q_k) pairs
        Correspondences of each overlap (:func:`ring_residuals`), RANSAC inliers.
    model : {'affine', 'similarity', 'translation'}, keyword-only
        Motion model of every camera's map (Eq. 5's affine by default).
    initial : (affines, period), keyword-only, optional
        Start; default the chain of pairwise least-squares fits (:func:`chain_affines`).
    max_iter : int, keyword-only
        Iteration budget of the engine (a step or two suffice: the problem is linear).

    Returns
    -------
    RingAlignment

    Raises
    ------
    DegenerateConfigurationError
        Too few correspondences: each camera's map needs three non-collinear points in its
        overlaps.

    Examples
    --------
    Four cameras 90 degrees apart on a common axis, f = 100 px: each map is a shift.

    >>> f, W = 100.0, 2 * np.pi * 100.0
    >>> g = np.random.default_rng(0)
    >>> pts = [g.uniform(-40, 40, (6, 2)) + [W / 8, 0] for _ in range(4)]
    >>> matches = [(p, p - [W / 4, 0]) for p in pts]
    >>> ring = align_ring(matches)
    >>> [round(float(A[0, 2]), 6) for A in ring.affines], round(ring.period / W, 12)
    ([0.0, 157.079633, 314.159265, 471.238898], 1.0)
    """
    pairs = check_ring_matches(matches)
    n = len(pairs)
    model = check_model(model)
    m = sum(p.shape[0] for p, _ in pairs)
    n_par = len(MOTION_MODELS[model][0]) * (n - 1) + 1
    if 2 * m < n_par:
        raise DegenerateConfigurationError(
            f"{m} correspondences give {2 * m} equations for {n_par} unknowns ({n} cameras): "
            "give each overlap at least 3 non-collinear correspondences"
        )
    if initial is None:
        G = [fit_affine(q, p, model=model).A for p, q in pairs]
        A0, closing = chain_affines(G)
        W0 = ring_drift(closing)[0]
    else:
        A0 = [np.asarray(a, dtype=float).reshape(2, 3) for a in initial[0]]
        W0 = float(initial[1])
    x0 = ring_params(A0, W0, model)
    n_rows = 2 * m

    def evaluate(
        g: NDArray[np.float64], _local: NDArray[np.float64], jacobians: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, None]:
        # the engine's sign: r = observed - predicted and H = d(predicted)/dx; the ring's
        # residual e is such an r (camera k + 1's position "observed", camera k's "predicted"
        # after moving both), so H = -de/dx
        e = ring_residuals(g, pairs, model=model).ravel()
        return e, (-ring_jacobian(g, pairs, model=model) if jacobians else None), None

    problem = BundleProblem(
        evaluate,
        np.zeros(n_rows, dtype=np.intp),
        global_names=ring_param_names(n, model),
    )
    sol = solve_bundle(problem, x0, max_iter=max_iter)
    x = sol.x_global
    affines, W = affines_from_ring_params(x, n, model)
    res = ring_residuals(x, pairs, model=model)
    sizes = np.cumsum([p.shape[0] for p, _ in pairs])[:-1]
    per = tuple(np.split(res, sizes))
    for r in per:
        r.setflags(write=False)
    closing = _closing(affines, W)
    return RingAlignment(
        affines=tuple(affines),
        period=W,
        residuals=per,
        rms=float(np.sqrt((res**2).sum(axis=1).mean())),
        per_pair_rms=np.array([np.sqrt((r**2).sum(axis=1).mean()) for r in per]),
        drift=ring_drift(closing),
        param_names=ring_param_names(n, model),
        params=x.copy(),
        covariance=sol.covariance,
        iterations=sol.iterations,
        converged=sol.converged,
        model=model,
    )
