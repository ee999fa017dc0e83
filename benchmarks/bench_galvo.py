"""Lab 05 (galvo laser scanner): accuracy of the calibration, the seed's findings, speed.

Every figure here is also what a test asserts a bound on (``tests/test_calib_galvo.py``,
``tests/test_lab05.py``); the benchmark records the values themselves, with the machine's
load average (the machine is shared: timings are only comparable at similar load).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import benchmark

ROOT = Path(__file__).resolve().parents[1]


def _load() -> float:
    return round(os.getloadavg()[0], 2)


@benchmark("galvo_noise_free_recovery")
def _(quick: bool) -> dict[str, Any]:
    from labkit.calib.galvo import calibrate_galvo_scanner, fit_scale_factor
    from labkit.exercises.lab05.scene import noisy_pixels, seed_scan
    from labkit.synthetic.galvo import make_galvo_bench

    bench = make_galvo_bench("seed")
    U, S = seed_scan()
    px = noisy_pixels(bench, U, S)
    out: dict[str, Any] = {}
    for refine in (False, True):
        cal = calibrate_galvo_scanner(bench.camera, px, U, S, bench.T_cam_world, refine=refine)
        T = bench.T_world_galvo
        key = "refined" if refine else "closed_form"
        out[f"{key}_a_rel_err"] = abs(cal.volts_per_deg / bench.volts_per_deg - 1)
        out[f"{key}_shaft_err"] = float(np.linalg.norm(cal.shaft - T.R[:, 1]))
        out[f"{key}_origin_rel_err"] = float(np.linalg.norm(cal.origin - T.t) / np.linalg.norm(T.t))
    # the seed's arccos with U0 inside the scan (scan order 0, -2, 2, ... is typical)
    cal = calibrate_galvo_scanner(bench.camera, px, U, S, bench.T_cam_world, u0=1.0)
    N = cal.plane_normals
    j = int(np.argmin(np.abs(cal.plane_volts - 1.0)))
    unsigned = np.degrees(np.arccos(np.clip(N @ N[j], -1.0, 1.0)))
    a_arccos = fit_scale_factor(cal.plane_volts, unsigned).volts_per_deg
    out["arccos_u0_inside_a_rel_err"] = abs(a_arccos / bench.volts_per_deg - 1)
    out["signed_u0_inside_a_rel_err"] = abs(cal.scale_fit.volts_per_deg / bench.volts_per_deg - 1)
    return out


@benchmark("galvo_seed_protocol_rendered")
def _(quick: bool) -> dict[str, Any]:
    """20 rendered board views -> Zhang -> 36 rendered, noisy stripe images -> a."""
    from labkit.calib.galvo import calibrate_galvo_scanner
    from labkit.calib.zhang import calibrate_zhang
    from labkit.exercises.lab05.scene import seed_scan
    from labkit.stripes import stripe_centres
    from labkit.synthetic import make_chessboard
    from labkit.synthetic.galvo import make_galvo_bench
    from labkit.targets import detect_board

    load0 = _load()
    errs, errs_closed, origin, times = [], [], [], []
    for seed in range(1 if quick else 3):
        bench = make_galvo_bench("seed")
        rng = np.random.default_rng(seed)
        t0 = time.perf_counter()
        imgs, _ = bench.board_views(rng, 20, supersample=2)
        corners = [detect_board(im, bench.pattern_size, diagnose=False).corners for im in imgs]
        board = make_chessboard(bench.pattern_size, bench.square_size)
        zc = calibrate_zhang(board, corners, bench.image_size, distortion="radial2")
        U, S = seed_scan()
        px = [
            stripe_centres(bench.render_stripe(u, s, noise_std=2.0, rng=rng), background=100.0,
                           half_window=5)
            for u, s in zip(U, S, strict=True)
        ]  # fmt: skip
        cal = calibrate_galvo_scanner(zc.camera, px, U, S, zc.poses[-1])
        times.append(time.perf_counter() - t0)
        closed = calibrate_galvo_scanner(zc.camera, px, U, S, zc.poses[-1], refine=False)
        errs.append(100 * (cal.volts_per_deg / bench.volts_per_deg - 1))
        errs_closed.append(100 * (closed.volts_per_deg / bench.volts_per_deg - 1))
        origin.append(float(np.linalg.norm(cal.origin - bench.T_world_galvo.t)))
    return {
        "a_err_pct_refined_max_abs": float(np.max(np.abs(errs))),
        "a_err_pct_closed_form_max_abs": float(np.max(np.abs(errs_closed))),
        "a_err_pct_refined": [round(e, 4) for e in errs],
        "origin_err_mm_max": float(np.max(origin)),
        "a_fitted_below_spec": bool(np.all(np.array(errs) / 100 + 1 < 1 / 0.958)),
        "criterion_pct": 0.5,
        "pipeline_s_median": float(np.median(times)),
        "seeds": len(errs),
        "load_avg_1min": load0,
    }


@benchmark("galvo_misaligned_stage_bias")
def _(quick: bool) -> dict[str, Any]:
    from labkit.calib.galvo import calibrate_galvo_scanner
    from labkit.exercises.lab05.scene import noisy_pixels, seed_scan
    from labkit.synthetic.galvo import make_galvo_bench

    bench = make_galvo_bench("misaligned_stage")
    U, S = seed_scan()
    px = noisy_pixels(bench, U, S)
    out: dict[str, Any] = {"stage_tilt_deg": bench.stage_tilt_deg}
    for label, kw in (
        ("closed_form", {"refine": False}),
        ("refined", {}),
        ("refined_true_stage_axis", {"stage_axis_world": bench.stage_axis_world}),
    ):
        cal = calibrate_galvo_scanner(bench.camera, px, U, S, bench.T_cam_world, **kw)
        out[f"{label}_a_bias_pct"] = 100 * (cal.volts_per_deg / bench.volts_per_deg - 1)
        out[f"{label}_origin_err_mm"] = float(np.linalg.norm(cal.origin - bench.T_world_galvo.t))
    return out


@benchmark("galvo_metrology_trends")
def _(quick: bool) -> dict[str, Any]:
    """The paper's Figs. 8 and 11 over repeated calibrations (bench with the mirror offset)."""
    from labkit.exercises.lab05.scene import metrology_trials
    from labkit.synthetic.galvo import make_galvo_bench

    bench = make_galvo_bench("mirror_offset")
    xs = (100.0, 130.0, 160.0, 190.0, 220.0, 250.0)
    t0 = time.perf_counter()
    n = 8 if quick else 25
    t = metrology_trials(bench, n, np.random.default_rng(2018), gauge_xs=xs)
    elapsed = time.perf_counter() - t0
    spec = metrology_trials(
        bench, 4, np.random.default_rng(2018), gauge_xs=xs,
        use_volts_per_deg=bench.ideal_volts_per_deg,
    )  # fmt: skip
    ball = np.sqrt(np.mean(t.diameter_error**2, axis=0))
    gauge = np.sqrt(np.mean(t.thickness_error**2, axis=0))
    gspec = np.sqrt(np.mean(spec.thickness_error**2, axis=0))
    return {
        "trials": n,
        "a_mean": float(t.a.mean()),
        "a_std": float(t.a.std()),
        "a_true": bench.volts_per_deg,
        "a_spec": bench.ideal_volts_per_deg,
        "ball_distance_mm": t.ball_distance.tolist(),
        "ball_rms_diameter_err_mm": [round(float(v), 5) for v in ball],
        "gauge_rms_thickness_err_mm_below_8deg": float(gauge[t.gauge_angle < 8].mean()),
        "gauge_rms_thickness_err_mm_above_15deg": float(gauge[t.gauge_angle > 15].mean()),
        "gauge_rms_slope_mm_per_deg": float(np.polyfit(t.gauge_angle, gauge, 1)[0]),
        "spec_a_ball_rms_diameter_err_mm": [
            round(float(v), 4) for v in np.sqrt(np.mean(spec.diameter_error**2, axis=0))
        ],
        "spec_a_gauge_rms_thickness_err_mm_mean": float(gspec.mean()),
        "seconds_per_trial": elapsed / n,
        "load_avg_1min": _load(),
    }


@benchmark("galvo_calibration_time")
def _(quick: bool) -> dict[str, Any]:
    from labkit.calib.galvo import calibrate_galvo_scanner
    from labkit.exercises.lab05.scene import noisy_pixels, seed_scan
    from labkit.synthetic.galvo import make_galvo_bench

    bench = make_galvo_bench("seed")
    U, S = seed_scan()
    px = noisy_pixels(bench, U, S, noise_px=0.1, rng=np.random.default_rng(0))
    out: dict[str, Any] = {"stripe_points": int(sum(len(q) for q in px))}
    for refine in (False, True):
        ts = []
        for _ in range(3 if quick else 10):
            t0 = time.perf_counter()
            calibrate_galvo_scanner(bench.camera, px, U, S, bench.T_cam_world, refine=refine)
            ts.append(time.perf_counter() - t0)
        out["refined_s" if refine else "closed_form_s"] = float(np.median(ts))
    t0 = time.perf_counter()
    for u, s in zip(U, S, strict=True):
        bench.render_stripe(u, s)
    out["render_36_stripes_s"] = time.perf_counter() - t0
    out["load_avg_1min"] = _load()
    return out


@benchmark("galvo_widget_update")
def _(quick: bool) -> dict[str, Any]:
    """The explorer's callback per slider step (voltage: redraw; tilt: recalibrate + redraw)."""
    import matplotlib

    matplotlib.use("Agg")
    from labkit.widgets.galvo_bench import galvo_bench_explorer

    t0 = time.perf_counter()
    box = galvo_bench_explorer()
    build = time.perf_counter() - t0
    volts, tilt = box.children[1], box.children[3]
    steps = []
    for k in range(4 if quick else 10):
        t0 = time.perf_counter()
        volts.value = -4.0 + 0.5 * k
        steps.append(time.perf_counter() - t0)
    tilts = []
    for k in range(1, 3 if quick else 6):
        t0 = time.perf_counter()
        tilt.value = float(k)
        tilts.append(time.perf_counter() - t0)
    return {
        "build_s": build,
        "voltage_step_median_s": float(np.median(steps)),
        "tilt_step_median_s": float(np.median(tilts)),
        "goal_s": 0.3,
        "load_avg_1min": _load(),
    }


@benchmark("lab05_notebook_headless_seconds")
def _(quick: bool) -> dict[str, Any]:
    """Lab 05's master and student notebook, headless, from a fresh kernel (budget 45 s)."""
    from benchmarks.bench_notebooks import _run

    load0 = _load()
    out: dict[str, Any] = {
        "master_s": round(_run(ROOT / "instructor" / "source" / "05_galvo_scanner.py"), 2)
    }
    if not quick:
        out["student_s"] = round(_run(ROOT / "labs" / "05_galvo_scanner.ipynb"), 2)
    out["budget_s"] = 45.0
    out["load_avg_1min_before"] = load0
    out["load_avg_1min_after"] = _load()
    return out
