"""The images of a calibration: folders, globs and capture sessions, and their boards.

Kept light (numpy, OpenCV and :mod:`labkit.targets` only) so that ``labkit calibrate`` can
detect the boards while the calibration modules are still being imported.

Examples
--------
>>> from labkit.data import dataset_path
>>> files = find_images(str(dataset_path("opencv_stereo_chessboard") / "left*.jpg"))
>>> [f.name for f in files][:3]
['left01.jpg', 'left02.jpg', 'left03.jpg']
"""

from __future__ import annotations

import glob
import json
import os
import re
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "IMAGE_SUFFIXES",
    "natural_key",
    "ImageSet",
    "find_images",
    "open_image_set",
    "Detections",
    "detect_views",
]

#: Image files ``labkit calibrate`` reads.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp")
_SESSION_MANIFEST = "manifest.json"


def natural_key(name: str) -> list[Any]:
    """Sort key that orders numbers by value: ``Image2`` before ``Image10``.

    Examples
    --------
    >>> sorted(["Image10.png", "Image2.png", "image1.png"], key=natural_key)
    ['image1.png', 'Image2.png', 'Image10.png']
    """
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", str(name))]


@dataclass(frozen=True)
class ImageSet:
    """Images to calibrate from, and what a capture session says about them.

    Attributes
    ----------
    files : tuple of Path
        In natural order (capture order for a session).
    board : (columns, rows) or None
        From a session's manifest.
    square_size : float or None
        From a session's manifest.
    session : Path or None
        The session folder, if the images came from ``labkit capture camera``.
    """

    files: tuple[Path, ...]
    board: tuple[int, int] | None = None
    square_size: float | None = None
    session: Path | None = None


def find_images(spec: str) -> list[Path]:
    """Images named by a folder or a glob pattern, in natural order.

    Examples
    --------
    >>> find_images("/nonexistent/*.png")
    []
    """
    p = Path(spec)
    if p.is_dir():
        files = [f for f in p.iterdir() if f.is_file() and f.suffix.lower() in IMAGE_SUFFIXES]
    else:
        files = [Path(f) for f in glob.glob(spec) if Path(f).suffix.lower() in IMAGE_SUFFIXES]
    return sorted(files, key=lambda f: natural_key(f.name))


def open_image_set(spec: str) -> ImageSet:
    """Open the images of a folder, a glob, or a capture session folder (with its manifest).

    A session written by ``labkit capture camera --out DIR`` holds ``DIR/manifest.json``
    (the board, the square size and the kept frames) and ``DIR/frames/``; the frames are
    taken in capture order.

    Raises
    ------
    ValueError
        A session manifest that cannot be read (the message says why).
    """
    p = Path(spec)
    mpath = p / _SESSION_MANIFEST
    if p.is_dir() and mpath.is_file():
        try:
            m = json.loads(mpath.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ValueError(f"cannot read the capture manifest {mpath}: {exc}") from exc
        files = tuple(p / rec["file"] for rec in m.get("frames", []) if rec.get("file"))
        board = m.get("board")
        return ImageSet(
            files=tuple(f for f in files if f.is_file()),
            board=(int(board[0]), int(board[1])) if board else None,
            square_size=float(m["square_size"]) if m.get("square_size") else None,
            session=p,
        )
    return ImageSet(files=tuple(find_images(spec)))


@dataclass(frozen=True)
class Detections:
    """Boards found in a set of images (one image size: the most common one).

    Attributes
    ----------
    names : tuple of str
        Images where the board was found, in order.
    corners : tuple of (N, 2) ndarray
        Their corners (OpenCV's order, :func:`labkit.targets.detect_board`).
    sharpness : tuple of float
        Edge width of each, px.
    image_size : (width, height) or None
    sizes : dict
        Every image size seen -> the names of its readable images.
    failures : tuple of (name, reason)
        Images without a board (or unreadable, or of another size), with the reason.
    board_sizes : dict
        ``(columns, rows)`` of a bigger board than asked -> number of images that showed it.
    """

    names: tuple[str, ...]
    corners: tuple[NDArray[np.float64], ...]
    sharpness: tuple[float, ...]
    image_size: tuple[int, int] | None
    sizes: dict[tuple[int, int], list[str]]
    failures: tuple[tuple[str, str], ...]
    board_sizes: dict[tuple[int, int], int] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"Detections(found={len(self.names)}, failed={len(self.failures)}, "
            f"image_size={self.image_size})"
        )


def _detect_one(path: Path, pattern: tuple[int, int]) -> tuple[Any, ...]:
    import cv2

    from labkit.targets import detect_board

    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        return path.name, None, None, "cannot read the file as an image"
    size = (int(img.shape[1]), int(img.shape[0]))
    det = detect_board(img, pattern, first="classic")  # the fast detector first
    return path.name, size, det, ""


def detect_views(
    files: Sequence[Path],
    pattern_size: tuple[int, int],
    *,
    workers: int | None = None,
    progress: Callable[[str, Any], None] | None = None,
) -> Detections:
    """Detect the board in every image, keeping the images of the most common size.

    Parameters
    ----------
    files : sequence of Path
    pattern_size : (columns, rows)
        Inner corners.
    workers : int, optional, keyword-only
        Detector threads (OpenCV releases the GIL); default: the CPU count, at most 4.
    progress : callable ``(name, BoardDetection or reason str)``, optional, keyword-only
        Called for every image, in order.

    Returns
    -------
    Detections
    """
    n = workers if workers is not None else max(1, min(4, os.cpu_count() or 1))
    if n > 1 and len(files) > 1:
        with ThreadPoolExecutor(max_workers=n) as ex:
            results = list(ex.map(lambda f: _detect_one(f, pattern_size), files))
    else:
        results = [_detect_one(f, pattern_size) for f in files]
    sizes: dict[tuple[int, int], list[str]] = {}
    for name, size, _, _ in results:
        if size is not None:
            sizes.setdefault(size, []).append(name)
    main = max(sizes, key=lambda s: len(sizes[s])) if sizes else None
    names, corners, sharp, failures = [], [], [], []
    bigger: dict[tuple[int, int], int] = {}
    for name, size, det, why in results:
        if size is None:
            failures.append((name, why))
            if progress:
                progress(name, why)
            continue
        if size != main and main is not None:
            why = f"size {size[0]}x{size[1]} differs from the other images' {main[0]}x{main[1]}"
            failures.append((name, why))
            if progress:
                progress(name, why)
            continue
        if progress:
            progress(name, det)
        if not det.found:
            failures.append((name, det.reason))
            if det.board_size is not None:
                bigger[det.board_size] = bigger.get(det.board_size, 0) + 1
            continue
        names.append(name)
        corners.append(det.corners)
        sharp.append(float(det.sharpness))
    return Detections(
        tuple(names), tuple(corners), tuple(sharp), main, sizes, tuple(failures), bigger
    )
