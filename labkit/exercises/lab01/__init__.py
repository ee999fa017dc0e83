"""Lab 01 (least-squares calibration): the DLT, P -> K, R, t, and GLSDC with uncertainty.

- :mod:`~labkit.exercises.lab01.spec` ``LAB``: references, cases, comparisons, hints, banned
  calls
- :mod:`~labkit.exercises.lab01.scene` the virtual stereo rig and its chessboard
  (:func:`~labkit.exercises.lab01.scene.make_scene`), shared by the notebook and the widgets
"""

from __future__ import annotations

from labkit.exercises.lab01.scene import (
    BOARD,
    IMAGE_SIZE,
    SCENE_CAMERAS,
    look_at,
    make_scene,
    rig_points,
    true_params,
)
from labkit.exercises.lab01.spec import (
    LAB,
    dlt_calibrate_reference,
    glsdc_loop_reference,
    reprojection_error_reference,
)

__all__ = [
    "LAB",
    "BOARD",
    "IMAGE_SIZE",
    "SCENE_CAMERAS",
    "make_scene",
    "rig_points",
    "look_at",
    "true_params",
    "reprojection_error_reference",
    "dlt_calibrate_reference",
    "glsdc_loop_reference",
]
