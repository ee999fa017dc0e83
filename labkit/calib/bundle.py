r"""The shared estimator engine: sparse Levenberg-Marquardt over shared + per-view parameters.

Many calibrations have the same structure: a few *global* parameters shared by every
observation (a camera's intrinsics, a stereo pair's relative pose, a laser plane's model,
a posture) and a block of *local* parameters per view (the board pose in each image).
Every residual row depends on the global parameters and on the local parameters of its own
view only, so the normal equations have the block-arrow form

.. math::

    \begin{pmatrix} U & W \\ W^T & \mathrm{diag}(V_1, \dots, V_n) \end{pmatrix}
    \begin{pmatrix} \delta_g \\ \delta_l \end{pmatrix} =
    \begin{pmatrix} H_g^T r \\ H_l^T r \end{pmatrix}

and are reduced to the global block with the Schur complement
:math:`S = U - \sum_v W_v V_v^{-1} W_v^T` (Triggs et al., "Bundle adjustment - a modern
synthesis", 2000, sec. 6.1), which costs :math:`O(n_{views})`, not :math:`O(n_{views}^3)`.
At the optimum :math:`\sigma^2 S^{-1}` is the covariance of the global parameters with the
local ones marginalised out (what OpenCV's ``stdDeviationsIntrinsics`` reports).

One engine serves Zhang's method (:func:`labkit.calib.zhang.calibrate_zhang`), stereo
(:func:`labkit.calib.stereo.calibrate_stereo`), the board pose
(:func:`labkit.calib.board_pose.fit_board_pose`, global only) and the star posture
(:func:`labkit.calib.posture.calibrate_star_posture`). A fisheye calibration uses it as
Zhang does with another lens model; a galvo-scanner calibration puts the plane model in
the global block and per-position unknowns in the local one; a linear-sensor GLSDC or a
surround-view ring alignment (all camera poses global, ``n_local = 0``) is a dense problem
it solves the same way.

The problem definition (:class:`BundleProblem`)
------------------------------------------------
- ``evaluate(x_global, x_local, jacobians)`` returns ``(r, H_g, H_l)``: the residuals
  **observed minus predicted** (labkit's sign, ``docs/conventions.md``), already whitened
  if the observations have unequal noise (divide row ``i`` and its Jacobian rows by
  ``sigma_i``), and the derivatives of the *prediction* (not of the residual) by the global
  parameters ``(M, n_g)`` and by the row's own view's local parameters ``(M, n_l)``, as in
  differential correction: :math:`\delta = (H^T H)^{-1} H^T r`. With ``jacobians=False``
  the two may be ``None``.
- ``view_index`` ``(M,)``: the view of each row, non-decreasing (rows grouped by view).
- ``retract(x_global, x_local, d_global, d_local)``: the update, ``x + d`` by default;
  parameters on a manifold (rotations) supply their own, e.g. :func:`retract_poses`.
- ``global_names`` / ``local_names``: parameter names for results and error messages.

Examples
--------
Five lines share a slope ``a`` (global) and each has its own offset ``b_v`` (local):
``y = a x + b_v``.

>>> x = np.tile(np.linspace(0.0, 1.0, 4), 5)
>>> view = np.repeat(np.arange(5), 4)
>>> b_true = np.array([0.0, 1.0, -2.0, 0.5, 3.0])
>>> y = 2.5 * x + b_true[view]
>>> def evaluate(g, loc, jacobians):
...     r = y - (g[0] * x + loc[view, 0])
...     return r, x[:, None], np.ones((x.size, 1))
>>> problem = BundleProblem(evaluate, view, global_names=("a",), local_names=("b",))
>>> sol = solve_bundle(problem, [1.0], np.zeros((5, 1)))
>>> round(float(sol.x_global[0]), 12), sol.x_local[:, 0].round(12) + 0.0
(2.5, array([ 0. ,  1. , -2. ,  0.5,  3. ]))
>>> sol.converged, bool(sol.cost < 1e-25)
(True, True)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array
from labkit.errors import ConvergenceError, DegenerateConfigurationError
from labkit.geometry import rotate_left

__all__ = [
    "BundleProblem",
    "BundleSolution",
    "solve_bundle",
    "retract_poses",
    "poses_from_local",
    "local_from_poses",
]

Evaluate = Callable[
    [NDArray[np.float64], NDArray[np.float64], bool],
    tuple[NDArray[np.float64], NDArray[np.float64] | None, NDArray[np.float64] | None],
]
Retract = Callable[
    [NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    tuple[NDArray[np.float64], NDArray[np.float64]],
]


@dataclass(frozen=True)
class BundleProblem:
    """A least-squares problem with shared (global) and per-view (local) parameters.

    Parameters
    ----------
    evaluate : callable ``(x_global, x_local, jacobians) -> (r, H_g, H_l)``
        ``r`` ``(M,)`` observed minus predicted (whitened); ``H_g`` ``(M, n_g)`` and
        ``H_l`` ``(M, n_l)`` the derivatives of the prediction (see the module docstring).
    view_index : (M,) array_like of int
        View of each residual row, non-decreasing, ``0 .. n_views - 1``.
    retract : callable, optional
        ``(x_global, x_local, d_global, d_local) -> (x_global', x_local')``; additive if
        omitted.
    global_names, local_names : tuple of str, optional
        Names of the global parameters and of one view's local parameters (their number
        is the local *step* dimension).
    local_dim : int, optional
        Columns of ``H_l`` (the dimension of a local step ``d_local``) when it differs from
        the width of the stored ``x_local``: a pose stored as ``[R.ravel(), t]`` (12 numbers,
        :func:`local_from_poses`) moves in 6 dimensions. Default: ``len(local_names)`` or,
        without names, ``x_local.shape[1]``.
    """

    evaluate: Evaluate
    view_index: NDArray[np.intp]
    retract: Retract | None = None
    global_names: tuple[str, ...] = ()
    local_names: tuple[str, ...] = ()
    local_dim: int | None = None

    def __post_init__(self) -> None:
        v = np.asarray(self.view_index)
        if v.ndim != 1 or (v.size and (not np.issubdtype(v.dtype, np.integer) or v.min() < 0)):
            raise ValueError("expected `view_index` as a 1-D array of view numbers >= 0")
        if v.size > 1 and np.any(np.diff(v) < 0):
            raise ValueError("`view_index` must be non-decreasing: group the rows by view")
        object.__setattr__(self, "view_index", v.astype(np.intp))


@dataclass(frozen=True, repr=False)
class BundleSolution:
    """Result of :func:`solve_bundle` (frozen).

    Attributes
    ----------
    x_global : (n_g,) ndarray
    x_local : (V, n_l) ndarray
    residuals : (M,) ndarray
        Observed minus predicted at the solution (as ``evaluate`` returns them).
    view_index : (M,) ndarray of int
    cost : float
        ``sum r^2``.
    information : (n_g, n_g) ndarray
        ``S``, the Schur complement of ``H^T H`` onto the global parameters.
    covariance : (n_g, n_g) ndarray
        ``sigma2 S^-1``: the global parameters' covariance, local ones marginalised.
    sigma2 : float
        ``cost / dof`` (a-posteriori variance factor), or 1 with ``absolute_sigma``.
    dof : int
        ``M - n_g - V n_l``.
    iterations : int
        Linear solves (accepted and rejected steps).
    n_evaluations : int
        Calls of ``evaluate``.
    converged : bool
    message : str
        Why the iteration stopped.
    global_names, local_names : tuple of str
    """

    x_global: NDArray[np.float64]
    x_local: NDArray[np.float64]
    residuals: NDArray[np.float64]
    view_index: NDArray[np.intp]
    cost: float
    information: NDArray[np.float64]
    covariance: NDArray[np.float64]
    sigma2: float
    dof: int
    iterations: int
    n_evaluations: int
    converged: bool
    message: str
    global_names: tuple[str, ...] = field(default=())
    local_names: tuple[str, ...] = field(default=())

    @property
    def std(self) -> NDArray[np.float64]:
        """``(n_g,)`` 1 sigma of the global parameters."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def n_views(self) -> int:
        """Number of views (rows of ``x_local``)."""
        return int(self.x_local.shape[0])

    def per_view_rms(self, point_dim: int = 2) -> NDArray[np.float64]:
        """``(V,)`` RMS per view over points of ``point_dim`` residual rows each.

        ``sqrt(sum r^2 / n_points)`` per view: OpenCV's ``perViewErrors`` for pixels
        (``point_dim=2``).
        """
        sq = np.bincount(self.view_index, weights=self.residuals**2, minlength=self.n_views)
        n = np.bincount(self.view_index, minlength=self.n_views) / point_dim
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.sqrt(sq / n)

    def rms(self, point_dim: int = 2) -> float:
        """``sqrt(sum r^2 / n_points)``, OpenCV's RMS for pixels (``point_dim=2``)."""
        return float(np.sqrt(self.cost / (self.residuals.size / point_dim)))

    def split(self, values: NDArray[np.float64], point_dim: int = 1) -> list[NDArray[np.float64]]:
        """Split per-row (or, with ``point_dim``, per-point) values into a list per view.

        ``sol.split(sol.residuals.reshape(-1, 2), point_dim=2)`` gives each view's ``(N_v, 2)``
        pixel residuals.
        """
        counts = np.bincount(self.view_index, minlength=self.n_views) // point_dim
        return np.split(values, np.cumsum(counts)[:-1])

    def __repr__(self) -> str:
        return (
            f"BundleSolution(n_global={self.x_global.size}, views={self.n_views}, "
            f"n_local={self.x_local.shape[1]}, cost={self.cost:.6g}, "
            f"iterations={self.iterations}, converged={self.converged})"
        )


class _Normal:
    """The block-arrow normal equations ``H^T H``, ``H^T r`` of one linearisation."""

    def __init__(
        self,
        Hg: NDArray[np.float64],
        Hl: NDArray[np.float64],
        r: NDArray[np.float64],
        starts: NDArray[np.intp],
        counts: NDArray[np.intp],
        equal: bool,
    ) -> None:
        nv, ng, nl = counts.size, Hg.shape[1], Hl.shape[1]
        self.U = Hg.T @ Hg
        self.gg = Hg.T @ r
        if nl == 0:
            self.W = np.zeros((nv, ng, 0))
            self.V = np.zeros((nv, 0, 0))
            self.gl = np.zeros((nv, 0))
        elif equal:  # every view has the same number of rows: batched products
            m = counts[0]
            Hg3 = Hg.reshape(nv, m, ng)
            Hl3 = Hl.reshape(nv, m, nl)
            Hl3t = Hl3.transpose(0, 2, 1)
            self.W = Hg3.transpose(0, 2, 1) @ Hl3
            self.V = Hl3t @ Hl3
            self.gl = (Hl3t @ r.reshape(nv, m, 1))[:, :, 0]
        else:
            self.W = np.empty((nv, ng, nl))
            self.V = np.empty((nv, nl, nl))
            self.gl = np.empty((nv, nl))
            for v in range(nv):
                sl = slice(starts[v], starts[v] + counts[v])
                self.W[v] = Hg[sl].T @ Hl[sl]
                self.V[v] = Hl[sl].T @ Hl[sl]
                self.gl[v] = Hl[sl].T @ r[sl]

    def solve(
        self, mu: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None:
        """Damped step ``(A + mu diag A) d = g`` by the Schur complement; None if singular."""
        ng, nl = self.U.shape[0], self.V.shape[1]
        Ud = self.U + mu * np.diag(np.diag(self.U))
        try:
            if nl:
                Vd = self.V.copy()
                idx = np.arange(nl)
                Vd[:, idx, idx] *= 1.0 + mu
                Vinv = np.linalg.inv(Vd)
                WVi = self.W @ Vinv
                S = Ud - np.einsum("vij,vkj->ik", WVi, self.W)
                rhs = self.gg - np.einsum("vij,vj->i", WVi, self.gl)
            else:
                S, rhs = Ud, self.gg
            dg = np.linalg.solve(S, rhs) if ng else np.zeros(0)
        except np.linalg.LinAlgError:
            return None
        if nl:
            dl = np.einsum("vij,vj->vi", Vinv, self.gl - np.einsum("vji,j->vi", self.W, dg))
        else:
            dl = np.zeros((self.V.shape[0], 0))
        return dg, dl, S

    def information(self) -> NDArray[np.float64]:
        """Undamped Schur complement ``S`` (the information matrix of the globals)."""
        if self.V.shape[1] == 0:
            return self.U.copy()
        try:
            Vinv = np.linalg.inv(self.V)
        except np.linalg.LinAlgError:
            raise DegenerateConfigurationError(
                "a view's local parameters are not determined by its observations (singular "
                "block); the view has too few or degenerate points: drop it"
            ) from None
        WVi = self.W @ Vinv
        return self.U - np.einsum("vij,vkj->ik", WVi, self.W)


def solve_bundle(
    problem: BundleProblem,
    x_global: ArrayLike,
    x_local: ArrayLike | None = None,
    *,
    max_iter: int = 100,
    ftol: float = 1e-18,
    xtol: float = 1e-13,
    absolute_sigma: bool = False,
    mu0: float = 1e-3,
) -> BundleSolution:
    r"""Minimise ``||r(x)||^2`` over global and per-view parameters (Levenberg-Marquardt).

    Parameters
    ----------
    problem : BundleProblem
    x_global : (n_g,) array_like
        Start of the global parameters.
    x_local : (V, n_l) array_like, optional
        Start of the local parameters, one row per view (``(V, 0)`` if omitted: a dense
        problem; ``V`` is then ``max(view_index) + 1``).
    max_iter : int, keyword-only
        Linear solves (accepted and rejected steps together).
    ftol : float, keyword-only
        Converged when the decrease the linear model predicts for the next step is below
        ``ftol * cost``, or the achieved decrease is (the default runs to the optimum at
        machine precision: the same numbers as ``cv2.calibrateCamera`` run to tight
        criteria, to ~1e-10 relative).
    xtol : float, keyword-only
        Converged when a step changes no parameter by more than ``xtol`` relative to it
        (noise-free data reach this at machine precision).
    absolute_sigma : bool, keyword-only
        The residuals are whitened by their true noise: ``sigma2 = 1``. Otherwise the
        covariance is scaled by ``cost / dof``.
    mu0 : float, keyword-only
        Initial damping, relative to the diagonal of ``H^T H``.

    Returns
    -------
    BundleSolution

    Raises
    ------
    DegenerateConfigurationError
        More unknowns than residuals, or parameters the data do not determine (singular
        information matrix at the solution).
    ConvergenceError
        The residuals are not finite at the start.

    Notes
    -----
    Marquardt's scaling (``A + mu diag A``) and Nielsen's damping update: after a step
    with gain ratio ``rho = actual / predicted decrease > 0`` the step is accepted and
    ``mu *= max(1/10, 1 - (2 rho - 1)^3)`` (a floor of 1/10 rather than Nielsen's 1/3
    reaches Gauss-Newton's rate sooner on calibration problems, which start close to
    their optimum); otherwise ``mu *= nu``, ``nu *= 2``
    (Madsen, Nielsen & Tingleff, *Methods for non-linear least squares problems*, 2004,
    sec. 3.2). A step that would make the residuals non-finite (a point behind a camera)
    is rejected like one that increases the cost. Each linear solve is the Schur-complement
    reduction of the module docstring.
    """
    g = as_float_array(x_global, "x_global").reshape(-1)
    L, nl = _local_start(problem, x_local)
    st = _Structure(problem.view_index, L.shape[0], nl)
    n_unknown = g.size + st.nv * nl
    if st.m < n_unknown:
        raise DegenerateConfigurationError(
            f"{st.m} residuals for {n_unknown} unknowns: add observations or fix parameters"
        )
    r, Hg, Hl = problem.evaluate(g, L, True)
    if not np.all(np.isfinite(r)):
        raise ConvergenceError(
            "the residuals are not finite at the start (a point behind a camera, or NaN "
            "input); start from a better initial guess"
        )
    state = _State(g, L, r, st.normal(r, Hg, Hl), float(r @ r))
    _check_columns(state.normal, problem.global_names, problem.local_names)
    it, n_eval, converged, message = _iterate(
        problem, st, state, max_iter=max_iter, ftol=ftol, xtol=xtol, mu0=mu0
    )
    S = state.normal.information()
    dof = st.m - n_unknown
    sigma2 = 1.0 if absolute_sigma else (state.cost / dof if dof > 0 else float("nan"))
    return BundleSolution(
        x_global=state.g,
        x_local=state.L,
        residuals=state.r,
        view_index=st.view,
        cost=state.cost,
        information=S,
        covariance=_covariance(S, sigma2, problem.global_names),
        sigma2=float(sigma2),
        dof=int(dof),
        iterations=it,
        n_evaluations=n_eval,
        converged=converged,
        message=message,
        global_names=problem.global_names,
        local_names=problem.local_names,
    )


def _local_start(
    problem: BundleProblem, x_local: ArrayLike | None
) -> tuple[NDArray[np.float64], int]:
    """Return the local start ``(V, k)`` (``(V, 0)`` if dense) and the local step size."""
    view = problem.view_index
    nv_rows = int(view.max()) + 1 if view.size else 0
    if x_local is None:
        L = np.zeros((nv_rows, 0))
    else:
        L = as_float_array(x_local, "x_local")
        if L.size == 0:
            L = np.zeros((max(nv_rows, L.shape[0] if L.ndim == 2 else 0), 0))
    if L.ndim != 2:
        raise ValueError(f"expected `x_local` with shape (V, n_local), got {L.shape}")
    if view.size and view.max() >= L.shape[0]:
        raise ValueError(
            f"`view_index` refers to view {int(view.max())} but x_local has {L.shape[0]}"
        )
    if problem.local_dim is not None:
        return L, int(problem.local_dim)
    return L, len(problem.local_names) if problem.local_names else L.shape[1]


class _Structure:
    """Which residual rows belong to which view (fixed for a problem)."""

    def __init__(self, view: NDArray[np.intp], nv: int, nl: int) -> None:
        self.view, self.nv, self.nl, self.m = view, nv, nl, view.size
        self.counts = np.bincount(view, minlength=nv).astype(np.intp)
        self.starts = np.concatenate([[0], np.cumsum(self.counts)[:-1]]).astype(np.intp)
        self.equal = bool(nv > 0 and np.all(self.counts == self.counts[0]))

    def normal(
        self,
        r: NDArray[np.float64],
        Hg: NDArray[np.float64] | None,
        Hl: NDArray[np.float64] | None,
    ) -> _Normal:
        Hg = np.zeros((self.m, 0)) if Hg is None else Hg
        Hl = np.zeros((self.m, 0)) if Hl is None else Hl
        return _Normal(Hg, Hl, r, self.starts, self.counts, self.equal)


@dataclass
class _State:
    """The current point of the iteration and its linearisation."""

    g: NDArray[np.float64]
    L: NDArray[np.float64]
    r: NDArray[np.float64]
    normal: _Normal
    cost: float


def _predicted_decrease(
    normal: _Normal, dg: NDArray[np.float64], dl: NDArray[np.float64], mu: float
) -> float:
    """Decrease of the cost the linear model predicts: ``d^T g + mu d^T diag(A) d``."""
    pred = float(dg @ normal.gg + np.sum(dl * normal.gl))
    pred += mu * float(dg @ (np.diag(normal.U) * dg))
    if dl.size:
        pred += mu * float(np.sum(np.diagonal(normal.V, axis1=1, axis2=2) * dl * dl))
    return pred


def _iterate(
    problem: BundleProblem,
    st: _Structure,
    state: _State,
    *,
    max_iter: int,
    ftol: float,
    xtol: float,
    mu0: float,
) -> tuple[int, int, bool, str]:
    """Levenberg-Marquardt with Nielsen's damping; updates ``state`` in place."""
    mu, nu = float(mu0), 2.0
    n_eval = 1
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - `it` is reported after the loop
        sol = state.normal.solve(mu)
        if sol is None:
            mu, nu = mu * nu, 2.0 * nu
            if mu > 1e16:
                return it, n_eval, False, "the damped normal equations stay singular"
            continue
        dg, dl, _ = sol
        pred = _predicted_decrease(state.normal, dg, dl, mu)
        small_step = bool(
            np.all(np.abs(dg) <= xtol * (np.abs(state.g) + xtol))
            and (st.nl == 0 or np.abs(dl).max() <= xtol * (1.0 + np.abs(state.L).max()))
        )
        if small_step:
            return it, n_eval, True, "the step is below xtol"
        if not pred > ftol * state.cost:
            return it, n_eval, True, "the predicted decrease is below ftol"
        if problem.retract is None:
            g_new, L_new = state.g + dg, state.L + dl
        else:
            g_new, L_new = problem.retract(state.g, state.L, dg, dl)
        r_new, Hg, Hl = problem.evaluate(g_new, L_new, True)
        n_eval += 1
        if np.all(np.isfinite(r_new)):
            # the decrease as sum (r - r') (r + r'): no cancellation near the optimum
            drop = float((state.r - r_new) @ (state.r + r_new))
            cost_new = float(r_new @ r_new)
        else:
            drop, cost_new = -np.inf, np.inf
        rho = drop / pred
        # near the optimum the predicted decrease drops below what the cost can resolve
        # (rounding): the linear model is then exact enough to be trusted on its own
        polish = pred <= 1e-10 * state.cost and cost_new <= state.cost * (1.0 + 1e-13)
        if rho > 0 or polish:  # accept; the trial's Jacobian is the next linearisation
            state.g, state.L, state.r, state.cost = g_new, L_new, r_new, cost_new
            state.normal = st.normal(r_new, Hg, Hl)
            mu, nu = mu * max(0.1, 1.0 - (2.0 * min(max(rho, 0.0), 1.0) - 1.0) ** 3), 2.0
            if 0 <= drop <= ftol * state.cost:
                return it, n_eval, True, "the cost decrease is below ftol"
        else:
            mu, nu = mu * nu, 2.0 * nu
            if mu > 1e16:
                return it, n_eval, True, "no step decreases the cost (machine precision reached)"
    return it, n_eval, False, f"stopped after max_iter={max_iter} linear solves"


def _check_columns(
    normal: _Normal, global_names: Sequence[str], local_names: Sequence[str]
) -> None:
    """Raise if a parameter does not affect any residual (a zero Jacobian column)."""
    zero = np.flatnonzero(np.diag(normal.U) == 0)
    if zero.size:
        k = int(zero[0])
        name = global_names[k] if k < len(global_names) else f"#{k}"
        raise DegenerateConfigurationError(
            f"the global parameter {name} does not affect any residual: it cannot be "
            "estimated; fix it"
        )
    if normal.V.shape[1]:
        dv = np.diagonal(normal.V, axis1=1, axis2=2)
        bad = np.argwhere(dv == 0)
        if bad.size:
            v, k = (int(i) for i in bad[0])
            name = local_names[k] if k < len(local_names) else f"#{k}"
            raise DegenerateConfigurationError(
                f"the local parameter {name} of view {v} does not affect any residual: the "
                "view has no observations that determine it; drop the view"
            )


def _covariance(S: NDArray[np.float64], sigma2: float, names: Sequence[str]) -> NDArray[np.float64]:
    if S.size == 0:
        return np.zeros((0, 0))
    d = np.sqrt(np.abs(np.diag(S)))
    if np.any(d == 0):
        k = int(np.flatnonzero(d == 0)[0])
        name = names[k] if k < len(names) else f"#{k}"
        raise DegenerateConfigurationError(
            f"the global parameter {name} does not affect any residual: it cannot be "
            "estimated; fix it"
        )
    Sn = S / np.outer(d, d)  # equilibrated: the condition number is scale-free
    try:
        inv = np.linalg.inv(Sn)
    except np.linalg.LinAlgError:
        inv = None
    if inv is None or not np.all(np.isfinite(inv)) or np.linalg.cond(Sn) > 1e15:
        raise DegenerateConfigurationError(
            "the information matrix of the global parameters is singular: some of them (or a "
            "combination) are not determined by the data; fix parameters or add varied views"
        )
    return sigma2 * inv / np.outer(d, d)


# --------------------------------------------------------------------------- pose blocks
def poses_from_local(x_local: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(V, 12)`` pose blocks ``[R.ravel(), t]`` -> rotations ``(V, 3, 3)``, translations.

    Examples
    --------
    >>> R, t = poses_from_local([np.r_[np.eye(3).ravel(), 1.0, 2.0, 3.0]])
    >>> R.shape, t
    ((1, 3, 3), array([[1., 2., 3.]]))
    """
    Lp = np.asarray(x_local, dtype=np.float64)
    return Lp[:, :9].reshape(-1, 3, 3).copy(), Lp[:, 9:12].copy()


def local_from_poses(poses: Sequence[Any]) -> NDArray[np.float64]:
    """``(V, 12)`` pose blocks ``[R.ravel(), t]`` of ``RigidTransform`` poses.

    The state of a pose in :func:`solve_bundle` (a step is 6-dimensional: use
    ``local_dim=6`` and :func:`retract_poses`).

    Examples
    --------
    >>> from labkit.geometry import RigidTransform
    >>> local_from_poses([RigidTransform(np.eye(3), [0.0, 0.0, 5.0])])[0, 9:]
    array([0., 0., 5.])
    """
    if not len(poses):
        return np.zeros((0, 12))
    return np.array(
        [np.concatenate([np.asarray(T.R, dtype=np.float64).ravel(), T.t]) for T in poses]
    )


def retract_poses(
    x_local: NDArray[np.float64], d_local: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Update ``(V, 12)`` pose blocks by ``(V, 6)`` steps: ``R <- exp([d]x) R``, ``t += d_t``.

    The update whose derivative :func:`labkit.geometry.pose_jacobian` gives (its default,
    left-perturbation columns). Extra columns beyond 12 are updated additively by the step
    columns beyond 6.

    Examples
    --------
    >>> L = np.r_[np.eye(3).ravel(), 0.0, 0.0, 0.0][None]
    >>> out = retract_poses(L, np.array([[0.0, 0.0, np.pi / 2, 1.0, 0.0, 0.0]]))
    >>> out[0, :9].reshape(3, 3).round(12) + 0.0, out[0, 9:]
    (array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]]), array([1., 0., 0.]))
    """
    out = x_local.copy()
    R = x_local[:, :9].reshape(-1, 3, 3)
    out[:, :9] = (rotate_left(R, d_local[:, :3])).reshape(-1, 9)
    out[:, 9:12] += d_local[:, 3:6]
    if x_local.shape[1] > 12:
        out[:, 12:] += d_local[:, 6:]
    return out
