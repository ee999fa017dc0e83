r"""The galvo laser-plane model: a laser plane rotating about a galvanometer's shaft.

A one-mirror galvanometric scanner (Yang et al., *Nanomanufacturing and Metrology*, 2018;
seed 001) turns a laser line into a plane that rotates about the galvo shaft as the control
voltage ``U`` changes. In the galvo frame *G* (``Y_G`` along the shaft, ``X_G`` the plane's
normal at ``U = U_0``) the plane at rotation angle :math:`\theta` is

.. math::

    X_G \cos\theta + Z_G \sin\theta = 0, \qquad \theta = (U - U_0) / a,

with *a* the scale factor in volts per degree (ideal 1 V/°, measured 0.958 V/° in the paper).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit.geometry import RigidTransform

__all__ = ["LaserPlaneModel"]


@dataclass(frozen=True)
class LaserPlaneModel:
    """Laser plane rotating about the galvo shaft, angle linear in the control voltage.

    Parameters
    ----------
    T_cam_galvo : RigidTransform
        Galvo frame *G* in the camera frame (``Y_G`` = shaft axis through ``O_G``).
    volts_per_deg : float
        Scale factor *a* (V/°).
    u0 : float
        Voltage at which the plane normal is ``X_G``.

    Examples
    --------
    >>> m = LaserPlaneModel(RigidTransform(), volts_per_deg=1.0)
    >>> round(m.angle_deg(5.0), 6)
    5.0
    >>> n, d = m.plane_cam(0.0)
    >>> n.tolist(), d
    ([1.0, 0.0, 0.0], 0.0)
    """

    T_cam_galvo: RigidTransform = field(default_factory=RigidTransform)
    volts_per_deg: float = 1.0
    u0: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.T_cam_galvo, RigidTransform):
            raise TypeError("expected `T_cam_galvo` to be a labkit.geometry.RigidTransform")
        if not (math.isfinite(self.volts_per_deg) and self.volts_per_deg != 0):
            raise ValueError(
                f"expected a finite non-zero `volts_per_deg`, got {self.volts_per_deg!r}"
            )

    def angle_deg(self, volts: float) -> float:
        """Rotation angle θ of the plane (degrees) at control voltage ``volts``."""
        return (float(volts) - self.u0) / self.volts_per_deg

    def plane_galvo(self, volts: float) -> NDArray[np.float64]:
        """Return the plane's unit normal ``(cos θ, 0, sin θ)`` in the galvo frame (through O_G)."""
        th = math.radians(self.angle_deg(volts))
        return np.array([math.cos(th), 0.0, math.sin(th)])

    def plane_cam(self, volts: float) -> tuple[NDArray[np.float64], float]:
        """Return the plane ``n . p = d`` in the camera frame: unit normal ``n`` (3,) and ``d``."""
        n = self.T_cam_galvo.R @ self.plane_galvo(volts)
        return n, float(n @ self.T_cam_galvo.t)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready ground truth."""
        return {
            "T_cam_galvo": self.T_cam_galvo.as_matrix().tolist(),
            "volts_per_deg": self.volts_per_deg,
            "u0": self.u0,
        }
