r"""A galvanometric laser scanner with ground truth: the mirror's physics, the stage, the target.

The bench of Yang et al., "Modeling and Calibration of the Galvanometric Laser Scanning
Three-Dimensional Measurement System" (*Nanomanufacturing and Metrology*, 2018), in
software, with everything its calibration model leaves out available as a knob:

- :class:`GalvoMirror` the **physics** of a one-mirror scanner: a line laser reflected by a
  mirror on the galvo shaft. The mirror turns by ``U_gal / (V per mechanical degree)``;
  the reflected light sheet turns by **twice** that; the voltage reaching the galvo is the
  commanded one times a **D/A gain** (the paper blames its D/A card for measuring
  0.958 V/° against an ideal 1 V/°); the mirror surface can sit a distance **off the
  shaft** (then the planes do not all contain one line).
- :class:`GalvoBench` camera (pinhole with radial distortion) + target on a linear stage
  (moving along the target's normal, or **misaligned**) + mirror; the stripe where the
  sheet meets the target, as exact points, as noisy pixels (fast, for Monte Carlo runs) or
  as a rendered image; the 20-view chessboard capture through the same camera, whose
  last view is the target on the stage (the world frame).
- :class:`Sphere` and :class:`Box` (a standard ball, gauge blocks) scanned by the sheet with
  **shadowing** (a point is lit only if the segment to the light's virtual source is
  free) and occlusion, analytically (:func:`scan_objects`) or ray-cast into an image
  (:func:`render_objects`).

:func:`make_galvo_bench` builds the named cases: ``"seed"`` (D/A gain error, aligned
stage), ``"ideal"`` (no gain error: ``a`` equals the galvo's specification),
``"misaligned_stage"`` (the stage moves along the camera axis while the target is tilted
by 10°, breaking the paper's assumption that it moves along the target normal) and
``"mirror_offset"`` (2 mm between mirror surface and shaft).

Frames: camera ``cam`` (x right, y down, z forward), world ``W`` (the target at the
reference stage position, z away from the camera), galvo ``G`` (the paper's: ``Y_G`` up
the shaft, ``X_G`` the plane normal at ``U_0`` facing the camera, origin where the shaft
meets ``Y_W = 0``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit._validate import check_positive, check_rng, check_vector
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_euler, RigidTransform
from labkit.models import BrownConrady, PinholeCamera
from labkit.synthetic.boards import make_chessboard
from labkit.synthetic.images import RayCache, checker_albedo, render_board_image
from labkit.synthetic.laser import stripe_truth
from labkit.synthetic.poses import make_board_poses

__all__ = [
    "GalvoMirror",
    "GalvoBench",
    "Sphere",
    "Box",
    "make_galvo_bench",
    "BENCH_CASES",
    "SEED_VOLTS",
    "SEED_POSITIONS",
    "PAPER_VOLTS",
    "PAPER_POSITIONS",
    "scan_objects",
    "render_objects",
    "make_gauge_blocks",
]

#: The paper's protocol: six voltages (planes) ...
SEED_VOLTS: tuple[float, ...] = (-5.0, -3.0, -1.0, 1.0, 3.0, 5.0)
#: ... at six stage positions 5 mm apart ("move six times ... 5 mm each time").
SEED_POSITIONS: tuple[float, ...] = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0)
#: The paper's protocol (Yang et al. 2018) under the names the lab uses.
PAPER_VOLTS = SEED_VOLTS
PAPER_POSITIONS = SEED_POSITIONS
#: The named benches of :func:`make_galvo_bench` (``"paper"`` and ``"seed"`` are the same
#: bench: the paper's numbers).
BENCH_CASES: tuple[str, ...] = ("paper", "seed", "ideal", "misaligned_stage", "mirror_offset")


def _dir(frame: NDArray[np.float64], deg: float) -> NDArray[np.float64]:
    """``cos a x_S + sin a z_S`` for the shaft frame's columns (x_S, y_S, z_S)."""
    a = math.radians(deg)
    return math.cos(a) * frame[:, 0] + math.sin(a) * frame[:, 2]


@dataclass(frozen=True)
class GalvoMirror:
    r"""A one-mirror galvanometer reflecting a line laser: the light sheet at each voltage.

    Parameters
    ----------
    T_cam_shaft : RigidTransform
        The shaft frame S in the camera: origin on the shaft axis, ``y_S`` up the shaft,
        ``z_S = x_S x y_S``. Angles below are measured in S's x-z plane, from ``x_S``
        towards ``z_S``.
    incident_deg : float
        Direction the laser light travels towards the mirror.
    mirror_deg0 : float
        Direction of the mirror's normal at 0 V.
    volts_per_mech_deg : float
        The galvo's specification: volts per degree of **mirror** rotation.
    dac_gain : float
        Volts at the galvo per commanded volt (1 = a perfect D/A converter).
    mirror_offset : float
        Distance (mm) of the mirror surface from the shaft axis.
    laser_distance : float
        Distance (mm) of the laser's emission point from the shaft, back along the beam.

    Notes
    -----
    With mirror normal :math:`m(\varphi)` and incident direction :math:`d_{in}` (both in
    the x-z plane of S), the reflected direction is :math:`d_{out} = d_{in} - 2 (d_{in}
    \cdot m) m`: when the mirror turns by :math:`\Delta\varphi` it turns by
    :math:`2\Delta\varphi`. The sheet contains the shaft direction and :math:`d_{out}`, so
    its normal :math:`y_S \times d_{out}` turns by :math:`2\Delta\varphi` too, about the
    shaft. It passes through the point where the beam meets the mirror, which is on the
    shaft only when ``mirror_offset = 0``. The light comes from the laser's mirror image
    (the virtual source), used for shadows. The plane's scale factor is therefore
    :math:`a = \text{volts\_per\_mech\_deg} / (2\,\text{dac\_gain})` V/°.

    Examples
    --------
    >>> m = GalvoMirror(RigidTransform(), incident_deg=180.0, mirror_deg0=-45.0,
    ...                 volts_per_mech_deg=2.0, dac_gain=1.0)
    >>> m.volts_per_deg, round(m.angle_deg(1.0, u0=0.0), 12)
    (1.0, 1.0)
    """

    T_cam_shaft: RigidTransform = field(default_factory=RigidTransform)
    incident_deg: float = 180.0
    mirror_deg0: float = -45.0
    volts_per_mech_deg: float = 2.0
    dac_gain: float = 1.0
    mirror_offset: float = 0.0
    laser_distance: float = 40.0

    def __post_init__(self) -> None:
        if not isinstance(self.T_cam_shaft, RigidTransform):
            raise TypeError("expected `T_cam_shaft` to be a labkit.geometry.RigidTransform")
        check_positive(self.volts_per_mech_deg, name="volts_per_mech_deg")
        check_positive(self.dac_gain, name="dac_gain")
        check_positive(self.laser_distance, name="laser_distance")

    # -- scale factors
    @property
    def volts_per_deg(self) -> float:
        """The true scale factor :math:`a` of the light sheet (V/°), D/A gain included."""
        return self.volts_per_mech_deg / (2.0 * self.dac_gain)

    @property
    def ideal_volts_per_deg(self) -> float:
        """The specification's :math:`a` of the sheet (V/°): a perfect D/A converter."""
        return self.volts_per_mech_deg / 2.0

    def mirror_deg(self, volts: float) -> float:
        """Mirror normal angle (degrees in S) at commanded voltage ``volts``."""
        return self.mirror_deg0 + self.dac_gain * float(volts) / self.volts_per_mech_deg

    def angle_deg(self, volts: float, *, u0: float = 0.0) -> float:
        """Rotation of the sheet (degrees) from its position at ``u0``: twice the mirror's."""
        return 2.0 * (self.mirror_deg(volts) - self.mirror_deg(u0))

    # -- geometry in the camera frame
    @property
    def shaft_cam(self) -> NDArray[np.float64]:
        """Unit shaft direction ``y_S`` in the camera frame."""
        return np.asarray(self.T_cam_shaft.R[:, 1])

    def _optics(self, volts: float) -> tuple[NDArray[np.float64], ...]:
        F = self.T_cam_shaft.R
        O = self.T_cam_shaft.t
        d_in = _dir(F, self.incident_deg)
        m = _dir(F, self.mirror_deg(volts))
        L = O - self.laser_distance * d_in
        den = float(m @ d_in)
        if abs(den) < 1e-9:
            raise DegenerateConfigurationError("the beam grazes the mirror at this voltage")
        s = (self.mirror_offset - float(m @ (L - O))) / den
        H = L + s * d_in
        d_out = d_in - 2.0 * float(d_in @ m) * m
        n = np.cross(F[:, 1], d_out)
        n /= np.linalg.norm(n)
        source = L - 2.0 * (float(m @ (L - O)) - self.mirror_offset) * m
        return n, H, d_out, source

    def plane_cam(self, volts: float) -> tuple[NDArray[np.float64], float]:
        """Return the light sheet ``n . p = d`` in the camera frame at commanded ``volts``."""
        n, H, _, _ = self._optics(volts)
        return n, float(n @ H)

    def source_cam(self, volts: float) -> NDArray[np.float64]:
        """Return the sheet's virtual source (the laser's mirror image), camera frame."""
        return self._optics(volts)[3]

    def beam_cam(self, volts: float) -> NDArray[np.float64]:
        """Return the unit direction of the reflected central ray, camera frame."""
        return self._optics(volts)[2]


_RAYS: dict[Any, RayCache] = {}


def _ray_cache(camera: Any, image_size: tuple[int, int], supersample: int) -> RayCache:
    """One :class:`RayCache` per camera model (unprojecting a frame's rays takes ~1 s)."""
    key = (camera, tuple(image_size), int(supersample))
    if key not in _RAYS:
        if len(_RAYS) >= 4:
            _RAYS.pop(next(iter(_RAYS)))
        _RAYS[key] = RayCache(camera, image_size, supersample)
    return _RAYS[key]


_BOX_RAYS: dict[Any, NDArray[np.float64]] = {}


def _box_rays(camera: Any, box: tuple[int, int, int, int], ss: int) -> NDArray[np.float64]:
    """Return the unit rays of an image box's sub-pixels (cached: scans repeat the box)."""
    key = (camera, box, ss)
    if key not in _BOX_RAYS:
        if len(_BOX_RAYS) >= 8:
            _BOX_RAYS.pop(next(iter(_BOX_RAYS)))
        u0, v0, u1, v1 = box
        off = (np.arange(ss) + 0.5) / ss - 0.5
        us = (np.arange(u0, u1)[:, None] + off[None, :]).ravel()
        vs = (np.arange(v0, v1)[:, None] + off[None, :]).ravel()
        uu, vv = np.meshgrid(us, vs)
        rays = camera.unproject(np.column_stack([uu.ravel(), vv.ravel()]), invalid="nan")
        _BOX_RAYS[key] = rays.reshape(vv.shape + (3,))
    return _BOX_RAYS[key]


class _SheetAtU0:
    """Adapter giving :func:`labkit.synthetic.laser.stripe_truth` a ``LaserPlaneModel`` face."""

    def __init__(self, mirror: GalvoMirror, u0: float) -> None:
        self.mirror, self.u0 = mirror, u0

    def plane_cam(self, volts: float) -> tuple[NDArray[np.float64], float]:
        return self.mirror.plane_cam(volts)

    def angle_deg(self, volts: float) -> float:
        return self.mirror.angle_deg(volts, u0=self.u0)


@dataclass(frozen=True)
class Sphere:
    """A ball: ``centre`` (3,) in the world frame (mm) and ``radius`` (mm)."""

    centre: NDArray[np.float64]
    radius: float
    albedo: float = 0.9

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", check_vector(self.centre, 3, name="centre"))
        check_positive(self.radius, name="radius")


@dataclass(frozen=True)
class Box:
    """A rectangular block: ``T_world_box`` (its centre and axes) and full ``size`` (3,) mm."""

    T_world_box: RigidTransform
    size: NDArray[np.float64]
    albedo: float = 0.8

    def __post_init__(self) -> None:
        s = check_vector(self.size, 3, name="size")
        if np.any(s <= 0):
            raise ValueError(f"expected a positive box `size`, got {s}")
        object.__setattr__(self, "size", s)


@dataclass(frozen=True)
class GalvoBench:
    """Camera, target on a linear stage and galvo mirror, with ground truth.

    Parameters
    ----------
    camera : PinholeCamera
    T_cam_world : RigidTransform
        The target at the reference stage position: the world frame.
    mirror : GalvoMirror
    stage_axis_world : (3,) array_like
        Unit direction the target moves per mm of stage reading (world frame); the paper's
        assumption is ``(0, 0, 1)``.
    u0 : float
        The voltage that defines the true ``X_G``.
    pattern_size, square_size
        The target's chessboard (inner corners; mm).
    name : str
    """

    camera: PinholeCamera
    T_cam_world: RigidTransform
    mirror: GalvoMirror
    stage_axis_world: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    u0: float = SEED_VOLTS[0]
    pattern_size: tuple[int, int] = (9, 6)
    square_size: float = 25.0
    name: str = "custom"

    def __post_init__(self) -> None:
        a = check_vector(self.stage_axis_world, 3, name="stage_axis_world")
        object.__setattr__(self, "stage_axis_world", a / np.linalg.norm(a))

    # -- truth
    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the camera."""
        assert self.camera.image_size is not None  # noqa: S101 - set by make_galvo_bench
        return self.camera.image_size

    @property
    def volts_per_deg(self) -> float:
        """The true scale factor :math:`a` (V/°)."""
        return self.mirror.volts_per_deg

    @property
    def ideal_volts_per_deg(self) -> float:
        """The galvo specification's :math:`a` (V/°)."""
        return self.mirror.ideal_volts_per_deg

    @property
    def stage_tilt_deg(self) -> float:
        """Angle between the stage's direction and the target normal (0 when aligned)."""
        return math.degrees(math.acos(min(1.0, abs(float(self.stage_axis_world[2])))))

    @property
    def camera_centre_world(self) -> NDArray[np.float64]:
        """The camera centre in the world frame."""
        return -self.T_cam_world.R.T @ self.T_cam_world.t

    def plane_cam(self, volts: float) -> tuple[NDArray[np.float64], float]:
        """Return the true light sheet ``n . p = d`` in the camera frame."""
        return self.mirror.plane_cam(volts)

    def plane_world(self, volts: float) -> tuple[NDArray[np.float64], float]:
        """Return the true light sheet ``n . p = d`` in the world frame."""
        n, d = self.mirror.plane_cam(volts)
        T = self.T_cam_world
        nw = T.R.T @ n
        return nw, float(d - n @ T.t)

    @property
    def shaft_world(self) -> NDArray[np.float64]:
        """True shaft direction (up) in the world frame."""
        return self.T_cam_world.R.T @ self.mirror.shaft_cam

    @property
    def T_world_galvo(self) -> RigidTransform:
        """The true galvo frame (the paper's R2, T2) in the world frame.

        ``Y_G`` the shaft (up), ``X_G`` the sheet normal at :attr:`u0` facing the camera
        (made perpendicular to the shaft), ``Z_G = X_G x Y_G``; the origin where the
        shaft axis crosses ``Y_W = 0``.
        """
        T = self.T_cam_world
        y = self.shaft_world
        n, d = self.plane_world(self.u0)
        if n @ self.camera_centre_world - d < 0:
            n = -n
        x = n - (n @ y) * y
        x /= np.linalg.norm(x)
        p = T.R.T @ (self.mirror.T_cam_shaft.t - T.t)  # a point of the shaft, world
        if abs(y[1]) < 1e-9:
            raise DegenerateConfigurationError("the shaft lies in the plane Y_W = 0")
        origin = p - (p[1] / y[1]) * y
        origin[1] = 0.0
        return RigidTransform(np.column_stack([x, y, np.cross(x, y)]), origin)

    def angle_deg(self, volts: ArrayLike) -> NDArray[np.float64]:
        """Return the true sheet angle(s) (degrees) relative to :attr:`u0`."""
        U = np.atleast_1d(np.asarray(volts, dtype=np.float64))
        return np.array([self.mirror.angle_deg(u, u0=self.u0) for u in U])

    # -- the stage
    def target_z(self, position: float) -> float:
        """Return the true ``Z_W`` of the target plane at a stage reading (mm)."""
        return float(position) * float(self.stage_axis_world[2])

    def T_cam_target(self, position: float) -> RigidTransform:
        """Return the true pose of the target at a stage reading."""
        T = self.T_cam_world
        return RigidTransform(T.R, T.t + T.R @ (float(position) * self.stage_axis_world))

    # -- stripes on the target
    def stripe_points(self, volts: float, position: float, *, n: int = 200) -> NDArray[np.float64]:
        """``(n, 3)`` exact world points where the sheet meets the target (board + border)."""
        truth = stripe_truth(
            _SheetAtU0(self.mirror, self.u0),  # type: ignore[arg-type]
            self.T_cam_target(position),
            volts,
            self.pattern_size,
            self.square_size,
            n=n,
        )
        p_cam = truth["stripe_points_cam"]
        return self.T_cam_world.inverse.apply(p_cam) if len(p_cam) else np.empty((0, 3))

    def stripe_pixels(
        self,
        volts: float,
        position: float,
        *,
        n: int = 120,
        noise_px: float = 0.0,
        rng: np.random.Generator | int | None = None,
    ) -> NDArray[np.float64]:
        """Pixels of the stripe (exact, or with Gaussian noise of ``noise_px`` on ``u``).

        The fast path for Monte Carlo runs: the true stripe line sampled at ``n`` points and
        projected, keeping those inside the image; the noise goes across the (near
        vertical) stripe, as a row-wise centre extraction makes it.
        """
        p = self.stripe_points(volts, position, n=n)
        q = self.camera.project(p, T_cam_world=self.T_cam_world)
        w, h = self.image_size
        q = q[(q[:, 0] >= 0) & (q[:, 0] <= w - 1) & (q[:, 1] >= 0) & (q[:, 1] <= h - 1)]
        if noise_px > 0:
            if rng is None:
                raise ValueError("`noise_px` > 0 needs `rng`, e.g. rng=np.random.default_rng(0)")
            q = q.copy()
            q[:, 0] += check_rng(rng).normal(0.0, noise_px, q.shape[0])
        return q

    @property
    def _rays(self) -> RayCache:
        return _ray_cache(self.camera, self.image_size, 2)

    @cached_property
    def _targets(self) -> dict[tuple[float, float], tuple[Any, ...]]:
        return {}

    def _target(self, position: float, ambient: float) -> tuple[Any, ...]:
        """Per stage position: ray depths on the target, target mask, ambient image."""
        key = (float(position), float(ambient))
        cache = self._targets
        if key not in cache:
            if len(cache) > 16:
                cache.clear()
            rays = self._rays
            T = self.T_cam_target(position)
            xy, hit, _ = rays.hit_plane(T)
            albedo = checker_albedo(xy, self.pattern_size, self.square_size, background=0.0)
            on = hit & (albedo > 0)
            nz = T.R[:, 2].astype(np.float32)
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = np.float32(nz @ T.t) / (rays.rays @ nz)
            lam = np.where(on, lam, np.float32(np.nan))
            base = rays.downsample(np.where(on, 255.0 * ambient * albedo, 0.0))
            cache[key] = (lam, on, base)
        return cache[key]

    def render_stripe(
        self,
        volts: float,
        position: float,
        *,
        noise_std: float = 0.0,
        rng: np.random.Generator | int | None = None,
        sheet_sigma: float = 0.8,
        peak: float = 180.0,
        ambient: float = 0.25,
    ) -> NDArray[np.uint8]:
        """Render the stripe image at ``(volts, position)`` (8-bit, 2x2 supersampled).

        ``255 ambient albedo`` of the dimmed chessboard plus ``peak exp(-dist^2 / 2
        sigma^2)`` of the light sheet (``sheet_sigma`` mm thick), as
        :func:`labkit.synthetic.laser.render_stripe_image` draws it (a test checks they
        agree), with the target's rays cached per stage position so a frame takes tens of
        milliseconds; ``peak = 0`` gives the laser-off frame.
        """
        check_positive(sheet_sigma, name="sheet_sigma")
        lam, on, base = self._target(position, ambient)
        img = base.copy()
        if peak > 0:
            n, d = self.plane_cam(volts)
            dist = lam * (self._rays.rays @ n.astype(np.float32)) - np.float32(d)
            near = on & (np.abs(dist) < 6.0 * sheet_sigma)
            cols = np.flatnonzero(near.any(axis=0))
            if cols.size:  # only the band of columns the sheet touches
                ss = self._rays.supersample
                c0, c1 = (cols[0] // ss) * ss, (cols[-1] // ss + 1) * ss
                band = near[:, c0:c1]
                sheet = np.zeros(band.shape, dtype=np.float32)
                sheet[band] = np.exp(-0.5 * (dist[:, c0:c1][band] / np.float32(sheet_sigma)) ** 2)
                img[:, c0 // ss : c1 // ss] += self._rays.downsample(float(peak) * sheet)
        if noise_std > 0:
            if rng is None:
                raise ValueError("`noise_std` > 0 needs `rng`, e.g. rng=np.random.default_rng(0)")
            img = img + check_rng(rng).normal(0.0, noise_std, img.shape)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    # -- the camera calibration capture
    def board_views(
        self,
        rng: np.random.Generator | int,
        n_views: int = 20,
        *,
        noise_std: float = 1.0,
        supersample: int = 3,
    ) -> tuple[list[NDArray[np.uint8]], list[RigidTransform]]:
        """Render a chessboard capture through the bench's camera; the last view is the stage.

        ``n_views - 1`` random well-conditioned poses, then the target on the stage at the
        reference position (``T_cam_world``): the paper's twenty images.

        Returns
        -------
        images : list of (H, W) uint8
        poses : list of RigidTransform
            The true ``T_cam_board`` of each view.
        """
        gen = check_rng(rng)
        board = make_chessboard(self.pattern_size, self.square_size)
        poses = make_board_poses(
            gen, n_views - 1, board_points=board, camera=self.camera, tilt_deg=(15.0, 45.0)
        )
        poses.append(self.T_cam_world)
        images = []
        for T in poses:
            img, _ = render_board_image(
                self.camera,
                T,
                self.pattern_size,
                self.square_size,
                supersample=supersample,
                noise_std=noise_std,
                rng=gen,
            )
            images.append(img)
        return images, poses

    def truth(self) -> dict[str, Any]:
        """JSON-ready ground truth (for a capture manifest)."""
        T = self.T_world_galvo
        return {
            "bench": self.name,
            "volts_per_deg": self.volts_per_deg,
            "ideal_volts_per_deg": self.ideal_volts_per_deg,
            "u0": self.u0,
            "dac_gain": self.mirror.dac_gain,
            "mirror_offset_mm": self.mirror.mirror_offset,
            "stage_axis_world": self.stage_axis_world.tolist(),
            "T_cam_world": self.T_cam_world.as_matrix().tolist(),
            "T_world_galvo": T.as_matrix().tolist(),
            "camera": {
                "K": self.camera.K.tolist(),
                "dist_coeffs": self.camera.dist_coeffs.tolist(),
                "image_size": list(self.image_size),
            },
        }


def make_galvo_bench(
    case: str = "seed",
    *,
    image_size: tuple[int, int] = (640, 480),
    k1: float = -0.12,
    dac_gain: float | None = None,
    mirror_offset: float | None = None,
    stage_tilt_deg: float | None = None,
    target_tilt_deg: float = 10.0,
    distance: float = 450.0,
    baseline: float = 150.0,
) -> GalvoBench:
    r"""Build one of the named benches (:data:`BENCH_CASES`), optionally with changed knobs.

    Parameters
    ----------
    case : {"paper", "seed", "ideal", "misaligned_stage", "mirror_offset"}
        ``"paper"`` (or its older name ``"seed"``): a D/A converter 4.4 % hot
        (``dac_gain = 1 / 0.958``), so the plane turns by 1/0.958 °/V and
        :math:`a = 0.958` V/° against the specification's 1 V/° (the paper's numbers),
        stage along the target normal, mirror on the shaft.
        ``"ideal"``: a perfect D/A converter. ``"misaligned_stage"``: as ``"paper"`` but
        the stage moves along the camera's optical axis while the target is tilted by
        ``target_tilt_deg`` (so it also moves sideways and only ``cos 10°`` of each step is
        along the normal). ``"mirror_offset"``: as ``"paper"`` with the mirror surface
        2 mm off the shaft.
    image_size : (width, height), keyword-only
    k1 : float, keyword-only
        The lens's radial distortion (the paper's Eq. 2 has one coefficient).
    dac_gain, mirror_offset : float, optional, keyword-only
        Override the case's values.
    stage_tilt_deg : float, optional, keyword-only
        Tilt the stage's direction away from the target normal (about the world x axis).
    target_tilt_deg, distance, baseline : float, keyword-only
        Target tilt about the camera x axis, its distance from the camera (mm) and the
        galvo's distance to the right of the camera (mm).

    Returns
    -------
    GalvoBench

    Examples
    --------
    >>> bench = make_galvo_bench("seed")
    >>> round(bench.volts_per_deg, 6), bench.ideal_volts_per_deg, bench.stage_tilt_deg
    (0.958, 1.0, 0.0)
    >>> round(make_galvo_bench("misaligned_stage").stage_tilt_deg, 6)
    10.0
    """
    if case not in BENCH_CASES:
        raise ValueError(f"unknown bench case {case!r}; choose one of {BENCH_CASES}")
    w, h = image_size
    f = (w / 2) / math.tan(math.radians(50.0) / 2)
    camera = PinholeCamera(
        f,
        f,
        (w - 1) / 2 + 3.2,
        (h - 1) / 2 - 2.1,
        distortion=BrownConrady(k1=k1) if k1 else None,
        image_size=(w, h),
    )
    cols, rows = 9, 6
    s = 25.0
    centre = np.array([(cols - 1) * s / 2, (rows - 1) * s / 2, 0.0])
    R = R_from_euler("x", [target_tilt_deg], degrees=True)
    T_cam_world = RigidTransform(R, np.array([0.0, 0.0, distance]) - R @ centre)
    gain = {"ideal": 1.0}.get(case, 1.0 / 0.958) if dac_gain is None else float(dac_gain)
    offset = (2.0 if case == "mirror_offset" else 0.0) if mirror_offset is None else mirror_offset
    # shaft frame: 'baseline' mm right of the camera, slightly above, shaft up (-y_cam)
    O_S = np.array([baseline, -10.0, 0.0])
    F = np.column_stack([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    T_cam_shaft = RigidTransform(F, O_S)
    incident = 180.0  # the laser sits to the right, shining along -x_cam
    aim = np.array([0.0, 0.0, distance + 10.0]) - O_S
    aim_s = F.T @ aim
    out_deg = math.degrees(math.atan2(aim_s[2], aim_s[0]))
    d_in = np.array([math.cos(math.radians(incident)), math.sin(math.radians(incident))])
    d_out = np.array([math.cos(math.radians(out_deg)), math.sin(math.radians(out_deg))])
    bis = d_out - d_in
    mirror0 = math.degrees(math.atan2(bis[1], bis[0]))
    mirror = GalvoMirror(
        T_cam_shaft,
        incident_deg=incident,
        mirror_deg0=mirror0,
        volts_per_mech_deg=2.0,
        dac_gain=gain,
        mirror_offset=offset,
    )
    if case == "misaligned_stage":
        axis = R.T @ np.array([0.0, 0.0, 1.0])  # the camera's axis, in the world frame
    else:
        axis = np.array([0.0, 0.0, 1.0])
    if stage_tilt_deg is not None:
        axis = R_from_euler("x", [stage_tilt_deg], degrees=True) @ np.array([0.0, 0.0, 1.0])
    return GalvoBench(
        camera=camera,
        T_cam_world=T_cam_world,
        mirror=mirror,
        stage_axis_world=axis,
        u0=SEED_VOLTS[0],
        pattern_size=(cols, rows),
        square_size=s,
        name=case,
    )


# ----------------------------------------------------------------------- objects
def _hit_sphere(
    o: NDArray[np.float64], v: NDArray[np.float64], c: NDArray[np.float64], r: float
) -> NDArray[np.float64]:
    """Nearest positive ray parameter of rays ``o + t v`` (unit ``v``) on a sphere; inf if none."""
    oc = o - c
    b = np.sum(v * oc, axis=-1)
    cc = np.sum(oc * oc, axis=-1) - r * r
    disc = b * b - cc
    with np.errstate(invalid="ignore"):
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
    t1, t2 = -b - sq, -b + sq
    t = np.where(t1 > 1e-9, t1, np.where(t2 > 1e-9, t2, np.inf))
    return np.where(np.isfinite(t), t, np.inf)


def _hit_box(
    o: NDArray[np.float64], v: NDArray[np.float64], box: Box
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Slab test: nearest positive ray parameter on a box (inf if none) and the hit axis."""
    T = box.T_world_box
    ob = (o - T.t) @ T.R
    vb = v @ T.R
    half = box.size / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / vb
        t_lo = (-half - ob) * inv
        t_hi = (half - ob) * inv
    t_near = np.minimum(t_lo, t_hi)
    t_far = np.maximum(t_lo, t_hi)
    t_near = np.where(np.isnan(t_near), -np.inf, t_near)
    t_far = np.where(np.isnan(t_far), np.inf, t_far)
    t_enter = t_near.max(axis=-1)
    axis = t_near.argmax(axis=-1)
    t_exit = t_far.min(axis=-1)
    ok = (t_enter <= t_exit) & (t_exit > 1e-9)
    t = np.where(ok, np.where(t_enter > 1e-9, t_enter, t_exit), np.inf)
    return t, axis


def _surface(
    objects: Sequence[Sphere | Box], o: NDArray[np.float64], v: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64]]:
    """Nearest hit of rays among objects: ``t``, object index (-1 none), unit normals."""
    t_best = np.full(v.shape[:-1], np.inf)
    idx = np.full(v.shape[:-1], -1, dtype=np.intp)
    normals = np.zeros(v.shape)
    for k, obj in enumerate(objects):
        if isinstance(obj, Sphere):
            t = _hit_sphere(o, v, obj.centre, obj.radius)
            better = t < t_best
            p = o + t[..., None] * v
            nrm = (p - obj.centre) / obj.radius
        else:
            t, ax = _hit_box(o, v, obj)
            better = t < t_best
            T = obj.T_world_box
            p = o + np.where(np.isfinite(t), t, 0.0)[..., None] * v
            pb = (p - T.t) @ T.R
            sign = np.sign(np.take_along_axis(pb, ax[..., None], axis=-1))
            e = np.zeros(v.shape)
            np.put_along_axis(e, ax[..., None], sign, axis=-1)
            nrm = e @ T.R.T
        t_best = np.where(better, t, t_best)
        idx = np.where(better, k, idx)
        normals = np.where(better[..., None], nrm, normals)
    return t_best, idx, normals


def _lit(
    objects: Sequence[Sphere | Box],
    p: NDArray[np.float64],
    normals: NDArray[np.float64],
    source: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Lambert factor of the sheet at surface points (0 in shadow or facing away)."""
    to_src = source - p
    dist = np.linalg.norm(to_src, axis=-1)
    ldir = to_src / dist[..., None]
    cos_i = np.sum(normals * ldir, axis=-1)
    start = p + 1e-6 * ldir
    t, _, _ = _surface(objects, start, ldir)
    shadow = t < dist - 1e-6
    return np.where((cos_i > 0) & ~shadow, cos_i, 0.0)


def scan_objects(
    bench: GalvoBench,
    objects: Sequence[Sphere | Box],
    volts: float,
    *,
    step: float = 0.25,
    noise_px: float = 0.0,
    rng: np.random.Generator | int | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.intp]]:
    """Trace the stripe the sheet draws on objects, as the camera sees it (fast, analytic).

    The sheet at ``volts`` is sampled on a grid of ``step`` mm; each sample is followed back
    to the camera (kept if the camera sees that object first there) and to the light's
    virtual source (kept if nothing is in between and the surface faces the laser).

    Returns
    -------
    pixels : (N, 2) ndarray
        Projected stripe points (``noise_px`` Gaussian noise on ``u``).
    points : (N, 3) ndarray
        The true world points.
    which : (N,) ndarray of int
        Index of the object each point lies on.
    """
    n, d = bench.plane_world(volts)
    C = bench.camera_centre_world
    src = bench.T_cam_world.inverse.apply(bench.mirror.source_cam(volts)[None])[0]
    # rays from the source fanning in the sheet: directions in the plane
    beam = bench.T_cam_world.R.T @ bench.mirror.beam_cam(volts)
    y = bench.shaft_world
    y = y - (y @ n) * n
    y /= np.linalg.norm(y)
    beam = beam - (beam @ n) * n
    beam /= np.linalg.norm(beam)
    # fan angles covering the objects
    rel = [o.centre if isinstance(o, Sphere) else o.T_world_box.t for o in objects]
    ext = [o.radius if isinstance(o, Sphere) else float(np.linalg.norm(o.size)) for o in objects]
    angs = []
    for c, e in zip(rel, ext, strict=True):
        r_c = c - src
        dist = float(np.linalg.norm(r_c))
        a = math.atan2(float(r_c @ y), float(r_c @ beam))
        half = math.asin(min(1.0, e / dist)) * 1.2 + 1e-3
        angs.append((a - half, a + half, dist))
    lo = min(a[0] for a in angs)
    hi = max(a[1] for a in angs)
    dmax = max(a[2] for a in angs) + max(ext)
    n_fan = max(16, int(math.ceil((hi - lo) * dmax / step)))
    fan = np.linspace(lo, hi, n_fan)
    dirs = np.cos(fan)[:, None] * beam + np.sin(fan)[:, None] * y
    t, idx, normals = _surface(objects, src[None, :], dirs)
    ok = np.isfinite(t)
    p = src + t[ok, None] * dirs[ok]
    idx, normals = idx[ok], normals[ok]
    cos_i = -np.sum(normals * dirs[ok], axis=1)
    keep = cos_i > 0
    # the camera must see the same point
    v = p - C
    dist = np.linalg.norm(v, axis=1)
    vu = v / dist[:, None]
    tc, idc, _ = _surface(objects, np.broadcast_to(C, p.shape), vu)
    keep &= (idc == idx) & (np.abs(tc - dist) < 1e-6 * np.maximum(dist, 1.0))
    p, idx = p[keep], idx[keep]
    if p.shape[0] == 0:
        return np.empty((0, 2)), np.empty((0, 3)), np.empty(0, dtype=np.intp)
    q = bench.camera.project(p, T_cam_world=bench.T_cam_world, invalid="nan")
    w, h = bench.image_size
    inside = np.all(np.isfinite(q), axis=1)
    inside &= (q[:, 0] >= 0) & (q[:, 0] <= w - 1) & (q[:, 1] >= 0) & (q[:, 1] <= h - 1)
    q, p, idx = q[inside], p[inside], idx[inside]
    if noise_px > 0:
        if rng is None:
            raise ValueError("`noise_px` > 0 needs `rng`")
        q = q.copy()
        q[:, 0] += check_rng(rng).normal(0.0, noise_px, q.shape[0])
    del d
    return q, p, idx


def render_objects(
    bench: GalvoBench,
    objects: Sequence[Sphere | Box],
    volts: float,
    *,
    sheet_sigma: float = 0.5,
    peak: float = 200.0,
    ambient: float = 0.05,
    noise_std: float = 0.0,
    rng: np.random.Generator | int | None = None,
    supersample: int = 4,
) -> NDArray[np.uint8]:
    """Ray-cast the objects lit by the sheet at ``volts`` (black background), with shadows.

    Every sub-pixel ray finds its nearest surface; the sheet adds ``peak * albedo * cos(i)
    * exp(-dist^2 / 2 sigma^2)`` where the surface point sees the light's virtual source
    (no object in between, facing the laser), and the ambient light ``255 ambient
    albedo`` shades every surface.
    """
    T = bench.T_cam_world
    ss = int(supersample)
    if ss < 1:
        raise ValueError(f"expected `supersample` >= 1, got {supersample!r}")
    w, h = bench.image_size
    light = np.zeros((h * ss, w * ss))
    # only the rays inside the objects' image bounding box are traced
    corners = []
    for obj in objects:
        c, r = (
            (obj.centre, obj.radius)
            if isinstance(obj, Sphere)
            else (
                obj.T_world_box.t,
                0.5 * float(np.linalg.norm(obj.size)),
            )
        )
        cube = c + r * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
        corners.append(bench.camera.project(cube, T_cam_world=T, invalid="nan"))
    q = np.vstack(corners)
    q = q[np.all(np.isfinite(q), axis=1)]
    if q.size:
        u0_, v0_ = (int(x) for x in np.floor(q.min(axis=0)) - 2)
        u1_, v1_ = (int(x) for x in np.ceil(q.max(axis=0)) + 3)
        u0_, v0_ = max(u0_, 0), max(v0_, 0)
        u1_, v1_ = min(u1_, w), min(v1_, h)
    if q.size and u1_ > u0_ and v1_ > v0_:
        sub = (slice(v0_ * ss, v1_ * ss), slice(u0_ * ss, u1_ * ss))
        v_cam = _box_rays(bench.camera, (u0_, v0_, u1_, v1_), ss)
        v_world = v_cam @ T.R  # rows R^T v
        C = bench.camera_centre_world
        t, idx, normals = _surface(objects, C, v_world)
        hit = np.isfinite(t)
        albedo = np.zeros(t.shape)
        for k, obj in enumerate(objects):
            albedo[idx == k] = obj.albedo
        part = np.where(hit, 255.0 * ambient * albedo, 0.0)
        n, d = bench.plane_world(volts)
        p = C + np.where(hit, t, 0.0)[..., None] * v_world
        dist = p @ n - d
        near = hit & (np.abs(dist) < 5.0 * sheet_sigma)
        if np.any(near):
            src = T.inverse.apply(bench.mirror.source_cam(volts)[None])[0]
            lam = _lit(objects, p[near], normals[near], src)
            sheet = np.exp(-0.5 * (dist[near] / sheet_sigma) ** 2)
            part[near] += peak * albedo[near] * lam * sheet
        light[sub] = part
    img = light.reshape(h, ss, w, ss).mean(axis=(1, 3))
    if noise_std > 0:
        if rng is None:
            raise ValueError("`noise_std` > 0 needs `rng`")
        img = img + check_rng(rng).normal(0.0, noise_std, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def make_gauge_blocks(
    centre_world: ArrayLike,
    *,
    thickness: float = 9.0,
    front_size: tuple[float, float] = (35.0, 9.0),
    back_size: tuple[float, float, float] = (35.0, 35.0, 20.0),
) -> tuple[Box, Box]:
    """Two gauge blocks as the paper stacks them: a thin one on the face of a larger one.

    The back block's front face (plane 2) faces the camera (``-Z_W``); the front block, of
    ``thickness`` mm, is wrung onto its middle, so its front face (plane 1) is
    ``thickness`` mm nearer the camera. A vertical laser stripe crosses plane 2 above and
    below the front block and plane 1 on it.

    Returns
    -------
    (front, back) : Box, Box
        In the world frame (axes along the world's).
    """
    c = check_vector(centre_world, 3, name="centre_world")
    bw, bh, bd = back_size
    back = Box(RigidTransform(np.eye(3), c + [0.0, 0.0, bd / 2]), np.array([bw, bh, bd]))
    fw, fh = front_size
    front = Box(
        RigidTransform(np.eye(3), c - [0.0, 0.0, thickness / 2]),
        np.array([fw, fh, float(thickness)]),
    )
    return front, back
