"""Capture sessions on disk, galvo scans on the virtual bench (real pty), interrupt, resume."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from labkit.capture import (
    CameraError,
    CaptureSession,
    GalvoController,
    GalvoError,
    LaserPlaneModel,
    VirtualScanner,
    parse_range,
    scan,
)
from labkit.capture import session as session_mod
from labkit.cli import main as labkit_main
from labkit.geometry import RigidTransform

VOLTS = [-10.0, -4.0, 2.0, 8.0]
POS = [0.0, 20.0]


@pytest.fixture
def bench():
    with VirtualScanner(image_size=(160, 120), supersample=1) as b:
        yield b


@pytest.fixture
def galvo(bench):
    with GalvoController(bench.port, timeout_s=0.5) as g:
        yield g


def _manifest(out):
    return json.loads((out / "manifest.json").read_text())


# -- sessions -------------------------------------------------------------------------------
def test_session_round_trip_and_manifest(tmp_path):
    out = tmp_path / "s"
    s = CaptureSession(out, camera={"kind": "test", "model": {"fx": 500.0}}, meta={"note": "hi"})
    rng = np.random.default_rng(0)
    imgs = [
        rng.integers(0, 256, (10, 12), dtype=np.uint8),
        rng.integers(0, 256, (10, 12, 3), dtype=np.uint8),
    ]
    for i, im in enumerate(imgs):
        pts = np.arange(60.0).reshape(20, 3)
        s.add(im, voltage=float(i), truth={"angle": np.float64(1.5), "pts": pts})
    m = _manifest(out)
    assert m["format"] == "labkit-capture/1" and m["note"] == "hi"
    assert m["camera"]["model"]["fx"] == 500.0
    assert set(m["software"]) >= {"labkit", "numpy", "opencv", "pyserial", "python"}
    assert [f["index"] for f in m["frames"]] == [0, 1]
    assert m["frames"][0]["time_unix"] <= m["frames"][1]["time_unix"]
    assert m["frames"][1]["truth"] == {"angle": 1.5}  # big arrays go to the .npz
    again = CaptureSession.open(out)
    assert again.resumed and len(again) == 2
    for i, im in enumerate(imgs):
        np.testing.assert_array_equal(again.read_frame(i), im)
        np.testing.assert_array_equal(again.read_truth(i)["pts"], np.arange(60.0).reshape(20, 3))
    rec = m["frames"][0]
    assert hashlib.sha256((out / rec["file"]).read_bytes()).hexdigest() == rec["sha256"]


def test_session_refuses_or_rejects(tmp_path):
    CaptureSession(tmp_path)
    with pytest.raises(FileExistsError, match="already holds"):
        CaptureSession(tmp_path, resume=False)
    with pytest.raises(FileNotFoundError, match="no capture session"):
        CaptureSession.open(tmp_path / "nope")
    s = CaptureSession.open(tmp_path)
    with pytest.raises(ValueError, match="image array"):
        s.add(np.zeros(5))
    with pytest.raises(ValueError, match="managed"):
        s.update(frames=[])
    (tmp_path / "manifest.json").write_text('{"format": "other"}')
    with pytest.raises(ValueError, match="not a labkit-capture/1"):
        CaptureSession.open(tmp_path)


def test_crash_while_writing_manifest_keeps_previous_state(tmp_path, monkeypatch):
    s = CaptureSession(tmp_path)
    s.add(np.zeros((4, 4), np.uint8))
    before = (tmp_path / "manifest.json").read_bytes()
    real_replace = session_mod.os.replace

    def dying_replace(src, dst):
        if str(dst).endswith("manifest.json"):
            raise KeyboardInterrupt("power cut")
        return real_replace(src, dst)

    monkeypatch.setattr(session_mod.os, "replace", dying_replace)
    with pytest.raises(KeyboardInterrupt):
        s.add(np.ones((4, 4), np.uint8))
    monkeypatch.undo()
    assert (tmp_path / "manifest.json").read_bytes() == before  # never half-written
    assert not list(tmp_path.glob(".*.tmp")) and not list((tmp_path / "frames").glob(".*.tmp"))
    again = CaptureSession.open(tmp_path)
    assert len(again) == 1 and again.dropped == []
    rec = again.add(np.full((4, 4), 7, np.uint8))  # the orphan PNG is simply overwritten
    assert rec["index"] == 1 and again.read_frame(1)[0, 0] == 7


def test_damaged_or_missing_frames_are_dropped_on_resume(tmp_path):
    s = CaptureSession(tmp_path)
    for v in range(3):
        s.add(np.full((4, 4), v, np.uint8), voltage=v)
    (tmp_path / "frames" / "frame_00001.png").unlink()
    (tmp_path / "frames" / "frame_00002.png").write_bytes(b"truncated")
    again = CaptureSession.open(tmp_path)
    assert [r["voltage"] for r in again] == [0]
    assert {d["problem"] for d in again.dropped} == {"missing", "checksum mismatch"}
    assert len(_manifest(tmp_path)["frames"]) == 1


# -- the laser-plane model -----------------------------------------------------------------
def test_laser_plane_model_rotates_linearly_about_the_shaft():
    T = RigidTransform.from_rvec_tvec([0.1, -0.3, 0.05], [120.0, 5.0, 10.0])
    m = LaserPlaneModel(T, volts_per_deg=0.958, u0=0.5)
    shaft = T.R[:, 1]
    for v in [-10, 0.5, 3, 10]:
        n, d = m.plane_cam(v)
        assert abs(np.linalg.norm(n) - 1) < 1e-15
        assert abs(n @ shaft) < 1e-15  # the shaft lies in every plane
        assert abs(n @ T.t - d) < 1e-12  # so does O_G
        n0, _ = m.plane_cam(0.5)
        angle = np.degrees(np.arccos(np.clip(n @ n0, -1, 1)))
        assert angle == pytest.approx(abs(v - 0.5) / 0.958, abs=1e-9)
    with pytest.raises(ValueError, match="volts_per_deg"):
        LaserPlaneModel(T, volts_per_deg=0.0)


def test_stripe_image_matches_ground_truth(bench, galvo):
    galvo.set_voltage(3.0)
    img = bench.camera.read().astype(float)
    t = bench.camera.last_truth
    assert t["volts"] == pytest.approx(3.0, abs=20 / 4095)
    assert t["angle_deg"] == pytest.approx(t["volts"] / 0.958)
    pts = t["stripe_points_cam"]
    n = np.array(t["plane_cam"][:3])
    np.testing.assert_allclose(pts @ n, t["plane_cam"][3], atol=1e-9)  # on the laser plane
    T = np.array(t["T_cam_target"])
    np.testing.assert_allclose((pts - T[:3, 3]) @ T[:3, 2], 0, atol=1e-9)  # on the target
    # the brightest pixel of each image row lies on the projected true stripe
    px = t["stripe_px"]
    checked = 0
    for v in range(int(px[:, 1].min()) + 3, int(px[:, 1].max()) - 3, 7):
        u_true = (
            np.interp(v, px[:, 1], px[:, 0])
            if px[0, 1] < px[-1, 1]
            else np.interp(v, px[::-1, 1], px[::-1, 0])
        )
        assert abs(int(np.argmax(img[v])) - u_true) <= 1.0
        checked += 1
    assert checked >= 5


# -- scans ---------------------------------------------------------------------------------
def test_scan_grid_with_stage(bench, galvo, tmp_path):
    out = tmp_path / "scan"
    session = scan(
        galvo,
        bench.camera,
        VOLTS,
        settle_s=0.0,
        out=out,
        stage=bench.stage,
        positions=POS,
        meta={"truth": bench.truth()},
    )
    m = _manifest(out)
    assert m["complete"] and len(m["frames"]) == len(VOLTS) * len(POS) == len(session)
    assert m["plan"]["voltages"] == VOLTS and m["plan"]["positions"] == POS
    assert m["galvo"]["identity"]["vendor"] == "labkit-galvo" and m["galvo"]["range"] == [-10, 10]
    assert m["camera"]["model"]["type"] == "PinholeCamera"
    assert m["truth"]["laser"]["volts_per_deg"] == 0.958
    pairs = [(f["position"], f["voltage"]) for f in m["frames"]]
    assert pairs == [(p, v) for p in POS for v in VOLTS]
    for f in m["frames"]:
        assert f["voltage_applied"] == pytest.approx(f["voltage"], abs=20 / 4095)
        assert f["voltage_readback"] == pytest.approx(f["voltage_applied"], abs=1e-4)
        assert f["truth"]["volts"] == pytest.approx(f["voltage_applied"], abs=1e-4)
        assert f["truth"]["position"] == f["position"]
    assert bench.stage.moves == POS


def test_scan_refuses_out_of_range_before_moving(bench, galvo, tmp_path):
    n = len(bench.galvo.received)
    with pytest.raises(ValueError, match="outside the galvo's range.*nothing was moved"):
        scan(galvo, bench.camera, [0, 5, 12], settle_s=0, out=tmp_path / "x")
    assert [r for r in bench.galvo.received[n:] if not r.startswith(b"RANGE?")] == []
    assert not (tmp_path / "x").exists()
    with pytest.raises(ValueError, match="together"):
        scan(galvo, bench.camera, [0], settle_s=0, out=tmp_path / "y", stage=bench.stage)
    with pytest.raises(ValueError, match="settle_s"):
        scan(galvo, bench.camera, [0], settle_s=-1, out=tmp_path / "y")


def test_interrupted_scan_resumes_without_losing_anything(bench, galvo, tmp_path):
    out = tmp_path / "scan"
    bench.camera.fail_after = 3  # the camera "is unplugged" after 3 frames
    with pytest.raises(CameraError, match="after 3 frame") as info:
        scan(galvo, bench.camera, VOLTS, settle_s=0.0, out=out, stage=bench.stage, positions=POS)
    assert "3 frame(s) are safely on disk" in " ".join(getattr(info.value, "__notes__", []))
    m = _manifest(out)
    assert not m["complete"] and len(m["frames"]) == 3
    kept = {f["file"]: f["sha256"] for f in m["frames"]}
    # a fresh camera (replugged) and the same call: only the missing frames are captured
    bench.camera.fail_after = None
    bench.camera.frame_index = -1
    session = scan(
        galvo, bench.camera, VOLTS, settle_s=0.0, out=out, stage=bench.stage, positions=POS
    )
    m = _manifest(out)
    assert m["complete"] and len(session) == 8 and len(m["resumed_at"]) == 1
    for f in m["frames"]:
        if f["file"] in kept:
            assert f["sha256"] == kept[f["file"]]
        data = (out / f["file"]).read_bytes()
        assert hashlib.sha256(data).hexdigest() == f["sha256"]
    pairs = sorted((f["position_index"], f["voltage_index"]) for f in m["frames"])
    assert pairs == [(p, v) for p in range(2) for v in range(4)]  # each exactly once
    assert [f["index"] for f in m["frames"]] == list(range(8))
    # resuming a finished scan captures nothing new
    again = scan(
        galvo, bench.camera, VOLTS, settle_s=0.0, out=out, stage=bench.stage, positions=POS
    )
    assert len(again) == 8


def test_galvo_vanishing_mid_scan_keeps_frames(bench, galvo, tmp_path):
    out = tmp_path / "scan"

    def progress(rec):
        if rec["index"] == 1:
            bench.galvo.disconnect()

    with pytest.raises(GalvoError, match="vanished|no reply"):
        scan(galvo, bench.camera, VOLTS, settle_s=0.0, out=out, progress=progress)
    assert len(CaptureSession.open(out)) == 2


def test_ctrl_c_mid_scan_keeps_frames_and_plan_must_match(bench, galvo, tmp_path):
    out = tmp_path / "scan"

    def progress(rec):
        if rec["index"] == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        scan(galvo, bench.camera, VOLTS, settle_s=0.0, out=out, progress=progress)
    assert len(CaptureSession.open(out)) == 3
    with pytest.raises(ValueError, match="different plan"):
        scan(galvo, bench.camera, VOLTS[:2], settle_s=0.0, out=out)


def test_parse_range():
    assert parse_range("-10:10:21")[::10] == [-10.0, 0.0, 10.0]
    assert parse_range("1") == [1.0]
    for bad in ["1:2", "a:b:c", "0:1:0", "x,y"]:
        with pytest.raises(ValueError):
            parse_range(bad)


# -- the command line ----------------------------------------------------------------------
def test_cli_scan_on_the_virtual_bench(tmp_path, capsys):
    out = tmp_path / "cli"
    rc = labkit_main(
        [
            "capture",
            "scan",
            "--port",
            "sim",
            "--source",
            "virtual",
            "--voltages",
            "-10:10:3",
            "--out",
            str(out),
            "--settle",
            "0",
            "--width",
            "160",
        ]
    )
    assert rc == 0
    assert "scan complete: 3 frame(s)" in capsys.readouterr().out
    m = _manifest(out)
    assert [f["voltage"] for f in m["frames"]] == [-10.0, 0.0, 10.0]
    assert "laser" in m["truth"] and m["camera"]["size"] == [160, 120]


def test_cli_scan_reports_a_missing_port(tmp_path, capsys):
    rc = labkit_main(
        [
            "capture",
            "scan",
            "--port",
            "/dev/labkit-no-such-port",
            "--source",
            "virtual",
            "--voltages",
            "0,1",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert rc == 1
    assert "cannot open galvo port" in capsys.readouterr().err
