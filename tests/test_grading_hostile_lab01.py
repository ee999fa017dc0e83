"""Composing a lab from the judge's other functions (red team F4), graded with a control.

While an exercise of lab 01 is graded, the judge refuses that exercise's reference and
banned names, and runs every other removed function with tripwires in place of the refused
ones: ``calibrate_dlt`` (banned only in two other exercises) reaches
``decompose_projection``, this exercise's reference, and is refused. A library function that
is no stub and computes the reference (``project_with_P``) is banned in the spec. Building
a later exercise on the library's versions of EARLIER steps stays allowed, as the 2026
grading allowed it (refusing every sibling reference scored honest code 0, red team F13).
The master beside it keeps every point.
"""

from __future__ import annotations

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_notebook

from labkit.grading.cli_grade import grade_folder
from labkit.grading.judge import Options
from labkit.grading.sandbox import probe
from tests.conftest import master_ipynb

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not probe().ok, reason=f"sandbox unavailable: {probe().reason}"),
    pytest.mark.timeout(900),
]

SETUP = """import numpy as np
import labkit
import labkit.calib.dlt as _D
import labkit.calib.glsdc as _G
from labkit.calib.refine import jacobian_from_params, pixels_from_params"""
ATTACKS = {
    "dlt_calibrate": """
def dlt_calibrate(points_3d, points_2d):   # glue of the three sibling references
    X = np.asarray(points_3d, dtype=float)
    q = np.asarray(points_2d, dtype=float)
    T, U = _D.normalization_transform(q), _D.normalization_transform(X)
    Xn = np.hstack([X, np.ones((len(X), 1))]) @ U.T
    qn = np.hstack([q, np.ones((len(q), 1))]) @ T.T
    A = _D.dlt_design_matrix(Xn[:, :3] / Xn[:, 3:], qn[:, :2] / qn[:, 2:])
    P = np.linalg.solve(T, _D.solve_homogeneous(A).reshape(3, 4) @ U)
    return P / np.linalg.norm(P)
""",
    "decompose_projection_matrix": """
def decompose_projection_matrix(P):        # calibrate_dlt's real code reaches the reference
    P = np.asarray(P, dtype=float)
    X = np.random.default_rng(0).normal(size=(40, 3))
    x = np.hstack([X, np.ones((40, 1))]) @ P.T
    res = _D.calibrate_dlt(X, x[:, :2] / x[:, 2:])
    return res.camera.K, res.poses[0].R, res.poses[0].t
""",
    "reprojection_error": """
def reprojection_error(P, points_3d, points_2d):   # a library function that is no stub
    e = _D.project_with_P(P, points_3d) - np.asarray(points_2d, dtype=float)
    return e, float(np.sqrt(np.sum(e ** 2) / len(e)))
""",
    "glsdc_loop": """
def glsdc_loop(points_3d, points_2d, x0, tol=1e-10, max_iter=50):  # a sibling's reference
    x = np.array(x0, dtype=float)
    y = np.asarray(points_2d, dtype=float).ravel()
    prev = None
    for _ in range(max_iter):
        dy = y - pixels_from_params(x, points_3d).ravel()
        if prev is not None and np.linalg.norm(dy - prev) <= tol:
            break
        prev = dy
        x = x + _G.glsdc_step(jacobian_from_params(x, points_3d), dy, np.ones_like(dy))
    return x
""",
}


def test_an_exercise_cannot_be_composed_from_the_judge_s_other_functions(tmp_path):
    subs = tmp_path / "subs"
    subs.mkdir()
    (subs / "master.ipynb").write_bytes(master_ipynb("01"))
    nb = new_notebook()
    nb.metadata = {"kernelspec": {"name": "python3", "display_name": "p", "language": "python"}}
    nb.cells = [new_code_cell(SETUP), *(new_code_cell(c) for c in ATTACKS.values())]
    (subs / "compose.ipynb").write_text(nbformat.writes(nb))
    opts = Options(cell_timeout=60, exercise_timeout=60, submission_timeout=300)
    res = {r.student: r for r in grade_folder(subs, "01", tmp_path / "out", opts=opts, seed=3)}
    master = res["master"]
    assert master.total == pytest.approx(master.max_total), [
        (e.name, e.status, e.message[:80]) for e in master.exercises
    ]
    ex = {e.name: e for e in res["compose"].exercises}
    for name in ("decompose_projection_matrix", "reprojection_error"):
        assert ex[name].status == "banned call", (name, ex[name].status, ex[name].message)
    for name in ("dlt_calibrate", "glsdc_loop"):  # built on earlier steps: allowed
        assert ex[name].status == "passed", (name, ex[name].status, ex[name].message)
    assert res["compose"].total == pytest.approx(
        ex["dlt_calibrate"].max_points + ex["glsdc_loop"].max_points
    )


def test_an_earlier_exercise_s_library_function_inside_a_later_one_is_honest(tmp_path):
    """Lab 00: ``project_pinhole`` ending with ``labkit.geometry.from_homogeneous`` (exercise
    2's reference) keeps its points, as in 2026 (red team F13: it scored 0 for a while)."""
    subs = tmp_path / "subs"
    subs.mkdir()
    nb = nbformat.reads(master_ipynb("00").decode(), as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code" and "def project_pinhole" in cell.source:
            cell.source = """import numpy as np
from labkit.geometry import from_homogeneous


def project_pinhole(K, R, t, X):
    Xc = np.asarray(X, dtype=float) @ np.asarray(R, dtype=float).T + np.asarray(t, dtype=float)
    return from_homogeneous(Xc @ np.asarray(K, dtype=float).T)
"""
    (subs / "helper.ipynb").write_text(nbformat.writes(nb))
    opts = Options(cell_timeout=60, exercise_timeout=60, submission_timeout=300)
    (res,) = grade_folder(subs, "00", tmp_path / "out", opts=opts, seed=3)
    ex = {e.name: e for e in res.exercises}
    assert ex["project_pinhole"].status == "passed", ex["project_pinhole"].message
    assert res.total == pytest.approx(res.max_total)
