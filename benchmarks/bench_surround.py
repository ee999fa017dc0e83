"""Benchmarks for lab 07: the surround-view lookup-table chain, on one core.

``surround_lut_chain_4x960x640_to_circular``: the four real 960x640 fisheye frames of
``surround_view_4fisheye`` to an 800x800 circular view, (a) through one composed lookup
table per camera (:class:`labkit.imaging.surround.SurroundView`: a fixed-point
``cv2.remap`` per camera and the feathering weights) and (b) through the equivalent chain of
OpenCV calls (:class:`labkit.imaging.surround.OpenCVChain`: remap to each cylinder image,
``warpAffine`` into the strip, weights, ``warpPolar``). OpenCV and BLAS are limited to one
thread. The seed paper's system ran at 5 frames per second; the lab asks for 25.

``surround_explorer_update``: one update of the lab's widget (render the virtual ring,
register, stitch, measure, draw the PNG).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks import benchmark


def _median_time(fn: Callable[[], Any], repeats: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _real_chain() -> tuple[Any, Any, list[Any]]:
    from labkit.calib.affine import ransac_affine
    from labkit.calib.ring import align_ring
    from labkit.exercises.lab07.scene import (
        load_floor_matches,
        load_surround_frames,
        pixel_matches_to_cylinder,
    )
    from labkit.imaging.surround import (
        OpenCVChain,
        build_circular_view,
        build_strip_view,
        strip_geometry,
    )

    cams = load_surround_frames()
    f = 180.0
    models = [c.camera for c in cams]
    R = [c.R_cam_level for c in cams]
    cyl = pixel_matches_to_cylinder(models, load_floor_matches(), f, R)
    inliers = []
    for k, (p, q) in enumerate(cyl):
        fit = ransac_affine(q, p, threshold=9.0, rng=k, model="translation")
        inliers.append((p[fit.inliers], q[fit.inliers]))
    ring = align_ring(inliers, model="translation")
    geom = strip_geometry(f, ring.period, elevation_deg=(30.0, -65.0))
    sizes = [c.image_size for c in cams]
    strip = build_strip_view(models, R, ring.affines, geom, image_sizes=sizes)
    lut = build_circular_view(
        models,
        R,
        ring.affines,
        geom,
        size=(800, 800),
        r_inner=80.0,
        image_sizes=sizes,
        strip_weights=strip.weights,
    )
    chain = OpenCVChain(
        models, R, ring.affines, geom, size=(800, 800), r_inner=80.0, image_sizes=sizes
    )
    return lut, chain, [c.image for c in cams]


@benchmark("surround_lut_chain_4x960x640_to_circular")
def _lut_chain(quick: bool) -> dict[str, Any]:
    import cv2

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        t0 = time.perf_counter()
        lut, chain, images = _real_chain()
        t_build = time.perf_counter() - t0
        reps = 5 if quick else 30
        t_lut = _median_time(lambda: lut.render(images), reps)
        t_cv = _median_time(lambda: chain.render(images), max(3, reps // 3))
        a = lut.render(images).astype(float)
        b = chain.render(images).astype(float)
        diff = np.abs(a - b).mean(axis=2)[lut.covered]
    finally:
        cv2.setNumThreads(threads)
    return {
        "opencv_threads": 1,
        "tables_build_s": round(t_build, 3),
        "lut_frame_s": t_lut,
        "lut_fps": 1.0 / t_lut,
        "opencv_chain_frame_s": t_cv,
        "opencv_chain_fps": 1.0 / t_cv,
        "speedup": t_cv / t_lut,
        "median_abs_diff_grey": float(np.median(diff)),
        "goal_fps": 25.0,
        "seed_paper_fps": 5.0,
    }


@benchmark("surround_explorer_update")
def _explorer(quick: bool) -> dict[str, Any]:
    from labkit.widgets.surround_view import (
        draw_surround,
        figure_png,
        simulate_surround,
        update_surround,
    )

    state: dict[str, Any] = {"fov": 185.0, "fig": draw_surround(simulate_surround())}

    def step() -> None:  # what one slider move costs: simulate, update the figure, PNG
        state["fov"] = 190.0 if state["fov"] == 185.0 else 185.0
        update_surround(state["fig"], simulate_surround(fov_deg=state["fov"]))
        figure_png(state["fig"])

    reps = 3 if quick else 10
    t_sim = _median_time(lambda: simulate_surround(fov_deg=190.0), reps)
    return {"update_s": _median_time(step, reps), "simulate_s": t_sim, "goal_s": 0.3}
