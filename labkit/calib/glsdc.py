"""Gaussian least-squares differential correction (GLSDC): weighted Gauss-Newton.

Lab 01, part 2. Given measurements ``y`` and a model ``y_hat = f(x)``, GLSDC repeats

1. simulate ``y_hat = f(x)`` and form ``dy = y - y_hat``;
2. linearise, ``H = d y_hat / d x``;
3. correct, ``dx = (H^T W H)^{-1} H^T W dy`` and ``x <- x + dx``;

until the weighted residual stops changing. At the optimum ``(H^T W H)^{-1}`` is the
covariance of ``x`` (exactly so when ``W`` is the inverse covariance of the measurement
noise; up to the variance factor otherwise).

Conventions of this module
--------------------------
``residual_fn(x)`` returns ``dy = y - f(x)``, **observed minus predicted** (labkit's one
residual sign, ``docs/conventions.md``; note that ``scipy.optimize.least_squares`` takes
the opposite sign), and ``jacobian(x)`` returns ``H = d f / d x``, the derivative of the
*model* (so ``dy`` decreases along ``H dx``). ``weights`` is ``None`` (identity), a vector
of per-residual weights ``w_i = 1 / sigma_i^2`` (diagonal ``W``) or a full symmetric
positive definite ``(m, m)`` matrix. The shared engine of the planar calibrations,
:mod:`labkit.calib.bundle`, follows the same convention.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array
from labkit.errors import DegenerateConfigurationError

__all__ = [
    "GLSDCResult",
    "IterationRecord",
    "glsdc",
    "glsdc_step",
    "covariance_from_jacobian",
    "parameter_std",
    "numerical_jacobian",
]

ResidualFn = Callable[[NDArray[np.float64]], ArrayLike]
JacobianFn = Callable[[NDArray[np.float64]], ArrayLike]


# --------------------------------------------------------------------------- weighting
def _whitener(
    weights: ArrayLike | None, m: int
) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """Return ``apply(M)`` computing ``L^T M`` with ``W = L L^T`` (rows of M = residuals)."""
    if weights is None:
        return lambda M: M
    w = as_float_array(weights, "weights")
    if w.ndim == 1:
        if w.shape[0] != m:
            raise ValueError(
                f"expected `weights` with shape ({m},) (one per residual), got {w.shape}"
            )
        if not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError("`weights` must be finite and >= 0 (w_i = 1 / sigma_i^2)")
        sw = np.sqrt(w)
        return lambda M: (sw * M.T).T
    if w.shape != (m, m):
        raise ValueError(f"expected `weights` with shape ({m},) or ({m}, {m}), got {w.shape}")
    if not np.all(np.isfinite(w)) or not np.allclose(w, w.T, rtol=1e-12, atol=0):
        raise ValueError("a full `weights` matrix must be finite and symmetric")
    try:
        L = np.linalg.cholesky(w)
    except np.linalg.LinAlgError:
        raise ValueError(
            "the `weights` matrix is not positive definite; pass the inverse of a valid "
            "measurement covariance"
        ) from None
    Lt = L.T
    return lambda M: Lt @ M


def _scaled_lstsq(
    Hw: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[NDArray[np.float64], int]:
    """Solve ``min ||Hw dx - b||`` with column equilibration; return ``(dx, rank)``."""
    norms = np.linalg.norm(Hw, axis=0)
    if np.any(norms == 0):
        j = int(np.argmax(norms == 0))
        raise DegenerateConfigurationError(
            f"parameter {j} does not affect any residual (its Jacobian column is zero): it "
            f"cannot be estimated; fix it (leave it out of the free parameters)"
        )
    Hs = Hw / norms
    sol, _, rank, _ = np.linalg.lstsq(Hs, b, rcond=None)
    return sol / norms, int(rank)


# ----------------------------------------------------------------------- building blocks
def glsdc_step(
    H: ArrayLike, delta_y: ArrayLike, weights: ArrayLike | None = None
) -> NDArray[np.float64]:
    """One differential correction ``dx = (H^T W H)^{-1} H^T W dy``.

    Parameters
    ----------
    H : (m, n) array_like
        Jacobian of the simulated measurements, ``d y_hat / d x``.
    delta_y : (m,) array_like
        Measured minus simulated, ``y - y_hat``.
    weights : (m,) or (m, m) array_like, optional
        ``W``; identity if omitted.

    Returns
    -------
    (n,) ndarray of float64

    Notes
    -----
    Solved as the least-squares problem ``min ||W^{1/2} (H dx - dy)||`` with the columns
    of ``W^{1/2} H`` scaled to unit norm (SVD-based ``lstsq``); this is the same ``dx`` as
    the normal equations but never squares the condition number (Bjorck, *Numerical
    Methods for Least Squares Problems*, 1996, sec. 2.2).

    Examples
    --------
    >>> H = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    >>> np.round(glsdc_step(H, [1.0, 2.0, 2.0]), 12)
    array([1., 1.])
    """
    H = as_float_array(H, "H")
    if H.ndim != 2:
        raise ValueError(f"expected `H` with shape (m, n), got {H.shape}")
    dy = as_float_array(delta_y, "delta_y").reshape(-1)
    if dy.shape[0] != H.shape[0]:
        raise ValueError(f"expected `delta_y` with shape ({H.shape[0]},), got {dy.shape}")
    if not (np.all(np.isfinite(H)) and np.all(np.isfinite(dy))):
        raise ValueError("`H` and `delta_y` must be finite")
    wh = _whitener(weights, H.shape[0])
    dx, rank = _scaled_lstsq(wh(H), wh(dy))
    if rank < H.shape[1]:
        raise DegenerateConfigurationError(
            f"H^T W H is singular (rank {rank} < {H.shape[1]} parameters): some parameters "
            f"cannot be told apart from these measurements; fix some or add measurements"
        )
    return dx


def covariance_from_jacobian(
    H: ArrayLike,
    weights: ArrayLike | None = None,
    *,
    residuals: ArrayLike | None = None,
    absolute_sigma: bool = False,
) -> tuple[NDArray[np.float64], float]:
    """Parameter covariance ``sigma2 (H^T W H)^{-1}`` and the variance factor ``sigma2``.

    Parameters
    ----------
    H : (m, n) array_like
        Jacobian at the optimum.
    weights : (m,) or (m, m) array_like, optional
    residuals : (m,) array_like, optional
        Residuals at the optimum; needed unless ``absolute_sigma``.
    absolute_sigma : bool, optional
        ``True`` if ``W`` is the true inverse noise covariance: ``sigma2 = 1``.
        ``False`` (default): the a-posteriori variance factor
        ``sigma2 = r^T W r / (m - n)`` rescales it, so unit weights give pixel units.

    Returns
    -------
    cov : (n, n) ndarray of float64
    sigma2 : float

    Notes
    -----
    From the SVD ``W^{1/2} H = U S V^T``: ``(H^T W H)^{-1} = V S^{-2} V^T``, computed
    without forming ``H^T W H``.

    Examples
    --------
    >>> H = np.array([[1.0], [1.0], [1.0], [1.0]])
    >>> cov, s2 = covariance_from_jacobian(H, residuals=[1.0, -1.0, 1.0, -1.0])
    >>> round(float(cov[0, 0]), 6), round(s2, 6)
    (0.333333, 1.333333)
    """
    H = as_float_array(H, "H")
    if H.ndim != 2:
        raise ValueError(f"expected `H` with shape (m, n), got {H.shape}")
    m, n = H.shape
    wh = _whitener(weights, m)
    Hw = wh(H)
    norms = np.linalg.norm(Hw, axis=0)
    norms[norms == 0] = 1.0
    _, s, Vt = np.linalg.svd(Hw / norms, full_matrices=False)
    if s[-1] <= s[0] * max(m, n) * np.finfo(float).eps:
        raise DegenerateConfigurationError(
            "H^T W H is singular: the parameters are not all identifiable from these "
            "measurements, so they have no finite covariance; fix some parameters"
        )
    Vs = Vt.T / s
    cov = (Vs @ Vs.T) / np.outer(norms, norms)
    if absolute_sigma:
        sigma2 = 1.0
    else:
        if residuals is None:
            raise ValueError("pass `residuals` (or absolute_sigma=True) to scale the covariance")
        r = as_float_array(residuals, "residuals").reshape(-1)
        if r.shape[0] != m:
            raise ValueError(f"expected `residuals` with shape ({m},), got {r.shape}")
        if m <= n:
            raise DegenerateConfigurationError(
                f"{m} residuals for {n} parameters leave no redundancy: the variance factor "
                f"r^T W r / (m - n) is undefined; add measurements or use absolute_sigma=True"
            )
        rw = wh(r)
        sigma2 = float(rw @ rw / (m - n))
    return sigma2 * cov, sigma2


def parameter_std(
    H: ArrayLike,
    residuals: ArrayLike,
    weights: ArrayLike | None = None,
    *,
    absolute_sigma: bool = False,
) -> NDArray[np.float64]:
    """Return the standard deviations ``sqrt(diag(sigma2 (H^T W H)^{-1}))`` of the parameters.

    See :func:`covariance_from_jacobian` for ``sigma2``. The sign convention of
    ``residuals`` does not matter (only ``r^T W r`` enters).

    Examples
    --------
    >>> H = np.array([[1.0], [1.0], [1.0], [1.0]])
    >>> np.round(parameter_std(H, [1.0, -1.0, 1.0, -1.0]), 6)
    array([0.57735])
    """
    cov, _ = covariance_from_jacobian(
        H, weights, residuals=residuals, absolute_sigma=absolute_sigma
    )
    return np.sqrt(np.diag(cov))


def numerical_jacobian(
    fn: ResidualFn, x: ArrayLike, *, rel_step: float = 1e-6
) -> NDArray[np.float64]:
    """Central finite-difference Jacobian of ``fn`` at ``x``, ``(m, n)``.

    The step for parameter ``j`` is ``rel_step * max(|x_j|, 1)``; the error is
    ``O(step^2)``. Use it to check analytic Jacobians, not in production loops.

    Examples
    --------
    >>> J = numerical_jacobian(lambda x: np.array([x[0] ** 2, x[0] * x[1]]), [3.0, 2.0])
    >>> np.round(J, 6)
    array([[6., 0.],
           [2., 3.]])
    """
    x = as_float_array(x, "x").reshape(-1)
    f0 = np.asarray(fn(x), dtype=float).reshape(-1)
    J = np.empty((f0.shape[0], x.shape[0]))
    for j in range(x.shape[0]):
        h = rel_step * max(abs(x[j]), 1.0)
        xp = x.copy()
        xm = x.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (
            np.asarray(fn(xp), float).reshape(-1) - np.asarray(fn(xm), float).reshape(-1)
        ) / (2 * h)
    return J


# ------------------------------------------------------------------------------- result
@dataclass(frozen=True)
class IterationRecord:
    """One GLSDC iteration: state *after* the correction."""

    iteration: int
    x: NDArray[np.float64] = field(repr=False)
    cost: float
    """``r^T W r`` (weighted sum of squares)."""
    step_norm: float
    """``||dx||`` of this iteration's correction."""
    halvings: int = 0
    """How often the step was halved because the cost went up (0 for a plain GN step)."""


@dataclass(frozen=True, repr=False)
class GLSDCResult:
    """Result of :func:`glsdc`.

    Attributes
    ----------
    x : (n,) ndarray
        Estimated parameters.
    covariance : (n, n) ndarray
        ``sigma2 (H^T W H)^{-1}`` at ``x`` (see :func:`covariance_from_jacobian`).
    std : (n,) ndarray
        ``sqrt(diag(covariance))``.
    sigma2 : float
        Variance factor used (1 with ``absolute_sigma``).
    residuals : (m,) ndarray
        ``dy = y - f(x)`` at the solution (observed minus predicted).
    cost : float
        ``r^T W r``.
    jacobian : (m, n) ndarray
        ``H`` at the solution.
    iterations : int
        Corrections applied.
    history : tuple of IterationRecord
        Starting point first (iteration 0, step 0), then one record per iteration.
    converged : bool
    message : str
        Why the loop stopped.
    """

    x: NDArray[np.float64]
    covariance: NDArray[np.float64]
    std: NDArray[np.float64]
    sigma2: float
    residuals: NDArray[np.float64]
    cost: float
    jacobian: NDArray[np.float64]
    iterations: int
    history: tuple[IterationRecord, ...]
    converged: bool
    message: str

    @property
    def rms(self) -> float:
        """Root mean square of the unweighted residuals."""
        return float(np.sqrt(np.mean(self.residuals**2)))

    @property
    def correlation(self) -> NDArray[np.float64]:
        """Correlation matrix of the parameters."""
        d = np.sqrt(np.diag(self.covariance))
        d[d == 0] = 1.0
        return self.covariance / np.outer(d, d)

    def __repr__(self) -> str:
        return (
            f"GLSDCResult(n_params={self.x.shape[0]}, n_residuals={self.residuals.shape[0]}, "
            f"cost={self.cost:.6g}, sigma2={self.sigma2:.4g}, iterations={self.iterations}, "
            f"converged={self.converged})"
        )


# --------------------------------------------------------------------------------- loop
def _halved_step(
    res: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    wh: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    x: NDArray[np.float64],
    dx: NDArray[np.float64],
    cost: float,
    it: int,
) -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float, NDArray[np.float64], int
]:
    """Take ``x + dx``, halving ``dx`` (at most 30 times) until the cost does not rise."""
    halvings = 0
    while True:
        x_new = x + dx
        r_new = res(x_new)
        if np.all(np.isfinite(r_new)):
            rw_new = wh(r_new)
            cost_new = float(rw_new @ rw_new)
            if cost_new <= cost * (1 + 1e-12) or halvings >= 30:
                return x_new, r_new, rw_new, cost_new, dx, halvings
        elif halvings >= 30:
            raise ValueError(f"the model is not finite near x at iteration {it}")
        dx = dx / 2
        halvings += 1


def glsdc(
    residual_fn: ResidualFn,
    x0: ArrayLike,
    *,
    jacobian: JacobianFn | None = None,
    weights: ArrayLike | None = None,
    tol: float = 1e-10,
    max_iter: int = 50,
    absolute_sigma: bool = False,
) -> GLSDCResult:
    """Minimise ``r(x)^T W r(x)`` by Gaussian least-squares differential correction.

    Parameters
    ----------
    residual_fn : callable ``x -> (m,) array``
        ``dy(x) = y - f(x)``, observed minus predicted.
    x0 : (n,) array_like
        Starting parameters (e.g. from the DLT).
    jacobian : callable ``x -> (m, n) array``, optional
        ``H = df/dx`` (``= -d dy / dx``). Central finite differences if omitted.
    weights : (m,) or (m, m) array_like, optional
        ``W`` (``1 / sigma_i^2`` per residual, or a full inverse covariance).
    tol : float, optional
        Stop when the weighted residuals (equivalently the simulated measurements) move
        by at most ``tol`` in one iteration, ``||W^{1/2} (dy_k - dy_{k-1})|| <= tol``: the
        seed's "while difference in y > tolerance". In the units of ``W^{1/2} r``: pixels
        for unit weights, standard deviations for ``W = 1 / sigma^2``. Near the optimum
        the parameter change is of the same relative size, so 1e-10 px gives parameters
        to about 12 digits.
    max_iter : int, optional
        Iteration budget; ``converged`` is ``False`` if it runs out.
    absolute_sigma : bool, optional
        See :func:`covariance_from_jacobian`. Default ``False``: the covariance is scaled
        by ``sigma2 = r^T W r / (m - n)``.

    Returns
    -------
    GLSDCResult

    Notes
    -----
    Each step is :func:`glsdc_step` with ``dy = residual_fn(x)``. If a full step increases the cost
    (far from the optimum) it is halved until it does not (at most 30 times); near the
    optimum every step is a plain Gauss-Newton step, which converges quadratically for
    small residuals. Crassidis & Junkins, *Optimal Estimation of Dynamic Systems*, 2nd ed.,
    sec. 1.4 (GLSDC) and 2.1 (covariance).

    Examples
    --------
    Fit ``y = a exp(b t)``:

    >>> t = np.linspace(0.0, 1.0, 8)
    >>> y = 2.0 * np.exp(-1.5 * t)
    >>> res = glsdc(lambda x: y - x[0] * np.exp(x[1] * t), [1.0, 0.0])
    >>> np.round(res.x, 8), res.converged
    (array([ 2. , -1.5]), True)
    """
    x = as_float_array(x0, "x0").reshape(-1)
    if x.shape[0] == 0 or not np.all(np.isfinite(x)):
        raise ValueError("`x0` must be a non-empty vector of finite numbers")
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
        raise ValueError(f"expected `max_iter` >= 1, got {max_iter!r}")
    if not (tol > 0):
        raise ValueError(f"expected `tol` > 0, got {tol!r}")
    n = x.shape[0]

    def res(xv: NDArray[np.float64]) -> NDArray[np.float64]:
        r = np.asarray(residual_fn(xv), dtype=float).reshape(-1)
        return r

    def jac(xv: NDArray[np.float64]) -> NDArray[np.float64]:
        if jacobian is None:
            return -numerical_jacobian(res, xv)
        J = np.asarray(jacobian(xv), dtype=float)
        if J.shape != (m, n):
            raise ValueError(f"`jacobian` returned shape {J.shape}, expected ({m}, {n})")
        return J

    r = res(x)
    m = r.shape[0]
    if m < n:
        raise DegenerateConfigurationError(
            f"{m} residuals cannot determine {n} parameters; add measurements or fix parameters"
        )
    if not np.all(np.isfinite(r)):
        raise ValueError("`residual_fn(x0)` is not finite; start from a valid x0")
    wh = _whitener(weights, m)
    rw = wh(r)
    cost = float(rw @ rw)
    history = [IterationRecord(0, x.copy(), cost, 0.0, 0)]
    converged = False
    message = f"stopped after max_iter={max_iter} iterations without meeting tol={tol:g}"
    it = 0
    for it in range(1, max_iter + 1):
        H = jac(x)
        dx, rank = _scaled_lstsq(wh(H), rw)
        if rank < n:
            raise DegenerateConfigurationError(
                f"H^T W H is singular at iteration {it} (rank {rank} < {n}): some parameters "
                f"cannot be told apart; fix some or add measurements"
            )
        x_new, r_new, rw_new, cost_new, dx, halvings = _halved_step(res, wh, x, dx, cost, it)
        step = float(np.linalg.norm(dx))
        change = float(np.linalg.norm(rw_new - rw))
        x, r, rw, cost = x_new, r_new, rw_new, cost_new
        history.append(IterationRecord(it, x.copy(), cost, step, halvings))
        if halvings >= 30:
            message = f"iteration {it}: no step along the Gauss-Newton direction lowers the cost"
            break
        if change <= tol:
            converged = True
            message = f"the weighted residuals changed by {change:.2g} <= tol={tol:g}"
            break
    H = jac(x)
    if m > n or absolute_sigma:
        cov, sigma2 = covariance_from_jacobian(
            H, weights, residuals=r, absolute_sigma=absolute_sigma
        )
    else:
        cov, sigma2 = np.full((n, n), np.nan), float("nan")
    return GLSDCResult(
        x=x,
        covariance=cov,
        std=np.sqrt(np.diag(cov)),
        sigma2=sigma2,
        residuals=r,
        cost=cost,
        jacobian=H,
        iterations=it,
        history=tuple(history),
        converged=converged,
        message=message,
    )
