"""Lab 05 through the hardware path: ``labkit capture scan`` on the simulated galvo (a real pty)."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.calib.galvo import calibrate_galvo_scanner
from labkit.capture.scan import read_scan
from labkit.cli import main as labkit_main
from labkit.geometry import RigidTransform
from labkit.models import PinholeCamera
from labkit.stripes import stripe_centres


def _scan(out, volts, positions, bench="seed"):
    rc = labkit_main(
        ["capture", "scan", "--port", "sim", "--source", "virtual", "--bench", bench,
         "--voltages", volts, "--positions", positions, "--settle", "0", "--out", str(out)]
    )  # fmt: skip
    assert rc == 0


def test_cli_scan_on_the_galvo_bench_records_applied_volts_and_truth(tmp_path, capsys):
    out = tmp_path / "scan"
    _scan(out, "-5:5:3", "0:5:2")
    assert "scan complete: 6 frame(s)" in capsys.readouterr().out
    frames = read_scan(out)
    assert len(frames) == 6 and frames.images[0].shape == (480, 640)
    np.testing.assert_allclose(frames.positions, [0, 0, 0, 5, 5, 5])
    # the 12-bit DAC quantises: the applied volts are within half a step of the request
    assert np.all(np.abs(frames.volts - np.tile([-5.0, 0.0, 5.0], 2)) <= 20 / 4095 / 2 + 1e-9)
    truth = frames.manifest["truth"]["galvo_bench"]
    assert truth["bench"] == "seed" and truth["volts_per_deg"] == pytest.approx(0.958)
    with pytest.raises(ValueError, match="no galvo scan"):
        from labkit.capture.session import CaptureSession

        CaptureSession(tmp_path / "other", meta={"kind": "board-capture"})
        read_scan(tmp_path / "other")


@pytest.mark.slow
def test_the_seed_protocol_through_the_simulated_galvo_recovers_a():
    """36 frames over the pty -> stripe centres -> calibration: a within 0.5 % of the truth."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "scan"
        _scan(out, "-5:5:6", "0:25:6")
        frames = read_scan(out)
    truth = frames.manifest["truth"]["galvo_bench"]
    cam_t = truth["camera"]
    camera = PinholeCamera.from_K(cam_t["K"], cam_t["dist_coeffs"], tuple(cam_t["image_size"]))
    T_cam_world = RigidTransform.from_matrix(truth["T_cam_world"])
    px = [stripe_centres(im, background=100.0, half_window=5) for im in frames.images]
    cal = calibrate_galvo_scanner(camera, px, frames.volts, frames.positions, T_cam_world)
    assert abs(cal.volts_per_deg / truth["volts_per_deg"] - 1) < 0.005
    assert cal.volts_per_deg < truth["ideal_volts_per_deg"]
    T = RigidTransform.from_matrix(truth["T_world_galvo"])
    assert np.linalg.norm(cal.origin - T.t) < 1.0
