from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from labkit.calibtool.pipeline import Detections, calibrate_views
from labkit.calibtool.report import (
    distortion_displacement_any,
    projection_sigma_map,
    write_report,
)
from labkit.diagnostics import projection_uncertainty_map
from labkit.synthetic import make_board_poses, make_camera, make_chessboard, synthesize_views

sys.path.insert(0, str(Path(__file__).parent))
from test_calib_fisheye import CASES, fisheye_scene  # noqa: E402

FIGURES = ("per_view", "residuals", "coverage", "distortion", "uncertainty", "extrinsics")


def detections(views, size):
    names = tuple(f"view{i + 1}.png" for i in range(len(views)))
    return Detections(names, tuple(views), (2.0,) * len(views), size, {size: list(names)}, ())


@pytest.fixture(scope="module")
def pinhole_run():
    rng = np.random.default_rng(0)
    board = make_chessboard((9, 6), 25.0)
    cam = make_camera(rng, distortion="mild")
    views = synthesize_views(
        cam, board, make_board_poses(rng, 8, board_points=board, camera=cam), noise_px=0.1, rng=rng
    )
    views[2][5] += [4.0, 4.0]
    return calibrate_views(detections(views, (640, 480)), board=(9, 6), square_size=25.0)


@pytest.mark.slow
def test_pinhole_report_has_every_figure_and_section(tmp_path, pinhole_run):
    page = write_report(pinhole_run, tmp_path / "rep")
    html = page.read_text()
    for fig in FIGURES:
        assert (tmp_path / "rep" / f"{fig}.png").read_bytes()[:4] == b"\x89PNG"
        assert f"src='{fig}.png'" in html
    assert "could not be drawn" not in html
    for section in ("Warnings", "Parameters (1 sigma)", "Views", "Corners far off the model"):
        assert f"<h2>{section}" in html
    for n in pinhole_run.result.param_names:
        assert f"<td>{n}</td>" in html
    assert "view3.png" in html and "Fix: " in html


@pytest.mark.slow
def test_fisheye_report(tmp_path):
    cam = CASES[0][1]
    board = make_chessboard((9, 6), 30.0)
    _, views = fisheye_scene(cam, 8, 80, np.random.default_rng(1))
    run = calibrate_views(
        detections(views, (1280, 960)),
        board=(9, 6),
        square_size=30.0,
        model="kb4",
        check_cameras=False,
    )
    html = write_report(run, tmp_path).read_text()
    assert "could not be drawn" not in html and "kb4" in html
    assert all((tmp_path / f"{f}.png").exists() for f in FIGURES)
    del board


def test_sigma_map_agrees_with_the_labs_uncertainty_map(pinhole_run):
    res = pinhole_run.result
    ours = projection_sigma_map(res, step=80.0)
    lab = projection_uncertainty_map(res, step=80.0)
    np.testing.assert_allclose(ours.sigma, lab.sigma, rtol=1e-9)


def test_distortion_displacement_of_a_pinhole_is_its_brown_distortion(pinhole_run):
    from labkit.plots.distortion import distortion_displacement

    cam = pinhole_run.result.camera
    U, V, dU, dV = distortion_displacement_any(cam, (640, 480), step=80.0)
    # the same field, sampled at distorted pixels instead of ideal ones: compare magnitudes
    # at the centre, where both vanish, and the sign at the rim (barrel: inwards)
    c = np.nanargmin(np.hypot(U - cam.cx, V - cam.cy))
    assert np.hypot(dU.ravel()[c], dV.ravel()[c]) < 0.5
    Ui, Vi, dUi, dVi = distortion_displacement(cam, step=80.0)
    assert np.sign(dU[0, 0]) == np.sign(dUi[0, 0])
