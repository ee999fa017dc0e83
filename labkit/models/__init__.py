"""Camera and lens models: small immutable objects with paired operations.

- :class:`PinholeCamera` — intrinsic matrix ``K`` (optional skew) and optional
  :class:`BrownConrady` distortion (OpenCV order ``k1, k2, p1, p2, k3``).
- Fisheye projections :class:`Equidistant`, :class:`Equisolid`, :class:`Stereographic`,
  :class:`Orthographic` (``r = f g(theta)``) and :class:`KannalaBrandt` (``cv2.fisheye``);
  :func:`fisheye_model` builds one by name.
- :class:`~labkit.models.linear_sensor.LinearSensor`,
  :class:`~labkit.models.linear_sensor.LinearSensorCamera` (in
  :mod:`labkit.models.linear_sensor`) — linear (1-D) sensors behind slits, the
  motion-capture camera of lab 06 (one reading per beacon per sensor).

Every model has ``project`` (``(N, 3)`` camera-frame points -> ``(N, 2)`` pixels),
``unproject`` (pixels -> ``(N, 3)`` unit directions), ``project_jacobian`` (``(N, 2, 3)``)
and ``params``/``from_params``/``params_jacobian`` for estimators (:class:`CameraModel`).
Conventions and the names of each model in OpenCV, Bouguet, MATLAB, mrcal and ROS are in
``docs/conventions.md``.
"""

from __future__ import annotations

from labkit.models.directions import project_directions
from labkit.models.distortion import BrownConrady
from labkit.models.fisheye import (
    FISHEYE_MODELS,
    Equidistant,
    Equisolid,
    KannalaBrandt,
    Orthographic,
    Stereographic,
    fisheye_model,
)
from labkit.models.pinhole import PinholeCamera
from labkit.models.protocol import CameraModel, ParametricModel

__all__ = [
    "CameraModel",
    "ParametricModel",
    "PinholeCamera",
    "BrownConrady",
    "Equidistant",
    "Equisolid",
    "Stereographic",
    "Orthographic",
    "KannalaBrandt",
    "fisheye_model",
    "FISHEYE_MODELS",
    "project_directions",
]
