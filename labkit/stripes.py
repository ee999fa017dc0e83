r"""Laser stripe centres in images: the grey-level barycentre, row by row, to sub-pixel.

A line laser draws a bright stripe a few pixels wide. Its centre line, found to a fraction
of a pixel, is what a laser scanner triangulates. The classic estimate (used by Yang et
al., "Modeling and Calibration of the Galvanometric Laser Scanning Three-Dimensional
Measurement System", *Nanomanufacturing and Metrology*, 2018) is the **grey-level
barycentre**: in every image row, the intensity-weighted mean column of the stripe.

:func:`stripe_centres` does it with the two details that make it accurate:

- a **background** level is subtracted and what is left is clipped at zero, so the ambient
  light (the target's texture, the room) does not pull the centre towards the brighter
  side, and rows without a stripe are dropped;
- only a **window** of ``2 h + 1`` columns around the row's brightest pixel is weighted,
  so a reflection elsewhere in the row is ignored.

Pixel (0, 0) is the centre of the top-left pixel (labkit's convention), so a centre at
``u = 10.0`` lies exactly on column 10.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["stripe_centres"]


def _image(image: Any) -> NDArray[np.float64]:
    arr = np.asarray(image)
    if arr.ndim == 3 and arr.shape[2] in (3, 4):
        raise ValueError(
            f"expected a grey (H, W) image, got shape {arr.shape}; take the laser's colour "
            "channel (for a red laser in a BGR image: image[:, :, 2])"
        )
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"expected a grey (H, W) image, got shape {arr.shape}")
    if arr.dtype.kind not in "uif":
        raise TypeError(f"expected an image of numbers, got dtype {arr.dtype}")
    out = arr.astype(np.float64)
    if not np.all(np.isfinite(out)):
        raise ValueError("the image holds NaN or inf")
    return out


def stripe_centres(
    image: ArrayLike,
    *,
    background: float | ArrayLike,
    half_window: int = 4,
    axis: str = "rows",
    mask: ArrayLike | None = None,
) -> NDArray[np.float64]:
    r"""Return the sub-pixel centre of a laser stripe in every row (or column) that has one.

    Parameters
    ----------
    image : (H, W) array_like
        Grey image (uint8 or float).
    background : float or (H, W) array_like, keyword-only
        Grey level subtracted before weighting (a scalar threshold, or an image of the
        scene with the laser off). Pixels at or below it get no weight; a row whose
        brightest pixel is not above it has no stripe.
    half_window : int, keyword-only
        ``h``: the columns ``j - h .. j + h`` around the row's brightest pixel ``j`` are
        weighted (clipped at the image border). Choose ``h`` at least twice the stripe's
        half width.
    axis : {"rows", "columns"}, keyword-only
        ``"rows"`` finds one centre per image row (a roughly vertical stripe);
        ``"columns"`` one per column (a roughly horizontal stripe).
    mask : (H, W) array_like of bool, optional, keyword-only
        A region of interest: pixels outside it are ignored (neither peak nor weight).

    Returns
    -------
    (N, 2) ndarray of float64
        Centres ``(u, v)`` in pixels, one per row (``v`` integer) or column (``u``
        integer) with a stripe, in image order.

    Raises
    ------
    ValueError
        If the image is not 2-D, ``half_window < 0`` or ``axis`` is unknown.

    Notes
    -----
    In row :math:`v` with brightest column :math:`j` (first one on ties),

    .. math::

        u_v = \frac{\sum_{k=j-h}^{j+h} k\, w_k}{\sum_k w_k}, \qquad
        w_k = \max(I_{v k} - b, 0),

    the grey-level barycentre (centre of gravity) of the background-subtracted profile.
    With :math:`b` the true background (a laser-off image) and a window covering the
    stripe it is unbiased to a few thousandths of a pixel. A background left in
    (:math:`b = 0` over a textured target) pulls it towards the brighter side; a
    threshold well above the background cuts the sampled profile unevenly and biases it
    towards the nearest pixel centre ("pixel locking": up to 0.04 px for a stripe of
    1 px standard deviation cut at 30 % of its peak). Its noise grows with the window, so
    keep the window just wide enough.

    Examples
    --------
    A stripe centred on column 5.25 in both rows of a 2 x 12 image, on a background of 10:

    >>> u = np.arange(12.0)
    >>> row = 10 + 200 * np.exp(-0.5 * (u - 5.25) ** 2)
    >>> stripe_centres(np.vstack([row, row]), background=10.0, half_window=5).round(3)
    array([[5.25, 0.  ],
           [5.25, 1.  ]])
    """
    img = _image(image)
    if axis not in ("rows", "columns"):
        raise ValueError(f"expected axis='rows' or 'columns', got {axis!r}")
    if isinstance(half_window, bool) or int(half_window) != half_window or half_window < 0:
        raise ValueError(f"expected `half_window` as an int >= 0, got {half_window!r}")
    h = int(half_window)
    bg = np.asarray(background, dtype=np.float64)
    if bg.ndim == 0:
        if not np.isfinite(bg):
            raise ValueError(f"expected a finite `background`, got {background!r}")
        contrast = img - float(bg)
    elif bg.shape == img.shape:
        contrast = img - bg
    else:
        raise ValueError(
            f"expected `background` as a number or an image of shape {img.shape}, got "
            f"shape {bg.shape}"
        )
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != img.shape:
            raise ValueError(f"expected `mask` of shape {img.shape}, got {m.shape}")
        contrast = np.where(m, contrast, -np.inf)
    if axis == "columns":
        contrast = contrast.T
    n_lines, width = contrast.shape
    lines = np.arange(n_lines)
    j = np.argmax(contrast, axis=1)
    has_peak = contrast[lines, j] > 0
    cols = j[:, None] + np.arange(-h, h + 1)[None, :]
    inside = (cols >= 0) & (cols < width)
    w = np.where(inside, np.maximum(contrast[lines[:, None], np.clip(cols, 0, width - 1)], 0), 0)
    total = w.sum(axis=1)
    keep = has_peak & (total > 0)
    centre = (w[keep] * cols[keep]).sum(axis=1) / total[keep]
    out = np.column_stack([centre, lines[keep].astype(np.float64)])
    return out if axis == "rows" else out[:, ::-1].copy()
