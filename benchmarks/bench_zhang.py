"""Zhang calibration against cv2.calibrateCamera on the same corners, and the lab 02 widget.

``zhang_vs_opencv_synthetic_20``: 20 synthetic views (9x6 board, Brown-Conrady lens,
0.3 px noise), model ``brown5`` (OpenCV's default flags); ``zhang_vs_opencv_synthetic_5``:
5 views of the same camera (few views: the closed form and the per-call overhead weigh
more). ``zhang_vs_opencv_real_left``: the 13 real left images of the OpenCV stereo set
(corners by ``labkit.targets``).
Each reports the median wall time of both (run in turn, so both see the same load), their
ratio (budget: labkit within 2x of OpenCV with its default stopping criteria), the ratio
against OpenCV run to tight criteria (the same optimum), and the parameter differences
from that tight OpenCV run.
``zhang_widget_update``: one recalibrate + redraw of the lab 02 widget (budget 200 ms).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from benchmarks import benchmark

IMAGE_SIZE = (640, 480)


def _median_time(fn, reps: int) -> float:
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _interleaved_medians(fns, reps: int) -> list[float]:
    """Median wall time of each function, run in turn (so all see the same machine load)."""
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(reps):
        for f, t in zip(fns, times, strict=True):
            t0 = time.perf_counter()
            f()
            t.append(time.perf_counter() - t0)
    return [float(np.median(t)) for t in times]


def _synthetic_views(n_views: int = 20, seed: int = 11):
    from labkit.models import BrownConrady, PinholeCamera
    from labkit.synthetic import make_board_poses, make_chessboard, synthesize_views

    cam = PinholeCamera(
        560.0,
        555.0,
        322.0,
        236.0,
        image_size=IMAGE_SIZE,
        distortion=BrownConrady(k1=-0.28, k2=0.09, p1=0.0012, p2=-0.0007, k3=-0.01),
    )
    board = make_chessboard((9, 6), 25.0)
    poses = make_board_poses(np.random.default_rng(seed), n_views, board_points=board, camera=cam)
    noise = np.random.default_rng(seed + 1)
    return board, synthesize_views(cam, board, poses, noise_px=0.3, rng=noise)


def _real_left():
    import cv2

    from labkit.data import dataset_path
    from labkit.synthetic import make_chessboard
    from labkit.targets import detect_board

    views = []
    for p in sorted(dataset_path("opencv_stereo_chessboard").glob("left*.jpg")):
        det = detect_board(cv2.imread(str(p), cv2.IMREAD_GRAYSCALE), (9, 6), diagnose=False)
        if det.found:
            views.append(det.corners)
    return make_chessboard((9, 6), 30.0), views


def _compare(board, views, quick: bool) -> dict[str, Any]:
    import cv2

    from labkit.calib.zhang import calibrate_zhang

    # OpenCV 4.x takes float32 points: give both solvers the same float32-representable data
    views = [np.asarray(v, np.float32).astype(np.float64) for v in views]
    objs = [board.astype(np.float32)] * len(views)
    imgs = [v.astype(np.float32) for v in views]
    tight = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 1000, 1e-15)
    reps = 3 if quick else 31
    ours = lambda: calibrate_zhang(board, views, IMAGE_SIZE, distortion="brown5")  # noqa: E731
    cv_default = lambda: cv2.calibrateCamera(objs, imgs, IMAGE_SIZE, None, None)  # noqa: E731
    cv_tight = lambda: cv2.calibrateCamera(objs, imgs, IMAGE_SIZE, None, None, criteria=tight)  # noqa: E731
    for f in (ours, cv_default, cv_tight):  # warm up
        f()
    t_ours, t_def, t_tight = _interleaved_medians((ours, cv_default, cv_tight), reps)
    cal = ours()
    rms_cv, K_cv, d_cv, _, _ = cv_tight()
    dist = getattr(cal, "dist_coeffs", None)  # the result contract (older labkit: .dist)
    dist = cal.dist if dist is None else dist
    return {
        "views": len(views),
        "labkit_median_s": t_ours,
        "opencv_default_median_s": t_def,
        "opencv_tight_median_s": t_tight,
        "ratio_vs_default": t_ours / t_def,
        "ratio_vs_tight": t_ours / t_tight,
        "max_rel_diff_K": float(np.abs(cal.K - K_cv).max() / K_cv[0, 0]),
        "max_abs_diff_dist": float(np.abs(dist - d_cv.ravel()[:5]).max()),
        "abs_diff_rms_px": abs(cal.rms - float(rms_cv)),
        "rms_px": cal.rms,
        "lm_iterations": cal.iterations,
    }


@benchmark("zhang_vs_opencv_synthetic_20")
def _(quick: bool) -> dict[str, Any]:
    board, views = _synthetic_views()
    return _compare(board, views, quick)


@benchmark("zhang_vs_opencv_synthetic_5")
def _(quick: bool) -> dict[str, Any]:
    board, views = _synthetic_views(5, seed=21)
    return _compare(board, views, quick)


@benchmark("zhang_vs_opencv_real_left")
def _(quick: bool) -> dict[str, Any]:
    board, views = _real_left()
    return _compare(board, views, quick)


@benchmark("zhang_widget_update")
def _(quick: bool) -> dict[str, Any]:
    from labkit.widgets.zhang_views import _png, draw_zhang_views, recalibrate

    board, views = _real_left()
    use = [True] * len(views)
    use[3] = False

    def update() -> None:
        cal = recalibrate(board, views, IMAGE_SIZE, use=use, distortion="brown4")
        _png(draw_zhang_views(cal))

    update()
    t_cal = _median_time(
        lambda: recalibrate(board, views, IMAGE_SIZE, use=use, distortion="brown4"),
        3 if quick else 10,
    )
    t_all = _median_time(update, 3 if quick else 10)
    return {"median_s": t_all, "recalibrate_median_s": t_cal, "draw_median_s": t_all - t_cal}
