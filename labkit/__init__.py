"""labkit: a Jupyter teaching lab kit for camera calibration.

The package holds the reference ("checked") solutions of the labs, seeded synthetic
data, the autograder and the capture helpers. Subpackages are imported on first use so
``import labkit`` stays fast:

- :mod:`labkit.geometry` rotations, rigid transforms ``T_a_b``, homogeneous helpers
- :mod:`labkit.models` pinhole, Brown-Conrady and fisheye camera models
- :mod:`labkit.calib` estimators (DLT, GLSDC, Zhang, star posture)
- :mod:`labkit.diagnostics` reprojection errors, uncertainty, cross-validation
- :mod:`labkit.synthetic` virtual cameras, boards, poses and rendered images
- :mod:`labkit.targets` chessboard detection
- :mod:`labkit.sky` star catalogue and star directions
- :mod:`labkit.capture` cameras, galvo, capture sessions
- :mod:`labkit.labformat` the lab format: exercises, cases, comparison
- :mod:`labkit.exercises` the labs' specifications and scenes, one package per lab
- :mod:`labkit.grading` checks, release and the secure grader

In a lab notebook, ``labkit.check("name")`` checks one exercise, ``labkit.hint("name")``
shows the next hint and ``labkit.show_solution("name")`` shows the reference (outside
graded mode).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_SUBMODULES = {
    "geometry",
    "models",
    "calib",
    "diagnostics",
    "synthetic",
    "targets",
    "sky",
    "capture",
    "grading",
    "plots",
    "widgets",
    "data",
    "errors",
    "exercises",
    "labformat",
    "cli",
}
_NOTEBOOK_API = {
    "check": "labkit.grading.notebook",
    "hint": "labkit.grading.notebook",
    "show_solution": "labkit.grading.notebook",
}

__all__ = sorted(_SUBMODULES | set(_NOTEBOOK_API) | {"__version__"})


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f"labkit.{name}")
    if name in _NOTEBOOK_API:
        return getattr(importlib.import_module(_NOTEBOOK_API[name]), name)
    raise AttributeError(f"module 'labkit' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
