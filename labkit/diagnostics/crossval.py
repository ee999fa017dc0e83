r"""Would the calibration generalise? Held-out views, disjoint subsets, model comparison.

The RMS of a fit is measured on the data the fit was tuned to, so it always flatters, and
more parameters always lower it. Three honest checks:

- :func:`heldout_errors` - calibrate on training views, then predict test views (with a
  known pose, as in a lab where the board's pose is measured, or with the pose fitted to
  the test view alone, :func:`labkit.calib.board_pose.fit_board_pose`, which leaves only
  the intrinsics to judge).
- :func:`cross_validate_subsets` - calibrate disjoint subsets of the views and map how far
  apart their projections are over the image (:func:`projection_difference_map`), next to
  the spread that the covariance predicts (:mod:`labkit.diagnostics.uncertainty`): if the
  difference is much larger than predicted, the uncertainty is optimistic (a model error
  or correlated detection errors).
- :func:`compare_models_heldout` - leave-one-view-out error of competing lens models
  (e.g. with or without ``k3``): the extra parameter earns its place only if the held-out
  error drops.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_image_size, check_rng
from labkit.calib.board_pose import fit_board_pose
from labkit.diagnostics.checks import check_camera, check_view, per_view_objects, pixel_grid
from labkit.diagnostics.uncertainty import projection_covariance

__all__ = [
    "fit_board_pose",
    "HeldOutErrors",
    "heldout_errors",
    "split_views",
    "projection_difference_map",
    "CrossValidation",
    "cross_validate_subsets",
    "ModelComparison",
    "compare_models_heldout",
]


@dataclass(frozen=True, repr=False)
class HeldOutErrors:
    """Errors of a calibration on views it did not see.

    Attributes
    ----------
    calibration : ZhangCalibration
        Fitted on ``train``.
    train, test : tuple of int
    poses : tuple of RigidTransform
        Pose used for each test view (given or fitted).
    residuals : tuple of (N_v, 2) ndarray
        Observed minus predicted pixels of each test view.
    rms : float
        Over all test points.
    per_view_rms : (T,) ndarray
    """

    calibration: Any
    train: tuple[int, ...]
    test: tuple[int, ...]
    poses: tuple[Any, ...]
    residuals: tuple[NDArray[np.float64], ...]
    rms: float
    per_view_rms: NDArray[np.float64]

    def __repr__(self) -> str:
        return (
            f"HeldOutErrors(train={len(self.train)} views (rms {self.calibration.rms:.4g} px), "
            f"test={len(self.test)} views, held-out rms={self.rms:.4g} px)"
        )


def _indices(idx: Any, nv: int, name: str) -> tuple[int, ...]:
    out = tuple(int(i) for i in np.atleast_1d(np.asarray(idx, dtype=int)))
    if not out:
        raise ValueError(f"`{name}` is empty")
    if any(i < 0 or i >= nv for i in out) or len(set(out)) != len(out):
        raise ValueError(f"`{name}` must hold distinct view indices in [0, {nv}), got {list(out)}")
    return out


def heldout_errors(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    train: Sequence[int],
    test: Sequence[int],
    distortion: str = "radial2",
    test_poses: Sequence[Any] | None = None,
) -> HeldOutErrors:
    """Calibrate on ``train`` views and measure the reprojection error on ``test`` views.

    Parameters
    ----------
    object_points, image_points, image_size
        As for :func:`labkit.calib.zhang.calibrate_zhang`.
    train, test : sequence of int, keyword-only
        Disjoint view indices.
    distortion : str, keyword-only
    test_poses : sequence of RigidTransform, keyword-only
        Known ``T_cam_board`` of the test views; fitted with :func:`fit_board_pose` if
        omitted (6 of the test view's 2N numbers then go into its pose).

    Returns
    -------
    HeldOutErrors

    Examples
    --------
    >>> from labkit.synthetic import (make_camera, make_chessboard, make_board_poses,
    ...                               synthesize_views)
    >>> rng = np.random.default_rng(1)
    >>> cam = make_camera(rng, distortion="mild")
    >>> board = make_chessboard((7, 5), 30.0)
    >>> poses = make_board_poses(rng, 6, board_points=board, camera=cam)
    >>> views = synthesize_views(cam, board, poses)
    >>> h = heldout_errors(board, views, (640, 480), train=[0, 1, 2, 3, 4], test=[5],
    ...                    distortion="brown5")
    >>> h.rms < 1e-6
    True
    """
    from labkit.calib.zhang import calibrate_zhang

    views = list(image_points)
    nv = len(views)
    objs = per_view_objects(object_points, nv)
    tr, te = _indices(train, nv, "train"), _indices(test, nv, "test")
    if set(tr) & set(te):
        raise ValueError(
            f"`train` and `test` share views {sorted(set(tr) & set(te))}: a held-out view must "
            "not be trained on"
        )
    cal = calibrate_zhang(
        [objs[i] for i in tr], [views[i] for i in tr], image_size, distortion=distortion
    )
    cam = cal.camera
    if test_poses is not None and len(test_poses) != len(te):
        raise ValueError(f"got {len(test_poses)} test poses for {len(te)} test views")
    poses, res = [], []
    for k, i in enumerate(te):
        T = test_poses[k] if test_poses is not None else fit_board_pose(cam, objs[i], views[i]).pose
        P, q = check_view(objs[i], views[i])
        poses.append(T)
        res.append(q - cam.project(P, T_cam_world=T))
    sq = np.concatenate([np.sum(r**2, axis=1) for r in res])
    return HeldOutErrors(
        cal,
        tr,
        te,
        tuple(poses),
        tuple(res),
        float(np.sqrt(sq.mean())),
        np.array([np.sqrt(np.mean(np.sum(r**2, axis=1))) for r in res]),
    )


def split_views(
    n_views: int, n_subsets: int = 2, *, rng: np.random.Generator | None = None
) -> list[NDArray[np.intp]]:
    """Split ``range(n_views)`` into ``n_subsets`` disjoint, nearly equal subsets.

    Interleaved (0, 2, 4, ... / 1, 3, 5, ...) without ``rng``; a random permutation with one.

    Examples
    --------
    >>> [s.tolist() for s in split_views(7)]
    [[0, 2, 4, 6], [1, 3, 5]]
    """
    if isinstance(n_views, bool) or not isinstance(n_views, (int, np.integer)) or n_views < 1:
        raise ValueError(f"expected `n_views` to be a positive int, got {n_views!r}")
    if (
        isinstance(n_subsets, bool)
        or not isinstance(n_subsets, (int, np.integer))
        or not 2 <= n_subsets <= n_views
    ):
        raise ValueError(
            f"expected `n_subsets` to be an int in [2, n_views={n_views}], got {n_subsets!r}"
        )
    order = np.arange(n_views) if rng is None else check_rng(rng).permutation(n_views)
    return [np.sort(order[k::n_subsets]) for k in range(n_subsets)]


def projection_difference_map(
    camera_a: Any, camera_b: Any, *, image_size: tuple[int, int] | None = None, step: float = 20.0
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Where camera B images the rays that camera A sees at a grid of pixels, minus those pixels.

    Parameters
    ----------
    camera_a, camera_b : PinholeCamera (or calibration results)
    image_size : (width, height), optional
        Default: camera A's.
    step : float, keyword-only
        Grid spacing in px.

    Returns
    -------
    u : (W,) ndarray
    v : (H,) ndarray
    difference : (H, W, 2) ndarray
        ``project_B(unproject_A(q)) - q`` in px; NaN where a ray cannot be formed (outside
        the invertible region of A's distortion).

    Examples
    --------
    >>> from labkit.models import PinholeCamera
    >>> a = PinholeCamera(500.0, 500.0, 320.0, 240.0, image_size=(640, 480))
    >>> b = PinholeCamera(500.0, 500.0, 321.0, 240.0)
    >>> u, v, d = projection_difference_map(a, b, step=320)
    >>> d[0, 0], d.shape
    (array([1., 0.]), (2, 2, 2))
    """
    a, b = check_camera(camera_a), check_camera(camera_b)
    size = image_size if image_size is not None else a.image_size
    if size is None:
        raise ValueError("pass `image_size`: camera A has none")
    u, v = pixel_grid(check_image_size(size), float(step))
    U, V = np.meshgrid(u, v)
    q = np.column_stack([U.ravel(), V.ravel()])
    rays = a.unproject(q, invalid="nan")
    ok = np.all(np.isfinite(rays), axis=1)
    diff = np.full(q.shape, np.nan)
    diff[ok] = b.project(rays[ok], invalid="nan") - q[ok]
    return u, v, diff.reshape(len(v), len(u), 2)


@dataclass(frozen=True, repr=False)
class CrossValidation:
    """Two calibrations from disjoint view subsets, compared over the image.

    Attributes
    ----------
    calibrations : tuple of two ZhangCalibration
    subsets : tuple of two tuples of int
    u, v : ndarray
        Grid.
    difference : (H, W, 2) ndarray
        ``project_B(unproject_A(q)) - q``.
    predicted_sigma : (H, W) ndarray
        ``sqrt(trace(C_A + C_B))``: the expected length of the difference if both
        covariances are right (independent subsets).
    """

    calibrations: tuple[Any, Any]
    subsets: tuple[tuple[int, ...], tuple[int, ...]]
    u: NDArray[np.float64]
    v: NDArray[np.float64]
    difference: NDArray[np.float64]
    predicted_sigma: NDArray[np.float64]

    @property
    def norm(self) -> NDArray[np.float64]:
        """``(H, W)`` length of the difference (px)."""
        return np.sqrt(np.sum(self.difference**2, axis=2))

    @property
    def ratio(self) -> float:
        """RMS observed difference / RMS predicted: about 1 if the covariance is honest."""
        ok = np.isfinite(self.norm) & np.isfinite(self.predicted_sigma)
        return float(np.sqrt(np.mean(self.norm[ok] ** 2) / np.mean(self.predicted_sigma[ok] ** 2)))

    def __repr__(self) -> str:
        n = self.norm
        return (
            f"CrossValidation(subsets of {len(self.subsets[0])} and {len(self.subsets[1])} views, "
            f"difference rms {np.sqrt(np.nanmean(n**2)):.3g} px (max {np.nanmax(n):.3g}), "
            f"predicted rms {np.sqrt(np.nanmean(self.predicted_sigma**2)):.3g} px, "
            f"ratio {self.ratio:.2f})"
        )


def cross_validate_subsets(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    subsets: Sequence[Sequence[int]] | None = None,
    rng: np.random.Generator | None = None,
    distortion: str = "radial2",
    step: float = 20.0,
) -> CrossValidation:
    """Calibrate two disjoint subsets of views and compare their projections over the image.

    Parameters
    ----------
    object_points, image_points, image_size
        As for :func:`labkit.calib.zhang.calibrate_zhang`.
    subsets : two sequences of int, keyword-only
        Default :func:`split_views` (interleaved, or random with ``rng``).
    rng : numpy.random.Generator, keyword-only
    distortion : str, keyword-only
    step : float, keyword-only
        Grid spacing of the maps (px).

    Returns
    -------
    CrossValidation

    Notes
    -----
    Each calibration's intrinsics covariance ``C`` predicts the projection covariance of a
    fixed ray (see :mod:`labkit.diagnostics.uncertainty`); for independent subsets the
    difference has covariance ``C_A + C_B``, so its expected squared length is the trace.

    Examples
    --------
    >>> from labkit.synthetic import (make_camera, make_chessboard, make_board_poses,
    ...                               synthesize_views)
    >>> rng = np.random.default_rng(3)
    >>> cam = make_camera(rng, distortion="mild")
    >>> board = make_chessboard((7, 5), 30.0)
    >>> poses = make_board_poses(rng, 8, board_points=board, camera=cam)
    >>> views = synthesize_views(cam, board, poses, noise_px=0.2, rng=rng)
    >>> cv = cross_validate_subsets(board, views, (640, 480), step=80)
    >>> cv.difference.shape, 0.2 < cv.ratio < 5
    ((6, 8, 2), True)
    """
    from labkit.calib.zhang import calibrate_zhang

    views = list(image_points)
    nv = len(views)
    objs = per_view_objects(object_points, nv)
    subs = split_views(nv, 2, rng=rng) if subsets is None else list(subsets)
    if len(subs) != 2:
        raise ValueError(f"expected two subsets, got {len(subs)}")
    a, b = _indices(subs[0], nv, "subsets[0]"), _indices(subs[1], nv, "subsets[1]")
    if set(a) & set(b):
        raise ValueError(
            f"the subsets share views {sorted(set(a) & set(b))}; they must be disjoint"
        )
    cals = [
        calibrate_zhang(
            [objs[i] for i in s], [views[i] for i in s], image_size, distortion=distortion
        )
        for s in (a, b)
    ]
    u, v, diff = projection_difference_map(
        cals[0].camera, cals[1].camera, image_size=image_size, step=step
    )
    U, V = np.meshgrid(u, v)
    q = np.column_stack([U.ravel(), V.ravel()])
    tr = np.zeros(q.shape[0])
    for c in cals:
        tr += np.trace(projection_covariance(c, q), axis1=1, axis2=2)
    return CrossValidation(
        (cals[0], cals[1]), (a, b), u, v, diff, np.sqrt(tr).reshape(len(v), len(u))
    )


@dataclass(frozen=True, repr=False)
class ModelComparison:
    """Training and leave-one-view-out errors of several lens models.

    Attributes
    ----------
    models : tuple of str
    train_rms : (M,) ndarray
        RMS of the calibration on all views.
    heldout_rms : (M,) ndarray
        RMS over all held-out points (each view predicted by a calibration without it).
    per_view_heldout : (M, V) ndarray
    n_params : (M,) ndarray of int
        Free intrinsics of each model.
    """

    models: tuple[str, ...]
    train_rms: NDArray[np.float64]
    heldout_rms: NDArray[np.float64]
    per_view_heldout: NDArray[np.float64]
    n_params: NDArray[np.int64]

    @property
    def best(self) -> str:
        """The model with the smallest held-out RMS."""
        return self.models[int(np.argmin(self.heldout_rms))]

    def table(self) -> str:
        """One line per model."""
        lines = [f"{'model':>8} {'params':>6} {'train rms':>10} {'held-out rms':>13}"]
        lines += [
            f"{m:>8} {n:6d} {t:10.4f} {h:13.4f}"
            for m, n, t, h in zip(
                self.models, self.n_params, self.train_rms, self.heldout_rms, strict=True
            )
        ]
        return "\n".join(lines)

    def __repr__(self) -> str:
        held = np.round(self.heldout_rms, 4).tolist()
        return f"ModelComparison(models={self.models}, heldout_rms={held}, best={self.best!r})"


def compare_models_heldout(
    object_points: Sequence[ArrayLike] | ArrayLike,
    image_points: Sequence[ArrayLike],
    image_size: tuple[int, int],
    *,
    models: Sequence[str] = ("brown4", "brown5"),
) -> ModelComparison:
    """Compare lens models by their leave-one-view-out reprojection error.

    For each model and each view ``v``: calibrate on the other views, fit the pose of ``v``
    alone (:func:`fit_board_pose`) and measure its error. ``V + 1`` calibrations per model.

    Examples
    --------
    >>> from labkit.synthetic import (make_camera, make_chessboard, make_board_poses,
    ...                               synthesize_views)
    >>> rng = np.random.default_rng(2)
    >>> cam = make_camera(rng, distortion="mild")
    >>> board = make_chessboard((7, 5), 30.0)
    >>> poses = make_board_poses(rng, 6, board_points=board, camera=cam)
    >>> views = synthesize_views(cam, board, poses, noise_px=0.2, rng=rng)
    >>> mc = compare_models_heldout(board, views, (640, 480), models=("none", "radial2"))
    >>> mc.best
    'radial2'
    """
    from labkit.calib.zhang import DISTORTION_MODELS, calibrate_zhang

    views = list(image_points)
    nv = len(views)
    objs = per_view_objects(object_points, nv)
    ms = tuple(models)
    if not ms:
        raise ValueError("expected at least one model")
    for m in ms:
        if m not in DISTORTION_MODELS:
            raise ValueError(f"unknown model {m!r}; choose from {tuple(DISTORTION_MODELS)}")
    train, held, per, npar = [], [], [], []
    for m in ms:
        cal = calibrate_zhang(objs, views, image_size, distortion=m)
        train.append(cal.rms)
        npar.append(len(cal.param_names))
        sq_all, pv = [], []
        for i in range(nv):
            h = heldout_errors(
                objs,
                views,
                image_size,
                train=[k for k in range(nv) if k != i],
                test=[i],
                distortion=m,
            )
            sq_all.append(np.sum(h.residuals[0] ** 2, axis=1))
            pv.append(h.per_view_rms[0])
        held.append(float(np.sqrt(np.concatenate(sq_all).mean())))
        per.append(pv)
    return ModelComparison(
        ms, np.array(train), np.array(held), np.array(per), np.array(npar, dtype=np.int64)
    )
