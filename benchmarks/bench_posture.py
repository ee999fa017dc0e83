"""Lab 04 benchmarks: Wahba solvers, star detection, star directions, star posture."""

from __future__ import annotations

import datetime as dt
import time
from typing import Any

import numpy as np

from benchmarks import benchmark

_NIGHT = dt.datetime(2012, 2, 1, 10, 0, tzinfo=dt.timezone.utc)


def _wahba(method: str, quick: bool) -> dict[str, Any]:
    from labkit.calib.posture import solve_wahba
    from labkit.geometry import R_from_rvec, rotation_angle_deg

    rng = np.random.default_rng(0)
    trials, n, sigma = (50 if quick else 500), 20, np.radians(0.05)
    errs, times = [], []
    for _ in range(trials):
        R = R_from_rvec(rng.normal(size=3))
        v_ref = rng.normal(size=(n, 3))
        v_ref /= np.linalg.norm(v_ref, axis=1, keepdims=True)
        v_cam = v_ref @ R.T + sigma * rng.normal(size=(n, 3))
        t0 = time.perf_counter()
        R_est = solve_wahba(v_cam, v_ref, method=method)
        times.append(time.perf_counter() - t0)
        errs.append(rotation_angle_deg(R_est, R))
    return {
        "median_s": float(np.median(times)),
        "rms_error_deg": float(np.sqrt(np.mean(np.square(errs)))),
        "n_stars": n,
        "noise_deg": 0.05,
        "trials": trials,
    }


for _m in ("svd", "davenport", "quest", "triad"):
    benchmark(f"wahba_{_m}_20stars")(lambda quick, _m=_m: _wahba(_m, quick))


def _night(size: int = 600) -> tuple[Any, ...]:
    from labkit.geometry import R_from_euler
    from labkit.models import Equisolid
    from labkit.sky import POKER_FLAT, load_bright_stars, star_directions
    from labkit.sky.render import render_sky

    stars = load_bright_stars(5.0)
    d = star_directions(stars, _NIGHT, POKER_FLAT)
    R = R_from_euler("zxy", [12.0, 0.8, -0.5], degrees=True) @ np.diag([-1.0, -1.0, 1.0])
    cam = Equisolid(f=size / 2 / np.sqrt(2) * 0.97, cx=size / 2 + 2.9, cy=size / 2 - 2.4)
    sky = render_sky(
        cam,
        d,
        stars.vmag,
        R,
        (size, size),
        rng=np.random.default_rng(1),
        hr=stars.hr,
        psf_sigma_px=0.9,
        n_hot_pixels=20,
    )
    return stars, d, R, cam, sky


@benchmark("star_detection_600px")
def _(quick: bool) -> dict[str, Any]:
    from scipy.spatial import cKDTree

    from labkit.sky.detect import detect_stars, identify_stars

    stars, d, R, cam, sky = _night()
    times = []
    for _ in range(2 if quick else 7):
        t0 = time.perf_counter()
        det = detect_stars(sky.image)
        times.append(time.perf_counter() - t0)
    m = identify_stars(det.pixels, sky.pixels, max_distance_px=1.5)
    err = det.pixels[m.detection_index] - sky.pixels[m.catalog_index]
    gap, _ = cKDTree(sky.pixels).query(sky.pixels, k=2)
    bright = np.flatnonzero((sky.vmag < 4.0) & (gap[:, 1] > 6.0))
    return {
        "median_s": float(np.median(times)),
        "centroid_rms_px": float(np.sqrt(np.mean(np.sum(err**2, 1)))),
        "centroid_median_px": float(np.median(np.hypot(*err.T))),
        "recall_V_lt_4": float(np.isin(bright, m.catalog_index).mean()),
        "hot_rejected": f"{det.n_hot_rejected}/{len(sky.hot_pixels)}",
        "detections": len(det),
    }


@benchmark("star_render_600px")
def _(quick: bool) -> dict[str, Any]:
    from labkit.sky.render import render_sky

    stars, d, R, cam, sky = _night()
    times = []
    for i in range(2 if quick else 5):
        t0 = time.perf_counter()
        render_sky(
            cam, d, stars.vmag, R, (600, 600), rng=np.random.default_rng(i), psf_sigma_px=0.9
        )
        times.append(time.perf_counter() - t0)
    return {"median_s": float(np.median(times)), "stars_drawn": int(sky.pixels.shape[0])}


@benchmark("star_directions_1630")
def _(quick: bool) -> dict[str, Any]:
    import subprocess
    import sys

    from labkit.sky import POKER_FLAT, load_bright_stars, star_directions

    # first call in a fresh interpreter (astropy import + IERS table read)
    code = (
        "import time, datetime as dt; t0 = time.perf_counter(); "
        "from labkit.sky import POKER_FLAT, load_bright_stars, star_directions; "
        "s = load_bright_stars(5.0); "
        "star_directions(s, dt.datetime(2012, 2, 1, 10, tzinfo=dt.timezone.utc), POKER_FLAT); "
        "print(time.perf_counter() - t0)"
    )
    first = float(
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout.strip()
    )
    stars = load_bright_stars(5.0)
    star_directions(stars, _NIGHT, POKER_FLAT)
    times = []
    for _ in range(3 if quick else 10):
        t0 = time.perf_counter()
        star_directions(stars, _NIGHT, POKER_FLAT)
        times.append(time.perf_counter() - t0)
    return {
        "median_s": float(np.median(times)),
        "first_call_fresh_process_s": first,
        "stars": len(stars),
    }


@benchmark("star_posture_identify_and_calibrate_600px")
def _(quick: bool) -> dict[str, Any]:
    from labkit.geometry import rotation_angle_deg
    from labkit.models import Equisolid
    from labkit.sky.detect import detect_stars
    from labkit.sky.identify import identify_and_calibrate

    stars, d, R, cam, sky = _night()
    det = detect_stars(sky.image)
    tentative = Equisolid(f=600 / 2 / np.sqrt(2), cx=299.5, cy=299.5)
    out: dict[str, Any] = {}
    for label, fit in (("joint", ("rotation", "f", "center")), ("rotation_only", ("rotation",))):
        times = []
        for _ in range(1 if quick else 3):
            t0 = time.perf_counter()
            res, m = identify_and_calibrate(
                d,
                stars.vmag,
                det,
                camera_initial=tentative,
                R_initial=np.diag([-1.0, -1.0, 1.0]),
                image_size=(600, 600),
                fit=fit,
                roll_search_deg=180,
            )
            times.append(time.perf_counter() - t0)
        out[f"{label}_median_s"] = float(np.median(times))
        out[f"{label}_posture_error_deg"] = rotation_angle_deg(res.R, R)
        out[f"{label}_mean_angle_deg"] = res.mean_angular_error_deg
        out[f"{label}_stars"] = res.n_stars
    out["median_s"] = out["joint_median_s"]
    return out


@benchmark("sky_chart_redraw_600px")
def _(quick: bool) -> dict[str, Any]:
    from labkit.sky.detect import detect_stars
    from labkit.widgets.sky_chart import SkyChartView

    stars, d, R, cam, sky = _night()
    det = detect_stars(sky.image)
    view = SkyChartView(  # what the widget redraws on each slider step
        det.pixels[:200],
        d,
        stars.vmag,
        R,
        cam,
        image_size=(600, 600),
        image=sky.image,
        max_magnitude=3.5,
    )
    times = []
    for _ in range(3 if quick else 8):
        t0 = time.perf_counter()
        view.render(R, cam)
        times.append(time.perf_counter() - t0)
    return {"median_s": float(np.median(times[1:]))}
