"""Star detection in night-sky images and identification against the catalogue.

:func:`detect_stars`: background (tile medians, interpolated), noise (MAD), threshold,
8-connected components, sub-pixel intensity-weighted centroids, saturation flags and
rejection of hot pixels (isolated single-pixel spikes).

:func:`identify_stars` / :func:`match_catalog`: project the catalogue with an approximate
posture and intrinsics, then pair each detection with its nearest predicted star when
the pair is mutual, within ``max_distance_px`` and unambiguous.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from labkit._validate import check_image, check_points, check_positive
from labkit.models import project_directions
from labkit.robust import robust_sigma

__all__ = ["StarDetections", "StarMatches", "detect_stars", "identify_stars", "match_catalog"]


@dataclass(frozen=True, repr=False)
class StarDetections:
    """Stars found in an image, brightest first.

    Attributes
    ----------
    pixels : (K, 2) ndarray of float64
        Intensity-weighted centroids ``(x, y)`` (pixel centres at integers).
    flux : (K,) ndarray
        Background-subtracted sum in the centroid window (DN).
    peak : (K,) ndarray
        Highest background-subtracted pixel (DN).
    area : (K,) ndarray of int
        Pixels above the threshold.
    saturated : (K,) ndarray of bool
        Some pixel reached the saturation level: the centroid is less reliable.
    snr : (K,) ndarray
        ``flux / (noise_sigma sqrt(window pixels))``.
    background, noise_sigma : float
        Median background and the robust noise estimate (DN).
    n_hot_rejected : int
        Single-pixel spikes rejected (and repaired) as hot pixels.
    hot_pixels : (H, 2) ndarray
        Where they were.
    """

    pixels: NDArray[np.float64]
    flux: NDArray[np.float64]
    peak: NDArray[np.float64]
    area: NDArray[np.int64]
    saturated: NDArray[np.bool_]
    snr: NDArray[np.float64]
    background: float
    noise_sigma: float
    n_hot_rejected: int
    hot_pixels: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.pixels.shape[0])

    def __repr__(self) -> str:
        return (
            f"StarDetections({len(self)} stars, {int(self.saturated.sum())} saturated, "
            f"{self.n_hot_rejected} hot pixels rejected, noise {self.noise_sigma:.3g} DN)"
        )


def _background(
    img: NDArray[np.float64], valid: NDArray[np.bool_], tile: int
) -> NDArray[np.float64]:
    h, w = img.shape
    ny, nx = max(1, int(np.ceil(h / tile))), max(1, int(np.ceil(w / tile)))
    med = np.full((ny, nx), np.nan)
    for j in range(ny):
        for i in range(nx):
            blk = img[j * tile : (j + 1) * tile, i * tile : (i + 1) * tile]
            ok = valid[j * tile : (j + 1) * tile, i * tile : (i + 1) * tile]
            if np.count_nonzero(ok) > 0.2 * ok.size:
                med[j, i] = np.median(blk[ok])
    glob = float(np.median(img[valid])) if np.any(valid) else 0.0
    med = np.where(np.isfinite(med), med, glob)
    if med.size == 1:
        return np.full((h, w), med[0, 0])
    return cv2.resize(med.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR).astype(
        np.float64
    )


def _search_mask(img: NDArray[np.float64], mask: ArrayLike | None) -> NDArray[np.bool_]:
    """Pixels to search: ``mask``, or (a masked all-sky image) the non-zero ones."""
    if mask is None:
        zero = img == 0
        masked = zero.mean() > 0.01 and np.median(img) > 0
        valid = ~zero if masked else np.ones_like(zero)
    else:
        valid = np.asarray(mask, dtype=bool)
        if valid.shape != img.shape:
            raise ValueError(f"expected `mask` with shape {img.shape}, got {valid.shape}")
    if not np.any(valid):
        raise ValueError("the mask leaves no pixel to search")
    return valid


def _repair_hot_pixels(
    res: NDArray[np.float64],
    img: NDArray[np.float64],
    valid: NDArray[np.bool_],
    level: float,
    ratio: float,
    saturation: float,
) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.intp]]:
    """Replace isolated spikes by the mean of their four neighbours; return where they were.

    A hot pixel is far above all four neighbours (a real PSF always spills into them),
    isolated or sitting on a star.
    """
    pad = np.pad(res, 1, mode="edge")
    nb = np.stack([pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]])
    hot = valid & (res > level) & (nb.max(axis=0) < ratio * res) & (img < saturation)
    hy, hx = np.nonzero(hot)
    if hy.size:
        res = res.copy()
        res[hy, hx] = nb[:, hy, hx].mean(axis=0)
    return res, hy, hx


def _measure_components(
    binary: NDArray[np.uint8],
    res: NDArray[np.float64],
    img: NDArray[np.float64],
    sigma: float,
    window: int,
    min_area: int,
    max_area: int | None,
    saturation: float,
) -> tuple[list[Any], list[float], list[float], list[int], list[bool], list[float]]:
    """Centroid, flux, peak, area, saturation and SNR of each 8-connected component."""
    h, w = res.shape
    n_lab, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
    pix: list[Any] = []
    flux: list[float] = []
    peak: list[float] = []
    area: list[int] = []
    sat: list[bool] = []
    snr: list[float] = []
    for k in range(1, n_lab):
        x0, y0, ww, hh, a = (int(v) for v in stats[k])
        sub = labels[y0 : y0 + hh, x0 : x0 + ww] == k
        vals = np.where(sub, res[y0 : y0 + hh, x0 : x0 + ww], -np.inf)
        jy, jx = np.unravel_index(int(np.argmax(vals)), vals.shape)
        py, px = y0 + jy, x0 + jx
        pk = float(res[py, px])
        if a < min_area or (max_area is not None and a > max_area):
            continue
        ya, yb = max(py - window, 0), min(py + window + 1, h)
        xa, xb = max(px - window, 0), min(px + window + 1, w)
        wts = res[ya:yb, xa:xb]
        s = float(wts.sum())
        if s <= 0:
            wts = np.clip(wts, 0, None)
            s = float(wts.sum())
            if s <= 0:
                continue
        gy, gx = np.mgrid[ya:yb, xa:xb]
        pix.append(((wts * gx).sum() / s, (wts * gy).sum() / s))
        flux.append(s)
        peak.append(pk)
        area.append(a)
        sat.append(bool(np.any(img[y0 : y0 + hh, x0 : x0 + ww][sub] >= saturation)))
        snr.append(s / (sigma * np.sqrt(wts.size)))
    return pix, flux, peak, area, sat, snr


def detect_stars(
    image: Any,
    *,
    threshold_sigma: float = 5.0,
    background_tile: int = 32,
    window: int = 3,
    min_area: int = 1,
    max_area: int | None = None,
    saturation: float | None = None,
    hot_pixel_ratio: float = 0.2,
    mask: ArrayLike | None = None,
    max_stars: int | None = None,
) -> StarDetections:
    """Find stars and measure sub-pixel centroids.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) ndarray
        Gray (or colour, converted to gray) image, any numeric dtype.
    threshold_sigma : float
        Detection threshold above the local background, in noise sigmas.
    background_tile : int
        Tile size (pixels) of the median background; larger than a star, smaller than
        sky gradients.
    window : int
        Centroid window half-size: ``(2 window + 1)^2`` pixels around the brightest pixel.
    min_area, max_area : int
        Accept components with this many pixels above threshold (``max_area`` rejects
        planets, the Moon, lights).
    saturation : float, optional
        Saturation level; default the dtype's maximum for integer images, none for floats.
    hot_pixel_ratio : float
        A pixel above threshold whose four neighbours are all below this fraction of it is a
        hot pixel (a real star's PSF with sigma >= 0.6 px always spills into its
        neighbours); it is replaced by the mean of its neighbours, so a hot pixel sitting on
        a star does not pull the star's centroid.
    mask : (H, W) array_like of bool, optional
        Pixels to search (e.g. above the horizon); default: pixels that are not exactly 0
        when more than 1 % of the image is 0 but the median is not (a black horizon
        mask), else all.
    max_stars : int, optional
        Keep only the brightest ones.

    Returns
    -------
    StarDetections

    Notes
    -----
    Centroid ``x = sum_i w_i x_i / sum_i w_i`` with ``w_i = I_i - B_i`` (background
    subtracted, not clipped, so symmetric noise does not pull it toward the window
    centre). For a Gaussian PSF with ``sigma`` px and SNR ``S`` the centroid error is about
    ``sqrt(2) sigma / S`` per axis.

    Examples
    --------
    >>> yy, xx = np.mgrid[0:40, 0:40]
    >>> img = 10 + 500 * np.exp(-((xx - 20.3) ** 2 + (yy - 15.6) ** 2) / 2.0)
    >>> det = detect_stars(img.astype(np.float32), background_tile=40)
    >>> len(det), det.pixels.round(2)
    (1, array([[20.3, 15.6]]))
    """
    img0 = check_image(image)
    if img0.ndim == 3:
        img0 = img0[..., :3].mean(axis=2) if img0.shape[2] >= 3 else img0[..., 0]
    img = np.asarray(img0, dtype=np.float64)
    thr = check_positive(threshold_sigma, name="threshold_sigma")
    if saturation is None:
        kind = np.asarray(image).dtype
        saturation = float(np.iinfo(kind).max) if kind.kind in "ui" else np.inf
    valid = _search_mask(img, mask)
    bg = _background(img, valid, int(background_tile))
    res = img - bg
    sigma = robust_sigma(res[valid]) or float(np.std(res[valid]) or 1.0)
    res, hy, hx = _repair_hot_pixels(res, img, valid, thr * sigma, hot_pixel_ratio, saturation)
    binary = ((res > thr * sigma) & valid).astype(np.uint8)
    pix, flux, peak, area, sat, snr = _measure_components(
        binary, res, img, sigma, window, min_area, max_area, saturation
    )
    order = np.argsort(-np.asarray(flux, dtype=np.float64), kind="stable")
    if max_stars is not None:
        order = order[: int(max_stars)]
    P = np.asarray(pix, dtype=np.float64).reshape(-1, 2)[order]
    return StarDetections(
        pixels=P,
        flux=np.asarray(flux, dtype=np.float64)[order],
        peak=np.asarray(peak, dtype=np.float64)[order],
        area=np.asarray(area, dtype=np.int64)[order],
        saturated=np.asarray(sat, dtype=bool)[order],
        snr=np.asarray(snr, dtype=np.float64)[order],
        background=float(np.median(bg[valid])),
        noise_sigma=sigma,
        n_hot_rejected=int(hy.size),
        hot_pixels=np.column_stack([hx, hy]).astype(np.float64).reshape(-1, 2),
    )


@dataclass(frozen=True, repr=False)
class StarMatches:
    """Detections paired with catalogue stars.

    Attributes
    ----------
    detection_index, catalog_index : (M,) ndarray of int
        Matched pairs (indices into the detections and into the catalogue/predictions).
    distance_px : (M,) ndarray
        Detection-to-prediction distance of each pair.
    pixels : (M, 2) ndarray
        The matched detections' pixels.
    directions : (M, 3) ndarray or None
        The matched stars' reference directions (:func:`match_catalog` only).
    n_ambiguous : int
        Detections rejected because a second prediction was nearly as close.
    n_unmatched : int
        Detections with no prediction within ``max_distance_px`` (or not mutual).
    """

    detection_index: NDArray[np.int64]
    catalog_index: NDArray[np.int64]
    distance_px: NDArray[np.float64]
    pixels: NDArray[np.float64]
    directions: NDArray[np.float64] | None
    n_ambiguous: int
    n_unmatched: int

    def __len__(self) -> int:
        return int(self.detection_index.shape[0])

    def __repr__(self) -> str:
        med = float(np.median(self.distance_px)) if len(self) else float("nan")
        return (
            f"StarMatches({len(self)} pairs, median distance {med:.3g} px, "
            f"{self.n_ambiguous} ambiguous, {self.n_unmatched} unmatched)"
        )


def identify_stars(
    detected: ArrayLike,
    predicted: ArrayLike,
    *,
    max_distance_px: float = 10.0,
    ambiguity_ratio: float = 2.0,
) -> StarMatches:
    """Pair detections with predicted catalogue positions by mutual nearest neighbour.

    Parameters
    ----------
    detected : (K, 2) array_like
        Detected centroids.
    predicted : (N, 2) array_like
        Predicted catalogue pixels; NaN rows (not visible) are ignored.
    max_distance_px : float
        Largest accepted distance.
    ambiguity_ratio : float
        Reject a detection whose second-nearest prediction is closer than
        ``ambiguity_ratio`` times the nearest (and within ``max_distance_px``).

    Returns
    -------
    StarMatches

    Examples
    --------
    >>> m = identify_stars([[10, 10], [50, 50], [90, 90]], [[11, 10], [49, 50.5], [300, 300]])
    >>> m.detection_index, m.catalog_index
    (array([0, 1]), array([0, 1]))
    """
    d = check_points(detected, 2, name="detected", min_n=0)
    p = check_points(predicted, 2, name="predicted", min_n=0, finite=False)
    dmax = check_positive(max_distance_px, name="max_distance_px")
    ok = np.flatnonzero(np.all(np.isfinite(p), axis=1))
    empty = np.zeros(0, dtype=np.int64)
    if d.shape[0] == 0 or ok.size == 0:
        return StarMatches(empty, empty, np.zeros(0), np.zeros((0, 2)), None, 0, d.shape[0])
    tree_p = cKDTree(p[ok])
    k = 2 if ok.size >= 2 else 1
    dist, nn = tree_p.query(d, k=k)
    if k == 1:
        dist, nn = dist[:, None], nn[:, None]
        dist = np.column_stack([dist[:, 0], np.full(d.shape[0], np.inf)])
    tree_d = cKDTree(d)
    _, back = tree_d.query(p[ok][nn[:, 0]], k=1)
    det_i, cat_i, dd = [], [], []
    n_amb = n_un = 0
    for i in range(d.shape[0]):
        d1, d2 = float(dist[i, 0]), float(dist[i, 1])
        if d1 > dmax or int(back[i]) != i:
            n_un += 1
            continue
        if d2 <= dmax and d2 < ambiguity_ratio * d1:
            n_amb += 1
            continue
        det_i.append(i)
        cat_i.append(int(ok[nn[i, 0]]))
        dd.append(d1)
    di = np.asarray(det_i, dtype=np.int64)
    return StarMatches(
        di,
        np.asarray(cat_i, dtype=np.int64),
        np.asarray(dd, dtype=np.float64),
        d[di],
        None,
        n_amb,
        n_un,
    )


def match_catalog(
    camera: Any,
    directions: ArrayLike,
    detected: ArrayLike,
    R_cam_ref: ArrayLike,
    *,
    image_size: tuple[int, int] | None = None,
    min_altitude_deg: float | None = 0.0,
    max_distance_px: float = 10.0,
    ambiguity_ratio: float = 2.0,
) -> StarMatches:
    """Identify detections by projecting the catalogue with an approximate posture.

    Parameters
    ----------
    camera : fisheye model
        Approximate intrinsics.
    directions : (N, 3) array_like or StarDirections
        Reference-frame (ENU) directions of the catalogue stars.
    detected : (K, 2) array_like or StarDetections
        Detected centroids.
    R_cam_ref : (3, 3) array_like
        Approximate posture.
    image_size, min_altitude_deg
        Visibility of predictions (see :func:`labkit.models.project_directions`).
    max_distance_px, ambiguity_ratio
        As in :func:`identify_stars`. Pick ``max_distance_px`` larger than the expected
        prediction error but smaller than the typical star spacing.

    Returns
    -------
    StarMatches
        With ``directions`` of the matched stars, ready for
        :func:`labkit.calib.posture.calibrate_star_posture`.
    """
    if hasattr(detected, "pixels") and not isinstance(detected, np.ndarray):
        detected = detected.pixels
    if hasattr(directions, "enu"):
        directions = directions.enu
    v = check_points(directions, 3, name="directions")
    pred, _ = project_directions(
        camera, v, R_cam_ref, image_size=image_size, min_altitude_deg=min_altitude_deg
    )
    m = identify_stars(
        detected, pred, max_distance_px=max_distance_px, ambiguity_ratio=ambiguity_ratio
    )
    return StarMatches(
        m.detection_index,
        m.catalog_index,
        m.distance_px,
        m.pixels,
        v[m.catalog_index],
        m.n_ambiguous,
        m.n_unmatched,
    )
