"""``labkit doctor``: check that this machine can run the labs, and say how to fix it.

Prints the versions that matter, whether a Jupyter kernel starts (and how long it takes),
the serial ports found, whether the grading sandbox works, and every problem with a
one-line fix. It never hangs: every probe runs with a time limit (the import and kernel
probes in a child process that is killed, with everything it started, on timeout).

Exit status 0 if nothing is wrong, 1 if there is a problem. Warnings (for example no
sandbox on a student's laptop) do not fail the check, but the report never ends in "All
good." after one. Optional hardware that is absent (no camera, no galvo serial port) is
information, not a warning: the labs need none. ``--json`` prints the same report as JSON.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import platform
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["Check", "add_arguments", "run", "collect"]

#: (import name, distribution name(s), required?) of the packages the labs use.
PACKAGES: tuple[tuple[str, tuple[str, ...], bool], ...] = (
    ("numpy", ("numpy",), True),
    ("scipy", ("scipy",), True),
    (
        "cv2",
        (
            "opencv-python-headless",
            "opencv-python",
            "opencv-contrib-python",
            "opencv-contrib-python-headless",
        ),
        True,
    ),
    ("matplotlib", ("matplotlib",), True),
    ("astropy", ("astropy",), True),
    ("jupyterlab", ("jupyterlab",), True),
    ("ipywidgets", ("ipywidgets",), True),
    ("ipykernel", ("ipykernel",), True),
    ("nbformat", ("nbformat",), True),
    ("nbclient", ("nbclient",), True),
    ("jupyter_client", ("jupyter_client",), True),
    ("serial", ("pyserial",), True),
)

_IMPORT_PROBE = r"""
import importlib, json, sys, time
out = {}
for name in sys.argv[1:]:
    t = time.perf_counter()
    try:
        m = importlib.import_module(name)
        out[name] = {"ok": True, "version": str(getattr(m, "__version__", "") or ""),
                     "seconds": time.perf_counter() - t}
    except Exception as exc:  # report, never raise
        out[name] = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
print(json.dumps(out))
"""

_KERNEL_PROBE = r"""
import json, sys, time
t0 = time.perf_counter()
from jupyter_client.manager import start_new_kernel
timeout = float(sys.argv[1])
km, kc = start_new_kernel(kernel_name="python3", startup_timeout=timeout)
try:
    started = time.perf_counter() - t0
    results = []
    def hook(msg):
        if msg["msg_type"] == "execute_result":
            results.append(msg["content"]["data"].get("text/plain"))
    reply = kc.execute_interactive("1+1", timeout=timeout, output_hook=hook)
    status = reply["content"]["status"]
    print(json.dumps({"ok": status == "ok" and results == ["2"], "result": results,
                      "status": status, "start_s": started,
                      "total_s": time.perf_counter() - t0}))
finally:
    kc.stop_channels()
    km.shutdown_kernel(now=True)
"""

_SERIAL_PROBE = r"""
import json
from serial.tools import list_ports
print(json.dumps([{"device": p.device, "description": p.description or ""}
                  for p in sorted(list_ports.comports(), key=lambda p: p.device)]))
"""


@dataclass(frozen=True)
class Check:
    """One line of the report.

    ``status`` is ``"ok"``, ``"info"`` (optional hardware absent: nothing to do), ``"warn"``
    (worth knowing, not fatal) or ``"fail"``.
    """

    name: str
    status: str
    detail: str
    fix: str = ""
    seconds: float = 0.0


def _run_python(code: str, args: list[str], timeout: float) -> tuple[Any, str, float]:
    """Run ``code`` in a child Python; returns (parsed JSON stdout or None, error, seconds).

    The child gets its own session, so on timeout it is killed with everything it started
    (a Jupyter kernel, say).
    """
    t0 = time.perf_counter()
    try:
        proc = subprocess.Popen(
            [sys.executable, "-c", code, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
    except OSError as exc:
        return None, f"could not start Python: {exc}", time.perf_counter() - t0
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        _kill_group(proc)
        _drain(proc)
        return None, f"timed out after {timeout:g} s", time.perf_counter() - t0
    _kill_group(proc)  # leftovers (e.g. a kernel that outlived the probe)
    elapsed = time.perf_counter() - t0
    lines = [ln for ln in out.strip().splitlines() if ln.strip()]
    if proc.returncode != 0 or not lines:
        tail = (err or out).strip().splitlines()
        return None, (tail[-1] if tail else f"exit status {proc.returncode}"), elapsed
    try:
        return json.loads(lines[-1]), "", elapsed
    except json.JSONDecodeError:
        return None, f"unexpected output: {lines[-1][:200]}", elapsed


def _drain(proc: subprocess.Popen) -> None:
    """Collect what a killed child left in its pipes and close them."""
    try:
        proc.communicate(timeout=5)
    except (subprocess.TimeoutExpired, ValueError, OSError):  # pragma: no cover
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError, OSError):
        pass
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:  # pragma: no cover - a zombie we cannot reap
        pass


def _dist_version(dists: tuple[str, ...]) -> str:
    from importlib import metadata

    for d in dists:
        try:
            return metadata.version(d)
        except metadata.PackageNotFoundError:
            continue
    return ""


def check_python() -> Check:
    v = sys.version_info
    detail = f"{platform.python_version()} ({sys.executable})"
    if v < (3, 10):
        return Check(
            "python", "fail", detail, "labkit needs Python >= 3.10: install a newer Python"
        )
    return Check("python", "ok", detail)


def check_packages(timeout: float = 60.0) -> list[Check]:
    """Import every package in a child process (a broken binary wheel shows up here)."""
    names = [p[0] for p in PACKAGES]
    res, err, secs = _run_python(_IMPORT_PROBE, names, timeout)
    checks = []
    for name, dists, required in PACKAGES:
        label = dists[0] if name != "cv2" else "opencv"
        dist_v = _dist_version(dists)
        if res is None:
            checks.append(
                Check(
                    label,
                    "fail",
                    f"import probe failed: {err}",
                    "reinstall: pip install --force-reinstall labkit",
                    secs,
                )
            )
            continue
        info = res.get(name, {})
        if info.get("ok"):
            version = info.get("version") or dist_v or "?"
            detail = version
            if name == "cv2" and version.split(".")[0] not in ("4", "5"):
                checks.append(
                    Check(
                        label,
                        "warn",
                        f"{version}: labkit is tested with OpenCV 4 and 5",
                        "pip install 'opencv-python-headless>=4.8'",
                    )
                )
                continue
            checks.append(Check(label, "ok", detail, "", float(info.get("seconds", 0.0))))
        else:
            pip_name = dists[0]
            checks.append(
                Check(
                    label,
                    "fail" if required else "warn",
                    f"cannot import {name}: {info.get('error', 'unknown error')}",
                    f"pip install '{pip_name}'",
                )
            )
    return checks


def check_data() -> Check:
    try:
        from labkit.data import list_datasets

        sets = list_datasets()
    except Exception as exc:  # report, never raise
        return Check("data", "fail", f"cannot list data sets: {exc}", "reinstall labkit")
    missing = {"opencv_stereo_chessboard", "bsc5"} - set(sets)
    if missing:
        return Check(
            "data",
            "fail",
            f"missing data sets: {', '.join(sorted(missing))}",
            "reinstall labkit (pip install --force-reinstall labkit) or use a full clone",
        )
    return Check("data", "ok", ", ".join(sets))


def check_kernel(timeout: float = 20.0) -> Check:
    """Start a Jupyter kernel, run ``1+1``, shut it down; all within ``timeout`` seconds."""
    res, err, secs = _run_python(_KERNEL_PROBE, [str(max(timeout - 2.0, 1.0))], timeout)
    fix = (
        "pip install ipykernel jupyter_client && python -m ipykernel install --user --name python3"
    )
    if res is None:
        return Check("jupyter kernel", "fail", f"kernel did not start: {err}", fix, secs)
    if not res.get("ok"):
        got = f"{res.get('result')} ({res.get('status')})"
        return Check("jupyter kernel", "fail", f"kernel started but 1+1 gave {got}", fix, secs)
    detail = f"starts in {res['start_s']:.1f} s, 1+1 = 2 (total {res['total_s']:.1f} s)"
    return Check("jupyter kernel", "ok", detail, "", secs)


def check_serial(timeout: float = 10.0) -> Check:
    res, err, secs = _run_python(_SERIAL_PROBE, [], timeout)
    if res is None:
        return Check(
            "serial ports",
            "warn",
            f"could not list ports: {err}",
            "pip install pyserial (only needed for the galvo hardware)",
            secs,
        )
    return _serial_check(res, secs)


_USB_SERIAL = ("/dev/ttyUSB", "/dev/ttyACM", "/dev/cu.", "/dev/tty.usb", "COM")


def _describe_port(device: str, description: str) -> str:
    """``/dev/ttyS0 (a built-in serial port, ...)`` instead of pyserial's ``(n/a)``."""
    if description and description.lower() != "n/a":
        return f"{device} ({description})"
    if device.startswith("/dev/ttyS"):
        return f"{device} (a built-in serial port of the computer, not a USB device)"
    return f"{device} (no description from the system)"


def _serial_check(ports: list[dict[str, str]], secs: float = 0.0) -> Check:
    """Turn the list of ports into a check line that a student can read.

    Examples
    --------
    >>> _serial_check([{"device": "/dev/ttyS0", "description": "n/a"}]).detail
    'no USB serial device (only the galvo hardware needs one); /dev/ttyS0 is a built-in serial port of the computer, not the galvo'
    >>> _serial_check([]).status
    'info'
    """  # noqa: E501
    if not ports:
        return Check(
            "serial ports",
            "info",
            "none found: fine, only the galvo hardware needs one (plug it in for "
            "`labkit capture galvo`)",
            "",
            secs,
        )
    usb = [p for p in ports if p["device"].startswith(_USB_SERIAL)]
    if not usb:
        builtin = ", ".join(p["device"] for p in ports)
        what = "is a built-in serial port" if len(ports) == 1 else "are built-in serial ports"
        return Check(
            "serial ports",
            "info",
            "no USB serial device (only the galvo hardware needs one); "
            f"{builtin} {what} of the computer, not the galvo",
            "",
            secs,
        )
    listed = ", ".join(_describe_port(p["device"], p.get("description", "")) for p in ports)
    return Check("serial ports", "ok", listed, "", secs)


def check_cameras() -> Check:
    """Video devices this machine exposes (Linux ``/dev/video*``), without opening any.

    Opening a camera can block for seconds, so the doctor only lists the device nodes;
    ``labkit capture camera --source N`` opens one with a timeout.
    """
    t0 = time.perf_counter()
    if not sys.platform.startswith("linux"):
        return Check(
            "cameras",
            "ok",
            "not listed on this platform; try `labkit capture camera --source 0`",
            "",
            time.perf_counter() - t0,
        )
    devices = sorted(glob.glob("/dev/video*"))
    if not devices:
        return Check(
            "cameras",
            "info",
            "none found: fine, the labs use virtual cameras (a real one is only for "
            "`labkit capture camera`)",
            "",
            time.perf_counter() - t0,
        )
    return Check("cameras", "ok", ", ".join(devices), "", time.perf_counter() - t0)


_SANDBOX_FIX = (
    "allow unprivileged user namespaces: sudo sysctl "
    "kernel.apparmor_restrict_unprivileged_userns=0 (Ubuntu >= 23.10) or "
    "kernel.unprivileged_userns_clone=1 (Debian), or grade on Gradescope"
)


def check_sandbox(timeout: float = 10.0) -> Check:
    """Whether the grading sandbox works here with every guarantee it promises.

    Only instructors grading submissions need it, so a failure is a warning; the
    per-guarantee lines come from :func:`check_sandbox_features`.
    """
    t0 = time.perf_counter()
    try:
        from labkit.grading.sandbox import probe

        status = probe()
    except Exception as exc:  # noqa: BLE001 - the report never raises
        return Check(
            "grading sandbox",
            "warn",
            f"could not probe the sandbox: {type(exc).__name__}: {exc} (only needed for "
            "`labkit grade`)",
            _SANDBOX_FIX,
            time.perf_counter() - t0,
        )
    if status.ok:
        held = [f for f in status.features if f.ok]
        return Check(
            "grading sandbox",
            "ok",
            f"every promised guarantee holds ({len(held)} of {len(status.features)} features; "
            "see the sandbox lines)",
            "",
            time.perf_counter() - t0,
        )
    fix = " ".join(str(status.fix).split()) or _SANDBOX_FIX
    if "sysctl" not in fix:
        fix += f" (or: {_SANDBOX_FIX})"
    return Check(
        "grading sandbox",
        "warn",
        f"{status.reason} (only needed for `labkit grade`, which refuses without it)",
        fix,
        time.perf_counter() - t0,
    )


def check_sandbox_features() -> list[Check]:
    """One line per sandbox feature: namespaces, uid mapping, cgroups, read-only proc, ..."""
    try:
        from labkit.grading.sandbox import probe

        status = probe()
    except Exception:  # noqa: BLE001 - reported by check_sandbox
        return []
    out = []
    for f in status.features:
        kind = "required" if f.required else "optional"
        out.append(
            Check(
                f"sandbox: {f.name}",
                "ok" if f.ok else "warn",
                f"{f.detail} ({kind})",
                f.fix if not f.ok else "",
            )
        )
    return out


def collect(
    *, kernel: bool = True, sandbox: bool = True, kernel_timeout: float = 20.0
) -> list[Check]:
    """Run every probe and return the checks in report order."""
    checks = [check_python(), *check_packages()]
    try:
        from labkit import __version__

        checks.insert(0, Check("labkit", "ok", __version__))
    except Exception as exc:  # pragma: no cover - labkit itself broken
        checks.insert(0, Check("labkit", "fail", str(exc), "pip install -e . in the clone"))
    checks.append(check_data())
    if kernel:
        checks.append(check_kernel(kernel_timeout))
    checks.append(check_serial())
    checks.append(check_cameras())
    if sandbox:
        checks.append(check_sandbox())
        checks += check_sandbox_features()
    return checks


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``labkit doctor``."""
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument(
        "--no-kernel",
        action="store_true",
        help="skip starting a Jupyter kernel (the slowest probe)",
    )
    parser.add_argument("--no-sandbox", action="store_true", help="skip the grading-sandbox probe")
    parser.add_argument(
        "--kernel-timeout",
        type=float,
        default=20.0,
        metavar="SECONDS",
        help="time limit for the kernel probe (default 20)",
    )


_MARK = {"ok": "ok  ", "info": " -- ", "warn": "warn", "fail": "FAIL"}


def run(args: argparse.Namespace) -> int:
    """Run ``labkit doctor``; 0 if no check failed, 1 otherwise."""
    checks = collect(
        kernel=not args.no_kernel, sandbox=not args.no_sandbox, kernel_timeout=args.kernel_timeout
    )
    failed = [c for c in checks if c.status == "fail"]
    if args.json:
        print(
            json.dumps(
                {
                    "ok": not failed,
                    "platform": platform.platform(),
                    "checks": [asdict(c) for c in checks],
                },
                indent=2,
            )
        )
        return 1 if failed else 0
    width = max(len(c.name) for c in checks)
    print(f"labkit doctor on {platform.platform()}")
    for c in checks:
        print(f"  [{_MARK.get(c.status, c.status)}] {c.name:<{width}}  {c.detail}")
    problems = [c for c in checks if c.status in ("warn", "fail") and c.fix]
    if problems:
        print("\nTo fix:")
        for c in problems:
            print(f"  - {c.name}: {c.fix}")
    print("\n" + summary_line(checks))
    return 1 if failed else 0


def summary_line(checks: list[Check]) -> str:
    """Return the report's last line: "All good." only when nothing failed or warned.

    Examples
    --------
    >>> summary_line([Check("python", "ok", "3.12"), Check("cameras", "info", "none found")])
    'All good: the labs will run on this machine.'
    >>> summary_line([Check("grading sandbox", "warn", "no namespaces", "sysctl ...")])
    'No problem for the labs; 1 warning above (grading sandbox) is worth a look.'
    """
    failed = [c.name for c in checks if c.status == "fail"]
    warned = [c.name for c in checks if c.status == "warn"]
    if failed:
        return f'{len(failed)} problem(s) found ({", ".join(failed)}): see "To fix" above.'
    if warned:
        many = len(warned) > 1
        return (
            f"No problem for the labs; {len(warned)} warning{'s' if many else ''} above "
            f"({', '.join(warned)}) {'are' if many else 'is'} worth a look."
        )
    return "All good: the labs will run on this machine."
