"""Benchmarks for labkit.models: projection vs OpenCV, full-image undistortion."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks import benchmark
from labkit.geometry import R_from_euler, RigidTransform, rvec_from_R
from labkit.models import BrownConrady, KannalaBrandt, PinholeCamera, _cv

# strong barrel on 640x480 at f = 300 px: corners move by ~170 px (same camera as the tests)
STRONG = BrownConrady(k1=-0.45, k2=0.15, p1=0.002, p2=-0.001, k3=-0.01)


def _median_time(fn: Callable[[], Any], repeats: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _scene(n: int) -> tuple[np.ndarray, RigidTransform]:
    rng = np.random.default_rng(0)
    T = RigidTransform(R_from_euler("xyz", [0.2, -0.1, 0.3]), [0.1, -0.2, 4.0])
    return rng.uniform(-1.5, 1.5, (n, 3)), T


@benchmark("models_project_100k_vs_opencv")
def _project(quick: bool) -> dict:
    n = 100_000
    p, T = _scene(n)
    cam = PinholeCamera(300.0, 302.0, 319.5, 239.5, distortion=STRONG)
    rvec = rvec_from_R(T.R)
    reps = 3 if quick else 15
    t_lab = _median_time(lambda: cam.project(p, T_cam_world=T), reps)
    t_cv = _median_time(lambda: _cv.project_points(p, cam.K, cam.dist_coeffs, rvec, T.t), reps)
    diff = np.abs(
        cam.project(p, T_cam_world=T) - _cv.project_points(p, cam.K, cam.dist_coeffs, rvec, T.t)
    ).max()
    return {
        "n_points": n,
        "labkit_median_s": t_lab,
        "opencv_median_s": t_cv,
        "time_ratio_labkit_over_opencv": t_lab / t_cv,
        "max_abs_diff_px": float(diff),
    }


@benchmark("models_kb_project_100k_vs_opencv")
def _project_kb(quick: bool) -> dict:
    n = 100_000
    p, T = _scene(n)
    kb = KannalaBrandt(300.0, 302.0, 319.5, 239.5, k=(-0.012, 0.004, -0.0011, 0.0002))
    rvec = rvec_from_R(T.R)
    reps = 3 if quick else 15
    t_lab = _median_time(lambda: kb.project(p, T_cam_world=T), reps)
    t_cv = _median_time(lambda: _cv.fisheye_project_points(p, kb.K, kb.coeffs, rvec, T.t), reps)
    diff = np.abs(
        kb.project(p, T_cam_world=T) - _cv.fisheye_project_points(p, kb.K, kb.coeffs, rvec, T.t)
    ).max()
    return {
        "n_points": n,
        "labkit_median_s": t_lab,
        "opencv_median_s": t_cv,
        "time_ratio_labkit_over_opencv": t_lab / t_cv,
        "max_abs_diff_px": float(diff),
    }


@benchmark("models_undistort_640x480_strong_barrel")
def _undistort(quick: bool) -> dict:
    cam = PinholeCamera(300.0, 300.0, 319.5, 239.5, distortion=STRONG, image_size=(640, 480))
    u, v = np.meshgrid(np.arange(640.0), np.arange(480.0))
    q = np.column_stack([u.ravel(), v.ravel()])
    xd = cam.normalized_from_pixels(q)
    reps = 1 if quick else 5
    t_lab = _median_time(lambda: STRONG.undistort(xd), reps)
    x = STRONG.undistort(xd)
    rt = np.abs(cam.pixels_from_normalized(STRONG.distort(x)) - q).max()
    moved = np.hypot(*(cam.pixels_from_normalized(x) - q).T).max()
    # OpenCV's fixed-point iteration: default 5 iterations, and 1000 iterations
    out: dict[str, Any] = {
        "n_pixels": int(q.shape[0]),
        "labkit_median_s": t_lab,
        "labkit_max_roundtrip_px": float(rt),
        "max_distortion_shift_px": float(moved),
    }
    for iters in (5, 1000):
        t0 = time.perf_counter()
        xc = _cv.undistort_points(q, cam.K, cam.dist_coeffs, max_iter=iters)
        t_cv = time.perf_counter() - t0  # one run for 1000 iterations (it takes seconds)
        if iters == 5 and not quick:
            t_cv = _median_time(
                lambda: _cv.undistort_points(q, cam.K, cam.dist_coeffs, max_iter=5), reps
            )
        res = np.hypot(*(cam.pixels_from_normalized(STRONG.distort(xc)) - q).T)
        out[f"opencv_{iters}it_median_s"] = t_cv
        out[f"opencv_{iters}it_max_roundtrip_px"] = float(res.max())
        out[f"opencv_{iters}it_frac_pixels_over_1e-6px"] = float(np.mean(res > 1e-6))
    return out
