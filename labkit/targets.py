"""Chessboard detection with reasons a student can act on.

:func:`detect_board` wraps OpenCV's two detectors: ``cv2.findChessboardCornersSB`` (the
sector-based detector, robust and accurate) first, then the classic
``cv2.findChessboardCorners`` (``first="classic"``: the fast classic one first), both refined
with ``cv2.cornerSubPix``. Corners come back as labkit's ``(N, 2)`` float64 pixels (pixel
(0, 0) is the centre of the top-left pixel, as in OpenCV), row-major in OpenCV's order. When
no board is found, ``reason`` says why in words a student can act on: wrong pattern size,
board cut off at an edge, too blurred, too dark or overexposed, not an 8-bit image.

A piece is never a board
------------------------
Asked for 9x6 corners on a 13x12 board, a detector happily returns a 9x6 piece of it, and a
calibration on such pieces fails much later with a misleading message (every view's object
points are wrong by a different shift). :func:`detect_board` therefore runs the sector-based
detector with ``CALIB_CB_LARGER``, which returns the whole board it sees with its layout, and
refuses a board larger than asked for: "this board has 13x12 inner corners, not 9x6". The
classic detector only accepts a board with its white quiet zone, and its grid is checked
once more by looking one square beyond each edge for more chessboard corners.

Never hangs
-----------
The classic detector can run for minutes on nearly black or noisy images (OpenCV issue
#23558). labkit therefore (1) checks exposure first and does not call a detector on an
image that is too dark, washed out or without contrast, and (2) runs the classic detector
in a daemon worker thread with a time limit (``timeout_s``); if it runs over, the call returns
``found=False`` with a reason and the (native) worker is left to finish in the background.

Works with OpenCV 4.x and 5.x: these functions are exposed as ``cv2.*`` in both.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit._validate import check_image, check_pattern_size, check_positive

__all__ = ["BoardDetection", "detect_board", "estimate_edge_width"]

#: An edge wider than this (10–90 % rise, pixels) counts as "too blurred".
BLUR_LIMIT_PX = 3.0
_DARK_P99 = 40  # brightest 1 % of the image below this grey level: too dark
_BRIGHT_P1 = 215  # darkest 1 % above this: washed out
_MIN_RANGE = 30  # p99 - p1 below this: no contrast
_PROBE_BUDGET_S = 2.0  # time allowed for trying other pattern sizes when diagnosing


@dataclass(frozen=True)
class BoardDetection:
    """Result of :func:`detect_board`.

    Attributes
    ----------
    found : bool
        True if all ``columns * rows`` inner corners were found.
    corners : (N, 2) ndarray of float64
        Sub-pixel corners in OpenCV's row-major order. Of the two orders a board allows (180
        degrees apart), the one starting next to the dark outer corner square when the board's
        colours tell them apart (``columns + rows`` odd, e.g. 9x6), else the one starting
        nearer the image's top-left. Shape ``(0, 2)`` if not found.
    reason : str
        Empty if found; otherwise what went wrong and what to do.
    sharpness : float
        Mean edge width in pixels (smaller is sharper; about 2 for a sharp image): from
        ``cv2.estimateChessboardSharpness`` when found, else estimated from the image
        gradients; NaN if unknown.
    method : str
        ``"sb"`` (``findChessboardCornersSB`` + ``cornerSubPix``), ``"classic"``
        (``findChessboardCorners`` + ``cornerSubPix``) or ``""`` if not found.
    pattern_size : (int, int)
        The ``(columns, rows)`` searched for.
    elapsed_s : float
        Wall time of the call.
    board_size : (int, int) or None
        When the image shows a chessboard with *more* inner corners than ``pattern_size``
        (so a ``pattern_size`` piece of it would be a wrong match), its ``(columns, rows)``
        in the orientation of ``pattern_size``; ``found`` is then False. None otherwise.
    """

    found: bool
    corners: NDArray[np.float64] = field(repr=False)
    reason: str
    sharpness: float
    method: str
    pattern_size: tuple[int, int]
    elapsed_s: float = 0.0
    board_size: tuple[int, int] | None = None

    def __repr__(self) -> str:
        c, r = self.pattern_size
        if self.found:
            return (
                f"BoardDetection(found=True, {c}x{r}, method={self.method!r}, "
                f"sharpness={self.sharpness:.2f} px)"
            )
        return f"BoardDetection(found=False, {c}x{r}, reason={self.reason!r})"


def _to_gray_u8(image: np.ndarray) -> tuple[np.ndarray | None, str]:
    import cv2

    if image.dtype != np.uint8:
        hint = (
            "(img / 257).astype(np.uint8)"
            if image.dtype == np.uint16
            else "np.clip(img * 255, 0, 255).astype(np.uint8) for values in [0, 1]"
        )
        return None, (
            f"the image is {image.dtype}, not 8-bit: the detectors need uint8; "
            f"convert it, e.g. {hint}"
        )
    if image.ndim == 3:
        if image.shape[2] == 1:
            image = image[:, :, 0]
        elif image.shape[2] == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        else:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    return np.ascontiguousarray(image), ""


def _percentiles_u8(hist: np.ndarray, qs: tuple[float, ...]) -> list[float]:
    """``np.percentile`` (linear) of 8-bit values given their histogram, without a sort.

    The order statistics come from the cumulative counts and are interpolated as numpy
    does, so the figures equal ``np.percentile(values, qs)`` exactly (tested).
    """
    cum = np.cumsum(hist)
    n = int(cum[-1])
    out = []
    for q in qs:
        h = (n - 1) * (q / 100)
        lo = int(np.floor(h))
        g = h - lo
        a = float(np.searchsorted(cum, lo, side="right"))
        b = float(np.searchsorted(cum, min(lo + 1, n - 1), side="right"))
        out.append(a + (b - a) * g if g < 0.5 else b - (b - a) * (1 - g))
    return out


def _exposure_problem(gray: np.ndarray) -> str:
    sample = gray[::2, ::2]
    hist = np.bincount(sample.ravel(), minlength=256)
    p1, p99 = _percentiles_u8(hist, (1, 99))
    if p99 < _DARK_P99:
        return (
            f"too dark: the brightest part of the image is only {p99:.0f}/255; add light, "
            "or increase the exposure time or gain"
        )
    if p1 > _BRIGHT_P1 or hist[250:].sum() / sample.size > 0.5:
        return (
            f"overexposed: even the darkest part of the image is {p1:.0f}/255; reduce the "
            "exposure time or gain, or the light"
        )
    if p99 - p1 < _MIN_RANGE:
        return (
            f"too little contrast (grey levels {p1:.0f}..{p99:.0f}): light the board evenly, "
            "avoid glare, and make sure it is in view"
        )
    return ""


def estimate_edge_width(image: np.ndarray) -> float:
    r"""Estimate the width (10–90 % rise, pixels) of the sharpest edges in an image.

    Parameters
    ----------
    image : (H, W) ndarray of uint8
        A grey image.

    Returns
    -------
    float
        About 2 px for a sharp image, larger when blurred; NaN if the image is flat.

    Notes
    -----
    A step of contrast :math:`C` blurred by a Gaussian of standard deviation
    :math:`\sigma` has maximum slope :math:`C / (\sigma\sqrt{2\pi})` and a 10–90 % width of
    :math:`2.563\,\sigma`, so width :math:`\approx 1.02\, C / g_{max}`. :math:`C` is the
    spread between the 2nd and 98th intensity percentiles, :math:`g_{max}` the 99.9th
    percentile of the gradient magnitude (Sobel / 8). This is a heuristic for images
    where no board was found; with a board, ``cv2.estimateChessboardSharpness`` is used.

    Examples
    --------
    >>> img = np.zeros((40, 40), np.uint8); img[:, 20:] = 200
    >>> round(estimate_edge_width(img), 1)
    2.0
    """
    import cv2

    gray = check_image(image)
    g = gray.astype(np.float32)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    mag = np.hypot(gx, gy)
    lo, hi = np.percentile(g, [2, 98])
    gmax = float(np.percentile(mag, 99.9))
    if gmax <= 0 or hi - lo <= 0:
        return float("nan")
    return float(1.02 * (hi - lo) / gmax)


def _subpix(gray: np.ndarray, corners: np.ndarray, pattern_size: tuple[int, int]) -> np.ndarray:
    """Refine with cv2.cornerSubPix, the window sized to the corner spacing."""
    import cv2

    c, r = pattern_size
    grid = corners.reshape(r, c, 2)
    dx = np.linalg.norm(np.diff(grid, axis=1), axis=2).min() if c > 1 else np.inf
    dy = np.linalg.norm(np.diff(grid, axis=0), axis=2).min() if r > 1 else np.inf
    half = int(np.clip(0.4 * min(dx, dy), 2, 11))
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    pts = np.ascontiguousarray(corners.reshape(-1, 1, 2), dtype=np.float32)
    return cv2.cornerSubPix(gray, pts, (half, half), (-1, -1), crit).reshape(-1, 2)


def _square_grey(gray: np.ndarray, quad: np.ndarray) -> float:
    """Median grey around the centre of the board square whose four corners are ``quad``.

    The centre (the mean of its corners) is exact enough in any perspective view; NaN if it
    falls off the image.
    """
    x, y = (int(round(v)) for v in quad.mean(axis=0))
    h, w = gray.shape[:2]
    if not (1 <= x < w - 1 and 1 <= y < h - 1):
        return float("nan")
    return float(np.median(gray[y - 1 : y + 2, x - 1 : x + 2]))


def _canonical(gray: np.ndarray, corners: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Choose between the two orders a board allows (d and d[::-1], 180 degrees apart).

    When ``columns + rows`` is odd (OpenCV's 9x6, for example) the two outer corner squares
    have different colours, so the order is anchored to the board itself: the first corner is
    the one next to the *dark* outer corner square (judged from its diagonal neighbour inside
    the grid, whose centre perspective cannot move off the square), as in
    :func:`labkit.synthetic.make_chessboard` with
    :func:`labkit.synthetic.render_board_image`. Two cameras that see the same board then
    report its corners in the same order at any roll. Otherwise (a symmetric board) the first
    corner is the one nearer the image's top-left.
    """
    c = corners.astype(np.float64).reshape(-1, 2)
    cols, rows = size
    if (cols + rows) % 2 == 1 and len(c) == cols * rows and cols > 1 and rows > 1:
        # the first square inside the grid touches corners 0, 1, cols, cols + 1; it is the
        # diagonal neighbour of the outer corner square, so it has the same colour
        first = _square_grey(gray, c[[0, 1, cols, cols + 1]])
        last = _square_grey(gray, c[[-1, -2, -1 - cols, -2 - cols]])
        if np.isfinite(first) and np.isfinite(last) and first != last:
            return np.ascontiguousarray(c if first < last else c[::-1])
    if c[0].sum() > c[-1].sum():
        c = c[::-1]
    return np.ascontiguousarray(c)


def _sharpness(gray: np.ndarray, pattern_size: tuple[int, int], corners: np.ndarray) -> float:
    import cv2

    try:
        pts = np.ascontiguousarray(corners.reshape(-1, 1, 2), dtype=np.float32)
        val: Any = cv2.estimateChessboardSharpness(gray, pattern_size, pts)
        return float(val[0][0])
    except cv2.error:  # pragma: no cover - depends on the OpenCV build
        return estimate_edge_width(gray)


def _right_handed(grid: np.ndarray) -> np.ndarray:
    """Order a ``(rows, cols, 2)`` grid so that it is right-handed in the image.

    A step along a row, then one down a column, turns clockwise in the image (x right,
    y down): the board's z axis then points away from the camera, for every detector and
    every camera of a rig.
    """
    du = np.diff(grid, axis=1).reshape(-1, 2).mean(axis=0) if grid.shape[1] > 1 else None
    dv = np.diff(grid, axis=0).reshape(-1, 2).mean(axis=0) if grid.shape[0] > 1 else None
    if du is None or dv is None:
        return grid
    if du[0] * dv[1] - du[1] * dv[0] < 0:
        return np.ascontiguousarray(grid[:, ::-1])
    return grid


def _oriented(size_seen: tuple[int, int], asked: tuple[int, int]) -> tuple[int, int]:
    """``(columns, rows)`` of a seen board, in the orientation the user asked in."""
    a, b = size_seen
    c, r = asked
    if c == r:
        return a, b
    big, small = max(a, b), min(a, b)
    return (big, small) if c > r else (small, big)


def _sb(
    gray: np.ndarray, size: tuple[int, int], flags: int
) -> tuple[np.ndarray | None, tuple[int, int] | None, np.ndarray | None]:
    """Sector-based detector with ``CALIB_CB_LARGER``.

    Returns ``(corners, bigger, grid)``: the ``(N, 2)`` corners of a board of exactly
    ``size`` (else None); the ``(columns, rows)`` of a board seen with more corners than
    asked (else None), and that board's ``(rows, cols, 2)`` corner grid.
    """
    import cv2

    c, r = size
    fn = getattr(cv2, "findChessboardCornersSBWithMeta", None)
    if fn is None:  # pragma: no cover - every OpenCV >= 4.3 has it
        ok, corners = cv2.findChessboardCornersSB(gray, size, flags=flags)
        return (corners.reshape(-1, 2) if ok else None), None, None
    ok, corners, meta = fn(gray, size, flags | cv2.CALIB_CB_LARGER)
    if not ok or meta is None or corners is None:
        return None, None, None
    meta = np.asarray(meta)
    mr, mc = meta.shape[:2]
    if corners.reshape(-1, 2).shape[0] != mr * mc:
        return None, None, None
    grid = _trim_false_lines(gray, corners.reshape(mr, mc, 2).astype(np.float64))
    br, bc = grid.shape[:2]
    if (br, bc) == (r, c):
        return grid.reshape(-1, 2), None, None
    if (br, bc) == (c, r) and c != r:
        # the board seen turned by 90 degrees: turn the grid (a rotation keeps handedness)
        return np.rot90(grid, k=1, axes=(0, 1)).reshape(-1, 2).copy(), None, None
    if ((br >= r and bc >= c) or (br >= c and bc >= r)) and br * bc > r * c:
        return None, (bc, br), grid
    return None, None, None


def _trim_false_lines(gray: np.ndarray, grid: np.ndarray, min_share: float = 0.7) -> np.ndarray:
    """Drop outer rows/columns of a ``(rows, cols, 2)`` grid that are not chessboard corners.

    ``CALIB_CB_LARGER`` may extend a board by a line of "corners" where its outer squares
    meet a dark background (OpenCV's own ``left11.jpg``, or a rendered board). A true inner
    corner is a saddle: the two diagonals of its four squares are of equal shade within
    each, and of opposite shade to each other. The outer line with the smallest share of
    saddles is dropped while that share is below ``min_share``.
    """
    import cv2

    box = cv2.blur(gray, (3, 3)).astype(np.float64)
    while min(grid.shape[:2]) >= 3:
        du = np.gradient(grid, axis=1)
        dv = np.gradient(grid, axis=0)
        con, s1, s2 = (
            x.reshape(grid.shape[:2])
            for x in _quadrant_scores(
                box, grid.reshape(-1, 2), du.reshape(-1, 2), dv.reshape(-1, 2)
            )
        )
        inner = con[1:-1, 1:-1]
        if not np.any(np.isfinite(inner)):
            break
        ref = float(np.nanmedian(inner))
        if ref <= 0:
            break
        with np.errstate(invalid="ignore"):
            ok = (con > 0.5 * ref) & (s1 < 0.35 * ref) & (s2 < 0.35 * ref)
        share = {
            "top": ok[0].mean(),
            "bottom": ok[-1].mean(),
            "left": ok[:, 0].mean(),
            "right": ok[:, -1].mean(),
        }
        side = min(share, key=lambda k: share[k])
        if share[side] >= min_share:
            break
        grid = {
            "top": grid[1:],
            "bottom": grid[:-1],
            "left": grid[:, 1:],
            "right": grid[:, :-1],
        }[side]
    return grid


def _classic(
    gray: np.ndarray, size: tuple[int, int], timeout_s: float, *, fast_check: bool = True
) -> tuple[np.ndarray | None, bool]:
    """Run the classic detector with a time limit; returns (corners or None, timed_out).

    It runs in a daemon thread (OpenCV releases the GIL), so a detector that never returns
    (OpenCV #23558) neither blocks this call beyond ``timeout_s`` nor the interpreter's exit.
    ``fast_check`` adds ``CALIB_CB_FAST_CHECK``, a pre-test that only rejects images early
    (the corners of a found board are the same without it, tested): worth it where a board
    is unlikely (probing other sizes), a waste of ~40 % of the time where one is expected.
    """
    import cv2

    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    if fast_check:
        flags |= cv2.CALIB_CB_FAST_CHECK
    box: dict[str, Any] = {}

    def work() -> None:
        try:
            box["out"] = cv2.findChessboardCorners(gray, size, flags=flags)
        except Exception as exc:  # re-raised in the caller's thread
            box["err"] = exc

    worker = threading.Thread(target=work, name="labkit-classic-detector", daemon=True)
    worker.start()
    worker.join(timeout_s)
    if worker.is_alive():
        return None, True
    if "err" in box:
        raise box["err"]
    ok, corners = box["out"]
    return (corners.reshape(-1, 2) if ok else None), False


def _quadrant_scores(
    box: np.ndarray, p: np.ndarray, u: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Score how much points look like chessboard corners.

    At points ``p`` with local grid steps ``u``, ``v`` (all (M, 2)): the contrast between
    the two diagonals of the four surrounding squares, and the differences within each
    diagonal; NaN where a sample falls outside the image.
    """
    h, w = box.shape

    def sample(q: np.ndarray) -> np.ndarray:
        x = np.rint(q[:, 0]).astype(np.int64)
        y = np.rint(q[:, 1]).astype(np.int64)
        ok = (x >= 0) & (x < w) & (y >= 0) & (y < h)
        out = np.full(q.shape[0], np.nan)
        out[ok] = box[y[ok], x[ok]]
        return out

    a, b = sample(p + 0.3 * (u + v)), sample(p - 0.3 * (u + v))
    c, d = sample(p + 0.3 * (u - v)), sample(p - 0.3 * (u - v))
    return np.abs((a + b) - (c + d)) / 2, np.abs(a - b), np.abs(c - d)


def _continues(gray: np.ndarray, corners: np.ndarray, size: tuple[int, int]) -> list[str]:
    """Sides on which the chessboard continues beyond the found grid (a bigger board).

    One grid step beyond each edge corner, a real board edge shows the outer squares
    against the white margin; a bigger board shows another X-shaped corner there (two
    equal diagonals of opposite shade). Points outside the image do not count.
    """
    import cv2

    c, r = size
    box = cv2.blur(gray, (3, 3)).astype(np.float64)
    G = corners.reshape(r, c, 2).astype(np.float64)
    du = np.asarray(np.gradient(G, axis=1))  # step along a row
    dv = np.asarray(np.gradient(G, axis=0))  # step along a column
    ref_contrast, _, _ = _quadrant_scores(
        box, G.reshape(-1, 2), du.reshape(-1, 2), dv.reshape(-1, 2)
    )
    ref = float(np.nanmedian(ref_contrast)) if np.any(np.isfinite(ref_contrast)) else 0.0
    if ref <= 0:
        return []
    sides = {
        "left": (2 * G[:, 0] - G[:, 1], du[:, 0], dv[:, 0]),
        "right": (2 * G[:, -1] - G[:, -2], du[:, -1], dv[:, -1]),
        "top": (2 * G[0] - G[1], du[0], dv[0]),
        "bottom": (2 * G[-1] - G[-2], du[-1], dv[-1]),
    }
    out = []
    for name, (p, u, v) in sides.items():
        contrast, s1, s2 = _quadrant_scores(box, p, u, v)
        inside = np.isfinite(contrast) & np.isfinite(s1) & np.isfinite(s2)
        if inside.sum() < 2:
            continue
        x_corner = (contrast > 0.5 * ref) & (s1 < 0.35 * ref) & (s2 < 0.35 * ref)
        if x_corner[inside].mean() >= 0.6:
            out.append(name)
    return out


def _near_border(
    corners: np.ndarray, shape: tuple[int, ...], size: tuple[int, int], squares: float = 2.0
) -> str:
    """Which image edges lie within ``squares`` squares of the found board."""
    h, w = shape[:2]
    c, r = size
    grid = corners.reshape(r, c, 2)
    step = max(
        float(np.linalg.norm(np.diff(grid, axis=1), axis=2).mean()) if c > 1 else 0.0,
        float(np.linalg.norm(np.diff(grid, axis=0), axis=2).mean()) if r > 1 else 0.0,
    )
    lim = squares * step
    sides = []
    if corners[:, 0].min() < lim:
        sides.append("left")
    if corners[:, 0].max() > w - 1 - lim:
        sides.append("right")
    if corners[:, 1].min() < lim:
        sides.append("top")
    if corners[:, 1].max() > h - 1 - lim:
        sides.append("bottom")
    return " and ".join(sides)


def _cut_sides(shape: tuple[int, ...], grid: np.ndarray) -> str:
    """Image edges a ``(rows, cols, 2)`` grid may continue beyond, unseen.

    Those where the next line of corners would be (nearly) outside the image.
    """
    h, w = shape[:2]
    G = grid.astype(np.float64)
    nxt = {
        "left": 2 * G[:, 0] - G[:, 1],
        "right": 2 * G[:, -1] - G[:, -2],
        "top": 2 * G[0] - G[1],
        "bottom": 2 * G[-1] - G[-2],
    }
    step = {
        "left": np.linalg.norm(G[:, 1] - G[:, 0], axis=1),
        "right": np.linalg.norm(G[:, -1] - G[:, -2], axis=1),
        "top": np.linalg.norm(G[1] - G[0], axis=1),
        "bottom": np.linalg.norm(G[-1] - G[-2], axis=1),
    }
    out = []
    for side, p in nxt.items():
        m = 0.5 * step[side]
        outside = (p[:, 0] < m) | (p[:, 0] > w - 1 - m) | (p[:, 1] < m) | (p[:, 1] > h - 1 - m)
        if outside.mean() >= 0.5:
            # name the image edge the board runs off, not the grid's own side
            q = p[outside].mean(axis=0)
            dist = {"left": q[0], "right": w - 1 - q[0], "top": q[1], "bottom": h - 1 - q[1]}
            out.append(min(dist, key=lambda k: dist[k]))
    return " and ".join(dict.fromkeys(out))


def _bigger_reason(
    gray: np.ndarray, size: tuple[int, int], seen: tuple[int, int], grid: np.ndarray
) -> str:
    """Reason for a board with more inner corners than asked for (whole, or cut off)."""
    c, r = size
    C, R = _oriented(seen, size)
    cut = _cut_sides(gray.shape, grid)
    if cut:
        return (
            f"wrong pattern size: the board continues beyond the {cut} edge of the image and "
            f"at least {C}x{R} of its inner corners are visible, not {c}x{r}; count the "
            "corners where four squares meet on the whole board, pass that as "
            "pattern_size=(columns, rows), and keep the whole board in view"
        )
    return (
        f"wrong pattern size: this board has {C}x{R} inner corners, not {c}x{r}; count the "
        f"corners where four squares meet (not the squares) and pass "
        f"pattern_size=({C}, {R})"
    )


def _probe_sizes(size: tuple[int, int]) -> list[tuple[int, int]]:
    c, r = size
    near = [
        (c + 1, r),
        (c, r + 1),
        (c - 1, r),
        (c, r - 1),
        (c + 1, r + 1),
        (c - 1, r - 1),
        (c + 2, r),
        (c, r + 2),
        (c - 2, r),
        (c, r - 2),
        (c + 1, r - 1),
        (c - 1, r + 1),
    ]
    common = [(9, 6), (8, 6), (7, 5), (7, 6), (9, 7), (10, 7), (11, 8), (6, 4), (5, 4), (8, 5)]
    out: list[tuple[int, int]] = []
    for cc, rr in near + common:
        s = (cc, rr)
        if cc >= 3 and rr >= 3 and s not in out and s != size and (rr, cc) != size:
            out.append(s)
    return out


def _diagnose(gray: np.ndarray, size: tuple[int, int], timed_out: bool) -> tuple[str, float]:
    c, r = size
    width = estimate_edge_width(gray)
    if np.isfinite(width) and width > BLUR_LIMIT_PX:
        return (
            f"too blurred: edges are about {width:.1f} px wide (sharp is about 2 px); focus "
            "the lens, hold the board and camera still, or add light for a shorter "
            "exposure"
        ), width
    deadline = time.monotonic() + _PROBE_BUDGET_S
    cut: tuple[tuple[int, int], str] | None = None
    for other in _probe_sizes(size):
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            break
        found, _ = _classic(gray, other, remaining)
        if found is None:
            continue
        oc, orr = other
        sides = _near_border(found, gray.shape, other)
        if _continues(gray, found, other):
            continue  # part of a bigger board: keep looking for its full size
        across = ("left" in sides or "right" in sides) if oc < c else True
        along = ("top" in sides or "bottom" in sides) if orr < r else True
        if oc <= c and orr <= r and sides and across and along:
            if cut is None:
                cut = (other, sides)
            continue
        return (
            f"wrong pattern size: the image shows a board with {oc}x{orr} inner corners, "
            f"not {c}x{r}; count the corners where four squares meet (not the squares) "
            f"and pass pattern_size=({oc}, {orr})"
        ), width
    if cut is not None:
        (oc, orr), sides = cut
        return (
            f"board cut off at the {sides} edge of the image: only about {oc}x{orr} of "
            f"the {c}x{r} inner corners are visible; move the board (or the camera) so the "
            "whole board, with a white margin, is inside the image"
        ), width
    extra = " (the classic detector also ran out of time)" if timed_out else ""
    return (
        f"no {c}x{r} chessboard found{extra}: check that pattern_size counts the INNER "
        "corners (columns, rows), that the whole board with a white margin is in view, "
        "flat, evenly lit and not too small in the image"
    ), width


def detect_board(
    image: Any,
    pattern_size: Any,
    *,
    refine: bool = True,
    diagnose: bool = True,
    timeout_s: float = 5.0,
    first: str = "sb",
) -> BoardDetection:
    """Find the inner corners of a chessboard, or say why not.

    Parameters
    ----------
    image : (H, W) or (H, W, 3|4) ndarray of uint8
        Grey or BGR(A) image (as ``cv2.imread`` returns).
    pattern_size : (columns, rows) or str
        Inner corners per row and per column, e.g. ``(9, 6)`` or ``"9x6"``.
    refine : bool, keyword-only
        Refine the corners with ``cv2.cornerSubPix`` (recommended).
    diagnose : bool, keyword-only
        When not found, spend up to ~2 s trying other pattern sizes to tell a wrong size
        from a board cut off at the edge. ``False`` returns a generic reason quickly.
    timeout_s : float, keyword-only
        Time limit for the classic detector (see the module notes on hangs).
    first : {"sb", "classic"}, keyword-only
        Which detector to try first: the sector-based one (the default: more robust to blur
        and strong distortion) or the classic one (about ten times faster and, after
        ``cornerSubPix``, as accurate on sharp images; ``labkit calibrate`` uses it). The
        other one runs if the first finds nothing.

    Returns
    -------
    BoardDetection
        ``found``, ``corners`` ``(N, 2)`` float64, ``reason``, ``sharpness``, ``method``.

    Raises
    ------
    TypeError, ValueError
        If ``image`` is not an image array or ``pattern_size`` is malformed.

    Notes
    -----
    Order of work: 8-bit check, exposure check (1st/99th percentiles), then
    ``findChessboardCornersSBWithMeta`` (``NORMALIZE_IMAGE | EXHAUSTIVE | LARGER``: a board
    with more corners than asked is refused and its size reported in ``board_size``), then
    the classic ``findChessboardCorners`` (``ADAPTIVE_THRESH | NORMALIZE_IMAGE |
    FAST_CHECK``), whose grid must not continue beyond its edges (``first="classic"``
    swaps the two, running the sector-based one also when the classic one finds a piece,
    and leaves out ``FAST_CHECK``, which only pre-rejects images without a board).
    Corners from either are refined with ``cornerSubPix`` using a window of 0.4 times the
    corner spacing (2..11 px) and ordered right-handed (row step, then column step,
    clockwise in the image). Duda & Frese,
    "Accurate detection and localization of checkerboard corners for calibration", BMVC 2018
    (the SB detector).

    Examples
    --------
    >>> from labkit.synthetic import make_camera, render_board_image
    >>> from labkit.geometry import RigidTransform
    >>> img, truth = render_board_image(make_camera(), RigidTransform(np.eye(3), [-100, -60, 500]),
    ...                                 (9, 6), 25.0)
    >>> det = detect_board(img, (9, 6))
    >>> det.found, det.corners.shape, bool(np.abs(det.corners - truth).max() < 0.3)
    (True, (54, 2), True)
    >>> detect_board(np.zeros((480, 640), np.uint8), (9, 6)).reason[:60]
    'too dark: the brightest part of the image is only 0/255; add'
    """
    import cv2

    t0 = time.perf_counter()
    img = check_image(image)
    size = check_pattern_size(pattern_size)
    limit = check_positive(timeout_s, name="timeout_s")
    if first not in ("sb", "classic"):
        raise ValueError(f"expected `first` to be 'sb' or 'classic', got {first!r}")
    empty = np.zeros((0, 2), dtype=np.float64)

    def result(
        found: bool,
        corners: np.ndarray,
        reason: str,
        sharp: float,
        method: str,
        board_size: tuple[int, int] | None = None,
    ) -> BoardDetection:
        return BoardDetection(
            found,
            corners,
            reason,
            float(sharp),
            method,
            size,
            time.perf_counter() - t0,
            board_size,
        )

    gray, problem = _to_gray_u8(img)
    if gray is None:
        return result(False, empty, problem, float("nan"), "")
    problem = _exposure_problem(gray)
    if problem:
        return result(False, empty, problem, float("nan"), "")

    flags = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE
    timed_out = False
    corners = None
    method = ""
    bigger: list[str] = []
    if first == "classic":
        # about ten times faster than the sector-based detector and, after cornerSubPix, as
        # accurate; it only accepts a board with its quiet zone, so it does not return a piece
        # of a bigger board (checked once more by looking beyond the grid)
        corners, timed_out = _classic(gray, size, limit, fast_check=False)
        method = "classic"
        bigger = _continues(gray, corners, size) if corners is not None else []
    if corners is None or bigger:
        # the sector-based detector, with CALIB_CB_LARGER so that a bigger board shows its size
        sb_corners, seen, seen_grid = _sb(gray, size, flags)
        if seen is not None and seen_grid is not None:
            reason = _bigger_reason(gray, size, seen, seen_grid)
            oriented = _oriented(seen, size)
            return result(False, empty, reason, estimate_edge_width(gray), "", oriented)
        if corners is None and sb_corners is not None:
            corners, method = sb_corners, "sb"
            bigger = _continues(gray, corners, size)
    if corners is None and first == "sb":
        corners, timed_out = _classic(gray, size, limit)
        method = "classic"
        bigger = _continues(gray, corners, size) if corners is not None else []
    if corners is not None:
        if bigger:
            c, r = size
            reason = (
                f"wrong pattern size: found {c}x{r} inner corners but the board continues "
                f"on the {' and '.join(bigger)}; count all the corners where four squares "
                "meet and pass that as pattern_size=(columns, rows)"
            )
            if diagnose:
                better, width = _diagnose(gray, size, False)
                if better.startswith("wrong pattern size"):
                    reason = better
            return result(False, empty, reason, estimate_edge_width(gray), "")
        if refine:
            corners = _subpix(gray, corners, size)
        c, r = size
        corners = _right_handed(corners.reshape(r, c, 2).astype(np.float64)).reshape(-1, 2)
        corners = _canonical(gray, corners, size)
        return result(True, corners, "", _sharpness(gray, size, corners), method)
    if not diagnose:
        width = estimate_edge_width(gray)
        c, r = size
        extra = " (the classic detector ran out of time)" if timed_out else ""
        return result(False, empty, f"no {c}x{r} chessboard found{extra}", width, "")
    reason, width = _diagnose(gray, size, timed_out)
    return result(False, empty, reason, width, "")
