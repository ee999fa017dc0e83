from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import pytest

from labkit import doctor
from labkit.cli import main
from labkit.doctor import Check


def _args(**kw):
    parser = argparse.ArgumentParser()
    doctor.add_arguments(parser)
    argv = [f"--{k.replace('_', '-')}" for k, v in kw.items() if v is True]
    return parser.parse_args(argv)


def test_run_python_times_out_and_kills_everything(tmp_path):
    pidfile = tmp_path / "pid"
    code = (
        "import subprocess, sys, time\n"
        "p = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])\n"
        f"open({str(pidfile)!r}, 'w').write(str(p.pid))\n"
        "time.sleep(60)\n"
    )
    t0 = time.perf_counter()
    res, err, secs = doctor._run_python(code, [], timeout=2.0)
    assert time.perf_counter() - t0 < 8
    assert res is None and "timed out after 2 s" in err
    grandchild = int(pidfile.read_text())
    deadline = time.time() + 5
    while time.time() < deadline:  # killed with its process group (may linger as a zombie)
        try:
            os.kill(grandchild, 0)
            with open(f"/proc/{grandchild}/stat") as fh:
                if fh.read().split(") ")[1].startswith("Z"):
                    break
        except (ProcessLookupError, FileNotFoundError):
            break
        time.sleep(0.1)
    else:
        pytest.fail("the probe's child survived the timeout")


def test_run_python_reports_errors():
    res, err, _ = doctor._run_python("raise SystemExit('boom')", [], timeout=20)
    assert res is None and "boom" in err


def test_missing_package_is_a_problem_with_a_fix(monkeypatch):
    monkeypatch.setattr(
        doctor,
        "PACKAGES",
        (("json", ("json-not-a-dist",), True), ("labkit_no_such_module", ("no-such-dist",), True)),
    )
    ok, missing = doctor.check_packages(timeout=30)
    assert ok.status == "ok"
    assert missing.status == "fail" and "cannot import" in missing.detail
    assert missing.fix == "pip install 'no-such-dist'"


def test_kernel_probe_timeout_is_a_failure(monkeypatch):
    monkeypatch.setattr(doctor, "_KERNEL_PROBE", "import time; time.sleep(60)")
    t0 = time.perf_counter()
    check = doctor.check_kernel(timeout=1.0)
    assert time.perf_counter() - t0 < 6
    assert check.status == "fail" and "timed out" in check.detail and "ipykernel" in check.fix


def test_quick_checks():
    assert doctor.check_python().status == "ok"
    assert doctor.check_data().status == "ok"
    serial = doctor.check_serial()
    assert serial.status in {"ok", "info", "warn"} and serial.name == "serial ports"
    assert "n/a" not in serial.detail


def test_sandbox_probe_reports(monkeypatch):
    check = doctor.check_sandbox()
    assert check.status in {"ok", "warn"} and check.name == "grading sandbox"
    sandbox = pytest.importorskip("labkit.grading.sandbox")
    failing = sandbox.SandboxStatus(False, "user namespaces are disabled", "long text")
    monkeypatch.setattr(sandbox, "probe", lambda: failing)
    check = doctor.check_sandbox()
    assert check.status == "warn" and "user namespaces are disabled" in check.detail
    assert "sysctl" in check.fix and "\n" not in check.fix


def test_exit_code_and_json(monkeypatch, capsys):
    checks = [
        Check("python", "ok", "3.x"),
        Check("serial ports", "warn", "none", "plug it in"),
        Check("opencv", "fail", "cannot import cv2", "pip install 'opencv-python-headless'"),
    ]
    monkeypatch.setattr(doctor, "collect", lambda **kw: checks)
    assert doctor.run(_args(no_kernel=True)) == 1
    out = capsys.readouterr().out
    assert "[FAIL] opencv" in out and "pip install 'opencv-python-headless'" in out
    assert "1 problem(s) found" in out
    assert doctor.run(_args(json=True)) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is False
    assert [c["status"] for c in report["checks"]] == ["ok", "warn", "fail"]
    monkeypatch.setattr(doctor, "collect", lambda **kw: checks[:2])
    assert doctor.run(_args()) == 0  # warnings do not fail
    out = capsys.readouterr().out
    assert "All good" not in out and "1 warning above (serial ports)" in out  # issue 19
    info = [Check("python", "ok", "3.x"), Check("cameras", "info", "none found: fine")]
    monkeypatch.setattr(doctor, "collect", lambda **kw: info)
    assert doctor.run(_args()) == 0
    out = capsys.readouterr().out
    assert "All good" in out and "To fix" not in out and "[ -- ] cameras" in out


def test_optional_hardware_is_explained_not_warned():
    assert doctor._serial_check([]).status == "info"
    legacy = doctor._serial_check([{"device": "/dev/ttyS0", "description": "n/a"}])
    assert legacy.status == "info" and "built-in serial port" in legacy.detail
    usb = doctor._serial_check(
        [
            {"device": "/dev/ttyS0", "description": "n/a"},
            {"device": "/dev/ttyUSB0", "description": "CP2102 USB to UART"},
        ]
    )
    assert usb.status == "ok" and "(n/a)" not in usb.detail and "CP2102" in usb.detail
    cams = doctor.check_cameras()
    assert cams.status in {"ok", "info"} and not cams.fix


def test_cli_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["doctor", "--help"])
    assert exc.value.code == 0
    assert "--no-kernel" in capsys.readouterr().out


@pytest.mark.slow
def test_doctor_end_to_end():
    """The real thing: versions, a real kernel running 1+1, serial ports, sandbox."""
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "labkit.cli", "doctor", "--json"],
        capture_output=True,
        text=True,
        timeout=180,
    )
    report = json.loads(proc.stdout)
    by_name = {c["name"]: c for c in report["checks"]}
    assert proc.returncode == (0 if report["ok"] else 1)
    for name in (
        "numpy",
        "scipy",
        "opencv",
        "astropy",
        "jupyterlab",
        "ipywidgets",
        "nbclient",
        "pyserial",
        "jupyter kernel",
        "serial ports",
        "grading sandbox",
    ):
        assert name in by_name, name
    assert by_name["jupyter kernel"]["status"] == "ok", by_name["jupyter kernel"]
    assert "1+1 = 2" in by_name["jupyter kernel"]["detail"]
    assert time.perf_counter() - t0 < 120
