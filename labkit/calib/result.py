"""The result contract shared by every labkit estimator.

Every estimator (:func:`~labkit.calib.dlt.calibrate_dlt`,
:func:`~labkit.calib.refine.refine_camera`, :func:`~labkit.calib.zhang.calibrate_zhang`,
:func:`~labkit.calib.stereo.calibrate_stereo`,
:func:`~labkit.calib.posture.calibrate_star_posture`,
:func:`~labkit.calib.board_pose.fit_board_pose_result`, ...) returns a frozen dataclass
derived from :class:`CalibrationResult`, so the same attributes mean the same thing
everywhere:

==================  ============================================================================
attribute           meaning
==================  ============================================================================
``camera``          the calibrated :mod:`labkit.models` object (``camera.K``, ``.dist_coeffs``)
``residuals``       **observed minus predicted** pixels: ``(N, 2)`` for one view, a tuple of
                    ``(N_v, 2)`` per view for several (``docs/conventions.md``, section 4)
``rms``             ``sqrt(mean_i ||e_i||^2)`` over points, px (``cv2.calibrateCamera``'s value)
``param_names``     names of the estimated parameters
``params``          ``(n,)`` their values
``covariance``      ``(n, n)`` their covariance (NaN where the method gives none)
``std``             ``{name: 1 sigma}`` (square roots of the diagonal of ``covariance``)
``poses``           tuple of :class:`~labkit.geometry.RigidTransform` ``T_cam_<target>``
==================  ============================================================================

plus estimator-specific extras (``per_view_rms``, ``iterations``, ...). Estimators take
3-D points before 2-D ones, the camera first when there is one, and options by keyword.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["CalibrationResult", "CONTRACT_FIELDS", "format_array"]

#: The attributes every estimator result has (:class:`CalibrationResult`).
CONTRACT_FIELDS: tuple[str, ...] = (
    "camera",
    "residuals",
    "rms",
    "param_names",
    "params",
    "covariance",
    "std",
    "poses",
)


@dataclass(frozen=True, repr=False, kw_only=True)
class CalibrationResult:
    """Base of every estimator's result (see the module docstring for the contract).

    Attributes
    ----------
    camera : labkit.models camera model
    residuals : (N, 2) ndarray or tuple of (N_v, 2) ndarray
        Observed minus predicted pixels.
    rms : float
        ``sqrt(mean ||e_i||^2)`` over all points, pixels.
    param_names : tuple of str
    params : (n,) ndarray
    covariance : (n, n) ndarray
    poses : tuple of RigidTransform
        ``T_cam_<target>`` of each view (board, world, sky ...).

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> r = CalibrationResult(camera=PinholeCamera(500.0, 500.0, 320.0, 240.0),
    ...     residuals=np.zeros((3, 2)), rms=0.0, param_names=("fx",), params=np.array([500.0]),
    ...     covariance=np.array([[0.25]]), poses=())
    >>> r.std
    {'fx': 0.5}
    """

    camera: Any
    residuals: Any
    rms: float
    param_names: tuple[str, ...]
    params: NDArray[np.float64]
    covariance: NDArray[np.float64]
    poses: tuple[Any, ...]

    @property
    def std(self) -> dict[str, float]:
        """``{name: 1 sigma}`` of the estimated parameters (Bouguet prints about 3 sigma)."""
        s = np.sqrt(np.abs(np.diag(self.covariance))) if self.covariance.size else np.zeros(0)
        return {n: float(v) for n, v in zip(self.param_names, s, strict=True)}

    @property
    def correlation(self) -> NDArray[np.float64]:
        """``(n, n)`` correlation matrix of the parameters."""
        d = np.sqrt(np.abs(np.diag(self.covariance)))
        d = np.where(d > 0, d, 1.0)
        return self.covariance / np.outer(d, d)

    def summary(self) -> str:
        """Return a short table: each parameter with its 1 sigma, then the RMS."""
        std = self.std
        lines = [
            f"{n:>8} = {v:12.6f} +- {std[n]:.6f} (1 sigma)"
            for n, v in zip(self.param_names, self.params, strict=True)
        ]
        lines.append(f"     rms = {self.rms:.6f} px")
        return "\n".join(lines)


def format_array(a: Any) -> str:
    """Short one-line repr of a small array (4 decimals), for result reprs."""
    return np.array2string(np.asarray(a), precision=4, suppress_small=True, separator=", ")
