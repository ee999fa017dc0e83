"""Plausible virtual cameras, with one set of distortion presets for the whole kit."""

from __future__ import annotations

from typing import Any

import numpy as np

from labkit._validate import check_image_size, check_positive, check_rng
from labkit.models import BrownConrady, PinholeCamera

__all__ = ["make_camera", "DISTORTION_PRESETS", "focal_length", "camera_image_size"]

#: Brown-Conrady presets ``(k1, k2, p1, p2, k3)`` of :func:`make_camera` (and of the
#: virtual capture camera, :func:`labkit.capture.virtual.default_camera`).
DISTORTION_PRESETS: dict[str, tuple[float, float, float, float, float]] = {
    # mild barrel, like a good webcam lens
    "mild": (-0.08, 0.012, 0.0, 0.0, 0.0),
    # strong barrel, like a cheap wide-angle lens (monotonic over the whole 60 deg image)
    "strong": (-0.30, 0.10, 0.0, 0.0, 0.0),
}


def make_camera(
    rng: np.random.Generator | int | None = None,
    *,
    image_size: Any = (640, 480),
    fov_deg: float = 60.0,
    distortion: None | str | BrownConrady = None,
) -> PinholeCamera:
    """Return a plausible pinhole camera, jittered by ``rng`` if given.

    Parameters
    ----------
    rng : numpy.random.Generator, int or None
        ``None`` gives the nominal camera (square pixels, centred principal point);
        a generator (or seed) jitters focal length (±5 %), aspect (±1 %), principal
        point (±3 % of the size) and the distortion preset (±10 %, small tangential terms).
    image_size : (width, height), keyword-only
    fov_deg : float, keyword-only
        Horizontal field of view in degrees (``fx = (w / 2) / tan(fov / 2)``).
    distortion : None, 'mild', 'strong' or BrownConrady, keyword-only
        ``'mild'`` is ``k1 = -0.08, k2 = 0.012``; ``'strong'`` is ``k1 = -0.3, k2 = 0.1``
        (barrel, still monotonic over the whole image at 60 degrees).

    Returns
    -------
    PinholeCamera
        With ``image_size`` set.

    Examples
    --------
    >>> cam = make_camera()
    >>> round(cam.fx, 3), cam.cx, cam.cy, cam.image_size
    (554.256, 319.5, 239.5, (640, 480))
    >>> make_camera(0, distortion="mild").distortion is not None
    True
    """
    w, h = check_image_size(image_size)
    fov = check_positive(fov_deg, name="fov_deg")
    if fov >= 180.0:
        raise ValueError(
            f"expected `fov_deg` < 180 for a pinhole camera, got {fov}; for wider views use a "
            "fisheye model from labkit.models"
        )
    f = (w / 2.0) / np.tan(np.radians(fov) / 2.0)
    fx, fy, cx, cy = f, f, (w - 1) / 2.0, (h - 1) / 2.0
    gen = None if rng is None else check_rng(rng)
    if gen is not None:
        fx = f * (1.0 + gen.uniform(-0.05, 0.05))
        fy = fx * (1.0 + gen.uniform(-0.01, 0.01))
        cx += gen.uniform(-0.03, 0.03) * w
        cy += gen.uniform(-0.03, 0.03) * h
    dist: BrownConrady | None
    if distortion is None:
        dist = None
    elif isinstance(distortion, BrownConrady):
        dist = distortion
    elif isinstance(distortion, str) and distortion in DISTORTION_PRESETS:
        c = np.array(DISTORTION_PRESETS[distortion])
        if gen is not None:
            c = c * (1.0 + gen.uniform(-0.1, 0.1, 5))
            c[2:4] = gen.uniform(-1e-3, 1e-3, 2)
        dist = BrownConrady.from_coeffs(c)
    else:
        raise ValueError(
            f"expected `distortion` None, 'mild', 'strong' or a BrownConrady, got {distortion!r}"
        )
    return PinholeCamera(
        float(fx), float(fy), float(cx), float(cy), distortion=dist, image_size=(w, h)
    )


def focal_length(camera: Any) -> float:
    """Focal length in pixels of any labkit camera model (``fx`` or ``f``).

    Examples
    --------
    >>> focal_length(make_camera())
    554.2562584220408
    """
    for attr in ("fx", "f"):
        v = getattr(camera, attr, None)
        if v is not None:
            return float(v)
    raise TypeError(f"expected a labkit camera model, got {type(camera).__name__}")


def camera_image_size(camera: Any, image_size: Any = None) -> tuple[int, int]:
    """``image_size`` if given, else the camera's; `ValueError` if neither has one.

    Examples
    --------
    >>> camera_image_size(make_camera())
    (640, 480)
    """
    if image_size is None:
        image_size = getattr(camera, "image_size", None)
    if image_size is None:
        raise ValueError(
            f"the {type(camera).__name__} has no image_size; pass image_size=(width, height)"
        )
    return check_image_size(image_size)
