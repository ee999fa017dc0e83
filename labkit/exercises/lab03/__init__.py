"""Lab 03 (distortion and calibration error): the measuring tools, graded one by one.

- :mod:`~labkit.exercises.lab03.spec` ``LAB``: references, cases, hints, banned calls
- :mod:`~labkit.exercises.lab03.scene` seeded distorted cameras and noisy board views
  (:func:`~labkit.exercises.lab03.scene.make_error_case`)
"""

from __future__ import annotations

from labkit.exercises.lab03.scene import make_error_case
from labkit.exercises.lab03.spec import (
    LAB,
    cross_validation_difference_reference,
    distort_normalized_reference,
    distorted_pixel_errors_reference,
    flag_outlier_views_reference,
    object_space_errors_reference,
    per_view_rms_reference,
    undistort_normalized_reference,
    undistorted_pixel_errors_reference,
)

__all__ = [
    "LAB",
    "distort_normalized_reference",
    "undistort_normalized_reference",
    "distorted_pixel_errors_reference",
    "undistorted_pixel_errors_reference",
    "object_space_errors_reference",
    "per_view_rms_reference",
    "flag_outlier_views_reference",
    "cross_validation_difference_reference",
    "make_error_case",
]
