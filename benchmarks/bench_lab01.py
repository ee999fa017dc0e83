"""Benchmarks for lab 01: DLT and GLSDC accuracy, predicted vs empirical sigma, time vs OpenCV.

All on the lab's virtual left camera (264 rig points: an 11x8 board at 0/50/100 mm, Brown-
Conrady distortion). GLSDC uses the 14-parameter model (skew and k3 fixed at 0), the same
model as ``cv2.calibrateCamera`` with ``CALIB_USE_INTRINSIC_GUESS | CALIB_FIX_K3``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks import benchmark
from labkit.calib.dlt import calibrate_dlt
from labkit.calib.refine import PARAM_NAMES, refine_camera
from labkit.exercises.lab01.scene import IMAGE_SIZE, make_scene

FIXED = {"skew": 0.0, "k3": 0.0}
FX = PARAM_NAMES.index("fx")


def _median_time(fn: Callable[[], Any], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


@benchmark("lab01_accuracy_vs_noise")
def _accuracy(quick: bool) -> dict:
    X, q0, x_true = make_scene("left")
    rng = np.random.default_rng(0)
    trials = 5 if quick else 30
    out: dict[str, Any] = {"trials": trials}
    for sigma in (0.1, 0.5, 1.0):
        e_dlt, e_gls, pp_dlt, pp_gls = [], [], [], []
        for _ in range(trials):
            q = q0 + rng.normal(scale=sigma, size=q0.shape)
            d = calibrate_dlt(X, q)
            g = refine_camera(X, q, initial=d, fixed=FIXED, tol=1e-8)
            e_dlt.append(d.K[0, 0] / x_true[0] - 1)
            e_gls.append(g.x[0] / x_true[0] - 1)
            pp_dlt.append(np.hypot(d.K[0, 2] - x_true[2], d.K[1, 2] - x_true[3]))
            pp_gls.append(np.hypot(g.x[2] - x_true[2], g.x[3] - x_true[3]))
        out[f"dlt_fx_rms_err_pct@{sigma}px"] = float(100 * np.sqrt(np.mean(np.square(e_dlt))))
        out[f"glsdc_fx_rms_err_pct@{sigma}px"] = float(100 * np.sqrt(np.mean(np.square(e_gls))))
        out[f"dlt_pp_rms_err_px@{sigma}px"] = float(np.sqrt(np.mean(np.square(pp_dlt))))
        out[f"glsdc_pp_rms_err_px@{sigma}px"] = float(np.sqrt(np.mean(np.square(pp_gls))))
    return out


@benchmark("lab01_sigma_fx_empirical_over_predicted")
def _sigma(quick: bool) -> dict:
    X, q0, x_true = make_scene("left")
    rng = np.random.default_rng(1)
    sigma = 0.5
    n = 40 if quick else 200
    fx = np.array(
        [
            refine_camera(X, q0 + rng.normal(scale=sigma, size=q0.shape), fixed=FIXED, tol=1e-6).x[
                FX
            ]
            for _ in range(n)
        ]
    )
    predicted = refine_camera(X, q0, fixed=FIXED, sigma_px=sigma).std["fx"]
    emp = float(np.std(fx, ddof=1))
    return {
        "trials": n,
        "noise_px": sigma,
        "empirical_sigma_fx_px": emp,
        "predicted_sigma_fx_px": float(predicted),
        "ratio_empirical_over_predicted": emp / predicted,
        "ratio_1sigma_sampling_band": float(1 / np.sqrt(2 * (n - 1))),
    }


@benchmark("lab01_glsdc_time_vs_opencv_intrinsic_guess")
def _time(quick: bool) -> dict:
    import cv2

    X, q0, _ = make_scene("left")
    q = q0 + np.random.default_rng(2).normal(scale=0.5, size=q0.shape)
    reps = 3 if quick else 20

    def ours() -> Any:
        return refine_camera(X, q, fixed=FIXED)

    dlt = calibrate_dlt(X, q)
    K0 = dlt.K.copy()
    K0[0, 1] = 0.0
    obj = [X.astype(np.float32)]
    img = [q.reshape(-1, 1, 2).astype(np.float32)]
    flags = cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K3
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)

    def opencv() -> Any:
        return cv2.calibrateCamera(
            obj, img, IMAGE_SIZE, K0.copy(), np.zeros(5), flags=flags, criteria=crit
        )

    def opencv_with_dlt() -> Any:  # the fair comparison: OpenCV also needs the DLT's guess
        d = calibrate_dlt(X, q)
        K = d.K.copy()
        K[0, 1] = 0.0
        return cv2.calibrateCamera(obj, img, IMAGE_SIZE, K, np.zeros(5), flags=flags, criteria=crit)

    t_ours = _median_time(ours, reps)
    t_cv = _median_time(opencv, reps)
    t_cv_dlt = _median_time(opencv_with_dlt, reps)
    t_dlt = _median_time(lambda: calibrate_dlt(X, q), reps)
    res = ours()
    rms_cv, K_cv, d_cv = opencv()[:3]
    return {
        "n_points": len(X),
        "labkit_dlt_s": t_dlt,
        "labkit_dlt_plus_glsdc_s": t_ours,
        "opencv_calibrateCamera_s": t_cv,
        "opencv_dlt_guess_plus_calibrateCamera_s": t_cv_dlt,
        "time_ratio_labkit_over_opencv": t_ours / t_cv_dlt,
        "glsdc_iterations": res.fit.iterations,
        "fx_rel_diff_vs_opencv": float(abs(res.K[0, 0] / K_cv[0, 0] - 1)),
        "rms_labkit_px": res.rms,
        "rms_opencv_px": float(rms_cv),
    }
