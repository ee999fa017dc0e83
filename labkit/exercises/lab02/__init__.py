"""Lab 02 (Zhang's method): the six bricks of planar calibration, graded one by one.

- :mod:`~labkit.exercises.lab02.spec` ``LAB``: references, cases, comparisons, hints, banned
  calls
- :mod:`~labkit.exercises.lab02.scene` seeded views of a planar board
  (:func:`~labkit.exercises.lab02.scene.make_case_scene`)
"""

from __future__ import annotations

from labkit.exercises.lab02.scene import make_case_scene
from labkit.exercises.lab02.spec import (
    LAB,
    init_radial_distortion_reference,
    zhang_residuals_reference,
)

__all__ = [
    "LAB",
    "init_radial_distortion_reference",
    "zhang_residuals_reference",
    "make_case_scene",
]
