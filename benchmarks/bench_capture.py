"""Capture helpers: galvo round trips over a real pty / TCP socket, virtual camera frame rates,
coaching and session writes."""

from __future__ import annotations

import statistics
import tempfile
import time

import numpy as np

from benchmarks import benchmark


def _round_trips(mode: str, n: int) -> dict:
    from labkit.capture import GalvoController, SimulatedGalvo

    with SimulatedGalvo(mode=mode) as sim, GalvoController(sim.port, timeout_s=1.0) as galvo:
        galvo.get_range()
        times = []
        for i in range(n):
            t0 = time.perf_counter()
            galvo.set_voltage(-10.0 + 20.0 * (i % 101) / 100)
            times.append(time.perf_counter() - t0)
        retries = galvo.stats["retries"]
    times.sort()
    return {
        "median_s": statistics.median(times),
        "p99_s": times[int(0.99 * (len(times) - 1))],
        "commands_per_s": 1.0 / statistics.mean(times),
        "n": n,
        "retries": retries,
    }


@benchmark("capture_galvo_roundtrip_pty")
def _(quick: bool) -> dict:
    return _round_trips("pty", 200 if quick else 2000)


@benchmark("capture_galvo_roundtrip_socket")
def _(quick: bool) -> dict:
    return _round_trips("socket", 200 if quick else 2000)


def _fps(camera, n: int) -> dict:
    camera.read()  # first frame builds the ray cache
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        camera.read()
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    return {"median_s": med, "fps": 1.0 / med, "n": n}


@benchmark("capture_virtual_board_640x480")
def _(quick: bool) -> dict:
    from labkit.capture import BoardScene, VirtualCamera, coverage_poses
    from labkit.capture.virtual import default_camera

    cam = default_camera((640, 480), distortion="mild")
    out = {}
    for ss in (1, 2):
        vc = VirtualCamera(
            cam,
            BoardScene((9, 6), 25.0, supersample=ss, use_synthetic=False),
            coverage_poses(cam),
            loop=True,
        )
        t0 = time.perf_counter()
        vc.read()
        first = time.perf_counter() - t0
        r = _fps(vc, 10 if quick else 40)
        out[f"fps_ss{ss}"] = r["fps"]
        out[f"first_frame_s_ss{ss}"] = first
        if ss == 2:
            out["median_s"] = r["median_s"]
    try:
        from labkit.synthetic import render_board_image  # noqa: F401

        vc = VirtualCamera(
            cam,
            BoardScene((9, 6), 25.0, supersample=2, use_synthetic=True),
            coverage_poses(cam),
            loop=True,
        )
        out["fps_synthetic_ss2"] = _fps(vc, 5 if quick else 20)["fps"]
    except ImportError:
        pass
    return out


@benchmark("capture_virtual_stripe_640x480")
def _(quick: bool) -> dict:
    from labkit.capture import GalvoController, VirtualScanner

    with VirtualScanner() as bench, GalvoController(bench.port) as galvo:
        galvo.set_voltage(1.0)
        return _fps(bench.camera, 5 if quick else 30)


@benchmark("capture_scan_virtual_bench")
def _(quick: bool) -> dict:
    """Full scan (galvo over the pty + render + PNG + atomic manifest) per frame."""
    from labkit.capture import GalvoController, VirtualScanner, scan

    volts = np.linspace(-10, 10, 5 if quick else 21)
    with (
        VirtualScanner(image_size=(640, 480)) as bench,
        GalvoController(bench.port) as galvo,
        tempfile.TemporaryDirectory() as out,
    ):
        t0 = time.perf_counter()
        session = scan(galvo, bench.camera, volts, settle_s=0.0, out=out)
        dt = time.perf_counter() - t0
    return {"median_s": dt / len(session), "frames": len(session), "total_s": dt}


@benchmark("capture_coach_update_640x480")
def _(quick: bool) -> dict:
    from labkit.capture import CaptureCoach, VirtualCamera

    frames = list(VirtualCamera.demo().frames())
    if quick:
        frames = frames[:6]
    coach = CaptureCoach((9, 6), square_size=25.0)
    times = []
    for f in frames:
        t0 = time.perf_counter()
        coach.update(f)
        times.append(time.perf_counter() - t0)
    return {
        "median_s": statistics.median(times),
        "max_s": max(times),
        "kept": len(coach.accepted),
        "frames": len(frames),
    }


@benchmark("capture_session_add_640x480")
def _(quick: bool) -> dict:
    from labkit.capture import CaptureSession

    rng = np.random.default_rng(0)
    img = (rng.random((480, 640)) * 40 + 100).astype(np.uint8)
    n = 10 if quick else 50
    with tempfile.TemporaryDirectory() as out:
        s = CaptureSession(out)
        times = []
        for i in range(n):
            t0 = time.perf_counter()
            s.add(img, voltage=float(i))
            times.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(times), "n": n}
