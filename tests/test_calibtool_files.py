from __future__ import annotations

import json

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from labkit.calib.fisheye import calibrate_fisheye  # noqa: E402
from labkit.calib.zhang import calibrate_zhang  # noqa: E402
from labkit.calibtool.files import (  # noqa: E402
    CalibrationRecord,
    kannala_brandt_equivalent,
    output_format,
    read_calibration,
    ros_camera_info,
    write_calibration,
)
from labkit.calibtool.outliers import CornerOutlier  # noqa: E402
from labkit.geometry import RigidTransform  # noqa: E402
from labkit.models import Equisolid, KannalaBrandt  # noqa: E402
from labkit.synthetic import (  # noqa: E402
    make_board_poses,
    make_camera,
    make_chessboard,
    synthesize_views,
)

BOARD = make_chessboard((9, 6), 25.0)
NAMES = [f"Image{i}.png" for i in (1, 2, 3, 4, 5, 6, 7, 8, 9, 10)]
MATRICES = {
    "camera_matrix": (3, 3),
    "distortion_coefficients": None,
    "parameters": None,
    "std_deviations": None,
    "per_view_reprojection_errors": (10, 1),
    "extrinsic_parameters": (10, 6),
}


def strings(node):
    """A FileStorage sequence of strings (XML reads a one-element sequence as a string)."""
    if node.isString():
        return [node.string()]
    return [node.at(i).string() for i in range(node.size())]


@pytest.fixture(scope="module")
def pinhole_record():
    rng = np.random.default_rng(0)
    cam = make_camera(rng, distortion="mild")
    poses = make_board_poses(rng, 10, board_points=BOARD, camera=cam)
    views = synthesize_views(cam, BOARD, poses, noise_px=0.1, rng=rng)
    cal = calibrate_zhang(BOARD, views, (640, 480), distortion="brown5")
    out = [CornerOutlier(2, 7, 1.5, 9.0, NAMES[2], (10.0, 20.0))]
    return cal, CalibrationRecord.from_result(
        cal, NAMES, board=(9, 6), square_size=25.0, outliers=out, warnings=("a warning",)
    )


def _fisheye_result(cam, model):
    board = BOARD - [100.0, 62.5, 0.0]
    poses = [
        RigidTransform.from_rvec_tvec(r, t)
        for r, t in [
            ([0.5, 0.1, 0.0], [0.0, 0.0, 300.0]),
            ([-0.2, 0.6, 0.1], [250.0, 50.0, 250.0]),
            ([0.3, -0.5, 0.0], [-260.0, -80.0, 200.0]),
            ([0.0, 0.4, -0.2], [0.0, 200.0, 220.0]),
            ([-0.5, -0.3, 0.2], [-100.0, -220.0, 260.0]),
            ([0.2, 0.2, 1.0], [200.0, -150.0, 300.0]),
        ]
    ]
    views = [cam.project(T.apply(board)) for T in poses]
    return calibrate_fisheye(board, views, (1280, 960), model=model)


@pytest.mark.opencv
@pytest.mark.parametrize("suffix", [".yml", ".yaml", ".xml", ".json"])
def test_filestorage_reads_every_matrix_back(tmp_path, pinhole_record, suffix):
    cal, rec = pinhole_record
    path = tmp_path / f"cam{suffix}"
    assert write_calibration(rec, path) == output_format(path)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert fs.isOpened()
    root = fs.root()
    for key in root.keys():
        node = fs.getNode(key)
        if node.isMap():  # every map in the file is an opencv-matrix
            assert isinstance(node.mat(), np.ndarray), key
    for name, shape in MATRICES.items():
        m = fs.getNode(name).mat()
        assert isinstance(m, np.ndarray), name
        if shape is not None:
            assert m.shape == shape, (name, m.shape)
    np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), cal.camera.K)
    np.testing.assert_array_equal(
        fs.getNode("distortion_coefficients").mat().ravel(), cal.camera.dist_coeffs
    )
    assert fs.getNode("distortion_coefficients").mat().shape == (1, 5)
    np.testing.assert_array_equal(fs.getNode("parameters").mat().ravel(), cal.params)
    std = fs.getNode("std_deviations").mat().ravel()
    assert strings(fs.getNode("parameter_names")) == list(cal.param_names)
    np.testing.assert_array_equal(std, [cal.std[n] for n in cal.param_names])
    assert strings(fs.getNode("image_names")) == NAMES  # natural order, as given
    np.testing.assert_array_equal(
        fs.getNode("per_view_reprojection_errors").mat().ravel(), cal.per_view_rms
    )
    ext = fs.getNode("extrinsic_parameters").mat()
    np.testing.assert_allclose(ext[:, :3], cal.rvecs, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(ext[:, 3:], cal.tvecs)
    assert fs.getNode("image_width").real() == 640 and fs.getNode("image_height").real() == 480
    assert fs.getNode("board_width").real() == 9 and fs.getNode("board_height").real() == 6
    assert fs.getNode("square_size").real() == 25.0
    assert fs.getNode("model").string() == "brown5"
    assert fs.getNode("opencv_model").string() == "pinhole"
    assert fs.getNode("avg_reprojection_error").real() == cal.rms
    np.testing.assert_array_equal(fs.getNode("corner_outliers").mat(), [[2.0, 7.0, 1.5]])
    assert strings(fs.getNode("warnings")) == ["a warning"]
    fs.release()


def test_json_is_strict_json(tmp_path, pinhole_record):
    _, rec = pinhole_record
    path = tmp_path / "cam.json"
    write_calibration(rec, path)
    d = json.loads(path.read_text())
    assert d["camera_matrix"]["type_id"] == "opencv-matrix"
    assert d["camera_matrix"]["rows"] == 3 and len(d["camera_matrix"]["data"]) == 9
    assert d["image_names"] == NAMES and d["model"] == "brown5"


@pytest.mark.parametrize("suffix", [".yml", ".xml", ".json"])
def test_round_trip_every_model(tmp_path, pinhole_record, suffix):
    _, rec = pinhole_record
    kb = _fisheye_result(
        KannalaBrandt(320.0, 321.0, 645.0, 478.0, k=(0.05, -0.01, 0.002, 0.0)), "kb4"
    )
    es = _fisheye_result(Equisolid(300.0, 642.0, 482.0), "equisolid")
    for r in (rec, CalibrationRecord.from_result(kb), CalibrationRecord.from_result(es)):
        path = tmp_path / f"{r.model}{suffix}"
        write_calibration(r, path)
        back = read_calibration(path)
        assert back["model"] == r.model and back["image_size"] == r.image_size
        assert type(back["camera"]) is type(r.camera)
        np.testing.assert_array_equal(back["camera"].params, r.camera.params)
        assert back["image_names"] == r.image_names
        np.testing.assert_array_equal(back["params"], r.params)
        assert back["std"] == dict(zip(r.param_names, r.std.tolist(), strict=True))


def test_fisheye_models_without_opencv_equivalent(tmp_path):
    res = _fisheye_result(Equisolid(300.0, 642.0, 482.0), "equisolid")
    rec = CalibrationRecord.from_result(res)
    coeffs, err = rec.opencv_coefficients()
    assert coeffs.shape == (4,) and 0 < err < 0.5
    path = tmp_path / "es.yml"
    write_calibration(rec, path)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert fs.getNode("opencv_model").string() == "fisheye"
    assert "no OpenCV equivalent" in fs.getNode("distortion_note").string()
    assert fs.getNode("opencv_approximation_max_error_px").real() == err
    fs.release()
    # OpenCV's fisheye model with those coefficients lands within the stated error
    cam = res.camera
    rays = cam.unproject(np.array([[642.0 + r, 482.0] for r in np.linspace(0, 470, 30)]))
    rays = rays[rays[:, 2] > 0.05]
    ref, _ = cv2.fisheye.projectPoints(
        rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cam.K, coeffs
    )
    assert np.abs(ref.reshape(-1, 2) - cam.project(rays)).max() <= err + 1e-9


def test_kannala_brandt_equivalent_of_equidistant_is_exact():
    from labkit.models import Equidistant

    f, k, err = kannala_brandt_equivalent(Equidistant(400.0, 0.0, 0.0), np.radians(100))
    assert f == 400.0 and np.abs(k).max() < 1e-12 and err < 1e-9


def test_ros_camera_info_layout(tmp_path, pinhole_record):
    yaml = pytest.importorskip("yaml")
    _, rec = pinhole_record
    path = tmp_path / "camera_info.yaml"
    assert write_calibration(rec, path, format="ros", camera_name="my cam") == "ros"
    d = yaml.safe_load(path.read_text())
    assert list(d) == [
        "image_width",
        "image_height",
        "camera_name",
        "camera_matrix",
        "distortion_model",
        "distortion_coefficients",
        "rectification_matrix",
        "projection_matrix",
    ]
    assert d["image_width"] == 640 and d["camera_name"] == "my_cam"
    assert d["distortion_model"] == "plumb_bob"
    for key, (r, c) in {
        "camera_matrix": (3, 3),
        "distortion_coefficients": (1, 5),
        "rectification_matrix": (3, 3),
        "projection_matrix": (3, 4),
    }.items():
        assert (d[key]["rows"], d[key]["cols"]) == (r, c)
        assert len(d[key]["data"]) == r * c
    np.testing.assert_array_equal(np.reshape(d["camera_matrix"]["data"], (3, 3)), rec.K)
    back = read_calibration(path)
    np.testing.assert_array_equal(back["camera"].K, rec.K)
    kb = _fisheye_result(
        KannalaBrandt(320.0, 321.0, 645.0, 478.0, k=(0.05, -0.01, 0.002, 0.0)), "kb4"
    )
    text = ros_camera_info(CalibrationRecord.from_result(kb))
    d = yaml.safe_load(text)
    assert d["distortion_model"] == "equidistant" and d["distortion_coefficients"]["cols"] == 4
    np.testing.assert_allclose(d["distortion_coefficients"]["data"], kb.camera.coeffs, rtol=1e-15)


def test_unknown_suffix_is_refused_and_nothing_written(tmp_path, pinhole_record):
    _, rec = pinhole_record
    with pytest.raises(ValueError, match=r"unknown suffix '\.txt'; use \.yml or \.yaml"):
        write_calibration(rec, tmp_path / "cam.txt")
    with pytest.raises(ValueError, match="unknown calibration format 'csv'"):
        write_calibration(rec, tmp_path / "cam.yml", format="csv")
    assert list(tmp_path.iterdir()) == []


def test_record_validation_and_reading_errors(tmp_path, pinhole_record):
    cal, _ = pinhole_record
    with pytest.raises(ValueError, match="got 3 image names for 10 views"):
        CalibrationRecord.from_result(cal, NAMES[:3])
    with pytest.raises(TypeError, match="expected a ZhangCalibration or FisheyeCalibration"):
        CalibrationRecord.from_result(object())
    with pytest.raises(FileNotFoundError, match="no calibration file"):
        read_calibration(tmp_path / "missing.yml")
    other = tmp_path / "other.yml"
    fs = cv2.FileStorage(str(other), cv2.FILE_STORAGE_WRITE)
    fs.write("something", 1)
    fs.release()
    with pytest.raises(ValueError, match="has no camera_matrix"):
        read_calibration(other)
    assert "CalibrationRecord(model='brown5'" in repr(CalibrationRecord.from_result(cal))
