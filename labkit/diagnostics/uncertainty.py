r"""How sure is a calibration? Correlations, and the projection uncertainty over the image.

The covariance of the intrinsics (``ZhangCalibration.covariance``, :math:`\sigma^2 (J^T J)^{-1}`
reduced to the intrinsics) says more than its diagonal:

- :func:`correlation_from_covariance` - the correlation matrix, and warnings when two
  parameters are nearly interchangeable (``|rho| > 0.95``, typical of ``k2`` and ``k3``) or
  the matrix is close to singular (a parameter the data cannot determine).
- :func:`projection_uncertainty_map` - what the parameter uncertainty means in pixels: the
  1-sigma displacement of the projection of a fixed ray, at every place in the image,
  propagated to first order with the Jacobian of the projection w.r.t. the intrinsics;
  :func:`monte_carlo_projection_sigma` checks it by sampling.

**The choice made here (fixed pose).** The 3-D point seen at pixel ``q`` by the nominal
camera, ``p = unproject(q)``, is held fixed in the camera frame and only the intrinsics vary:
``C(q) = J(q) Sigma J(q)^T`` with ``J = d project(p) / d theta``. This is the uncertainty of
*predicting where a known direction appears* (as for a star, or for a ray from another
calibrated sensor). It ignores that poses re-adjust when the intrinsics change (the marginal
covariance from the Schur complement already accounts for the pose uncertainty, but not for
the correlation of a new view's pose with the intrinsics). We report
``sigma(q) = sqrt(trace C(q))``, the RMS length of the displacement vector, so that it is
directly comparable to the length of a difference vector between two calibrations.
Reference: Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., sec. 5.2 (forward
propagation of covariance); mrcal's "projection uncertainty" (https://mrcal.secretsauce.net/uncertainty.html)
makes a different, pose-aware choice.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array, check_points, check_rng
from labkit.diagnostics.checks import pixel_grid
from labkit.models import PinholeCamera

__all__ = [
    "ParameterCorrelationWarning",
    "CorrelationReport",
    "correlation_from_covariance",
    "projection_covariance",
    "UncertaintyMap",
    "projection_uncertainty_map",
    "monte_carlo_projection_sigma",
]

_ALL = PinholeCamera.PARAM_NAMES


class ParameterCorrelationWarning(UserWarning):
    """Two parameters are nearly interchangeable, or the covariance is nearly singular."""


def _check_cov(cov: ArrayLike) -> NDArray[np.float64]:
    C = as_float_array(cov, "covariance")
    if C.ndim != 2 or C.shape[0] != C.shape[1] or C.shape[0] == 0:
        raise ValueError(f"expected `covariance` with shape (n, n), got {C.shape}")
    if not np.all(np.isfinite(C)):
        raise ValueError(
            "expected a finite `covariance`; a NaN/inf covariance means the fit did not converge"
        )
    if np.abs(C - C.T).max() > 1e-6 * float(np.abs(C).max()):
        raise ValueError("expected a symmetric `covariance`")
    return 0.5 * (C + C.T)


@dataclass(frozen=True, repr=False)
class CorrelationReport:
    """Correlation matrix of a covariance and what is worrying about it.

    Attributes
    ----------
    names : tuple of str
    std : (n,) ndarray
    correlation : (n, n) ndarray
    condition_number : float
        Of the correlation matrix (scale-free, unlike the covariance's).
    high_pairs : tuple of (str, str, float)
        Pairs with ``|rho|`` above the threshold, strongest first.
    messages : tuple of str
        The warnings (also issued as :class:`ParameterCorrelationWarning` when ``warn``).
    """

    names: tuple[str, ...]
    std: NDArray[np.float64]
    correlation: NDArray[np.float64]
    condition_number: float
    high_pairs: tuple[tuple[str, str, float], ...]
    messages: tuple[str, ...]

    def table(self) -> str:
        """Return the correlation matrix as text."""
        head = "      " + " ".join(f"{n:>7}" for n in self.names)
        rows = [
            f"{n:>5} " + " ".join(f"{v:7.3f}" for v in row)
            for n, row in zip(self.names, self.correlation, strict=True)
        ]
        return "\n".join([head, *rows])

    def __repr__(self) -> str:
        return (
            f"CorrelationReport(params={len(self.names)}, cond={self.condition_number:.3g}, "
            f"high_pairs={[(a, b, round(r, 3)) for a, b, r in self.high_pairs]})"
        )


def correlation_from_covariance(
    covariance: ArrayLike,
    names: Sequence[str] | None = None,
    *,
    threshold: float = 0.95,
    max_condition: float = 1e8,
    warn: bool = True,
) -> CorrelationReport:
    r"""Covariance -> correlation ``rho_ij = C_ij / (s_i s_j)``, with warnings.

    Parameters
    ----------
    covariance : (n, n) array_like
        Symmetric positive semi-definite.
    names : sequence of str, optional
        Parameter names (default ``p0, p1, ...``).
    threshold : float, keyword-only
        Warn for pairs with ``|rho|`` above it.
    max_condition : float, keyword-only
        Warn when the correlation matrix's condition number exceeds it (near-singular: some
        combination of parameters is not determined by the data).
    warn : bool, keyword-only
        Issue :class:`ParameterCorrelationWarning` (the messages are stored either way).

    Returns
    -------
    CorrelationReport

    Raises
    ------
    ValueError
        Not square, not symmetric, not finite, or a parameter with zero variance.

    Examples
    --------
    >>> C = np.array([[4.0, 1.98], [1.98, 1.0]])
    >>> rep = correlation_from_covariance(C, ["k2", "k3"], warn=False)
    >>> rep.correlation.round(3)
    array([[1.  , 0.99],
           [0.99, 1.  ]])
    >>> print(rep.messages[0])  # doctest: +NORMALIZE_WHITESPACE
    k2 and k3 are highly correlated (rho = +0.990): the data cannot tell them apart; fix one
    or add views covering the image corners
    """
    C = _check_cov(covariance)
    n = C.shape[0]
    nm = tuple(names) if names is not None else tuple(f"p{i}" for i in range(n))
    if len(nm) != n:
        raise ValueError(f"got {len(nm)} names for a {n}x{n} covariance")
    var = np.diag(C)
    if np.any(var <= 0):
        k = int(np.flatnonzero(var <= 0)[0])
        raise ValueError(
            f"parameter {nm[k]!r} has variance {var[k]:.3g} <= 0: drop fixed parameters first"
        )
    s = np.sqrt(var)
    R = C / np.outer(s, s)
    np.fill_diagonal(R, 1.0)
    ev = np.linalg.eigvalsh(R)
    cond = float(ev[-1] / ev[0]) if ev[0] > 0 else float("inf")
    pairs = [
        (nm[i], nm[j], float(R[i, j]))
        for i in range(n)
        for j in range(i + 1, n)
        if abs(R[i, j]) > threshold
    ]
    pairs.sort(key=lambda p: -abs(p[2]))
    msgs = [
        f"{a} and {b} are highly correlated (rho = {r:+.3f}): the data cannot tell them apart; "
        f"fix one or add views covering the image corners"
        for a, b, r in pairs
    ]
    if cond > max_condition:
        msgs.append(
            f"the correlation matrix is nearly singular (condition number {cond:.3g}): some "
            f"combination of parameters is not determined; simplify the model or add varied views"
        )
    if warn:
        for m in msgs:
            warnings.warn(m, ParameterCorrelationWarning, stacklevel=2)
    return CorrelationReport(nm, s, R, cond, tuple(pairs), tuple(msgs))


def _unpack(
    camera: Any, covariance: Any, param_names: Any
) -> tuple[Any, NDArray[np.float64], tuple[str, ...]]:
    if covariance is None:
        if not (hasattr(camera, "covariance") and hasattr(camera, "param_names")):
            raise TypeError(
                "pass `covariance` and `param_names`, or a calibration result that has them"
            )
        covariance, param_names = camera.covariance, camera.param_names
    if hasattr(camera, "camera") and not hasattr(camera, "project"):
        camera = camera.camera
    if not hasattr(camera, "params_jacobian"):
        raise TypeError(f"expected a labkit.models.PinholeCamera, got {type(camera).__name__}")
    C = _check_cov(covariance)
    names = tuple(param_names) if param_names is not None else _ALL[: C.shape[0]]
    bad = [n for n in names if n not in _ALL]
    if bad:
        raise ValueError(f"unknown parameter names {bad}; expected names from {_ALL}")
    if len(names) != C.shape[0]:
        raise ValueError(
            f"got {len(names)} parameter names for a {C.shape[0]}x{C.shape[0]} covariance"
        )
    return camera, C, names


def projection_covariance(
    camera: Any,
    q: ArrayLike,
    covariance: ArrayLike | None = None,
    param_names: Sequence[str] | None = None,
) -> NDArray[np.float64]:
    r"""``(N, 2, 2)`` covariance of the projection of the fixed rays seen at pixels ``q``.

    Parameters
    ----------
    camera : PinholeCamera or calibration result
        A result (with ``covariance`` and ``param_names``) supplies the next two arguments.
    q : (N, 2) array_like
        Pixels of the nominal camera.
    covariance : (n, n) array_like, optional
    param_names : sequence of n str, optional
        Which intrinsics the covariance is about (names of
        :attr:`labkit.models.PinholeCamera.PARAM_NAMES`).

    Returns
    -------
    (N, 2, 2) ndarray
        :math:`J \Sigma J^T` (see the module docstring for the fixed-ray choice); NaN for
        pixels outside the invertible region of the camera's distortion.

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    >>> projection_covariance(cam, [[320.0, 240.0]], np.diag([1.0, 1.0, 0.25, 0.25]),
    ...                       ["fx", "fy", "cx", "cy"])[0]
    array([[0.25, 0.  ],
           [0.  , 0.25]])
    """
    cam, C, names = _unpack(camera, covariance, param_names)
    qq = check_points(q, 2, name="q", min_n=0)
    p = cam.unproject(qq, invalid="nan")
    ok = np.all(np.isfinite(p), axis=1)
    out = np.full((qq.shape[0], 2, 2), np.nan)
    J = cam.params_jacobian(p[ok])[:, :, [_ALL.index(n) for n in names]]
    out[ok] = J @ C @ np.swapaxes(J, 1, 2)
    return out


@dataclass(frozen=True, repr=False)
class UncertaintyMap:
    """Projection uncertainty on a grid of pixels.

    Attributes
    ----------
    u : (W,) ndarray
    v : (H,) ndarray
        Grid pixel coordinates.
    covariance : (H, W, 2, 2) ndarray
    sigma : (H, W) ndarray
        ``sqrt(trace covariance)`` in px.
    """

    u: NDArray[np.float64]
    v: NDArray[np.float64]
    covariance: NDArray[np.float64]
    sigma: NDArray[np.float64]

    @property
    def pixels(self) -> NDArray[np.float64]:
        """``(H*W, 2)`` the grid pixels, row by row."""
        U, V = np.meshgrid(self.u, self.v)
        return np.column_stack([U.ravel(), V.ravel()])

    def __repr__(self) -> str:
        return (
            f"UncertaintyMap(grid={self.sigma.shape[1]}x{self.sigma.shape[0]}, sigma "
            f"{np.nanmin(self.sigma):.3g}..{np.nanmax(self.sigma):.3g} px)"
        )


def projection_uncertainty_map(
    camera: Any,
    covariance: ArrayLike | None = None,
    param_names: Sequence[str] | None = None,
    *,
    image_size: tuple[int, int] | None = None,
    step: float = 20.0,
) -> UncertaintyMap:
    """Map the 1-sigma projection uncertainty (px) over the whole image, from the covariance.

    Parameters
    ----------
    camera : PinholeCamera or calibration result
    covariance, param_names
        As in :func:`projection_covariance`.
    image_size : (width, height), optional
        Default: the camera's.
    step : float, keyword-only
        Grid spacing in px.

    Returns
    -------
    UncertaintyMap

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0, image_size=(640, 480))
    >>> m = projection_uncertainty_map(cam, np.diag([1.0, 1.0]), ["cx", "cy"], step=160)
    >>> m.sigma.round(6)
    array([[1.414214, 1.414214, 1.414214, 1.414214],
           [1.414214, 1.414214, 1.414214, 1.414214],
           [1.414214, 1.414214, 1.414214, 1.414214]])
    """
    from labkit._validate import check_image_size

    cam, C, names = _unpack(camera, covariance, param_names)
    size = (
        image_size
        if image_size is not None
        else (cam.image_size or getattr(camera, "image_size", None))
    )
    if size is None:
        raise ValueError("pass `image_size`: the camera has none")
    size = check_image_size(size)
    u, v = pixel_grid(size, float(step))
    U, V = np.meshgrid(u, v)
    cov = projection_covariance(cam, np.column_stack([U.ravel(), V.ravel()]), C, names)
    cov = cov.reshape(len(v), len(u), 2, 2)
    return UncertaintyMap(u, v, cov, np.sqrt(np.trace(cov, axis1=2, axis2=3)))


def monte_carlo_projection_sigma(
    camera: Any,
    q: ArrayLike,
    covariance: ArrayLike | None = None,
    param_names: Sequence[str] | None = None,
    *,
    n_samples: int = 2000,
    rng: np.random.Generator | None = None,
) -> NDArray[np.float64]:
    """Monte-Carlo check of :func:`projection_covariance`: sample intrinsics, reproject.

    Parameters
    ----------
    camera, q, covariance, param_names
        As in :func:`projection_covariance`.
    n_samples : int, keyword-only
    rng : numpy.random.Generator, keyword-only

    Returns
    -------
    (N,) ndarray
        ``sqrt(mean_s ||q_s - q||^2)`` with intrinsics ``theta_s ~ N(theta, Sigma)`` and the
        rays of ``q`` held fixed; agrees with ``sqrt(trace(J Sigma J^T))`` when the
        projection is close to linear over the spread of the parameters.

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0)
    >>> s = monte_carlo_projection_sigma(cam, [[320.0, 240.0]], np.diag([1.0, 1.0]), ["cx", "cy"],
    ...                                  rng=np.random.default_rng(0))
    >>> bool(abs(s[0] - np.sqrt(2)) < 0.05)
    True
    """
    cam, C, names = _unpack(camera, covariance, param_names)
    qq = check_points(q, 2, name="q")
    g = check_rng(rng) if rng is not None else np.random.default_rng()
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 2:
        raise ValueError(f"expected `n_samples` to be an int >= 2, got {n_samples!r}")
    p = cam.unproject(qq)
    base = cam.params
    idx = [_ALL.index(n) for n in names]
    draws = g.multivariate_normal(base[idx], C, size=int(n_samples), method="eigh")
    q0 = cam.project(p)
    acc = np.zeros(qq.shape[0])
    for d in draws:
        theta = base.copy()
        theta[idx] = d
        c = PinholeCamera.from_params(theta, image_size=cam.image_size)
        acc += np.sum((c.project(p) - q0) ** 2, axis=1)
    return np.sqrt(acc / int(n_samples))
