r"""``--model auto``: choose the lens model by its error on views it was not fitted to.

More parameters always lower the RMS of the views a model is fitted to; only the error on
*held-out* views says whether they describe the lens or the noise (lab 03,
:mod:`labkit.diagnostics.crossval`). :func:`compare_models` splits the views into ``folds``
disjoint subsets (:func:`labkit.diagnostics.crossval.split_views`, interleaved), calibrates
each model on all subsets but one, gives each held-out view its own pose with the
intrinsics fixed (:func:`labkit.calib.fisheye.fit_poses`, valid for every model and any
incidence angle, so only the intrinsics are judged), and pools the held-out residuals.

The choice (:attr:`ModelChoice.best`): among the models whose held-out RMS is within
``tolerance`` (2 %) of the lowest, the one with the fewest parameters. Pinhole and fisheye
models compete on the same footing; a model that cannot be fitted (a pinhole on a lens
wider than 180 degrees) is reported with its reason.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DEFAULT_MODELS",
    "ModelChoice",
    "compare_models",
    "calibrate_model",
    "model_names",
]

#: The models ``--model auto`` compares (pinhole ones first, then fisheye ones).
DEFAULT_MODELS: tuple[str, ...] = (
    "radial2",
    "brown4",
    "brown5",
    "kb2",
    "kb4",
    "equidistant",
    "equisolid",
    "stereographic",
)


def model_names() -> tuple[str, ...]:
    """Every model ``labkit calibrate --model`` accepts (pinhole, then fisheye).

    Examples
    --------
    >>> model_names()[:5], "kb4" in model_names()
    (('none', 'radial2', 'radial3', 'brown4', 'brown5'), True)
    """
    from labkit.calib.closed_form import DISTORTION_MODELS
    from labkit.calib.fisheye import FISHEYE_CALIBRATION_MODELS

    return tuple(DISTORTION_MODELS) + tuple(FISHEYE_CALIBRATION_MODELS)


def calibrate_model(
    model: str,
    object_points: Sequence[Any],
    image_points: Sequence[Any],
    image_size: tuple[int, int],
) -> Any:
    """Calibrate with any model name: Zhang's method for pinhole ones, else the fisheye fit.

    Examples
    --------
    >>> calibrate_model("kb9", [], [], (640, 480))
    Traceback (most recent call last):
    ...
    ValueError: unknown model 'kb9'; choose one of none, radial2, radial3, brown4, brown5, ...
    """
    from labkit.calib.closed_form import DISTORTION_MODELS
    from labkit.calib.fisheye import FISHEYE_CALIBRATION_MODELS, calibrate_fisheye
    from labkit.calib.zhang import calibrate_zhang

    if model in DISTORTION_MODELS:
        return calibrate_zhang(object_points, image_points, image_size, distortion=model)
    if model in FISHEYE_CALIBRATION_MODELS:
        return calibrate_fisheye(object_points, image_points, image_size, model=model)
    raise ValueError(f"unknown model {model!r}; choose one of {', '.join(model_names())}, or auto")


@dataclass(frozen=True, repr=False)
class ModelChoice:
    """Held-out comparison of lens models (see the module docstring).

    Attributes
    ----------
    models : tuple of str
        The models that could be fitted.
    n_params : (M,) ndarray of int
        Their free intrinsics.
    train_rms : (M,) ndarray
        RMS of each calibrated on all views, px.
    heldout_rms : (M,) ndarray
        RMS of the held-out views, px.
    failed : dict
        Model -> why it could not be fitted.
    folds : int
    best : str
        The choice.
    tolerance : float
    """

    models: tuple[str, ...]
    n_params: NDArray[np.int64]
    train_rms: NDArray[np.float64]
    heldout_rms: NDArray[np.float64]
    failed: dict[str, str]
    folds: int
    best: str
    tolerance: float = 0.02
    calibrations: dict[str, Any] = field(default_factory=dict)

    @property
    def reason(self) -> str:
        """Why :attr:`best` was chosen, in one sentence with the numbers."""
        i = self.models.index(self.best)
        lowest = int(np.argmin(self.heldout_rms))
        others = sorted(
            (j for j in range(len(self.models)) if j != i), key=lambda j: self.heldout_rms[j]
        )
        runner = ", ".join(f"{self.models[j]} {self.heldout_rms[j]:.3g} px" for j in others[:3])
        why = (
            "the lowest held-out error"
            if i == lowest
            else (
                f"the fewest parameters ({self.n_params[i]}) among the models within "
                f"{100 * self.tolerance:.0f} % of the lowest held-out error "
                f"({self.models[lowest]} {self.heldout_rms[lowest]:.3g} px)"
            )
        )
        return (
            f"chose {self.best}: {why}, {self.heldout_rms[i]:.3g} px on views it was not "
            f"fitted to ({self.folds}-fold), against {runner}"
        )

    def table(self) -> str:
        """One line per model, best held-out error first."""
        lines = [f"{'model':>14} {'params':>6} {'train rms':>10} {'held-out rms':>13}"]
        for j in np.argsort(self.heldout_rms):
            mark = "  <- chosen" if self.models[j] == self.best else ""
            lines.append(
                f"{self.models[j]:>14} {self.n_params[j]:6d} {self.train_rms[j]:10.4f} "
                f"{self.heldout_rms[j]:13.4f}{mark}"
            )
        for m, why in self.failed.items():
            lines.append(f"{m:>14}   could not be fitted: {why}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"ModelChoice(best={self.best!r}, heldout_rms="
            f"{dict(zip(self.models, np.round(self.heldout_rms, 4).tolist(), strict=True))})"
        )


def _heldout(
    model: str,
    obj: list[Any],
    img: list[Any],
    size: tuple[int, int],
    subsets: list[NDArray[np.intp]],
    fit_poses: Callable[[Any, Any, Any], Any],
) -> float:
    sq, n = 0.0, 0
    nv = len(img)
    for test in subsets:
        held = set(test.tolist())
        train = [i for i in range(nv) if i not in held]
        cal = calibrate_model(model, [obj[i] for i in train], [img[i] for i in train], size)
        _, rms = fit_poses(cal.camera, [obj[i] for i in test], [img[i] for i in test])
        if not np.all(np.isfinite(rms)):
            return float("inf")
        counts = np.array([len(img[i]) for i in test])
        sq += float(np.sum(rms**2 * counts))
        n += int(counts.sum())
    return float(np.sqrt(sq / n))


def compare_models(
    object_points: Sequence[Any] | Any,
    image_points: Sequence[Any],
    image_size: tuple[int, int],
    *,
    models: Sequence[str] = DEFAULT_MODELS,
    folds: int = 5,
    tolerance: float = 0.02,
) -> ModelChoice:
    """Compare lens models by k-fold held-out reprojection error and choose one.

    Parameters
    ----------
    object_points : sequence of V (N_v, 3) array_like, or one (N, 3) array
    image_points : sequence of V (N_v, 2) array_like
    image_size : (width, height)
    models : sequence of str, keyword-only
        Names from :func:`model_names`.
    folds : int, keyword-only
        Subsets of views (at most ``V``).
    tolerance : float, keyword-only
        Models within this relative margin of the lowest held-out error count as equal; the
        simplest of them is chosen.

    Returns
    -------
    ModelChoice

    Raises
    ------
    ValueError
        No model could be fitted (each one's reason is in the message), or fewer than 3
        views.

    Examples
    --------
    >>> from labkit.synthetic import (make_camera, make_chessboard, make_board_poses,
    ...                               synthesize_views)
    >>> rng = np.random.default_rng(2)
    >>> cam = make_camera(rng, distortion="mild")
    >>> board = make_chessboard((7, 5), 30.0)
    >>> views = synthesize_views(cam, board, make_board_poses(rng, 10, board_points=board,
    ...                          camera=cam), noise_px=0.2, rng=rng)
    >>> mc = compare_models(board, views, (640, 480), models=("none", "radial2", "brown5"))
    >>> mc.best
    'radial2'
    """
    from labkit.calib.fisheye import fit_poses
    from labkit.calib.views import check_views
    from labkit.diagnostics.crossval import split_views

    obj, img = check_views(object_points, image_points)
    nv = len(img)
    if nv < 3:
        raise ValueError(f"a held-out comparison needs at least 3 views, got {nv}")
    k = int(min(max(2, folds), nv))
    subsets = split_views(nv, k)
    names, npar, train, held, cals = [], [], [], [], {}
    failed: dict[str, str] = {}
    for m in models:
        try:
            cal = calibrate_model(m, obj, img, image_size)
            h = _heldout(m, obj, img, image_size, subsets, fit_poses)
        except (ValueError, RuntimeError) as exc:  # includes Degenerate/ConvergenceError
            failed[m] = str(exc).split(";")[0]
            continue
        if not np.isfinite(h):
            failed[m] = "a held-out view falls outside the model's field of view"
            continue
        names.append(m)
        npar.append(len(cal.param_names))
        train.append(cal.rms)
        held.append(h)
        cals[m] = cal
    if not names:
        raise ValueError(
            "no lens model could be fitted: "
            + "; ".join(f"{m}: {why}" for m, why in failed.items())
        )
    held_a = np.array(held)
    npar_a = np.array(npar, dtype=np.int64)
    ok = held_a <= held_a.min() * (1.0 + tolerance)
    cand = np.flatnonzero(ok)
    best = int(cand[np.lexsort((held_a[cand], npar_a[cand]))[0]])
    return ModelChoice(
        models=tuple(names),
        n_params=npar_a,
        train_rms=np.array(train),
        heldout_rms=held_a,
        failed=failed,
        folds=k,
        best=names[best],
        tolerance=float(tolerance),
        calibrations=cals,
    )
