"""Lab 06 (a motion-capture camera with linear sensors): the model, GLSDC, identifiability.

- :mod:`~labkit.exercises.lab06.spec` ``LAB``: references, cases, comparisons, hints, banned
  calls
- :mod:`~labkit.exercises.lab06.mistakes` the catalogue of typical wrong answers, each named
  by the check's message
- :mod:`~labkit.exercises.lab06.scene` the talk's cameras and tables, the beacons and the
  beacon-rig system, shared by the notebook, the cases and the widget
"""

from __future__ import annotations

from labkit.exercises.lab06.scene import (
    BEACONS_WORLD,
    IDEAL,
    NOISE_SIGMA,
    SLIDE10_PERCENT,
    SLIDE11_PERCENT,
    TRUE,
    make_rig_system,
)
from labkit.exercises.lab06.spec import LAB

__all__ = [
    "LAB",
    "IDEAL",
    "TRUE",
    "BEACONS_WORLD",
    "NOISE_SIGMA",
    "SLIDE10_PERCENT",
    "SLIDE11_PERCENT",
    "make_rig_system",
]
