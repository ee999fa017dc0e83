r"""``labkit calibrate``: calibrate a camera from a folder (or glob) of chessboard images.

Example::

    labkit calibrate --images "data/opencv_stereo_chessboard/left*.jpg" --board 9x6 \\
        --square 30 --distortion brown4 --out left.json

Detects the board in every image (:func:`labkit.targets.detect_board`), runs
:func:`labkit.calib.zhang.calibrate_zhang`, prints K and the distortion coefficients with
their 1 sigma, the RMS per view, and writes the result as JSON (``.json``) or YAML
(``.yml``/``.yaml``, in OpenCV's ``FileStorage`` layout so ``cv2.FileStorage`` reads it).
"""

from __future__ import annotations

import argparse
import glob
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from labkit.calib.zhang import DISTORTION_MODELS, ZhangCalibration, calibrate_zhang

__all__ = ["add_arguments", "run", "find_images", "result_dict", "write_result"]

_IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``calibrate`` options to ``parser``."""
    parser.add_argument(
        "--images",
        required=True,
        help="a folder of images or a glob pattern such as 'shots/left*.jpg'",
    )
    parser.add_argument(
        "--board", default="9x6", help="inner corners per row x per column (default 9x6)"
    )
    parser.add_argument(
        "--square",
        type=float,
        default=1.0,
        help="side of one square in your unit, e.g. 25 for 25 mm (default 1)",
    )
    parser.add_argument(
        "--distortion",
        choices=list(DISTORTION_MODELS),
        default="radial2",
        help="lens model (default radial2: k1, k2)",
    )
    parser.add_argument("--skew", action="store_true", help="also estimate the skew K[0, 1]")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="write the result here (.json, or .yml/.yaml for OpenCV FileStorage)",
    )


def find_images(spec: str) -> list[Path]:
    """Images named by a folder or a glob pattern, sorted by name.

    Examples
    --------
    >>> find_images("/nonexistent/*.png")
    []
    """
    p = Path(spec)
    if p.is_dir():
        files = [f for f in p.iterdir() if f.suffix.lower() in _IMAGE_EXT]
    else:
        files = [Path(f) for f in glob.glob(spec) if Path(f).suffix.lower() in _IMAGE_EXT]
    return sorted(files)


def result_dict(cal: ZhangCalibration, names: list[str]) -> dict[str, Any]:
    """Plain-data form of a calibration (JSON-ready)."""
    return {
        "image_size": list(cal.image_size),
        "distortion_model": cal.distortion,
        "K": cal.K.tolist(),
        "dist_coeffs": cal.dist_coeffs.tolist(),
        "param_names": list(cal.param_names),
        "params": cal.params.tolist(),
        "std_1sigma": [cal.std[n] for n in cal.param_names],
        "rms_px": cal.rms,
        "rms_definition": "sqrt(sum of squared residuals / number of points), "
        "as cv2.calibrateCamera",
        "views": [
            {"image": n, "rms_px": float(e), "rvec": r.tolist(), "tvec": t.tolist()}
            for n, e, r, t in zip(names, cal.per_view_rms, cal.rvecs, cal.tvecs, strict=False)
        ],
    }


def _yaml_matrix(name: str, a: np.ndarray) -> str:
    a = np.atleast_2d(a)
    data = ", ".join(f"{v:.17g}" for v in a.ravel())
    return (
        f"{name}: !!opencv-matrix\n   rows: {a.shape[0]}\n   cols: {a.shape[1]}\n   dt: d\n"
        f"   data: [ {data} ]\n"
    )


def write_result(cal: ZhangCalibration, names: list[str], path: Path) -> None:
    """Write JSON, or YAML in OpenCV's FileStorage layout (by the file's suffix)."""
    if path.suffix.lower() in (".yml", ".yaml"):
        text = "%YAML:1.0\n---\n"
        text += f"image_width: {cal.image_size[0]}\nimage_height: {cal.image_size[1]}\n"
        text += f'distortion_model: "{cal.distortion}"\n'
        text += _yaml_matrix("camera_matrix", cal.K)
        text += _yaml_matrix("distortion_coefficients", cal.dist_coeffs[None, :])
        text += _yaml_matrix("std_1sigma", np.array([list(cal.std.values())]))
        text += f"avg_reprojection_error: {cal.rms:.17g}\n"
        text += _yaml_matrix("per_view_reprojection_errors", cal.per_view_rms[:, None])
        path.write_text(text, encoding="utf-8")
    else:
        path.write_text(json.dumps(result_dict(cal, names), indent=2) + "\n", encoding="utf-8")


def run(args: argparse.Namespace) -> int:
    """Detect, calibrate, print and (optionally) write; returns the exit status."""
    import cv2

    from labkit._validate import check_pattern_size
    from labkit.synthetic import make_chessboard
    from labkit.targets import detect_board

    try:
        pattern = check_pattern_size(args.board)
    except (TypeError, ValueError) as exc:
        print(f"labkit calibrate: {exc}", file=sys.stderr)
        return 2
    files = find_images(args.images)
    if not files:
        print(f"labkit calibrate: no images match {args.images!r}", file=sys.stderr)
        return 2
    board = make_chessboard(pattern, args.square)
    names, corners, size = [], [], None
    for f in files:
        img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        if img is None:
            print(f"  {f.name}: cannot read, skipped")
            continue
        this = (img.shape[1], img.shape[0])
        if size is None:
            size = this
        elif this != size:
            print(f"  {f.name}: size {this[0]}x{this[1]} differs from {size[0]}x{size[1]}, skipped")
            continue
        det = detect_board(img, pattern)
        if not det.found:
            print(f"  {f.name}: board not found ({det.reason}), skipped")
            continue
        names.append(f.name)
        corners.append(det.corners)
    print(f"board found in {len(corners)} of {len(files)} images")
    if size is None:
        print("labkit calibrate: no readable image", file=sys.stderr)
        return 1
    try:
        cal = calibrate_zhang(board, corners, size, distortion=args.distortion, skew=args.skew)
    except ValueError as exc:  # includes DegenerateConfigurationError
        print(f"labkit calibrate: {exc}", file=sys.stderr)
        return 1
    np.set_printoptions(precision=6, suppress=True)
    print(f"\nK =\n{cal.K}")
    print(f"dist (k1 k2 p1 p2 k3) = {cal.dist_coeffs}")
    print("\nparameters with 1 sigma:")
    print(cal.summary())
    print("\nRMS per view (px):")
    for n, e in zip(names, cal.per_view_rms, strict=False):
        flag = "  <- check this view" if e > 2 * cal.rms else ""
        print(f"  {n:<24} {e:.4f}{flag}")
    if args.out is not None:
        write_result(cal, names, args.out)
        print(f"\nwrote {args.out}")
    return 0
