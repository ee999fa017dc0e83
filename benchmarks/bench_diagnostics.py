"""Benchmarks for lab 03's diagnostics: error spaces, uncertainty vs Monte Carlo, maps vs OpenCV.

- ``diag_three_spaces``: time of the three error measures on one 9x6 view.
- ``diag_uncertainty_vs_mc``: linear projection sigma vs Monte Carlo (relative difference).
- ``diag_crossval_ratio``: observed / predicted cross-validation difference over seeds.
- ``diag_undistort_maps``: map time and agreement with ``cv2.initUndistortRectifyMap``.
- ``diag_widget_redraw``: one redraw of the distortion-slider figure (budget 200 ms).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks import benchmark
from labkit import diagnostics as dg
from labkit.calib.zhang import calibrate_zhang
from labkit.models import BrownConrady, PinholeCamera
from labkit.synthetic import make_board_poses, make_chessboard, synthesize_views

CAM = PinholeCamera(
    531.3,
    528.5,
    331.1,
    241.9,
    distortion=BrownConrady(k1=-0.28, k2=0.09, p1=0.0011, p2=-0.0006),
    image_size=(640, 480),
)
BOARD = make_chessboard((9, 6), 25.0)


def _median_time(fn: Callable[[], Any], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _views(seed: int, n: int = 10, noise: float = 0.2):
    rng = np.random.default_rng(seed)
    poses = make_board_poses(rng, n, board_points=BOARD, camera=CAM)
    return poses, synthesize_views(CAM, BOARD, poses, noise_px=noise, rng=rng)


@benchmark("diag_three_spaces")
def _three(quick: bool) -> dict:
    poses, views = _views(0, 1)
    t = _median_time(
        lambda: dg.errors_in_three_spaces(CAM, BOARD, views[0], poses[0]), 5 if quick else 50
    )
    e = dg.errors_in_three_spaces(CAM, BOARD, views[0], poses[0])
    return {"median_s": t, **{f"rms_{k}": v for k, v in e.rms.items()}}


@benchmark("diag_uncertainty_vs_mc")
def _unc(quick: bool) -> dict:
    _, views = _views(1)
    cal = calibrate_zhang(BOARD, views, (640, 480), distortion="brown4")
    q = np.array([[320.0, 240.0], [40.0, 30.0], [600.0, 450.0], [100.0, 400.0]])
    lin = np.sqrt(np.trace(dg.projection_covariance(cal, q), axis1=1, axis2=2))
    n = 1000 if quick else 5000
    t0 = time.perf_counter()
    mc = dg.monte_carlo_projection_sigma(cal, q, n_samples=n, rng=np.random.default_rng(0))
    t_mc = time.perf_counter() - t0
    t_map = _median_time(lambda: dg.projection_uncertainty_map(cal, step=20), 3 if quick else 10)
    return {
        "median_s": t_map,
        "mc_s": t_mc,
        "mc_samples": n,
        "max_rel_diff_linear_vs_mc": float(np.max(np.abs(lin - mc) / mc)),
        "sigma_centre_px": float(lin[0]),
    }


@benchmark("diag_crossval_ratio")
def _cv(quick: bool) -> dict:
    seeds = range(3 if quick else 20)
    ratios = []
    t0 = time.perf_counter()
    for s in seeds:
        _, views = _views(100 + s, 12, 0.3)
        ratios.append(
            dg.cross_validate_subsets(BOARD, views, (640, 480), distortion="radial2", step=40).ratio
        )
    return {
        "median_s": (time.perf_counter() - t0) / len(ratios),
        "ratio_median": float(np.median(ratios)),
        "ratio_rms": float(np.sqrt(np.mean(np.square(ratios)))),
        "n": len(ratios),
    }


@benchmark("diag_undistort_maps")
def _maps(quick: bool) -> dict:
    import cv2

    t = _median_time(lambda: dg.undistort_maps(CAM), 3 if quick else 10)
    mu, mv = dg.undistort_maps(CAM)
    t_cv = _median_time(
        lambda: cv2.initUndistortRectifyMap(
            CAM.K, CAM.dist_coeffs, None, CAM.K, (640, 480), cv2.CV_32FC1
        ),
        3 if quick else 10,
    )
    cu, cv_ = cv2.initUndistortRectifyMap(
        CAM.K, CAM.dist_coeffs, None, CAM.K, (640, 480), cv2.CV_32FC1
    )
    return {
        "median_s": t,
        "opencv_s": t_cv,
        "max_diff_vs_opencv_float32_px": float(max(np.abs(mu - cu).max(), np.abs(mv - cv_).max())),
        "max_diff_after_float32_rounding_px": float(
            max(np.abs(mu.astype(np.float32) - cu).max(), np.abs(mv.astype(np.float32) - cv_).max())
        ),
    }


@benchmark("diag_widget_redraw")
def _widget(quick: bool) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    from labkit.widgets.distortion_sliders import DistortionFigure

    view = DistortionFigure()  # what the widget redraws on each slider step
    ks = iter(np.linspace(-0.4, 0.2, 100))
    return {"median_s": _median_time(lambda: view.png(k1=float(next(ks))), 3 if quick else 10)}
