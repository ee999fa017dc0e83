"""Lab 07 (surround view from wide-angle cameras): cylinder, registration, ring, blend, polar.

- :mod:`~labkit.exercises.lab07.spec` ``LAB``: references, cases, hints, banned calls
- :mod:`~labkit.exercises.lab07.scene` the virtual camera ring and the four real frames
"""

from __future__ import annotations

from labkit.exercises.lab07.scene import (
    CAMERA_ORDER,
    cylinder_matches,
    ground_matches,
    load_surround_frames,
    make_lab_rig,
    make_lab_scene,
)
from labkit.exercises.lab07.spec import LAB

__all__ = [
    "LAB",
    "CAMERA_ORDER",
    "load_surround_frames",
    "ground_matches",
    "make_lab_rig",
    "make_lab_scene",
    "cylinder_matches",
]
