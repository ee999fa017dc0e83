"""Lab 00 (orientation): homogeneous coordinates and a pinhole projection.

A short lab that teaches the lab format itself: write a function in place of its
``raise NotImplementedError`` stub, run ``labkit.check("name")``, ask
``labkit.hint("name")`` when stuck. The four warm-up exercises are the first bricks of
every later lab.

- :mod:`~labkit.exercises.lab00.spec` ``LAB``: references, cases, hints, banned calls
- :mod:`~labkit.exercises.lab00.scene` the cube and poses the cases are made of
"""

from __future__ import annotations

from labkit.exercises.lab00.scene import cube_corners, make_pose
from labkit.exercises.lab00.spec import (
    LAB,
    intrinsic_matrix_reference,
    project_pinhole_reference,
)

__all__ = [
    "LAB",
    "intrinsic_matrix_reference",
    "project_pinhole_reference",
    "cube_corners",
    "make_pose",
]
