"""Synthetic star images through any posed camera, with ground truth.

Stars (unit directions in a reference frame, e.g. east-north-up from
:func:`labkit.sky.star_directions`, with magnitudes) are projected through a camera with a
known posture and intrinsics (:func:`labkit.models.project_directions`) and drawn as
Gaussian spots whose flux follows the magnitude, ``F = F_0 10^(-0.4 V)``, on a sky
background, with photon (Poisson) and read noise and an optional horizon mask. The returned
truth lets every step downstream (detection, identification, posture) be checked against
the answer. The virtual capture camera's star field
(:class:`labkit.capture.virtual.StarFieldScene`) renders through here as well.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_positive, check_rng
from labkit.geometry import check_rotation
from labkit.models import project_directions

__all__ = ["SkyImage", "render_sky", "PSF_MODES"]

#: How a spot's Gaussian PSF becomes pixel values: integrated over each pixel (the
#: centroid of a spot is then its true position) or sampled at the pixel centres.
PSF_MODES = ("integrated", "sampled")


@dataclass(frozen=True, repr=False)
class SkyImage:
    """A rendered sky image and its ground truth.

    Attributes
    ----------
    image : (H, W) ndarray of uint16
        The image (digital numbers), saturating at ``saturation``.
    pixels : (M, 2) ndarray of float64
        True (noise-free) positions of the drawn stars.
    star_index : (M,) ndarray of int
        Index of each drawn star in the catalogue / directions passed in.
    hr : (M,) ndarray of int
        Their BSC numbers (``-1`` if no catalogue was given).
    directions : (M, 3) ndarray of float64
        Their reference-frame (ENU) directions.
    vmag, flux : (M,) ndarray of float64
        Magnitude and total flux (electrons) of each drawn star.
    hot_pixels : (K, 2) ndarray of float64
        Positions (x, y) of injected single-pixel spikes.
    mask : (H, W) ndarray of bool
        Pixels that see the sky (inside the lens field and above the horizon).
    camera, R_cam_ref
        The camera model and posture used.
    saturation : int
        The clipping level.
    """

    image: NDArray[np.uint16]
    pixels: NDArray[np.float64]
    star_index: NDArray[np.int64]
    hr: NDArray[np.int64]
    directions: NDArray[np.float64]
    vmag: NDArray[np.float64]
    flux: NDArray[np.float64]
    hot_pixels: NDArray[np.float64]
    mask: NDArray[np.bool_]
    camera: Any
    R_cam_ref: NDArray[np.float64]
    saturation: int

    def __repr__(self) -> str:
        h, w = self.image.shape
        return (
            f"SkyImage({w}x{h}, {self.pixels.shape[0]} stars, "
            f"{self.hot_pixels.shape[0]} hot pixels, camera={type(self.camera).__name__})"
        )


def _sky_mask(
    camera: Any, R: NDArray[np.float64], w: int, h: int, min_alt: float | None, max_theta: float
) -> NDArray[np.bool_]:
    yy, xx = np.mgrid[0:h, 0:w]
    q = np.column_stack([xx.ravel(), yy.ravel()]).astype(np.float64)
    v = camera.unproject(q, invalid="nan")
    ok = np.all(np.isfinite(v), axis=1)
    theta = np.arccos(np.clip(np.where(ok, v[:, 2], -1.0), -1.0, 1.0))
    ok &= theta <= max_theta
    if min_alt is not None:
        up = v @ R  # rows: R^T v_cam = v_ref
        ok &= np.where(ok, up[:, 2], -1.0) >= np.sin(np.radians(min_alt))
    return ok.reshape(h, w)


def _add_spots(
    expected: NDArray[np.float64],
    q: NDArray[np.float64],
    flux: NDArray[np.float64],
    sigma: float,
    psf: str,
) -> None:
    """Add Gaussian spots of total ``flux`` at ``q`` to ``expected`` (in place)."""
    from scipy.special import erf  # here: importing labkit.synthetic stays free of scipy

    h, w = expected.shape
    half = int(np.ceil(5.0 * sigma)) + 1
    s2 = np.sqrt(2.0) * sigma
    peak = flux / (2.0 * np.pi * sigma * sigma)
    for (x0, y0), F, A in zip(q, flux, peak, strict=True):
        ix, iy = int(round(x0)), int(round(y0))
        x_lo, x_hi = max(ix - half, 0), min(ix + half + 1, w)
        y_lo, y_hi = max(iy - half, 0), min(iy + half + 1, h)
        if x_lo >= x_hi or y_lo >= y_hi:
            continue
        if psf == "integrated":
            xs = np.arange(x_lo, x_hi + 1) - 0.5 - x0
            ys = np.arange(y_lo, y_hi + 1) - 0.5 - y0
            ex = np.diff(0.5 * erf(xs / s2))
            ey = np.diff(0.5 * erf(ys / s2))
            expected[y_lo:y_hi, x_lo:x_hi] += F * np.outer(ey, ex)
        else:
            xs = np.arange(x_lo, x_hi)
            ys = np.arange(y_lo, y_hi)
            r2 = (xs[None, :] - x0) ** 2 + (ys[:, None] - y0) ** 2
            expected[y_lo:y_hi, x_lo:x_hi] += A * np.exp(-r2 / (2 * sigma * sigma))


def _check_levels(
    psf_sigma_px: float,
    flux_mag0: float,
    gain: float,
    background: float,
    read_noise: float,
    saturation: int,
    psf: str,
) -> tuple[float, int]:
    sigma = check_positive(psf_sigma_px, name="psf_sigma_px")
    check_positive(flux_mag0, name="flux_mag0")
    check_positive(gain, name="gain")
    check_positive(background, name="background", allow_zero=True)
    check_positive(read_noise, name="read_noise", allow_zero=True)
    sat = int(saturation)
    if not 1 <= sat <= 65535:
        raise ValueError(f"expected `saturation` in [1, 65535], got {saturation}")
    if psf not in PSF_MODES:
        raise ValueError(f"expected `psf` in {PSF_MODES}, got {psf!r}")
    return sigma, sat


def _electrons(
    expected: NDArray[np.float64],
    rng: np.random.Generator | None,
    *,
    photon_noise: bool,
    read_noise: float,
) -> NDArray[np.float64]:
    if rng is None:
        return expected
    e = rng.poisson(expected).astype(np.float64) if photon_noise else expected
    return e + rng.normal(0.0, read_noise, expected.shape)


def render_sky(
    camera: Any,
    directions: ArrayLike,
    vmag: ArrayLike,
    R_cam_ref: ArrayLike,
    image_size: tuple[int, int],
    *,
    rng: Any = None,
    hr: ArrayLike | None = None,
    psf_sigma_px: float = 1.0,
    psf: str = "integrated",
    flux_mag0: float = 2.0e5,
    background: float = 100.0,
    read_noise: float = 5.0,
    photon_noise: bool = True,
    gain: float = 1.0,
    saturation: int = 65535,
    min_altitude_deg: float | None = 0.0,
    max_theta_deg: float | None = 90.0,
    max_magnitude: float | None = None,
    horizon_mask: bool = True,
    n_hot_pixels: int = 0,
    noise: bool = True,
) -> SkyImage:
    """Render stars seen by a posed camera (fisheye or pinhole).

    Parameters
    ----------
    camera : labkit.models camera model
        Intrinsics (``project`` / ``unproject``).
    directions : (N, 3) array_like or StarDirections
        Reference-frame (ENU) unit directions of the stars (``StarDirections.enu`` is used
        if a :class:`~labkit.sky.StarDirections` is passed).
    vmag : (N,) array_like
        Visual magnitudes.
    R_cam_ref : (3, 3) array_like
        Posture ``v_cam = R @ v_ref``.
    image_size : (width, height)
    rng : numpy.random.Generator or int
        Noise and hot-pixel positions (required when ``noise`` or ``n_hot_pixels``).
    hr : (N,) array_like of int, optional
        Catalogue ids carried into the truth.
    psf_sigma_px : float
        Gaussian PSF standard deviation, pixels.
    psf : {"integrated", "sampled"}
        Pixel values: the PSF integrated over each pixel (default; the intensity-weighted
        centroid is the true position), or sampled at the pixel centres (peak
        ``F / (2 pi sigma^2)``).
    flux_mag0 : float
        Electrons collected from a magnitude-0 star.
    background, read_noise, gain : float
        Sky level (electrons per pixel), read noise (electrons RMS), electrons per DN.
    photon_noise : bool
        Poisson noise on the electrons (with ``noise``); off for a read-noise-only image.
    saturation : int
        Clipping level in DN (at most 65535).
    min_altitude_deg : float or None
        Stars (and, with ``horizon_mask``, sky pixels) below this altitude are not seen.
    max_theta_deg : float or None
        Half field of view of the lens, degrees (90 for an all-sky lens; None: as far as
        the camera model reaches).
    max_magnitude : float or None
        Fainter stars are not drawn.
    horizon_mask : bool
        Black out pixels outside the field or below the horizon.
    n_hot_pixels : int
        Single-pixel spikes to inject (at ``saturation / 2`` to ``saturation``).
    noise : bool
        Add photon and read noise (otherwise the image is the rounded expected value).

    Returns
    -------
    SkyImage

    Notes
    -----
    With ``psf="integrated"`` the spot of a star at ``(x0, y0)`` puts
    ``F [Phi((x+1/2-x0)/s) - Phi((x-1/2-x0)/s)] [Phi((y+1/2-y0)/s) - Phi((y-1/2-y0)/s)]``
    electrons in pixel ``(x, y)`` (pixel centres at integers, DESIGN.md), so its
    intensity-weighted centroid is the true position.

    Examples
    --------
    >>> from labkit.models import Equisolid
    >>> cam = Equisolid(f=60.0, cx=99.5, cy=99.5)
    >>> v = [[0, 0, 1.0], [0.5, 0, 0.866]]
    >>> sky = render_sky(cam, v, [1.0, 2.0], np.eye(3), (200, 200), noise=False)
    >>> sky.image.shape, sky.pixels.round(2)
    ((200, 200), array([[ 99.5 ,  99.5 ],
           [130.56,  99.5 ]]))
    """
    if hasattr(directions, "enu"):
        directions = directions.enu
    w, h = check_image_size(image_size)
    R = check_rotation(R_cam_ref, name="R_cam_ref")
    mags = np.asarray(vmag, dtype=np.float64).reshape(-1)
    sigma, sat = _check_levels(
        psf_sigma_px, flux_mag0, gain, background, read_noise, saturation, psf
    )
    gen = None
    if noise or n_hot_pixels:
        if rng is None:
            raise TypeError(
                "render_sky needs `rng` (e.g. np.random.default_rng(0)) for noise "
                "and hot pixels; or pass noise=False"
            )
        gen = check_rng(rng)
    q, vis = project_directions(
        camera,
        directions,
        R,
        image_size=(w, h),
        min_altitude_deg=min_altitude_deg,
        max_theta_deg=max_theta_deg,
    )
    if mags.shape[0] != q.shape[0]:
        raise ValueError(f"expected `vmag` with shape ({q.shape[0]},), got {mags.shape}")
    if max_magnitude is not None:
        vis &= mags <= max_magnitude
    ids = (
        np.asarray(hr, dtype=np.int64).reshape(-1)
        if hr is not None
        else np.full(q.shape[0], -1, dtype=np.int64)
    )
    idx = np.flatnonzero(vis)
    flux = flux_mag0 * 10.0 ** (-0.4 * mags[idx])
    expected = np.full((h, w), float(background))
    _add_spots(expected, q[idx], flux, sigma, psf)
    mask = np.ones((h, w), dtype=bool)
    if horizon_mask:
        theta_max = np.pi if max_theta_deg is None else np.radians(max_theta_deg)
        mask = _sky_mask(camera, R, w, h, min_altitude_deg, theta_max)
    electrons = _electrons(
        expected, gen if noise else None, photon_noise=photon_noise, read_noise=read_noise
    )
    dn = electrons / gain
    dn[~mask] = 0.0
    hot = np.zeros((0, 2))
    if n_hot_pixels and gen is not None:
        pick = gen.choice(np.flatnonzero(mask.ravel()), size=int(n_hot_pixels), replace=False)
        yy, xx = np.divmod(pick, w)
        dn[yy, xx] = gen.uniform(sat / 2, sat, size=pick.size)
        hot = np.column_stack([xx, yy]).astype(np.float64)
    v = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    return SkyImage(
        image=np.clip(np.rint(dn), 0, sat).astype(np.uint16),
        pixels=q[idx],
        star_index=idx.astype(np.int64),
        hr=ids[idx],
        directions=v[idx] / np.linalg.norm(v[idx], axis=1, keepdims=True),
        vmag=mags[idx],
        flux=flux,
        hot_pixels=hot,
        mask=mask,
        camera=camera,
        R_cam_ref=R,
        saturation=sat,
    )
