"""Lab 04 (fisheye star posture): from a star image to a posture and a depth error.

- :mod:`~labkit.exercises.lab04.spec` ``LAB``: references, cases, hints, banned calls
- :mod:`~labkit.exercises.lab04.scene` random star directions for the cases
"""

from __future__ import annotations

from labkit.exercises.lab04.scene import make_sky_directions, make_unit_vectors
from labkit.exercises.lab04.spec import LAB, depth_error_linear_reference, wahba_svd_reference

__all__ = [
    "LAB",
    "wahba_svd_reference",
    "depth_error_linear_reference",
    "make_sky_directions",
    "make_unit_vectors",
]
