"""Lab 04's scene: random star directions on the sky and unit vectors for the cases.

The star catalogue, the sky at a time and site and the rendered images come from
:mod:`labkit.sky`; this module holds only what the cases of
:mod:`labkit.exercises.lab04.spec` draw at random.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["make_sky_directions", "make_unit_vectors"]


def make_sky_directions(
    rng: np.random.Generator, n: int, max_theta_deg: float = 85.0
) -> NDArray[np.float64]:
    """Return ``n`` random unit directions ``(n, 3)`` at most ``max_theta_deg`` from +z (zenith).

    Uniform on the spherical cap: the star directions of a sky seen by an upward camera.

    Examples
    --------
    >>> v = make_sky_directions(np.random.default_rng(0), 4, 30.0)
    >>> v.shape, bool(np.all(v[:, 2] >= np.cos(np.radians(30.0))))
    ((4, 3), True)
    """
    ct = rng.uniform(np.cos(np.radians(max_theta_deg)), 1.0, n)
    st = np.sqrt(1 - ct**2)
    ph = rng.uniform(-np.pi, np.pi, n)
    return np.column_stack([st * np.cos(ph), st * np.sin(ph), ct])


def make_unit_vectors(rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    """Return ``n`` random unit vectors ``(n, 3)``, uniform on the sphere.

    Examples
    --------
    >>> v = make_unit_vectors(np.random.default_rng(0), 5)
    >>> v.shape, bool(np.allclose(np.linalg.norm(v, axis=1), 1.0))
    ((5, 3), True)
    """
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)
