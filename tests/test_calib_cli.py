"""``labkit calibrate`` end to end: rendered images on disk, real OpenCV, real files."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from labkit.calibtool.files import read_calibration  # noqa: E402
from labkit.calibtool.pipeline import (  # noqa: E402
    Detections,
    calibrate_views,
    detect_views,
    find_images,
    natural_key,
    open_image_set,
)
from labkit.cli import main  # noqa: E402
from labkit.models import KannalaBrandt  # noqa: E402
from labkit.synthetic import (  # noqa: E402
    make_board_poses,
    make_camera,
    make_chessboard,
    render_board_image,
    synthesize_views,
)

sys.path.insert(0, str(Path(__file__).parent))
from test_calib_fisheye import fisheye_scene  # noqa: E402

pytestmark = pytest.mark.opencv
BOARD = make_chessboard((9, 6), 25.0)


@pytest.fixture(scope="module")
def pinhole_images(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pinhole")
    rng = np.random.default_rng(7)
    cam = make_camera(rng, distortion="mild")
    poses = make_board_poses(rng, 10, board_points=BOARD, camera=cam, margin_px=30)
    for i, T in enumerate(poses):  # names in an order a plain sort gets wrong
        img, _ = render_board_image(cam, T, (9, 6), 25.0)
        cv2.imwrite(str(folder / f"Image{i + 1}.png"), img)
    return folder, cam


@pytest.fixture(scope="module")
def fisheye_images(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fisheye")
    cam = KannalaBrandt(200.0, 200.5, 321.0, 241.0, k=(-0.03, 0.004, -0.0005, 0.0))
    board = make_chessboard((7, 5), 20.0)
    poses, _ = fisheye_scene(cam, 10, 70, np.random.default_rng(2), size=(640, 480), board=board)
    for i, T in enumerate(poses):
        img, _ = render_board_image(cam, T, (7, 5), 20.0, image_size=(640, 480))
        cv2.imwrite(str(folder / f"fish_{i:02d}.png"), img)
    return folder, cam


@pytest.mark.slow
def test_pinhole_end_to_end_with_every_output(tmp_path, pinhole_images, capsys):
    folder, cam = pinhole_images
    out = tmp_path / "out"
    args = ["calibrate", "--images", str(folder), "--board", "9x6", "--square", "25"]
    files = [out / "cam.yml", out / "cam.xml", out / "cam.json"]
    for f in files:
        args += ["--out", str(f)]
    args += ["--ros", str(out / "camera_info.yaml"), "--report", str(out / "report")]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "board found in 10 of 10 images" in text and "1 sigma" in text
    # per-view errors in natural order, with the image names
    table = text.split("RMS per view (px):")[1].split("\n\n")[0]
    lines = [ln.split()[0] for ln in table.strip().splitlines()]
    assert lines == [f"Image{i}.png" for i in range(1, 11)]
    for f in files:
        rec = read_calibration(f)
        assert rec["image_names"] == tuple(f"Image{i}.png" for i in range(1, 11))
        assert rec["board"] == (9, 6) and rec["square_size"] == 25.0
        np.testing.assert_allclose(rec["K"], cam.K, rtol=3e-3)
        assert rec["extrinsics"].shape == (10, 6) and rec["model"] == "radial2"
    assert json.loads((out / "cam.json").read_text())["camera_matrix"]["type_id"] == "opencv-matrix"
    assert "distortion_model: plumb_bob" in (out / "camera_info.yaml").read_text()
    page = (out / "report" / "index.html").read_text()
    for fig in ("per_view", "residuals", "coverage", "distortion", "uncertainty"):
        assert f"{fig}.png" in page
        assert (out / "report" / f"{fig}.png").read_bytes()[:4] == b"\x89PNG"
    assert "Parameters (1 sigma)" in page and "Image10.png" in page


def test_unknown_suffix_is_refused_before_any_work(tmp_path, capsys):
    folder = tmp_path / "images"
    folder.mkdir()
    cv2.imwrite(str(folder / "a.png"), np.zeros((48, 64), np.uint8))
    code = main(["calibrate", "--images", str(folder), "--out", str(tmp_path / "cam.txt")])
    assert code == 2
    cap = capsys.readouterr()
    assert "unknown suffix '.txt'" in cap.err and "board found" not in cap.out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["images"]


@pytest.mark.slow
def test_fisheye_model_from_the_command_line(tmp_path, fisheye_images, capsys):
    folder, cam = fisheye_images
    out = tmp_path / "fe.yml"
    args = ["calibrate", "--images", str(folder), "--board", "7x5", "--square", "20"]
    assert main([*args, "--model", "kb4", "--out", str(out), "--quiet"]) == 0
    rec = read_calibration(out)
    assert rec["model"] == "kb4" and rec["distortion_coefficients"].shape == (4,)
    np.testing.assert_allclose(rec["K"], cam.K, rtol=5e-3)
    fs = cv2.FileStorage(str(out), cv2.FILE_STORAGE_READ)
    assert fs.getNode("opencv_model").string() == "fisheye"
    fs.release()
    # the old option name still works
    assert main([*args, "--distortion", "equisolid", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "model: equisolid" in text


def test_wrong_board_size_says_which_size(tmp_path, capsys):
    rng = np.random.default_rng(0)
    cam = make_camera(rng)
    big = make_chessboard((13, 12), 20.0)
    for i, T in enumerate(make_board_poses(rng, 3, board_points=big, camera=cam, margin_px=20)):
        img, _ = render_board_image(cam, T, (13, 12), 20.0)
        cv2.imwrite(str(tmp_path / f"big{i}.png"), img)
    assert main(["calibrate", "--images", str(tmp_path), "--board", "9x6"]) == 1
    cap = capsys.readouterr()
    assert "this board has 13x12 inner corners, not 9x6" in cap.out
    assert "rerun with --board 13x12" in cap.out
    assert "board was found in 0 image(s)" in cap.err


def test_bad_arguments_and_empty_folders(tmp_path, capsys):
    assert main(["calibrate", "--images", str(tmp_path / "none*.png")]) == 2
    assert "no images match" in capsys.readouterr().err
    assert main(["calibrate", "--images", str(tmp_path), "--board", "9by6"]) == 2
    assert "--board COLUMNSxROWS" in capsys.readouterr().err
    assert main(["calibrate", "--images", str(tmp_path), "--square", "-2"]) == 2
    assert "--square must be positive" in capsys.readouterr().err
    assert main(["calibrate", "--images", str(tmp_path), "--model", "kb4", "--skew"]) == 2
    assert "--skew applies to the pinhole models only" in capsys.readouterr().err


# ----------------------------------------------------------------------------- the pipeline
def test_natural_order_and_image_sets(tmp_path):
    assert sorted(["b10.png", "b9.png", "a.png"], key=natural_key) == ["a.png", "b9.png", "b10.png"]
    for n in ("x10.png", "x2.png", "notes.txt"):
        (tmp_path / n).write_bytes(b"")
    assert [p.name for p in find_images(str(tmp_path))] == ["x2.png", "x10.png"]
    assert open_image_set(str(tmp_path)).session is None
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match="cannot read the capture manifest"):
        open_image_set(str(tmp_path))


def test_detections_keep_the_common_size_and_say_why(tmp_path):
    rng = np.random.default_rng(3)
    cam = make_camera(rng)
    files = []
    for i, T in enumerate(make_board_poses(rng, 4, board_points=BOARD, camera=cam)):
        files.append(tmp_path / f"v{i}.png")
        cv2.imwrite(str(files[-1]), render_board_image(cam, T, (9, 6), 25.0, supersample=2)[0])
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.full((240, 320), 128, np.uint8))
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"not an image")
    seen = []
    det = detect_views([*files, small, broken], (9, 6), progress=lambda n, d: seen.append(n))
    assert det.image_size == (640, 480) and len(det.names) == 4
    reasons = dict(det.failures)
    assert "differs from the other images' 640x480" in reasons["small.png"]
    assert reasons["broken.png"] == "cannot read the file as an image"
    assert set(seen) == {p.name for p in [*files, small, broken]}
    assert "Detections(found=4" in repr(det)


def test_drop_outliers_refits_and_reports_before_and_after():
    rng = np.random.default_rng(1)
    cam = make_camera(rng, distortion="mild")
    poses = make_board_poses(rng, 10, board_points=BOARD, camera=cam)
    views = synthesize_views(cam, BOARD, poses, noise_px=0.1, rng=rng)
    views[3][8] += [7.6, 0.0]
    names = tuple(f"v{i}.png" for i in range(10))
    det = Detections(names, tuple(views), (2.0,) * 10, (640, 480), {(640, 480): list(names)}, ())
    kept = calibrate_views(det, board=(9, 6), square_size=25.0, check_cameras=False)
    assert not kept.dropped and [(o.view, o.index) for o in kept.outliers] == [(3, 8)]
    assert "corner-outliers" in [a.code for a in kept.advice]
    assert kept.record().outliers.tolist()[0][:2] == [3.0, 8.0]
    dropped = calibrate_views(
        det, board=(9, 6), square_size=25.0, drop_outliers=True, check_cameras=False
    )
    assert dropped.dropped and dropped.result.rms < 0.6 * kept.result.rms
    assert sum(len(q) for q in dropped.result.image_points) == 539
    assert "corner-outliers" not in [a.code for a in dropped.advice]
    assert "CalibrationRun(model='radial2'" in repr(dropped)
    with pytest.raises(ValueError, match="unknown model 'fish'"):
        calibrate_views(det, board=(9, 6), model="fish")


@pytest.mark.slow
def test_auto_model_says_which_it_chose_and_why(pinhole_images, fisheye_images, capsys):
    folder, _ = fisheye_images
    assert (
        main(
            [
                "calibrate",
                "--images",
                str(folder),
                "--board",
                "7x5",
                "--square",
                "20",
                "--model",
                "auto",
                "--quiet",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "comparing lens models on held-out views" in text
    assert "held-out rms" in text and "<- chosen" in text
    chosen = [ln for ln in text.splitlines() if ln.startswith("chose ")][0]
    assert chosen.startswith(("chose kb", "chose equi", "chose stereo"))


@pytest.mark.slow
def test_capture_session_hands_off_to_calibrate(tmp_path, capsys):
    session = tmp_path / "session"
    assert (
        main(
            [
                "capture",
                "camera",
                "--source",
                "virtual",
                "--board",
                "9x6",
                "--square-size",
                "25",
                "--out",
                str(session),
                "--quiet",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "labkit calibrate --images" in text  # the capture says what to run next
    out = tmp_path / "cam.yml"
    assert main(["calibrate", "--images", str(session), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "capture session" in text and "board 9x6, square 25" in text
    rec = read_calibration(out)
    assert rec["board"] == (9, 6) and rec["square_size"] == 25.0
    truth = json.loads((session / "manifest.json").read_text())["camera"]["model"]
    assert abs(rec["K"][0, 0] - truth["fx"]) < 0.02 * truth["fx"]


def test_model_choices_are_every_model():
    from labkit.calibtool.cli import MODELS
    from labkit.calibtool.model_choice import model_names

    assert MODELS == (*model_names(), "auto")
