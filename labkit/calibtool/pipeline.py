"""From images (or a capture session) to a calibration: what ``labkit calibrate`` runs.

1. :func:`find_images` - a folder, a glob, or a ``labkit capture camera`` session folder
   (its manifest also gives the board and the square size), in natural order
   (``img2`` before ``img10``).
2. :func:`detect_views` - the board in every image (:func:`labkit.targets.detect_board`,
   which refuses a piece of a bigger board), grouped by image size.
3. :func:`calibrate_views` - the chosen lens model (or ``auto``:
   :func:`labkit.calibtool.model_choice.compare_models`), the per-corner outlier test and
   optional refit (:mod:`labkit.calibtool.outliers`), and the warnings
   (:mod:`labkit.calibtool.advice`).

Examples
--------
>>> from labkit.data import dataset_path
>>> files = find_images(str(dataset_path("opencv_stereo_chessboard") / "left*.jpg"))
>>> [f.name for f in files][:3]
['left01.jpg', 'left02.jpg', 'left03.jpg']
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit.calibtool.advice import Advice, advise
from labkit.calibtool.files import CalibrationRecord
from labkit.calibtool.images import (
    IMAGE_SUFFIXES,
    Detections,
    ImageSet,
    detect_views,
    find_images,
    natural_key,
    open_image_set,
)
from labkit.calibtool.model_choice import ModelChoice, calibrate_model, compare_models, model_names
from labkit.calibtool.outliers import OutlierRefit, refit_without_outliers

__all__ = [
    "IMAGE_SUFFIXES",
    "natural_key",
    "ImageSet",
    "find_images",
    "open_image_set",
    "Detections",
    "detect_views",
    "CalibrationRun",
    "calibrate_views",
]


@dataclass(frozen=True, repr=False)
class CalibrationRun:
    """Everything ``labkit calibrate`` computed.

    Attributes
    ----------
    result : calibration result
        The final one (without the flagged corners if they were dropped).
    model : str
    names : tuple of str
        Image name of each view of ``result``.
    corners : tuple of (N, 2) ndarray
        All detected corners of each view of ``result`` (for the coverage checks).
    board : (columns, rows)
    square_size : float
    refit : OutlierRefit
        The per-corner outlier test and the refit without the flagged corners.
    dropped : bool
        Whether ``result`` is the refit.
    choice : ModelChoice or None
        The held-out model comparison (``--model auto``).
    advice : tuple of Advice
    detections : Detections
    """

    result: Any
    model: str
    names: tuple[str, ...]
    corners: tuple[NDArray[np.float64], ...]
    board: tuple[int, int]
    square_size: float
    refit: OutlierRefit
    dropped: bool
    choice: ModelChoice | None
    advice: tuple[Advice, ...]
    detections: Detections

    @property
    def outliers(self) -> tuple[Any, ...]:
        """The flagged corners (original view indices)."""
        return self.refit.dropped

    def record(self) -> CalibrationRecord:
        """Return the content of the calibration file (a ``CalibrationRecord``)."""
        return CalibrationRecord.from_result(
            self.result,
            self.names,
            board=self.board,
            square_size=self.square_size,
            outliers=[] if self.dropped else list(self.outliers),
            warnings=[a.message for a in self.advice],
        )

    def __repr__(self) -> str:
        return (
            f"CalibrationRun(model={self.model!r}, views={len(self.names)}, "
            f"rms={self.result.rms:.4f} px, outliers={len(self.outliers)}, "
            f"warnings={[a.code for a in self.advice]})"
        )


def calibrate_views(
    detections: Detections,
    *,
    board: tuple[int, int],
    square_size: float = 1.0,
    model: str = "radial2",
    skew: bool = False,
    drop_outliers: bool = False,
    check_cameras: bool = True,
    auto_models: Sequence[str] | None = None,
) -> CalibrationRun:
    """Calibrate from detections: model (or ``"auto"``), outliers, warnings.

    Raises
    ------
    ValueError
        Unknown model, too few views; and everything the estimators raise (degenerate
        views, divergence), with their actionable messages.
    """
    from labkit.calib.fisheye import fit_poses
    from labkit.calib.zhang import calibrate_zhang
    from labkit.synthetic import make_chessboard

    if model != "auto" and model not in model_names():
        raise ValueError(
            f"unknown model {model!r}; choose one of {', '.join(model_names())}, or auto"
        )
    if detections.image_size is None or len(detections.names) < 2:
        raise ValueError(
            f"the board was found in {len(detections.names)} image(s); a calibration needs "
            "at least 3 (10-20 give a reliable one)"
        )
    size = detections.image_size
    obj_board = make_chessboard(board, square_size)
    views = list(detections.corners)
    names = list(detections.names)
    choice = None
    if model == "auto":
        choice = (
            compare_models(obj_board, views, size, models=auto_models)
            if auto_models
            else compare_models(obj_board, views, size)
        )
        model = choice.best

    def calibrate(obj: list[Any], img: list[Any]) -> Any:
        if skew and model in ("none", "radial2", "radial3", "brown4", "brown5"):
            return calibrate_zhang(obj, img, size, distortion=model, skew=True)
        return calibrate_model(model, obj, img, size)

    objs = [obj_board] * len(views)
    first = (
        choice.calibrations[model]
        if choice is not None and model in choice.calibrations
        else calibrate(objs, views)
    )
    refit = refit_without_outliers(first, calibrate, names=names)
    final = refit.after if (drop_outliers and refit.dropped) else first
    kept = list(refit.views) if (drop_outliers and refit.dropped) else list(range(len(views)))
    final_names = tuple(names[i] for i in kept)
    final_corners = tuple(views[i] for i in kept)

    def refit_model(m: str) -> Any:
        return calibrate_model(m, list(final.object_points), list(final.image_points), size)

    adv = advise(
        final,
        refit=refit_model,
        corners=final_corners,
        pattern_size=board,
        square_size=square_size,
        names=final_names,
        calibrate=calibrate if check_cameras else None,
        fit_poses=fit_poses if check_cameras else None,
        sizes=detections.sizes,
        # the camera check judges without the flagged corners: the refit of ``first`` above
        # is that very computation when ``final`` is ``first``
        clean=None if final is not first else refit,
    )
    if refit.dropped and not drop_outliers:
        worst = refit.dropped[0]
        adv.append(
            Advice(
                "corner-outliers",
                f"{len(refit.dropped)} corner(s) lie far off the model, the worst {worst}; "
                f"without them the RMS is {refit.after.rms:.4g} px instead of {first.rms:.4g} px",
                "check those corners in their images (a corner that snapped onto the board's "
                "edge or a reflection), or rerun with --drop-outliers to refit without them",
            )
        )
    return CalibrationRun(
        result=final,
        model=model,
        names=final_names,
        corners=final_corners,
        board=board,
        square_size=float(square_size),
        refit=refit,
        dropped=bool(drop_outliers and refit.dropped),
        choice=choice,
        advice=tuple(adv),
        detections=detections,
    )
