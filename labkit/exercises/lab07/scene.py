"""Lab 07's scenes: the virtual camera ring and the four real fisheye frames of a car.

- :func:`make_lab_rig` / :func:`make_lab_scene` the synthetic rig the notebook starts from
  (4 equidistant 190 degree cameras on a common centre, boards at 3 m, walls at 6 m);
- :func:`cylinder_matches` exact or noisy correspondences of every overlap in cylinder
  coordinates, with injected outliers (from :mod:`labkit.synthetic.surround`);
- :func:`load_surround_frames` the real data set ``surround_view_4fisheye``: four
  :class:`RealCamera` (lens model, image, ground homography, levelling rotation);
- :func:`bird_view` a camera's view of the ground plane through its homography, and
  :func:`ground_matches` putative floor correspondences between neighbours: SIFT features
  matched on the bird's-eye views (where the floor looks the same from both cameras), kept
  when a similarity between the two views roughly agrees, then mapped back to fisheye pixels.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from labkit.calib.zhang import extrinsics_from_homography
from labkit.data import dataset_path
from labkit.imaging.cylinder import cylinder_from_pixels, levelling_rotation_from_down
from labkit.models import KannalaBrandt
from labkit.synthetic.surround import (
    SurroundRig,
    SurroundScene,
    board_corners,
    make_ring_rig,
    make_surround_scene,
    overlap_matches,
)

__all__ = [
    "CAMERA_ORDER",
    "RealCamera",
    "load_surround_frames",
    "bird_view",
    "ground_matches",
    "FLOOR_MATCHES_FILE",
    "load_floor_matches",
    "floor_matches_csv",
    "make_lab_rig",
    "make_lab_scene",
    "cylinder_matches",
    "pixel_matches_to_cylinder",
]

#: The real cameras in ring order: turning right (clockwise seen from above).
CAMERA_ORDER: tuple[str, ...] = ("front", "right", "back", "left")

#: Putative floor correspondences of the real ring, shipped with the data set (derived by
#: :func:`ground_matches`, written by ``scripts/make_floor_matches.py``).
FLOOR_MATCHES_FILE = "labkit_floor_matches.csv"


# ------------------------------------------------------------------------ synthetic
def make_lab_rig(n: int = 4, **kw: Any) -> SurroundRig:
    """Make the lab's virtual rig: ``n`` equidistant 190 degree cameras, 480x320, common centre.

    Keywords go to :func:`~labkit.synthetic.surround.make_ring_rig`.

    Examples
    --------
    >>> make_lab_rig().n, make_lab_rig().image_size
    (4, (480, 320))
    """
    kw.setdefault("fov_deg", 190.0)
    kw.setdefault("image_size", (480, 320))
    return make_ring_rig(n, **kw)


def make_lab_scene(rig: SurroundRig, **kw: Any) -> SurroundScene:
    """Boards at 3 m in the overlaps, walls at 6 m, cameras 1 m above the ground.

    Examples
    --------
    >>> make_lab_scene(make_lab_rig()).board_distance
    3.0
    """
    kw.setdefault("board_distance", 3.0)
    kw.setdefault("wall_distance", 6.0)
    return make_surround_scene(rig, **kw)


def pixel_matches_to_cylinder(
    cameras: Any,
    matches: Any,
    f: float,
    R_cam_level: Any,
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Fisheye-pixel correspondences of a ring -> cylinder coordinates (levelled).

    Pair ``k`` joins camera ``k`` and camera ``(k + 1) mod n``. Rows either camera cannot
    unproject are dropped.

    Examples
    --------
    >>> rig = make_lab_rig()
    >>> px = overlap_matches(rig, board_corners(make_lab_scene(rig)))
    >>> cyl = pixel_matches_to_cylinder(rig.cameras, px, 150.0, rig.level_rotations())
    >>> cyl[0][0].shape
    (35, 2)
    """
    n = len(matches)
    out = []
    for k, (p, q) in enumerate(matches):
        nxt = (k + 1) % n
        a = cylinder_from_pixels(cameras[k], p, f, R_cam_level=R_cam_level[k], invalid="nan")
        b = cylinder_from_pixels(cameras[nxt], q, f, R_cam_level=R_cam_level[nxt], invalid="nan")
        ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
        out.append((a[ok], b[ok]))
    return out


def cylinder_matches(
    rig: SurroundRig,
    scene: SurroundScene,
    f: float,
    *,
    pitch_error_deg: float = 0.0,
    noise_px: float = 0.0,
    outliers: int = 0,
    rng: np.random.Generator | int | None = None,
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Board-corner correspondences of every overlap, in cylinder coordinates.

    The pixels come from the rig's truth (:func:`~labkit.synthetic.surround.overlap_matches`,
    with noise and wrong matches if asked); the cylinder coordinates use the levelling a
    calibration would give, wrong by ``pitch_error_deg``.

    Examples
    --------
    >>> rig = make_lab_rig()
    >>> m = cylinder_matches(rig, make_lab_scene(rig), 150.0)
    >>> len(m), m[0][0].shape
    (4, (35, 2))
    """
    px = overlap_matches(rig, board_corners(scene), noise_px=noise_px, outliers=outliers, rng=rng)
    R = rig.level_rotations(pitch_error_deg=pitch_error_deg)
    return pixel_matches_to_cylinder(rig.cameras, px, f, R)


# ------------------------------------------------------------------------ real data
@dataclass(frozen=True, eq=False)
class RealCamera:
    """One camera of the data set ``surround_view_4fisheye``.

    Attributes
    ----------
    name : str
        ``front``, ``right``, ``back`` or ``left``.
    camera : KannalaBrandt
        The upstream ``cv2.fisheye`` calibration (``camera_matrix``, ``dist_coeffs``).
    image : (640, 960, 3) ndarray of uint8
        The frame, RGB.
    K_undistorted : (3, 3) ndarray
        The pinhole matrix the upstream project undistorts to (focal lengths times
        ``scale_xy``, principal point plus ``shift_xy``).
    H_bird_undistorted : (3, 3) ndarray
        Upstream ``project_matrix``: undistorted pixels -> bird's-eye ground pixels.
    R_cam_ground : (3, 3) ndarray
        Rotation of the ground plane's frame (bird's-eye x, y and the plane normal pointing
        down, away from the camera) in the camera frame.
    height : float
        Camera height above the floor, in bird's-eye pixels.
    R_cam_level : (3, 3) ndarray
        The levelling rotation (gravity = the ground normal).
    """

    name: str
    camera: KannalaBrandt
    image: NDArray[np.uint8]
    K_undistorted: NDArray[np.float64]
    H_bird_undistorted: NDArray[np.float64]
    R_cam_ground: NDArray[np.float64]
    height: float
    R_cam_level: NDArray[np.float64]

    @property
    def pitch_deg(self) -> float:
        """Angle of the optical axis below the horizon (degrees)."""
        down = self.R_cam_level[:, 1]
        return float(np.degrees(np.arcsin(down[2])))

    @property
    def roll_deg(self) -> float:
        """Roll about the optical axis (degrees; horizon sloping down to the right > 0)."""
        down = self.R_cam_level[:, 1]
        return float(np.degrees(np.arctan2(-down[0], down[1])))

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)``."""
        return (int(self.image.shape[1]), int(self.image.shape[0]))

    def pixels_from_bird(self, b: Any) -> NDArray[np.float64]:
        """Fisheye pixels of bird's-eye ground pixels ``(N, 2)`` (NaN: not seen)."""
        bb = np.column_stack([np.asarray(b, dtype=float).reshape(-1, 2), np.ones(len(b))])
        und = np.linalg.solve(self.H_bird_undistorted, bb.T).T
        ray = np.linalg.solve(self.K_undistorted, und.T).T
        ray = ray * np.sign(ray[:, 2:3])  # the plane point, in front of the camera or not
        return self.camera.project(ray, invalid="nan")

    def __repr__(self) -> str:
        return (
            f"RealCamera({self.name!r}, pitch={self.pitch_deg:.1f} deg, roll="
            f"{self.roll_deg:.1f} deg, max_theta={np.degrees(self.camera.max_theta):.0f} deg)"
        )


def _read_yaml(path: Any) -> dict[str, NDArray[np.float64]]:
    import cv2

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        out = {
            key: np.asarray(fs.getNode(key).mat(), dtype=float)
            for key in ("camera_matrix", "dist_coeffs", "project_matrix", "scale_xy", "shift_xy")
        }
    finally:
        fs.release()
    return out


@lru_cache(maxsize=1)
def _load() -> tuple[RealCamera, ...]:
    import cv2

    root = dataset_path("surround_view_4fisheye")
    cams = []
    for name in CAMERA_ORDER:
        y = _read_yaml(root / "yaml" / f"{name}.yaml")
        K, D = y["camera_matrix"], y["dist_coeffs"].reshape(-1)
        s, sh = y["scale_xy"].reshape(-1), y["shift_xy"].reshape(-1)
        Ku = K.copy()
        Ku[0, 0] *= s[0]
        Ku[1, 1] *= s[1]
        Ku[0, 2] += sh[0]
        Ku[1, 2] += sh[1]
        P = y["project_matrix"]
        R, t = extrinsics_from_homography(Ku, np.linalg.inv(P))
        if R[1, 2] < 0:  # make the plane normal point down (away from the camera)
            R = R @ np.diag([1.0, -1.0, -1.0])
        bgr = cv2.imread(str(root / "images" / f"{name}.png"))
        if bgr is None:
            raise FileNotFoundError(f"cannot read {root / 'images' / f'{name}.png'}")
        img = np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
        img.setflags(write=False)
        cams.append(
            RealCamera(
                name=name,
                camera=KannalaBrandt.from_K(K, D),
                image=img,
                K_undistorted=Ku,
                H_bird_undistorted=P,
                R_cam_ground=R,
                height=float(abs(t @ R[:, 2])),
                R_cam_level=levelling_rotation_from_down(R[:, 2]),
            )
        )
    return tuple(cams)


def load_surround_frames() -> list[RealCamera]:
    """Load the four real cameras of ``surround_view_4fisheye``, in ring order (front first).

    Examples
    --------
    >>> cams = load_surround_frames()
    >>> [c.name for c in cams], cams[0].image.shape
    (['front', 'right', 'back', 'left'], (640, 960, 3))
    >>> [round(c.pitch_deg) for c in cams]
    [11, 48, 38, 49]
    """
    return list(_load())


def bird_view(
    cam: RealCamera,
    *,
    origin: tuple[float, float] = (-450.0, -150.0),
    size: tuple[int, int] = (2500, 900),
    scale: float = 1.0,
) -> NDArray[np.uint8]:
    """Render the floor seen from above through the camera's ground homography (RGB).

    Parameters
    ----------
    cam : RealCamera
    origin : (x, y), keyword-only
        Bird's-eye pixel of the output's top-left pixel.
    size : (width, height), keyword-only
        Output size in bird's-eye pixels (before ``scale``).
    scale : float, keyword-only
        Output pixels per bird's-eye pixel.

    Returns
    -------
    ndarray of uint8
        Black where the camera does not see the floor.
    """
    import cv2

    w, h = int(size[0] * scale), int(size[1] * scale)
    yy, xx = np.mgrid[0:h, 0:w].astype(float) / scale
    b = np.column_stack([xx.ravel() + origin[0], yy.ravel() + origin[1]])
    q = cam.pixels_from_bird(b)
    mx = np.where(np.isfinite(q[:, 0]), q[:, 0], -1000.0).reshape(h, w).astype(np.float32)
    my = np.where(np.isfinite(q[:, 1]), q[:, 1], -1000.0).reshape(h, w).astype(np.float32)
    return np.asarray(cv2.remap(np.asarray(cam.image), mx, my, cv2.INTER_LINEAR), dtype=np.uint8)


@lru_cache(maxsize=4)
def _ground_matches(
    loose_px: float, ratio: float, scale: float
) -> tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...]:
    import cv2

    cams = _load()
    origin = (-450.0, -150.0)
    views = [
        cv2.cvtColor(bird_view(c, origin=origin, scale=scale), cv2.COLOR_RGB2GRAY) for c in cams
    ]
    sift = cv2.SIFT_create(  # type: ignore[attr-defined]
        nfeatures=int(8000 * scale**2), contrastThreshold=0.02
    )
    feats = [sift.detectAndCompute(v, (v > 0).astype(np.uint8)) for v in views]
    out = []
    n = len(cams)
    for k in range(n):
        nxt = (k + 1) % n
        (ka, da), (kb, db) = feats[k], feats[nxt]
        knn = cv2.BFMatcher().knnMatch(da, db, k=2)
        good = [m[0] for m in knn if len(m) == 2 and m[0].distance < ratio * m[1].distance]
        pa = np.array([ka[g.queryIdx].pt for g in good], dtype=np.float64)
        pb = np.array([kb[g.trainIdx].pt for g in good], dtype=np.float64)
        M, _ = cv2.estimateAffinePartial2D(
            pa,
            pb,
            method=cv2.RANSAC,
            ransacReprojThreshold=8.0 * scale,
            maxIters=50000,
            confidence=0.9999,
        )
        keep = np.linalg.norm(pa @ M[:, :2].T + M[:, 2] - pb, axis=1) <= loose_px * scale
        qa = cams[k].pixels_from_bird(pa[keep] / scale + origin)
        qb = cams[nxt].pixels_from_bird(pb[keep] / scale + origin)
        ok = np.all(np.isfinite(qa), axis=1) & np.all(np.isfinite(qb), axis=1)
        qa, qb = qa[ok], qb[ok]
        qa.setflags(write=False)
        qb.setflags(write=False)
        out.append((qa, qb))
    return tuple(out)


def ground_matches(
    *, loose_px: float = 30.0, ratio: float = 0.85, scale: float = 1.0
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Putative floor correspondences of every overlap of the real ring, in fisheye pixels.

    For each pair of neighbours, SIFT features of their bird's-eye views
    (:func:`bird_view`) are matched (Lowe's ratio test ``ratio``); a similarity between the
    two views fitted by OpenCV's RANSAC keeps the matches within ``loose_px`` bird's-eye
    pixels of it (loose on purpose: a few wrong matches stay for the lab's own RANSAC). The
    kept features go back to each camera's fisheye pixels through its homography.

    Returns
    -------
    list of 4 (q_k, q_next) pairs of (N_k, 2) ndarray
        Pair ``k`` joins ``CAMERA_ORDER[k]`` and the next camera (the last joins left and
        front).

    Examples
    --------
    SIFT takes tens of seconds on a busy machine, so this example is not run:

    >>> m = ground_matches()  # doctest: +SKIP
    >>> len(m), all(p.shape == q.shape and len(p) >= 15 for p, q in m)  # doctest: +SKIP
    (4, True)
    """
    return [
        (p.copy(), q.copy())
        for p, q in _ground_matches(float(loose_px), float(ratio), float(scale))
    ]


def floor_matches_csv(matches: Any) -> str:
    r"""Write ring correspondences as CSV text: ``pair,camera_a,u_a,v_a,camera_b,u_b,v_b``.

    Pixels with 4 decimals (SIFT positions are not better than 0.01 px); ``\n`` line ends,
    so the same matches give the same bytes.

    Examples
    --------
    >>> print(floor_matches_csv([([[1.0, 2.0]], [[3.0, 4.0]])] * 4).splitlines()[1])
    0,front,1.0000,2.0000,right,3.0000,4.0000
    """
    n = len(CAMERA_ORDER)
    lines = ["pair,camera_a,u_a,v_a,camera_b,u_b,v_b"]
    for k, (p, q) in enumerate(matches):
        a, b = CAMERA_ORDER[k % n], CAMERA_ORDER[(k + 1) % n]
        for (ua, va), (ub, vb) in zip(np.asarray(p), np.asarray(q), strict=True):
            lines.append(f"{k},{a},{ua:.4f},{va:.4f},{b},{ub:.4f},{vb:.4f}")
    return "\n".join(lines) + "\n"


def load_floor_matches() -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Load the shipped putative floor correspondences, one ``(q_k, q_next)`` pair per overlap.

    Fisheye pixels of camera ``CAMERA_ORDER[k]`` and of the next camera; the same as
    :func:`ground_matches` computed with this OpenCV (SIFT results vary slightly between
    OpenCV versions, so the file fixes them).

    Examples
    --------
    >>> m = load_floor_matches()
    >>> len(m), [len(p) >= 15 for p, q in m]
    (4, [True, True, True, True])
    """
    path = dataset_path("surround_view_4fisheye") / FLOOR_MATCHES_FILE
    rows = np.genfromtxt(path, delimiter=",", skip_header=1, dtype=None, encoding="utf-8")
    out = []
    for k in range(len(CAMERA_ORDER)):
        sel = [r for r in rows if int(r[0]) == k]
        p = np.array([[float(r[2]), float(r[3])] for r in sel])
        q = np.array([[float(r[5]), float(r[6])] for r in sel])
        out.append((p.reshape(-1, 2), q.reshape(-1, 2)))
    return out
