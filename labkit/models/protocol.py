"""The interface every labkit camera model offers, for type hints and ``isinstance``."""

from __future__ import annotations

from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["CameraModel", "ParametricModel"]


@runtime_checkable
class CameraModel(Protocol):
    """Anything with ``project`` and ``unproject`` in labkit's conventions.

    :class:`~labkit.models.PinholeCamera`, the radial fisheye models and
    :class:`~labkit.models.KannalaBrandt` all satisfy it, so renderers and estimators can
    take "any lens model".

    Examples
    --------
    >>> from labkit.models import Equisolid, PinholeCamera
    >>> isinstance(Equisolid(300.0, 320.0, 240.0), CameraModel)
    True
    >>> isinstance(PinholeCamera(500.0, 500.0, 320.0, 240.0), CameraModel)
    True
    """

    def project(
        self, p_cam: ArrayLike, *, T_cam_world: Any = None, invalid: str = "raise"
    ) -> NDArray[np.float64]:
        """``(N, 3)`` camera-frame points -> ``(N, 2)`` pixels."""
        ...

    def unproject(self, q: ArrayLike, *, invalid: str = "raise") -> NDArray[np.float64]:
        """``(N, 2)`` pixels -> ``(N, 3)`` unit directions in the camera frame."""
        ...

    def project_jacobian(self, p_cam: ArrayLike) -> NDArray[np.float64]:
        """``(N, 2, 3)`` derivative of the pixels with respect to the point."""
        ...


@runtime_checkable
class ParametricModel(CameraModel, Protocol):
    """A :class:`CameraModel` an estimator can fit: a parameter vector and its derivatives.

    ``PARAM_NAMES`` names the entries of ``params``; ``from_params`` inverts ``params``;
    ``project_params(params, p, jacobians=True)`` returns the pixels with the derivatives by
    the point and by the parameters in one pass, the kernel every labkit estimator uses
    (:mod:`labkit.calib.bundle`). All labkit models satisfy it.

    Examples
    --------
    >>> from labkit.models import KannalaBrandt, PinholeCamera
    >>> isinstance(KannalaBrandt(300.0, 300.0, 320.0, 240.0), ParametricModel)
    True
    >>> PinholeCamera.PARAM_NAMES[:4]
    ('fx', 'fy', 'cx', 'cy')
    """

    PARAM_NAMES: ClassVar[tuple[str, ...]]

    @property
    def params(self) -> NDArray[np.float64]:
        """``(n,)`` parameter vector in ``PARAM_NAMES`` order."""
        ...

    def params_jacobian(self, p_cam: ArrayLike) -> NDArray[np.float64]:
        """``(N, 2, n)`` derivative of the pixels with respect to ``params``."""
        ...
