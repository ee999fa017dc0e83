"""Benchmarks for ``labkit calibrate`` (issue 15): detection, fisheye accuracy, CLI wall time.

- ``calibrate_detection``: boards found by :func:`labkit.targets.detect_board` against
  ``cv2.findChessboardCorners`` (+ ``cornerSubPix``, flags of OpenCV's tutorial) and
  ``cv2.findChessboardCornersSB`` (no flags, and ``EXHAUSTIVE | ACCURACY``), on OpenCV's 26
  real images and on rendered pinhole and fisheye boards (one lens wider than 180 degrees);
  corner error against the rendered truth; and how often each accepts a 9x6 piece of a 13x12
  board (labkit refuses it).
- ``calibrate_fisheye``: Kannala-Brandt and equisolid calibrations of rendered fisheye
  boards against the truth (in sigmas) and against ``cv2.fisheye.calibrate`` (given a good
  guess) on the same corners; how often ``cv2.fisheye.calibrate`` fails from a rough guess;
  the 200-degree lens, which ``cv2.fisheye`` cannot represent.
- ``calibrate_cli_time``: wall time of the whole ``labkit calibrate`` command (a new Python
  process: imports, detection, calibration, warnings, file) against an equivalent plain
  OpenCV script (detection, ``calibrateCamera``, ``FileStorage``), alternated in the same run,
  with and without ``--report``; medians of the wall times, the CPU times of the processes
  (less sensitive to the machine's load) and the load average. The processes run with
  Python's bytecode cache (in a temporary ``PYTHONPYCACHEPREFIX``, after one warm-up run of
  each), as on a user's machine: an environment with ``PYTHONDONTWRITEBYTECODE`` would
  recompile labkit's ~60 modules at every start (``labkit_inherited_env_s``: labkit run in
  the benchmark's own environment, whatever it says about bytecode).
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from benchmarks import benchmark
from labkit.calib.fisheye import calibrate_fisheye
from labkit.data import dataset_path
from labkit.geometry import R_from_rvec, RigidTransform
from labkit.models import Equisolid, KannalaBrandt
from labkit.synthetic import make_board_poses, make_camera, make_chessboard, render_board_image
from labkit.targets import detect_board

CRIT = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)


def _board_facing(board, direction, distance, tilt_rvec):
    z = np.asarray(direction, float) / np.linalg.norm(direction)
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z]) @ R_from_rvec(tilt_rvec)
    return RigidTransform(R, z * distance - R @ board.mean(axis=0))


def _fisheye_poses(cam, board, n, max_theta_deg, rng, size, margin=8.0):
    """Boards centred on rays up to ``max_theta_deg`` off the axis, all inside the image."""
    w, h = size
    poses = []
    while len(poses) < n:
        th = np.radians(rng.uniform(0.0, max_theta_deg))
        ph = rng.uniform(0.0, 2 * np.pi)
        d = [np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)]
        axis = rng.normal(size=3) * [1.0, 1.0, 0.3]
        tilt = np.radians(rng.uniform(5.0, 40.0)) * axis / np.linalg.norm(axis)
        T = _board_facing(board, d, rng.uniform(250.0, 500.0), tilt)
        # the outer squares and a quiet zone must be inside the image too
        s = board[1, 0] - board[0, 0]
        lo, hi = board[:, :2].min(0) - 2 * s, board[:, :2].max(0) + 2 * s
        outline = np.array(
            [
                [x, y, 0.0]
                for x in np.linspace(lo[0], hi[0], 8)
                for y in np.linspace(lo[1], hi[1], 8)
            ]
        )
        q = cam.project(T.apply(outline), invalid="nan")
        if (
            np.all(np.isfinite(q))
            and q.min() >= margin
            and q[:, 0].max() <= w - 1 - margin
            and q[:, 1].max() <= h - 1 - margin
        ):
            poses.append(T)
    return poses


# ----------------------------------------------------------------------------- detection
def _detectors(img, size):
    """Corners (or None) from labkit and the OpenCV calls a user would write."""
    out = {}
    det = detect_board(img, size)
    out["labkit"] = det.corners if det.found else None
    ok, c = cv2.findChessboardCorners(
        img, size, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    )
    out["cv2_classic_subpix"] = (
        cv2.cornerSubPix(img, c, (11, 11), (-1, -1), CRIT).reshape(-1, 2) if ok else None
    )
    ok, c = cv2.findChessboardCornersSB(img, size)
    out["cv2_sb"] = c.reshape(-1, 2) if ok else None
    ok, c = cv2.findChessboardCornersSB(
        img, size, flags=cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
    )
    out["cv2_sb_exhaustive_accuracy"] = c.reshape(-1, 2) if ok else None
    return out


def _rms_to_truth(corners, truth):
    """RMS corner error, allowing the reversed order OpenCV may return."""
    a = np.sqrt(np.mean(np.sum((corners - truth) ** 2, axis=1)))
    b = np.sqrt(np.mean(np.sum((corners[::-1] - truth) ** 2, axis=1)))
    return float(min(a, b))


def _count(images, size, truths=None):
    found, err = {}, {}
    for k, img in enumerate(images):
        for name, c in _detectors(img, size).items():
            found[name] = found.get(name, 0) + (c is not None)
            if truths is not None and c is not None and len(c) == len(truths[k]):
                err.setdefault(name, []).append(_rms_to_truth(c, truths[k]))
    out = {f"found_{n}": f"{v}/{len(images)}" for n, v in found.items()}
    for n, e in err.items():
        out[f"corner_rms_px_{n}"] = float(np.sqrt(np.mean(np.square(e))))
    return out


@benchmark("calibrate_detection")
def _detection(quick: bool) -> dict:
    """Detection counts and corner error: labkit vs OpenCV's detectors as users call them."""
    out: dict = {}
    paths = sorted(dataset_path("opencv_stereo_chessboard").glob("*.jpg"))[: 6 if quick else None]
    real = [cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in paths]
    out.update({f"opencv_set_{k}": v for k, v in _count(real, (9, 6)).items()})
    board = make_chessboard((9, 6), 25.0)
    n = 4 if quick else 12
    pin = make_camera(np.random.default_rng(3), distortion="mild")
    poses = make_board_poses(np.random.default_rng(4), n, board_points=board, camera=pin)
    imgs, truths = zip(*(render_board_image(pin, T, (9, 6), 25.0) for T in poses), strict=True)
    out.update({f"pinhole_{k}": v for k, v in _count(imgs, (9, 6), truths).items()})
    for label, cam, th in [
        ("fisheye_kb", KannalaBrandt(300.0, 300.5, 641.0, 481.0, k=(-0.03, 0.004, -5e-4, 0.0)), 80),
        ("fisheye_equisolid_200deg", Equisolid(290.0, 642.0, 478.0), 100),
    ]:
        b = make_chessboard((9, 6), 30.0)
        poses = _fisheye_poses(cam, b, n, th, np.random.default_rng(5), (1280, 960))
        rendered = [render_board_image(cam, T, (9, 6), 30.0, image_size=(1280, 960)) for T in poses]
        imgs, truths = zip(*rendered, strict=True)
        out.update({f"{label}_{k}": v for k, v in _count(imgs, (9, 6), truths).items()})
    big = make_chessboard((13, 12), 20.0)
    poses = make_board_poses(
        np.random.default_rng(6), n, board_points=big, camera=pin, margin_px=20
    )
    imgs = [render_board_image(pin, T, (13, 12), 20.0)[0] for T in poses]
    wrong = _count(imgs, (9, 6))
    out.update({f"bigger_13x12_asked_9x6_{k}": v for k, v in wrong.items()})
    return out


# ----------------------------------------------------------------------------- fisheye
def _cv_fisheye(obj, views, size, K0, D0):
    flags = (
        cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC
        | cv2.fisheye.CALIB_FIX_SKEW
        | cv2.fisheye.CALIB_USE_INTRINSIC_GUESS
    )
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 300, 1e-12)
    t0 = time.perf_counter()
    rms, K, D, _, _ = cv2.fisheye.calibrate(
        [obj.reshape(-1, 1, 3)] * len(views),
        [q.reshape(-1, 1, 2) for q in views],
        size,
        K0.copy(),
        np.asarray(D0, dtype=np.float64).reshape(4, 1).copy(),
        flags=flags,
        criteria=crit,
    )
    return rms, np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2], *D.ravel()]), time.perf_counter() - t0


@benchmark("calibrate_fisheye")
def _fisheye(quick: bool) -> dict:
    """Fisheye calibration vs the truth (rendered boards) and vs cv2.fisheye.calibrate."""
    size = (1280, 960)
    board = make_chessboard((9, 6), 30.0)
    kb = KannalaBrandt(300.0, 300.5, 641.0, 481.0, k=(-0.03, 0.004, -0.0005, 0.0))
    es = Equisolid(290.0, 642.0, 478.0)
    out: dict = {}
    seeds = range(2 if quick else 5)
    z_kb, z_es, z_es_kb, rel, cv_ok, lab_t, cv_t, rough_fail = [], [], [], [], 0, [], [], 0
    z_kb_wide, wide_inc = [], 0.0
    for s in seeds:
        rng = np.random.default_rng(100 + s)
        # boards out to about 100 degrees off the axis: labkit only (cv2.fisheye uses atan)
        poses = _fisheye_poses(kb, board, 14, 80, rng, size)
        views = []
        for T in poses:
            det = detect_board(render_board_image(kb, T, (9, 6), 30.0, image_size=size)[0], (9, 6))
            if det.found:
                views.append(det.corners)
        cw = calibrate_fisheye(board, views, size, model="kb4")
        z_kb_wide.append((cw.params - kb.params) / np.array([cw.std[n] for n in cw.param_names]))
        wide_inc = max(wide_inc, cw.max_incidence_deg)
        # boards within 85 degrees of the axis, which cv2.fisheye can represent
        poses = _fisheye_poses(kb, board, 14, 50, rng, size)
        views = []
        for T in poses:
            det = detect_board(render_board_image(kb, T, (9, 6), 30.0, image_size=size)[0], (9, 6))
            if det.found:
                views.append(det.corners)
        t0 = time.perf_counter()
        cal = calibrate_fisheye(board, views, size, model="kb4")
        lab_t.append(time.perf_counter() - t0)
        z_kb.append((cal.params - kb.params) / np.array([cal.std[n] for n in cal.param_names]))
        out["kb4_under_90deg_max_incidence_deg"] = max(
            out.get("kb4_under_90deg_max_incidence_deg", 0.0), cal.max_incidence_deg
        )
        try:
            rms, ocv, tc = _cv_fisheye(board, views, size, kb.K, kb.coeffs)
            cv_t.append(tc)
            if abs(rms - cal.rms) < 1e-6:
                cv_ok += 1
                rel.append(np.abs(ocv - cal.params) / np.abs(cal.params))
        except cv2.error:
            pass
        try:  # a rough guess: the image centre and f from a 180 degree field of view
            K_rough = np.array(
                [[size[0] / np.pi, 0, size[0] / 2], [0, size[0] / np.pi, size[1] / 2], [0, 0, 1.0]]
            )
            rms_r, _, _ = _cv_fisheye(board, views, size, K_rough, np.zeros(4))
            rough_fail += int(abs(rms_r - cal.rms) > 1e-3)
        except cv2.error:
            rough_fail += 1
        poses = _fisheye_poses(es, board, 14, 100, rng, size)
        views = []
        for T in poses:
            det = detect_board(render_board_image(es, T, (9, 6), 30.0, image_size=size)[0], (9, 6))
            if det.found:
                views.append(det.corners)
        ce = calibrate_fisheye(board, views, size, model="equisolid")
        z_es.append((ce.params - es.params) / np.array([ce.std[n] for n in ce.param_names]))
        ck = calibrate_fisheye(board, views, size, model="kb4")
        z_es_kb.append(ck.rms)
        out["equisolid_200deg_max_incidence_deg"] = max(
            out.get("equisolid_200deg_max_incidence_deg", 0.0), ce.max_incidence_deg
        )
    zk, ze, zw = np.array(z_kb), np.array(z_es), np.array(z_kb_wide)
    out.update(
        {
            "kb4_truth_max_abs_z": float(np.abs(zk).max()),
            "kb4_truth_rms_z": float(np.sqrt(np.mean(zk**2))),
            "kb4_wide_max_incidence_deg": float(wide_inc),
            "kb4_wide_truth_max_abs_z": float(np.abs(zw).max()),
            "kb4_wide_truth_rms_z": float(np.sqrt(np.mean(zw**2))),
            "equisolid_200deg_truth_max_abs_z": float(np.abs(ze).max()),
            "equisolid_200deg_truth_rms_z": float(np.sqrt(np.mean(ze**2))),
            "equisolid_200deg_kb4_rms_px": float(np.mean(z_es_kb)),
            "cv2_fisheye_good_guess_converged": f"{cv_ok}/{len(seeds)}",
            "cv2_fisheye_rough_guess_failed": f"{rough_fail}/{len(seeds)}",
            "labkit_vs_cv2_max_rel_fx_fy_cx_cy": float(np.max([r[:4] for r in rel]))
            if rel
            else float("nan"),
            "labkit_vs_cv2_max_rel_k1_k4": float(np.max([r[4:] for r in rel]))
            if rel
            else float("nan"),
            "labkit_kb4_calibrate_s": float(np.median(lab_t)),
            "cv2_fisheye_calibrate_s": float(np.median(cv_t)) if cv_t else float("nan"),
        }
    )
    return out


# ----------------------------------------------------------------------------- CLI time
_OPENCV_SCRIPT = r"""
import sys, glob, cv2, numpy as np
pattern, square, out, detector = (9, 6), 30.0, sys.argv[2], sys.argv[3]
objp = np.zeros((54, 3), np.float32)
objp[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2) * square
obj, img, size = [], [], None
crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
for f in sorted(glob.glob(sys.argv[1])):
    g = cv2.imread(f, cv2.IMREAD_GRAYSCALE)
    size = g.shape[::-1]
    if detector == "sb":
        flags = cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
        ok, c = cv2.findChessboardCornersSB(g, pattern, flags=flags)
    else:
        ok, c = cv2.findChessboardCorners(g, pattern, None)
        if ok:
            c = cv2.cornerSubPix(g, c, (11, 11), (-1, -1), crit)
    if ok:
        obj.append(objp)
        img.append(c)
flags = cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3
rms, K, D, rv, tv, si, se, pv = cv2.calibrateCameraExtended(obj, img, size, None, None, flags=flags)
fs = cv2.FileStorage(out, cv2.FILE_STORAGE_WRITE)
fs.write("camera_matrix", K)
fs.write("distortion_coefficients", D)
fs.write("avg_reprojection_error", rms)
fs.write("per_view_reprojection_errors", pv)
fs.release()
print(rms)
"""


def _run(cmd, env=None):
    """Wall and CPU time (user + system, of the child process) of one command."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


@benchmark("calibrate_cli_time")
def _cli_time(quick: bool) -> dict:
    """Whole `labkit calibrate` vs an equivalent plain OpenCV script (new processes)."""
    pattern = str(dataset_path("opencv_stereo_chessboard") / "left*.jpg")
    labkit = [
        sys.executable,
        "-m",
        "labkit.cli",
        "calibrate",
        "--images",
        pattern,
        "--board",
        "9x6",
        "--square",
        "30",
        "--quiet",
    ]
    reps = 1 if quick else 5
    runs: dict[str, list[tuple[float, float]]] = {
        "labkit": [],
        "labkit_report": [],
        "cv2_classic": [],
        "cv2_sb": [],
        "labkit_inherited_env": [],
    }
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = f"{tmp}/pycache"
        script = Path(tmp) / "opencv_calibrate.py"
        script.write_text(_OPENCV_SCRIPT)
        cmds = {
            "labkit": ([*labkit, "--out", f"{tmp}/lab.yml"], env),
            "cv2_classic": (
                [sys.executable, str(script), pattern, f"{tmp}/cv.yml", "classic"],
                env,
            ),
            "cv2_sb": ([sys.executable, str(script), pattern, f"{tmp}/sb.yml", "sb"], env),
            "labkit_report": (
                [*labkit, "--out", f"{tmp}/lab.yml", "--report", f"{tmp}/rep"],
                env,
            ),
            "labkit_inherited_env": ([*labkit, "--out", f"{tmp}/lab.yml"], None),
        }
        for key in ("labkit_report", "cv2_classic"):  # warm-up: writes the bytecode caches
            _run(*cmds[key])
        for _ in range(reps):  # alternated, so all see the same load
            for key, (cmd, e) in cmds.items():
                runs[key].append(_run(cmd, e))
    wall = {k: float(np.median([w for w, _ in v])) for k, v in runs.items()}
    cpu = {k: float(np.median([c for _, c in v])) for k, v in runs.items()}
    return {
        "images": 13,
        **{f"{k}_s": v for k, v in wall.items()},
        **{f"{k}_cpu_s": v for k, v in cpu.items()},
        "ratio_labkit_vs_cv2_classic": wall["labkit"] / wall["cv2_classic"],
        "ratio_labkit_vs_cv2_sb": wall["labkit"] / wall["cv2_sb"],
        "ratio_labkit_report_vs_cv2_classic": wall["labkit_report"] / wall["cv2_classic"],
        "ratio_labkit_inherited_env_vs_cv2_classic": (
            wall["labkit_inherited_env"] / wall["cv2_classic"]
        ),
        "cpu_ratio_labkit_vs_cv2_classic": cpu["labkit"] / cpu["cv2_classic"],
        "cpu_ratio_labkit_report_vs_cv2_classic": cpu["labkit_report"] / cpu["cv2_classic"],
        "load_average_1min": [load0, os.getloadavg()[0]],
        "repetitions": reps,
    }
