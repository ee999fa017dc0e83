r"""Feathering (Yebes et al., Eq. 6) and how visible a seam is.

Two images already warped into the strip's frame overlap on a run of columns in each row.
Row-wise feathering mixes them with weights that ramp linearly across the run:

.. math::

    I_w(x_i, y_j) = \frac{d_i}{l}\, I_1(x_i, y_j) + \Big(1 - \frac{d_i}{l}\Big) I_2(x_i, y_j)
    \qquad (6)

with :math:`l` the run's length and :math:`d_i` the distance of pixel :math:`x_i` from the
run's start. Read with pixel centres, the run of :math:`n` pixels :math:`[s, e]` spans
:math:`l = n` pixels from the border :math:`s - 1/2` to :math:`e + 1/2`, and
:math:`d_i = x_i - s + 1/2`; the weights are then symmetric and a one-pixel overlap gets
1/2 (the printed form leaves ``d`` and ``l`` to the reader).

**The image order matters.** At the run's start :math:`d_i/l \to 0`, so :math:`I_w \to I_2`:
:math:`I_2` must be the image that continues to the *left* of the overlap (:math:`I_1` the
one to the right), or the output jumps from one image to the other at both ends of the run:
two seams instead of none. :func:`feather_blend` takes ``left, right`` to make the order
explicit.

:func:`feather_weights` generalises Eq. 6 to any number of images: each image's weight is
its pixel's distance to the nearest edge of its own run, normalised over the images (the
"distance to the border" feathering of Szeliski, *Computer Vision: Algorithms and
Applications*, 2010, sec. 9.3.2). For two images, each extending beyond the overlap on its
own side by at least the overlap's length, it is Eq. 6 exactly.

Feathering hides exposure differences (per-camera gain) by spreading the step over the run;
it cannot hide misregistration (a feature seen twice, "ghosting").
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import as_float_array

__all__ = [
    "overlap_runs",
    "feather_blend",
    "feather_weights",
    "blend_images",
    "photometric_seam_error",
    "seam_step",
]


def _mask(m: ArrayLike, name: str) -> NDArray[np.bool_]:
    a = np.asarray(m)
    if a.ndim != 2:
        raise ValueError(f"expected `{name}` with shape (H, W), got {a.shape}")
    return a.astype(bool)


def _image(x: ArrayLike, name: str, shape: tuple[int, int]) -> NDArray[np.float64]:
    a = as_float_array(x, name)
    if a.shape[:2] != shape or a.ndim not in (2, 3):
        raise ValueError(f"expected `{name}` with shape {shape} or {shape + ('c',)}, got {a.shape}")
    return a


def overlap_runs(both: ArrayLike) -> list[tuple[int, int, int]]:
    """Return the runs of ``True`` in each row: ``(row, first column, last column)``.

    Examples
    --------
    >>> overlap_runs([[0, 1, 1, 0, 1], [0, 0, 0, 0, 0]])
    [(0, 1, 2), (0, 4, 4)]
    """
    b = _mask(both, "both")
    padded = np.zeros((b.shape[0], b.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = b
    d = np.diff(padded, axis=1)
    starts = np.argwhere(d == 1)
    ends = np.argwhere(d == -1)
    return [(int(r), int(s), int(e) - 1) for (r, s), (_, e) in zip(starts, ends, strict=True)]


def feather_blend(
    left: ArrayLike, right: ArrayLike, left_valid: ArrayLike, right_valid: ArrayLike
) -> NDArray[np.float64]:
    r"""Row-wise feathering of two images in the same frame (Eq. 6, pixel centres).

    Parameters
    ----------
    left, right : (H, W) or (H, W, c) array_like
        The two warped images; ``left`` is the one that continues to the left of the
        overlap.
    left_valid, right_valid : (H, W) array_like of bool
        Where each image has content.

    Returns
    -------
    (H, W) or (H, W, c) ndarray of float64
        Inside each row's overlap run :math:`[s, e]` of :math:`n` pixels,
        :math:`w\,\mathrm{right} + (1 - w)\,\mathrm{left}` with
        :math:`w = (x - s + 1/2)/n`; elsewhere the image that has content; 0 where neither.

    Examples
    --------
    >>> left = np.array([[10.0, 10.0, 10.0, 10.0, 0.0]])
    >>> right = np.array([[0.0, 20.0, 20.0, 20.0, 20.0]])
    >>> feather_blend(left, right, left > 0, right > 0)
    array([[10.        , 11.66666667, 15.        , 18.33333333, 20.        ]])
    """
    lv, rv = _mask(left_valid, "left_valid"), _mask(right_valid, "right_valid")
    if lv.shape != rv.shape:
        raise ValueError(f"the masks differ in shape: {lv.shape} and {rv.shape}")
    L = _image(left, "left", lv.shape)
    R = _image(right, "right", lv.shape)
    if L.shape != R.shape:
        raise ValueError(f"`left` and `right` differ in shape: {L.shape} and {R.shape}")
    w = np.where(rv & ~lv, 1.0, 0.0)
    for row, s, e in overlap_runs(lv & rv):
        x = np.arange(s, e + 1, dtype=float)
        w[row, s : e + 1] = (x - s + 0.5) / (e - s + 1)
    if L.ndim == 3:
        lv, rv, w = lv[..., None], rv[..., None], w[..., None]
    L0 = np.where(lv, L, 0.0)  # whatever lies outside an image's content never leaks in
    R0 = np.where(rv, R, 0.0)
    return w * R0 + (1.0 - w) * L0


def _edge_distance(valid: NDArray[np.bool_], wrap: bool) -> NDArray[np.float64]:
    """Distance (px) of each valid pixel's centre to the nearest border of its run."""
    h, w = valid.shape
    if wrap:
        period = w - 1  # the last column repeats the first
        core = valid[:, :period]
        tiled = np.concatenate([core, core, core], axis=1)
        d = _edge_distance(tiled, wrap=False)[:, period : 2 * period]
        return np.concatenate([d, d[:, :1]], axis=1)
    v = np.zeros((h, w + 2), dtype=bool)
    v[:, 1:-1] = valid
    idx = np.broadcast_to(np.arange(w + 2), v.shape)
    last_bad = np.maximum.accumulate(np.where(~v, idx, -1), axis=1)
    next_bad = np.minimum.accumulate(np.where(~v, idx, w + 2)[:, ::-1], axis=1)[:, ::-1]
    d = np.minimum(idx - last_bad, next_bad - idx) - 0.5
    return np.where(v, d, 0.0)[:, 1:-1]


def feather_weights(
    valid: ArrayLike, *, wrap: bool = False, feather: bool = True
) -> NDArray[np.float64]:
    r"""Blending weights of several images in one frame, summing to 1 where any has content.

    Parameters
    ----------
    valid : (K, H, W) array_like of bool
        Where each of the ``K`` warped images has content.
    wrap : bool, keyword-only
        The frame is a 360 degree strip whose last column repeats the first: runs continue
        across the ends.
    feather : bool, keyword-only
        False: no blending, each pixel takes the image whose content is farthest from its
        own edge (a hard seam in the middle of each overlap).

    Returns
    -------
    (K, H, W) ndarray of float64

    Notes
    -----
    Weight :math:`w_k \propto d_k`, the distance of the pixel's centre to the nearest
    border of image :math:`k`'s run in that row (0 outside). For two images each extending
    beyond the overlap by at least its length this is Eq. 6 (:func:`feather_blend`).

    Examples
    --------
    >>> valid = np.array([[[1, 1, 1, 1, 0, 0]], [[0, 0, 1, 1, 1, 1]]], dtype=bool)
    >>> feather_weights(valid)[1].round(3)
    array([[0.  , 0.  , 0.25, 0.75, 1.  , 1.  ]])
    >>> feather_weights(valid, feather=False)[1]
    array([[0., 0., 0., 1., 1., 1.]])
    """
    V = np.asarray(valid).astype(bool)
    if V.ndim != 3 or V.shape[0] < 1:
        raise ValueError(f"expected `valid` with shape (K, H, W), got {V.shape}")
    d = np.stack([_edge_distance(v, wrap) for v in V])
    if not feather:
        best = np.argmax(d, axis=0)
        hard = np.zeros_like(d)
        np.put_along_axis(hard, best[None], 1.0, axis=0)
        return np.where(d.sum(axis=0) > 0, hard, 0.0)
    total = d.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, d / np.where(total > 0, total, 1.0), 0.0)


def blend_images(images: Any, weights: ArrayLike) -> NDArray[np.float64]:
    """Weighted sum of ``K`` images of one frame: ``sum_k w_k I_k``.

    Parameters
    ----------
    images : sequence of K (H, W) or (H, W, c) arrays
    weights : (K, H, W) array_like

    Examples
    --------
    >>> blend_images([np.ones((1, 2)), 3 * np.ones((1, 2))], [[[0.5, 1]], [[0.5, 0]]])
    array([[2., 1.]])
    """
    W = as_float_array(weights, "weights")
    imgs = [as_float_array(im, "images") for im in images]
    if W.ndim != 3 or len(imgs) != W.shape[0]:
        raise ValueError(f"expected {len(imgs)} weight maps (K, H, W), got {W.shape}")
    out = np.zeros(imgs[0].shape)
    for im, w in zip(imgs, W, strict=True):
        if im.shape[:2] != w.shape:
            raise ValueError(f"image of shape {im.shape} does not match weights {w.shape}")
        out += (w[..., None] if im.ndim == 3 else w) * np.where(np.isfinite(im), im, 0.0)
    return out


def photometric_seam_error(
    a: ArrayLike, b: ArrayLike, valid_a: ArrayLike, valid_b: ArrayLike
) -> float:
    """Mean absolute difference of two warped images where both have content.

    It measures what a seam between them can show: misregistration (texture that does not
    line up) plus exposure differences. Grey levels (the images' units).

    Examples
    --------
    >>> photometric_seam_error([[1.0, 2.0, 5.0]], [[9.0, 3.0, 7.0]], [[1, 1, 1]], [[0, 1, 1]])
    1.5
    """
    va, vb = _mask(valid_a, "valid_a"), _mask(valid_b, "valid_b")
    A, B = _image(a, "a", va.shape), _image(b, "b", va.shape)
    both = va & vb
    if not both.any():
        raise ValueError("the two images do not overlap (no pixel valid in both)")
    diff = np.abs(A - B)
    if diff.ndim == 3:
        diff = diff.mean(axis=2)
    return float(diff[both].mean())


def seam_step(
    left: ArrayLike, right: ArrayLike, w_right: ArrayLike, both_valid: ArrayLike
) -> float:
    r"""Measure the step a blend leaves: median over rows of the largest stitching gradient.

    Writing the blend as :math:`(1 - w) L + w R`, its horizontal gradient is the images' own
    texture plus :math:`\Delta w\,(R - L)`: the part the stitching adds. A hard seam puts
    :math:`\Delta w = 1` on one column (the step is :math:`|R - L|` there); feathering over
    :math:`n` pixels divides it by :math:`n`. Grey levels per pixel.

    Parameters
    ----------
    left, right : (H, W) or (H, W, c) array_like
    w_right : (H, W) array_like
        Weight of ``right`` (0 to 1).
    both_valid : (H, W) array_like of bool
        The overlap.

    Examples
    --------
    >>> L, R = np.full((1, 6), 10.0), np.full((1, 6), 16.0)
    >>> both = np.ones((1, 6), bool)
    >>> seam_step(L, R, [[0, 0, 0, 1, 1, 1]], both)
    6.0
    >>> seam_step(L, R, [[0, 0.2, 0.4, 0.6, 0.8, 1]], both)
    1.2
    """
    bv = _mask(both_valid, "both_valid")
    A, B = _image(left, "left", bv.shape), _image(right, "right", bv.shape)
    w = _image(w_right, "w_right", bv.shape)
    diff = np.abs(B - A)
    if diff.ndim == 3:
        diff = diff.mean(axis=2)
    dw = np.abs(np.diff(w, axis=1))
    mid = 0.5 * (diff[:, 1:] + diff[:, :-1])
    ok = bv[:, 1:] & bv[:, :-1]
    excess = np.where(ok, dw * mid, 0.0)
    rows = ok.any(axis=1)
    if not rows.any():
        raise ValueError("no two neighbouring overlap pixels in any row")
    return float(np.median(excess[rows].max(axis=1)))
