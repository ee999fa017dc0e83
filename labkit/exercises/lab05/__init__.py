"""Lab 05 (galvo laser scanner): stripes, laser planes, galvo frame, scale factor, metrology.

- :mod:`~labkit.exercises.lab05.spec` ``LAB``: references, cases, hints, banned calls and
  the mistake catalogue
- :mod:`~labkit.exercises.lab05.scene` the paper's scan on the synthetic bench, the
  metrology trials, the random inputs of the cases
- :mod:`~labkit.exercises.lab05.mistakes` the catalogued mistakes, as code
"""

from __future__ import annotations

from labkit.exercises.lab05.scene import metrology_trials, paper_scan, yours_or_library
from labkit.exercises.lab05.spec import LAB

__all__ = ["LAB", "metrology_trials", "paper_scan", "yours_or_library"]
