"""Benchmarks for labkit.synthetic: rendering a 640x480 chessboard image."""

from __future__ import annotations

import time

import numpy as np

from benchmarks import benchmark
from labkit.models import Equisolid
from labkit.synthetic import make_board_poses, make_camera, make_chessboard, render_board_image

BOARD = make_chessboard((9, 6), 25.0)


def _render_times(camera, image_size, repeats: int) -> dict:
    poses = make_board_poses(
        np.random.default_rng(0), repeats, board_points=BOARD, camera=camera, image_size=image_size
    )
    from labkit.synthetic.images import clear_ray_cache

    clear_ray_cache()
    t0 = time.perf_counter()
    render_board_image(camera, poses[0], (9, 6), 25.0, image_size=image_size)
    cold = time.perf_counter() - t0  # includes unprojecting every pixel corner once
    times = []
    for T in poses:
        t0 = time.perf_counter()
        render_board_image(
            camera,
            T,
            (9, 6),
            25.0,
            image_size=image_size,
            blur_px=0.8,
            noise_std=2.0,
            rng=np.random.default_rng(1),
        )
        times.append(time.perf_counter() - t0)
    return {
        "median_s": float(np.median(times)),
        "max_s": float(np.max(times)),
        "first_render_s": cold,
        "renders": len(times),
    }


@benchmark("render_board_640x480")
def _pinhole(quick: bool) -> dict:
    """Pinhole + strong Brown-Conrady, supersample 4, blur and noise."""
    return _render_times(make_camera(distortion="strong"), None, 3 if quick else 11)


@benchmark("render_board_640x480_fisheye")
def _fisheye(quick: bool) -> dict:
    """Equisolid fisheye, supersample 4, blur and noise."""
    return _render_times(Equisolid(f=260.0, cx=319.5, cy=239.5), (640, 480), 3 if quick else 11)
