"""Benchmarks for labkit.targets: corner accuracy vs the rendered truth, and detection time."""

from __future__ import annotations

import time

import cv2
import numpy as np

from benchmarks import benchmark
from labkit.data import dataset_path
from labkit.models import Equisolid
from labkit.synthetic import make_board_poses, make_camera, make_chessboard, render_board_image
from labkit.targets import detect_board

BOARD = make_chessboard((9, 6), 25.0)
# (blur sigma px, noise std in grey levels) per rendered condition
CONDITIONS = [(0.0, 0.0), (0.8, 2.0), (1.5, 4.0)]


def _accuracy(camera, image_size, n_poses: int) -> dict:
    poses = make_board_poses(
        np.random.default_rng(42), n_poses, board_points=BOARD, camera=camera, image_size=image_size
    )
    errors, per_condition, times, found = [], {}, [], 0
    total = 0
    for blur, noise in CONDITIONS:
        cond = []
        for k, T in enumerate(poses):
            img, truth = render_board_image(
                camera,
                T,
                (9, 6),
                25.0,
                image_size=image_size,
                blur_px=blur,
                noise_std=noise,
                rng=np.random.default_rng(k),
            )
            t0 = time.perf_counter()
            det = detect_board(img, (9, 6))
            times.append(time.perf_counter() - t0)
            total += 1
            if det.found:
                found += 1
                d2 = np.sum((det.corners - truth) ** 2, axis=1)
                errors.append(d2)
                cond.append(d2)
        per_condition[f"rms_px_blur{blur:g}_noise{noise:g}"] = (
            float(np.sqrt(np.mean(np.concatenate(cond)))) if cond else float("nan")
        )
    all_d2 = np.concatenate(errors)
    return {
        "rms_px": float(np.sqrt(all_d2.mean())),
        "max_px": float(np.sqrt(all_d2.max())),
        **per_condition,
        "found": f"{found}/{total}",
        "median_detect_s": float(np.median(times)),
    }


@benchmark("detect_board_accuracy")
def _pinhole(quick: bool) -> dict:
    """detect_board on rendered 640x480 images (mild distortion), RMS vs the true corners."""
    return _accuracy(
        make_camera(np.random.default_rng(3), distortion="mild"), None, 3 if quick else 10
    )


@benchmark("detect_board_accuracy_fisheye")
def _fisheye(quick: bool) -> dict:
    """detect_board on rendered equisolid-fisheye images, RMS vs the true corners."""
    return _accuracy(Equisolid(f=260.0, cx=319.5, cy=239.5), (640, 480), 2 if quick else 6)


@benchmark("detect_board_time_opencv_images")
def _real(quick: bool) -> dict:
    """detect_board on OpenCV's 26 real 640x480 stereo images (9x6)."""
    paths = sorted(dataset_path("opencv_stereo_chessboard").glob("*.jpg"))
    if quick:
        paths = paths[:4]
    times, found, methods = [], 0, {}
    for p in paths:
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        t0 = time.perf_counter()
        det = detect_board(img, (9, 6))
        times.append(time.perf_counter() - t0)
        found += det.found
        methods[det.method] = methods.get(det.method, 0) + 1
    return {
        "median_detect_s": float(np.median(times)),
        "max_detect_s": float(np.max(times)),
        "found": f"{found}/{len(paths)}",
        "methods": ", ".join(f"{k}:{v}" for k, v in sorted(methods.items())),
    }


@benchmark("detect_board_failure_time")
def _failures(quick: bool) -> dict:
    """How long the reasons take: wrong size, cut off, black image."""
    cam = make_camera()
    from labkit.geometry import RigidTransform

    front = RigidTransform(np.eye(3), [-100.0, -62.5, 500.0])
    off = RigidTransform(np.eye(3), [-300.0, -62.5, 500.0])  # left columns outside the image
    img, _ = render_board_image(cam, front, (9, 6), 25.0)
    cut, _ = render_board_image(cam, off, (9, 6), 25.0)
    out = {}
    for name, (im, size) in {
        "wrong_size_s": (img, (7, 6)),
        "cut_off_s": (cut, (9, 6)),
        "black_s": (np.zeros((480, 640), np.uint8), (9, 6)),
    }.items():
        t0 = time.perf_counter()
        detect_board(im, size)
        out[name] = time.perf_counter() - t0
    return out
