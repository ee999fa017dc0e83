r"""``labkit calibrate``: calibrate a camera (fisheye included) from chessboard images.

Examples::

    labkit calibrate --images "data/opencv_stereo_chessboard/left*.jpg" --board 9x6 \
        --square 30 --out left.yml --out left.json --report left_report
    labkit calibrate --images shots/ --model auto --out cam.yml --ros cam_info.yaml
    labkit calibrate --images fisheye/ --board 8x6 --square 40 --model kb4 --out fe.xml

``--images`` takes a folder, a glob, or the folder of a ``labkit capture camera`` session
(whose manifest gives ``--board`` and ``--square``). The board is detected in every image
(a board bigger than ``--board`` is refused with its real size); the lens model is fitted
(``--model``: the pinhole models ``none radial2 radial3 brown4 brown5``, the fisheye models
``kb4 kb3 kb2 kb1 equidistant equisolid stereographic orthographic``, or ``auto``, which
compares them by their error on held-out views and says which it chose and why); single
corners far off the model are flagged (``--drop-outliers`` refits without them, before and
after printed); warnings say what is wrong and how to fix it; the result is written as
OpenCV FileStorage YAML/XML, JSON (``--out``, by suffix; any other suffix is refused) and
ROS ``camera_info`` (``--ros``), and an HTML report (``--report DIR``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["add_arguments", "run", "find_images", "MODELS"]

#: The ``--model`` choices (``labkit.calibtool.model_choice.model_names()`` and ``auto``),
#: spelled out so that ``--help`` and the argument parsing import no estimator.
MODELS: tuple[str, ...] = (
    "none",
    "radial2",
    "radial3",
    "brown4",
    "brown5",
    "kb4",
    "kb3",
    "kb2",
    "kb1",
    "equidistant",
    "equisolid",
    "stereographic",
    "orthographic",
    "auto",
)


def find_images(spec: str) -> list[Path]:
    """Images named by a folder or a glob pattern, in natural order (``img2`` before ``img10``).

    Examples
    --------
    >>> find_images("/nonexistent/*.png")
    []
    """
    from labkit.calibtool.images import find_images as _find

    return _find(spec)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``calibrate`` options to ``parser``."""
    parser.add_argument(
        "--images",
        required=True,
        help="a folder of images, a glob such as 'shots/left*.jpg', or a `labkit capture "
        "camera` session folder",
    )
    parser.add_argument(
        "--board",
        default=None,
        help="inner corners per row x per column, e.g. 9x6 (default: the session's, else 9x6)",
    )
    parser.add_argument(
        "--square",
        "--square-size",
        dest="square",
        type=float,
        default=None,
        help="side of one square in your unit, e.g. 25 for 25 mm (default: the session's, "
        "else 1); extrinsics come out in this unit",
    )
    parser.add_argument(
        "--model",
        "--distortion",
        dest="model",
        choices=MODELS,
        default="radial2",
        metavar="MODEL",
        help="lens model: pinhole none, radial2 (default), radial3, brown4, brown5; fisheye "
        "kb4 (OpenCV's cv2.fisheye), kb3, kb2, kb1, equidistant, equisolid, stereographic, "
        "orthographic; or auto (compare them on held-out views)",
    )
    parser.add_argument(
        "--skew", action="store_true", help="also estimate the skew (pinhole models)"
    )
    parser.add_argument(
        "--out",
        type=Path,
        action="append",
        default=[],
        metavar="FILE",
        help="write the calibration here: .yml/.yaml or .xml (OpenCV FileStorage), .json; "
        "may be given several times",
    )
    parser.add_argument(
        "--ros",
        type=Path,
        default=None,
        metavar="FILE",
        help="also write a ROS camera_info YAML (camera_calibration_parsers layout)",
    )
    parser.add_argument(
        "--camera-name", default="camera", help="camera_name in the ROS file (default camera)"
    )
    parser.add_argument(
        "--report", type=Path, default=None, metavar="DIR", help="write an HTML report into DIR"
    )
    parser.add_argument(
        "--drop-outliers",
        action="store_true",
        help="refit without the corners flagged as far off the model (before and after shown)",
    )
    parser.add_argument(
        "--no-camera-check",
        action="store_true",
        help="skip the check that all views come from one camera (it recalibrates subsets)",
    )
    parser.add_argument("--quiet", action="store_true", help="print only the summary")


def _import_estimators() -> None:
    import importlib

    for name in ("labkit.calibtool.pipeline", "labkit.capture.coach"):
        importlib.import_module(name)


def _fail(message: str, code: int = 1) -> int:
    print(f"labkit calibrate: {message}", file=sys.stderr)
    return code


def _print_detection(quiet: bool) -> Any:
    def progress(name: str, det: Any) -> None:
        if isinstance(det, str):
            print(f"  {name}: skipped ({det})")
        elif not det.found:
            print(f"  {name}: board not found ({det.reason})")
        elif not quiet:
            print(
                f"  {name}: {det.corners.shape[0]} corners ({det.method}, edges "
                f"{det.sharpness:.1f} px)"
            )

    return progress


def _print_result(run: Any, *, quiet: bool) -> None:
    res = run.result
    with np.printoptions(precision=6, suppress=True):
        _print_numbers(run, res, quiet=quiet)


def _print_numbers(run: Any, res: Any, *, quiet: bool) -> None:
    from labkit.robust import robust_z

    print(
        f"\nmodel: {run.model} ({len(run.names)} views, {sum(len(q) for q in res.image_points)}"
        " corners)"
    )
    print(f"camera_matrix =\n{np.asarray(res.camera.K)}")
    coeffs = run.record().opencv_coefficients()[0]
    label = (
        "k1 k2 p1 p2 k3"
        if run.model in ("none", "radial2", "radial3", "brown4", "brown5")
        else "k1 k2 k3 k4 (cv2.fisheye)"
    )
    print(f"distortion_coefficients ({label}) = {coeffs}")
    print("\nparameters with 1 sigma:")
    print(res.summary())
    pv = np.asarray(res.per_view_rms, dtype=np.float64)
    # Iglewicz & Hoaglin's test, as labkit.diagnostics.robust_outlier_flags (lab 03)
    flags = robust_z(pv) > 3.5 if pv.size >= 3 else np.zeros(pv.size, dtype=bool)
    if not quiet or flags.any():
        print("\nRMS per view (px):")
        width = max(len(n) for n in run.names)
        for n, e, f in zip(run.names, pv, flags, strict=True):
            if quiet and not f:
                continue
            mark = "  <- far above the other views: check this image" if f else ""
            print(f"  {n:<{width}}  {e:.4f}{mark}")


def run(args: argparse.Namespace) -> int:
    """Detect, calibrate, check, print and write; returns the exit status."""
    import threading

    import cv2  # noqa: F401 - before the import thread, so only one thread loads OpenCV

    from labkit._validate import check_pattern_size
    from labkit.calibtool.files import output_format, write_calibration
    from labkit.calibtool.images import detect_views, open_image_set
    from labkit.errors import ConvergenceError

    outs = list(getattr(args, "out", None) or [])
    try:  # refuse a bad output before any work
        for p in outs:
            output_format(p)
    except ValueError as exc:
        return _fail(str(exc), 2)
    try:
        images = open_image_set(args.images)
    except ValueError as exc:
        return _fail(str(exc), 2)
    board_arg = args.board if args.board is not None else (images.board or "9x6")
    try:
        pattern = check_pattern_size(board_arg)
    except (TypeError, ValueError) as exc:
        return _fail(f"{exc}; pass --board COLUMNSxROWS counting inner corners, e.g. 9x6", 2)
    if args.skew and args.model not in ("none", "radial2", "radial3", "brown4", "brown5", "auto"):
        return _fail(
            f"--skew applies to the pinhole models only; the fisheye model {args.model} has "
            "none (drop --skew)",
            2,
        )
    square = args.square if args.square is not None else (images.square_size or 1.0)
    if not square > 0:
        return _fail(f"--square must be positive, got {square}", 2)
    if not images.files:
        return _fail(
            f"no images match {args.images!r} (looked for {', '.join(('.png', '.jpg', '...'))})", 2
        )
    if images.session is not None:
        print(
            f"capture session {images.session}: {len(images.files)} frames, board "
            f"{pattern[0]}x{pattern[1]}, square {square:g}"
        )
    # the estimators (and scipy) load while the boards are being detected
    loader = threading.Thread(target=_import_estimators, name="labkit-import", daemon=True)
    loader.start()
    det = detect_views(images.files, pattern, progress=_print_detection(args.quiet))
    print(f"board found in {len(det.names)} of {len(images.files)} images")
    if det.board_sizes:
        ((size, n),) = sorted(det.board_sizes.items(), key=lambda kv: -kv[1])[:1]
        print(
            f"  {n} image(s) show a board with {size[0]}x{size[1]} inner corners, not "
            f"{pattern[0]}x{pattern[1]}: rerun with --board {size[0]}x{size[1]}"
        )
    if len(det.names) < 3:
        why: dict[str, int] = {}
        for _, reason in det.failures:
            why[reason.split(":")[0]] = why.get(reason.split(":")[0], 0) + 1
        common = ", ".join(f"{r} ({n})" for r, n in sorted(why.items(), key=lambda kv: -kv[1])[:3])
        return _fail(
            f"the board was found in {len(det.names)} image(s), a calibration needs at least 3 "
            f"(10-20 give a reliable one); why the others failed: {common or 'no images'}"
        )
    if args.model == "auto":
        print("\ncomparing lens models on held-out views (--model auto) ...")
    loader.join()
    from labkit.calibtool.pipeline import calibrate_views

    try:
        result = calibrate_views(
            det,
            board=pattern,
            square_size=square,
            model=args.model,
            skew=args.skew,
            drop_outliers=args.drop_outliers,
            check_cameras=not args.no_camera_check,
        )
    except (ValueError, ConvergenceError) as exc:
        return _fail(str(exc))
    if result.choice is not None:
        print(result.choice.table())
        print(result.choice.reason)
    _print_result(result, quiet=args.quiet)
    if result.outliers:
        print(f"\ncorners far off the model ({len(result.outliers)}):")
        for o in result.outliers[:20]:
            print(f"  {o}")
        if len(result.outliers) > 20:
            print(f"  ... and {len(result.outliers) - 20} more")
        if result.dropped:
            print("\n--drop-outliers: refitted without them")
            print(result.refit.table())
    if result.advice:
        print(f"\nwarnings ({len(result.advice)}):")
        for a in result.advice:
            print(f"  - {a}")
    rec = result.record()
    for p in outs:
        kind = write_calibration(rec, p)
        print(f"wrote {p} ({'OpenCV FileStorage ' if kind != 'json' else ''}{kind.upper()})")
    if args.ros is not None:
        write_calibration(rec, args.ros, format="ros", camera_name=args.camera_name)
        print(f"wrote {args.ros} (ROS camera_info)")
    if args.report is not None:
        from labkit.calibtool.report import write_report

        page = write_report(result, args.report)
        print(f"wrote the report {page}")
    return 0
