r"""Calibration files in the formats people load: OpenCV FileStorage, JSON, ROS ``camera_info``.

:func:`write_calibration` picks the format from the file's suffix and refuses any other:

=====================  ===========================================================
suffix / format        what is written
=====================  ===========================================================
``.yml``, ``.yaml``    OpenCV FileStorage YAML (``cv2.FileStorage(path, READ)``)
``.xml``               OpenCV FileStorage XML
``.json``              OpenCV FileStorage JSON: strict JSON that ``json.load`` reads too
``format="ros"``       ROS ``camera_info`` YAML, the ``camera_calibration_parsers`` layout
=====================  ===========================================================

The three FileStorage files hold the same nodes, named as OpenCV's own calibration sample
(``samples/cpp/calibration.cpp``) names them where it has a name, every matrix an
``opencv-matrix`` (``fs.getNode(name).mat()`` reads it back):

``camera_matrix`` (3x3), ``distortion_coefficients`` (1xN: ``k1 k2 p1 p2 k3`` for the
pinhole models, ``cv2.undistort``; ``k1 k2 k3 k4`` for the fisheye ones,
``cv2.fisheye.undistortImage``; ``opencv_model`` says which), ``image_width``,
``image_height``, ``model`` (labkit's name: ``radial2``, ``brown5``, ``kb4``, ``equisolid``
...), ``avg_reprojection_error`` (RMS, px), ``nr_of_frames``, ``image_names`` (a sequence, in
the views' order), ``per_view_reprojection_errors`` (Vx1), ``extrinsic_parameters`` (Vx6:
rotation vector and translation of each ``T_cam_board``), ``board_width``,
``board_height`` (inner corners), ``square_size``, ``parameter_names`` (a sequence),
``parameters`` and ``std_deviations`` (1xn, 1 sigma, in that order), ``corner_outliers``
(Kx3: view, corner index, distance in px; only if any), ``warnings`` (a sequence).

An equisolid, stereographic or orthographic lens has no OpenCV model: the file holds its
exact parameters (``parameters``) and, in ``distortion_coefficients``, the Kannala-Brandt
coefficients that approximate it over the calibrated field of view, with the largest
difference in px (``opencv_approximation_max_error_px``), so OpenCV's fisheye functions can
use it. ROS ``camera_info`` gets the same (``distortion_model: equidistant``, ROS's name for
the Kannala-Brandt model); the pinhole models are ``plumb_bob``.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "CalibrationRecord",
    "FORMATS",
    "output_format",
    "write_calibration",
    "read_calibration",
    "ros_camera_info",
    "kannala_brandt_equivalent",
]

#: File suffix -> format of :func:`write_calibration`.
FORMATS: dict[str, str] = {".yml": "yaml", ".yaml": "yaml", ".xml": "xml", ".json": "json"}
_KINDS = ("yaml", "xml", "json", "ros")
_PINHOLE_MODELS = ("none", "radial2", "radial3", "brown4", "brown5")


def output_format(path: str | os.PathLike[str], format: str | None = None) -> str:
    """Return the format :func:`write_calibration` writes ``path`` in; `ValueError` if none.

    Examples
    --------
    >>> output_format("left.xml"), output_format("cam.yaml", "ros")
    ('xml', 'ros')
    >>> output_format("left.txt")
    Traceback (most recent call last):
    ...
    ValueError: cannot write a calibration to 'left.txt': unknown suffix '.txt'; use .yml ...
    """
    if format is not None:
        if format not in _KINDS:
            raise ValueError(f"unknown calibration format {format!r}; choose one of {_KINDS}")
        return format
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(
            f"cannot write a calibration to {str(path)!r}: unknown suffix {suffix!r}; use .yml "
            "or .yaml (OpenCV FileStorage YAML), .xml (OpenCV FileStorage XML), .json (JSON, "
            "also read by cv2.FileStorage), or format='ros' for a ROS camera_info YAML"
        )
    return FORMATS[suffix]


@dataclass(frozen=True, repr=False)
class CalibrationRecord:
    """Everything a calibration file holds (built from a result with :meth:`from_result`).

    Attributes
    ----------
    model : str
        labkit's model name (``"brown5"``, ``"kb4"``, ``"equisolid"``, ...).
    camera : labkit.models camera
    image_size : (width, height)
    rms : float
        ``sqrt(mean ||e||^2)`` over every corner, px.
    param_names : tuple of str
    params : (n,) ndarray
    std : (n,) ndarray
        1 sigma, in ``param_names`` order.
    image_names : tuple of str
    per_view_rms : (V,) ndarray
    rvecs, tvecs : (V, 3) ndarray
        ``T_cam_board`` of each view.
    board : (columns, rows) or None
        Inner corners.
    square_size : float or None
    outliers : (K, 3) ndarray
        ``view, corner index, distance px`` of the flagged corners.
    warnings : tuple of str
    created : str
        ISO 8601 UTC time of the calibration.
    """

    model: str
    camera: Any
    image_size: tuple[int, int]
    rms: float
    param_names: tuple[str, ...]
    params: NDArray[np.float64]
    std: NDArray[np.float64]
    image_names: tuple[str, ...]
    per_view_rms: NDArray[np.float64]
    rvecs: NDArray[np.float64]
    tvecs: NDArray[np.float64]
    board: tuple[int, int] | None = None
    square_size: float | None = None
    outliers: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    warnings: tuple[str, ...] = ()
    created: str = ""

    @classmethod
    def from_result(
        cls,
        result: Any,
        image_names: Sequence[str] | None = None,
        *,
        board: tuple[int, int] | None = None,
        square_size: float | None = None,
        outliers: Any = None,
        warnings: Sequence[str] = (),
    ) -> CalibrationRecord:
        """Build from a ``ZhangCalibration`` or a ``FisheyeCalibration``.

        ``outliers`` is a sequence of objects with ``view``, ``index`` and ``distance``
        (:class:`labkit.calibtool.outliers.CornerOutlier`) or a ``(K, 3)`` array.
        """
        model = getattr(result, "model", None) or getattr(result, "distortion", None)
        if model is None:
            raise TypeError(
                f"expected a ZhangCalibration or FisheyeCalibration, got {type(result).__name__}"
            )
        nv = len(result.poses)
        names = (
            tuple(image_names)
            if image_names is not None
            else tuple(f"view{i + 1}" for i in range(nv))
        )
        if len(names) != nv:
            raise ValueError(f"got {len(names)} image names for {nv} views")
        if outliers is None:
            out = np.zeros((0, 3))
        elif isinstance(outliers, np.ndarray):
            out = np.asarray(outliers, dtype=np.float64).reshape(-1, 3)
        else:
            out = np.array(
                [[o.view, o.index, o.distance] for o in outliers], dtype=np.float64
            ).reshape(-1, 3)
        return cls(
            model=str(model),
            camera=result.camera,
            image_size=tuple(int(v) for v in result.image_size),  # type: ignore[arg-type]
            rms=float(result.rms),
            param_names=tuple(result.param_names),
            params=np.asarray(result.params, dtype=np.float64).copy(),
            std=np.array([result.std[n] for n in result.param_names], dtype=np.float64),
            image_names=names,
            per_view_rms=np.asarray(result.per_view_rms, dtype=np.float64).reshape(-1).copy(),
            rvecs=np.array([T.rvec for T in result.poses]).reshape(-1, 3),
            tvecs=np.array([T.t for T in result.poses]).reshape(-1, 3),
            board=None if board is None else (int(board[0]), int(board[1])),
            square_size=None if square_size is None else float(square_size),
            outliers=out,
            warnings=tuple(warnings),
            created=datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        )

    @property
    def is_fisheye(self) -> bool:
        """True for the fisheye models (``cv2.fisheye`` coefficients)."""
        return self.model not in _PINHOLE_MODELS

    @property
    def K(self) -> NDArray[np.float64]:
        """``(3, 3)`` camera matrix."""
        return np.asarray(self.camera.K, dtype=np.float64)

    def opencv_coefficients(self) -> tuple[NDArray[np.float64], float]:
        """OpenCV's coefficients and the px error of that representation (0 if exact).

        ``k1 k2 p1 p2 k3`` (pinhole) or ``k1..k4`` (``cv2.fisheye``); for a fisheye model
        OpenCV does not have, the Kannala-Brandt equivalent
        (:func:`kannala_brandt_equivalent`).
        """
        if not self.is_fisheye:
            return np.asarray(self.camera.dist_coeffs, dtype=np.float64), 0.0
        if hasattr(self.camera, "coeffs"):
            return np.asarray(self.camera.coeffs, dtype=np.float64), 0.0
        theta_max = _max_incidence(self)
        _, k, err = kannala_brandt_equivalent(self.camera, theta_max)
        return k, err

    def __repr__(self) -> str:
        return (
            f"CalibrationRecord(model={self.model!r}, {self.image_size[0]}x{self.image_size[1]}, "
            f"views={len(self.image_names)}, rms={self.rms:.4f} px)"
        )


def _max_incidence(rec: CalibrationRecord) -> float:
    """Largest incidence angle (rad) the image corners reach (bounded by the model)."""
    w, h = rec.image_size
    corners = np.array([[0.0, 0.0], [w - 1.0, 0.0], [0.0, h - 1.0], [w - 1.0, h - 1.0]])
    rays = rec.camera.unproject(corners, invalid="nan")
    th = np.arccos(np.clip(rays[:, 2], -1.0, 1.0))
    th = th[np.isfinite(th)]
    return float(th.max()) if th.size else float(rec.camera.max_theta)


def kannala_brandt_equivalent(
    camera: Any, theta_max: float
) -> tuple[float, NDArray[np.float64], float]:
    r"""Kannala-Brandt ``f`` and ``k1..k4`` that best match a radial fisheye model.

    Parameters
    ----------
    camera : Equidistant, Equisolid, Stereographic or Orthographic
    theta_max : float
        Largest incidence angle (rad) to match over.

    Returns
    -------
    f : float
        The model's ``f`` (the two agree to first order at the axis).
    k : (4,) ndarray
    max_error_px : float
        Largest radial difference between the two over ``[0, theta_max]``.

    Notes
    -----
    Least squares on :math:`r(\theta)/f - \theta = k_1\theta^3 + k_2\theta^5 + k_3\theta^7
    + k_4\theta^9` at 400 angles.

    Examples
    --------
    >>> from labkit.models import Equisolid
    >>> f, k, err = kannala_brandt_equivalent(Equisolid(300.0, 0.0, 0.0), np.radians(90))
    >>> f, bool(err < 0.01), bool(abs(k[0] + 1 / 24) < 1e-3)
    (300.0, True, True)
    """
    f = float(camera.f)
    tmax = min(float(theta_max), float(camera.max_theta) * (1 - 1e-9))
    th = np.linspace(0.0, tmax, 400)[1:]
    r = np.asarray(camera.r_from_theta(th)) / f
    A = np.column_stack([th**3, th**5, th**7, th**9])
    k, *_ = np.linalg.lstsq(A, r - th, rcond=None)
    fit = th + A @ k
    return f, np.asarray(k, dtype=np.float64), float(f * np.abs(fit - r).max())


# --------------------------------------------------------------------------- writing


def _atomic_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _write_filestorage(rec: CalibrationRecord, path: Path, kind: str) -> None:
    import cv2

    path.parent.mkdir(parents=True, exist_ok=True)
    # FileStorage picks the format from the suffix: write to a temporary name with the right
    # one, then move it into place (a crash never leaves half a file behind)
    suffix = {"yaml": ".yml", "xml": ".xml", "json": ".json"}[kind]
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        fs = cv2.FileStorage(tmp, cv2.FILE_STORAGE_WRITE)
        if not fs.isOpened():
            raise OSError(f"cannot open {path} for writing")
        if kind != "json":  # JSON has no comments
            fs.writeComment(
                "labkit calibration: camera_matrix and distortion_coefficients load with "
                "cv2.FileStorage(path, cv2.FILE_STORAGE_READ).getNode(name).mat()"
            )
        _fill(fs, rec)
        fs.release()
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _seq(fs: Any, name: str, items: Sequence[str]) -> None:
    import cv2

    fs.startWriteStruct(name, cv2.FileNode_SEQ)
    for s in items:
        fs.write("", str(s))
    fs.endWriteStruct()


def _fill(fs: Any, rec: CalibrationRecord) -> None:
    from labkit import __version__

    coeffs, approx = rec.opencv_coefficients()
    fs.write("calibration_time", rec.created)
    fs.write("software", f"labkit {__version__}")
    fs.write("model", rec.model)
    fs.write("opencv_model", "fisheye" if rec.is_fisheye else "pinhole")
    fs.write("image_width", int(rec.image_size[0]))
    fs.write("image_height", int(rec.image_size[1]))
    if rec.board is not None:
        fs.write("board_width", int(rec.board[0]))
        fs.write("board_height", int(rec.board[1]))
    if rec.square_size is not None:
        fs.write("square_size", float(rec.square_size))
    fs.write("nr_of_frames", len(rec.image_names))
    fs.write("camera_matrix", rec.K)
    fs.write("distortion_coefficients", coeffs.reshape(1, -1))
    if rec.is_fisheye and not hasattr(rec.camera, "coeffs"):
        fs.write("opencv_approximation_max_error_px", float(approx))
        fs.write(
            "distortion_note",
            f"the {rec.model} model has no OpenCV equivalent: distortion_coefficients are the "
            "cv2.fisheye (Kannala-Brandt) coefficients closest to it over the calibrated field "
            "of view; parameters hold the exact model",
        )
    fs.write("avg_reprojection_error", float(rec.rms))
    _seq(fs, "parameter_names", rec.param_names)
    fs.write("parameters", rec.params.reshape(1, -1))
    fs.write("std_deviations", rec.std.reshape(1, -1))
    _seq(fs, "image_names", rec.image_names)
    fs.write("per_view_reprojection_errors", rec.per_view_rms.reshape(-1, 1))
    fs.write("extrinsic_parameters", np.hstack([rec.rvecs, rec.tvecs]).reshape(-1, 6))
    if len(rec.outliers):
        fs.write("corner_outliers", rec.outliers.reshape(-1, 3))
    if rec.warnings:
        _seq(fs, "warnings", rec.warnings)


def _ros_matrix(name: str, a: NDArray[np.float64]) -> str:
    a = np.atleast_2d(a)
    data = ", ".join(f"{v:.17g}" for v in a.ravel())
    return f"{name}:\n  rows: {a.shape[0]}\n  cols: {a.shape[1]}\n  data: [{data}]\n"


def ros_camera_info(rec: CalibrationRecord, *, camera_name: str = "camera") -> str:
    """Return the text of a ROS ``camera_info`` YAML (``camera_calibration_parsers`` layout).

    ``distortion_model`` is ``plumb_bob`` (``k1 k2 p1 p2 k3``) for the pinhole models and
    ``equidistant`` (``k1..k4``, Kannala-Brandt) for the fisheye ones; the rectification
    matrix is the identity and the projection matrix ``[K' | 0]`` with the new camera matrix
    of ``cv2.getOptimalNewCameraMatrix(alpha=0)`` (pinhole) or
    ``cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(balance=0)`` (fisheye), as
    ROS's ``camera_calibration`` writes them.

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> cam = PinholeCamera(500.0, 500.0, 320.0, 240.0, image_size=(640, 480))
    >>> rec = CalibrationRecord("none", cam, (640, 480), 0.1, (), np.zeros(0), np.zeros(0),
    ...                         (), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
    >>> print(ros_camera_info(rec).splitlines()[:4])
    ['image_width: 640', 'image_height: 480', 'camera_name: camera', 'camera_matrix:']
    """
    import cv2

    w, h = rec.image_size
    K = rec.K
    coeffs, _ = rec.opencv_coefficients()
    if rec.is_fisheye:
        model = "equidistant"
        Kn = cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(
            K, coeffs.reshape(4, 1), (w, h), np.eye(3), balance=0.0
        )
    else:
        model = "plumb_bob"
        Kn, _ = cv2.getOptimalNewCameraMatrix(K, coeffs.reshape(1, -1), (w, h), 0.0, (w, h))
    P = np.hstack([np.asarray(Kn, dtype=np.float64), np.zeros((3, 1))])
    name = "".join(ch if (ch.isalnum() or ch in "_-") else "_" for ch in camera_name) or "camera"
    return (
        f"image_width: {int(w)}\nimage_height: {int(h)}\ncamera_name: {name}\n"
        + _ros_matrix("camera_matrix", K)
        + f"distortion_model: {model}\n"
        + _ros_matrix("distortion_coefficients", coeffs.reshape(1, -1))
        + _ros_matrix("rectification_matrix", np.eye(3))
        + _ros_matrix("projection_matrix", P)
    )


def write_calibration(
    rec: CalibrationRecord,
    path: str | os.PathLike[str],
    *,
    format: str | None = None,
    camera_name: str = "camera",
) -> str:
    """Write ``rec`` to ``path``; returns the format written.

    Parameters
    ----------
    rec : CalibrationRecord
    path : path
        Suffix ``.yml``/``.yaml``/``.xml``/``.json`` unless ``format`` is given.
    format : {"yaml", "xml", "json", "ros"}, optional, keyword-only
    camera_name : str, keyword-only
        ``camera_name`` of a ROS file.

    Raises
    ------
    ValueError
        An unknown suffix or format (nothing is written).

    Examples
    --------
    >>> import tempfile, cv2
    >>> from labkit.models import PinholeCamera
    >>> cam = PinholeCamera(500.0, 501.0, 320.0, 240.0, image_size=(640, 480))
    >>> rec = CalibrationRecord("none", cam, (640, 480), 0.1, ("fx",), np.array([500.0]),
    ...                         np.array([0.5]), ("a.png",), np.array([0.1]),
    ...                         np.zeros((1, 3)), np.array([[0.0, 0.0, 500.0]]))
    >>> path = Path(tempfile.mkdtemp()) / "cam.yml"
    >>> write_calibration(rec, path)
    'yaml'
    >>> fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    >>> fs.getNode("camera_matrix").mat()[1, 1], fs.getNode("image_names").at(0).string()
    (np.float64(501.0), 'a.png')
    """
    kind = output_format(path, format)
    p = Path(path)
    if kind == "ros":
        _atomic_text(p, ros_camera_info(rec, camera_name=camera_name))
    else:
        _write_filestorage(rec, p, kind)
    return kind


# --------------------------------------------------------------------------- reading


def _camera_from(
    model: str,
    names: Sequence[str],
    params: NDArray[np.float64],
    K: Any,
    coeffs: Any,
    size: tuple[int, int],
) -> Any:
    from labkit.calib.closed_form import DISTORTION_MODELS
    from labkit.calib.fisheye import FISHEYE_CALIBRATION_MODELS
    from labkit.models import PinholeCamera

    if model in DISTORTION_MODELS:
        return PinholeCamera.from_K(K, dist_coeffs=np.asarray(coeffs).reshape(-1), image_size=size)
    if model in FISHEYE_CALIBRATION_MODELS:
        cls, _ = FISHEYE_CALIBRATION_MODELS[model]
        if hasattr(cls, "from_K"):
            return cls.from_K(K, np.asarray(coeffs).reshape(-1)[:4])
        full = dict(zip(names, params, strict=True))
        return cls(full.get("f", K[0][0]), full.get("cx", K[0][2]), full.get("cy", K[1][2]))
    raise ValueError(f"unknown model {model!r} in the calibration file")


def read_calibration(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a file written by :func:`write_calibration` (any of its formats).

    Returns
    -------
    dict
        ``camera`` (the labkit model, exact for every model), ``model``, ``image_size``,
        ``K``, ``distortion_coefficients`` and, for FileStorage files, ``rms``,
        ``image_names``, ``per_view_rms``, ``extrinsics`` ``(V, 6)``, ``param_names``,
        ``params``, ``std`` (dict), ``board``, ``square_size``, ``warnings``.

    Raises
    ------
    FileNotFoundError, ValueError
        A missing file, or one that is not a labkit calibration or a ROS ``camera_info``.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no calibration file {p}")
    head = p.read_text(encoding="utf-8", errors="replace")[:4096]
    if "projection_matrix" in head and "%YAML" not in head and not head.lstrip().startswith("{"):
        return _read_ros(p)
    import cv2

    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    if not fs.isOpened():
        raise ValueError(f"{p} is not an OpenCV FileStorage file (YAML, XML or JSON)")
    try:

        def node(name: str) -> Any:
            n = fs.getNode(name)
            return None if n.empty() else n

        def strings(name: str) -> tuple[str, ...]:
            n = node(name)
            if n is None:
                return ()
            if n.isString():  # XML reads a one-element sequence as a plain string
                return (n.string(),)
            return tuple(n.at(i).string() for i in range(n.size()))

        if node("camera_matrix") is None:
            raise ValueError(f"{p} has no camera_matrix: not a calibration file")
        K = node("camera_matrix").mat()
        coeffs = node("distortion_coefficients").mat().reshape(-1)
        size = (int(node("image_width").real()), int(node("image_height").real()))
        model = (
            node("model").string()
            if node("model") is not None
            else ("kb4" if coeffs.size == 4 else "brown5")
        )
        names = strings("parameter_names")
        params = (
            node("parameters").mat().reshape(-1) if node("parameters") is not None else np.zeros(0)
        )
        std = (
            node("std_deviations").mat().reshape(-1)
            if node("std_deviations") is not None
            else np.zeros(0)
        )
        out: dict[str, Any] = {
            "model": model,
            "image_size": size,
            "K": K,
            "distortion_coefficients": coeffs,
            "camera": _camera_from(model, names, params, K, coeffs, size),
            "rms": node("avg_reprojection_error").real()
            if node("avg_reprojection_error")
            else None,
            "image_names": strings("image_names"),
            "per_view_rms": (
                node("per_view_reprojection_errors").mat().reshape(-1)
                if node("per_view_reprojection_errors") is not None
                else np.zeros(0)
            ),
            "extrinsics": (
                node("extrinsic_parameters").mat().reshape(-1, 6)
                if node("extrinsic_parameters") is not None
                else np.zeros((0, 6))
            ),
            "param_names": names,
            "params": params,
            "std": dict(zip(names, std.tolist(), strict=False)),
            "board": (
                (int(node("board_width").real()), int(node("board_height").real()))
                if node("board_width") is not None
                else None
            ),
            "square_size": node("square_size").real() if node("square_size") is not None else None,
            "warnings": strings("warnings"),
        }
        return out
    finally:
        fs.release()


def _read_ros(p: Path) -> dict[str, Any]:
    import yaml  # type: ignore[import-untyped]  # installed with Jupyter (a dependency)

    from labkit.models import KannalaBrandt, PinholeCamera

    d = yaml.safe_load(p.read_text(encoding="utf-8"))
    K = np.array(d["camera_matrix"]["data"], dtype=np.float64).reshape(3, 3)
    D = np.array(d["distortion_coefficients"]["data"], dtype=np.float64)
    size = (int(d["image_width"]), int(d["image_height"]))
    dm = d.get("distortion_model", "plumb_bob")
    if dm in ("equidistant", "fisheye"):
        cam: Any = KannalaBrandt.from_K(K, D[:4])
        model = "kb4"
    elif dm == "plumb_bob":
        cam = PinholeCamera.from_K(K, dist_coeffs=D, image_size=size)
        model = "brown5"
    else:
        raise ValueError(f"{p}: distortion_model {dm!r} is not one labkit reads")
    return {
        "model": model,
        "image_size": size,
        "K": K,
        "distortion_coefficients": D,
        "camera": cam,
        "camera_name": d.get("camera_name"),
        "projection_matrix": np.array(d["projection_matrix"]["data"]).reshape(3, 4),
        "rectification_matrix": np.array(d["rectification_matrix"]["data"]).reshape(3, 3),
    }
