"""Capture coaching: keep only the frames that make a calibration better, and say what is missing.

What is known to matter for a good planar calibration (Zhang 2000; Bouguet's toolbox notes;
OpenCV's and mrcal's capture advice): many views; the board covering the whole image,
its corners included (that is where distortion is largest); views tilted strongly (about
45°) in different directions, since fronto-parallel views leave the focal length poorly
determined; some close-ups filling much of the frame; sharp images of a board held still
(motion blur and rolling shutter bias the corners).

:class:`CaptureCoach` applies those rules frame by frame: it detects the board, measures its
sharpness (OpenCV's ``estimateChessboardSharpness``: edge width in pixels), checks that it
did not move since the previous frame, estimates its tilt and distance with ``solvePnP``
and a nominal camera, and accepts the frame only if it adds coverage (new cells of a grid
over the image), a new tilt direction or a first close-up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from labkit._validate import check_image, check_image_size, check_pattern_size, check_positive

__all__ = ["CaptureCoach", "CoachFeedback", "detect_corners", "TILT_DIRECTIONS"]

#: Tilt directions the coach asks for, named by which edge of the board is nearer the camera.
TILT_DIRECTIONS = ("left edge nearer", "right edge nearer", "top edge nearer", "bottom edge nearer")


def _gray(image: np.ndarray) -> NDArray[np.uint8]:
    img = check_image(image)
    if img.ndim == 3:
        img = (
            cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY if img.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
            if img.shape[2] in (3, 4)
            else img[..., 0]
        )
    if img.dtype != np.uint8:
        img = cv2.convertScaleAbs(img, alpha=255.0 / max(1.0, float(img.max())))
    return img


def detect_corners(
    gray: np.ndarray, pattern_size: tuple[int, int]
) -> tuple[NDArray[np.float64] | None, str]:
    """Find the inner corners: ``(N, 2)`` float64 in OpenCV order (or None) and a reason.

    Uses ``labkit.targets.detect_board`` (fast mode, no diagnosis) when available, else
    ``cv2.findChessboardCornersSB``. The reason is empty when the board was found.
    """
    detect: Any
    try:
        from labkit.targets import detect_board as detect
    except ImportError:
        detect = None
    if detect is not None:
        det = detect(gray, pattern_size, diagnose=False)
        if not det.found:
            return None, det.reason
        return np.asarray(det.corners, dtype=np.float64).reshape(-1, 2), ""
    ok, corners = cv2.findChessboardCornersSB(
        gray, tuple(pattern_size), flags=cv2.CALIB_CB_NORMALIZE_IMAGE
    )
    if not ok:
        c, r = pattern_size
        return None, f"no {c}x{r} chessboard found"
    return corners.reshape(-1, 2).astype(np.float64), ""


@dataclass(frozen=True)
class CoachFeedback:
    """What the coach made of one frame.

    ``accepted`` says whether to keep it and ``reason`` why (or why not); ``missing`` lists
    what the collection still lacks. ``tilt_deg`` is the angle between the board's normal and
    the optical axis, ``tilt_direction`` one of :data:`TILT_DIRECTIONS` (or ``"flat"``),
    ``distance`` the board centre's distance in the units of ``square_size``,
    ``area_fraction`` the share of the image inside the board's corners, ``edge_width_px``
    the sharpness (smaller is sharper), ``motion_px`` the mean corner motion since the
    previous frame.
    """

    found: bool
    accepted: bool
    reason: str
    missing: tuple[str, ...]
    n_accepted: int
    coverage: float
    corners: NDArray[np.float64] | None = field(default=None, repr=False)
    edge_width_px: float | None = None
    motion_px: float | None = None
    tilt_deg: float | None = None
    tilt_direction: str | None = None
    distance: float | None = None
    area_fraction: float | None = None
    new_cells: int = 0

    def __repr__(self) -> str:
        bits = [f"found={self.found}", f"accepted={self.accepted}", f"reason={self.reason!r}"]
        if self.tilt_deg is not None:
            bits.append(f"tilt_deg={self.tilt_deg:.1f} ({self.tilt_direction})")
        if self.edge_width_px is not None:
            bits.append(f"edge_width_px={self.edge_width_px:.2f}")
        bits += [
            f"coverage={self.coverage:.0%}",
            f"n_accepted={self.n_accepted}",
            f"missing={len(self.missing)}",
        ]
        return f"CoachFeedback({', '.join(bits)})"

    @property
    def message(self) -> str:
        """One line for a status bar."""
        head = ("KEPT: " if self.accepted else "skipped: ") + self.reason
        todo = f" | still missing: {self.missing[0]}" if self.missing else " | collection complete"
        return head + todo


class CaptureCoach:
    """Decide frame by frame which board views to keep for a calibration.

    Parameters
    ----------
    pattern_size : (cols, rows) or "9x6"
        Inner corners of the chessboard.
    square_size : float, optional
        Square side (distance is reported in this unit).
    camera : PinholeCamera, optional
        Nominal camera for the pose estimate; by default a pinhole with a 60° horizontal
        field of view and the image centre as principal point (tilts are then good to a few
        degrees, enough for coaching).
    grid : (gx, gy), optional
        Cells of the coverage heatmap across the image.
    max_edge_width_px : float, optional
        Sharpness gate: reject if the board's edges are wider (blur).
    still_px : float, optional
        Stillness gate: mean corner motion since the previous frame must be below this.
    min_new_cells : int, optional
        A frame adds coverage if its corners fall in at least this many unseen cells.
    tilt_min_deg : float, optional
        Tilts at least this large count as a tilted view in their direction (aim for ~45°).
    close_up_fraction : float, optional
        A close-up is a board covering at least this share of the image.
    target_frames : int, optional
        Frames to collect.
    target_coverage : float, optional
        Share of grid cells to cover.

    Examples
    --------
    >>> from labkit.capture import VirtualCamera
    >>> coach = CaptureCoach("9x6", square_size=25.0)
    >>> fb = [coach.update(img) for img in VirtualCamera.demo().frames(4)]
    >>> [f.accepted for f in fb]
    [False, True, False, True]
    >>> fb[0].reason, fb[1].reason
    ('hold the board still', '24 new cell(s); first close-up')
    """

    def __init__(
        self,
        pattern_size: Any,
        *,
        square_size: float = 1.0,
        camera: Any = None,
        grid: tuple[int, int] = (8, 6),
        max_edge_width_px: float = 3.0,
        still_px: float = 1.0,
        min_new_cells: int = 2,
        tilt_min_deg: float = 30.0,
        close_up_fraction: float = 0.25,
        target_frames: int = 15,
        target_coverage: float = 0.7,
    ) -> None:
        self.pattern_size = check_pattern_size(pattern_size)
        self.square_size = check_positive(square_size, name="square_size")
        self.camera = camera
        gx, gy = check_image_size(grid, name="grid")
        self.grid = (gx, gy)
        self.max_edge_width_px = check_positive(max_edge_width_px, name="max_edge_width_px")
        self.still_px = check_positive(still_px, name="still_px")
        self.min_new_cells = int(min_new_cells)
        self.tilt_min_deg = float(tilt_min_deg)
        self.close_up_fraction = float(close_up_fraction)
        self.target_frames = int(target_frames)
        self.target_coverage = float(target_coverage)
        cols, rows = self.pattern_size
        jj, ii = np.mgrid[0:rows, 0:cols]
        self.board_points = (
            np.column_stack([ii.ravel(), jj.ravel(), np.zeros(ii.size)]) * self.square_size
        )
        self.counts = np.zeros((gy, gx), dtype=np.int64)
        self.tilts_seen: set[str] = set()
        self.n_close_ups = 0
        self.accepted: list[NDArray[np.float64]] = []  # corners of kept frames
        self.image_size: tuple[int, int] | None = None
        self._prev: NDArray[np.float64] | None = None

    # -- geometry ------------------------------------------------------------------------
    def _K(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if self.camera is not None:
            return np.asarray(self.camera.K, dtype=np.float64), np.asarray(
                getattr(self.camera, "dist_coeffs", np.zeros(5)), dtype=np.float64
            )
        w, h = self.image_size  # type: ignore[misc]
        f = (w / 2) / math.tan(math.radians(30.0))
        return np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]]), np.zeros(5)

    def board_pose(self, corners: NDArray[np.float64]) -> tuple[float, str, float]:
        """Tilt (deg), tilt direction and distance of the board from its corners."""
        K, dist = self._K()
        obj = self.board_points.reshape(-1, 1, 3).astype(np.float64)
        img = corners.reshape(-1, 1, 2).astype(np.float64)
        # ITERATIVE starts from the homography for planar targets; SQPnP as a fallback.
        # (IPPE is avoided: OpenCV 5.1 returns NaN for some well-posed tilted boards.)
        methods = [cv2.SOLVEPNP_ITERATIVE] + (
            [cv2.SOLVEPNP_SQPNP] if hasattr(cv2, "SOLVEPNP_SQPNP") else []
        )
        for flags in methods:
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=flags)[:3]
            if ok and np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec)):
                break
        else:
            return float("nan"), "unknown", float("nan")
        R, _ = cv2.Rodrigues(rvec)
        return self.tilt_of_pose(R, tvec.reshape(3))

    def tilt_of_pose(self, R: Any, t: Any) -> tuple[float, str, float]:
        """Tilt (deg), tilt direction and distance of the board in pose ``R, t`` (board to camera).

        The tilt is the angle between the board's normal and the optical axis; the
        direction names the edge nearer the camera (:data:`TILT_DIRECTIONS`), ``"flat"``
        below 15 degrees.
        """
        R = np.asarray(R, dtype=np.float64)
        n = R[:, 2]
        if n[2] > 0:  # make the normal face the camera
            n = -n
        tilt = math.degrees(math.acos(min(1.0, abs(n[2]))))
        nx, ny = n[0], n[1]
        if tilt < 15.0:
            direction = "flat"
        elif abs(nx) >= abs(ny):
            direction = TILT_DIRECTIONS[0] if nx > 0 else TILT_DIRECTIONS[1]
        else:
            direction = TILT_DIRECTIONS[2] if ny > 0 else TILT_DIRECTIONS[3]
        centre = R @ self.board_points.mean(axis=0) + np.asarray(t, dtype=np.float64).reshape(3)
        return tilt, direction, float(np.linalg.norm(centre))

    def _cells(self, corners: NDArray[np.float64]) -> set[tuple[int, int]]:
        w, h = self.image_size  # type: ignore[misc]
        gx, gy = self.grid
        cx = np.clip((corners[:, 0] + 0.5) * gx / w, 0, gx - 1).astype(int)
        cy = np.clip((corners[:, 1] + 0.5) * gy / h, 0, gy - 1).astype(int)
        return set(zip(cy.tolist(), cx.tolist(), strict=False))

    # -- state ---------------------------------------------------------------------------
    @property
    def coverage(self) -> float:
        """Share of grid cells holding at least one accepted corner."""
        return float((self.counts > 0).mean())

    def heatmap(self) -> NDArray[np.int64]:
        """``(gy, gx)`` counts of accepted corners per grid cell (a copy)."""
        return self.counts.copy()

    def missing(self) -> tuple[str, ...]:
        """Say what the collection still lacks, most important first."""
        out: list[str] = []
        gy, gx = self.counts.shape
        names = {
            (0, 0): "top-left",
            (0, gx - 1): "top-right",
            (gy - 1, 0): "bottom-left",
            (gy - 1, gx - 1): "bottom-right",
        }
        for cell, name in names.items():
            if self.counts[cell] == 0:
                out.append(f"cover the {name} corner of the image")
        if self.coverage < self.target_coverage:
            out.append(
                f"cover more of the image ({self.coverage:.0%} of it so far, aim for "
                f"{self.target_coverage:.0%}): move the board into the empty cells"
            )
        for d in TILT_DIRECTIONS:
            if d not in self.tilts_seen:
                out.append(f"tilt the board about 45 degrees with its {d}")
        if self.n_close_ups == 0:
            out.append(
                f"a close-up: bring the board near so it fills at least "
                f"{self.close_up_fraction:.0%} of the image"
            )
        n = len(self.accepted)
        if n < self.target_frames:
            out.append(f"{self.target_frames - n} more good frame(s) ({n} of {self.target_frames})")
        return tuple(out)

    @property
    def done(self) -> bool:
        """True when nothing is missing."""
        return not self.missing()

    def summary(self) -> dict[str, Any]:
        """JSON-ready state for a capture manifest."""
        return {
            "pattern_size": list(self.pattern_size),
            "n_accepted": len(self.accepted),
            "coverage": self.coverage,
            "heatmap": self.counts.tolist(),
            "tilts_seen": sorted(self.tilts_seen),
            "close_ups": self.n_close_ups,
            "missing": list(self.missing()),
        }

    # -- the decision --------------------------------------------------------------------
    def update(self, image: np.ndarray) -> CoachFeedback:
        """Look at one frame; decide whether to keep it (and remember it if so)."""
        gray = _gray(image)
        size = (gray.shape[1], gray.shape[0])
        if self.image_size is None:
            self.image_size = size
        elif size != self.image_size:
            raise ValueError(f"frame size {size} differs from the session's {self.image_size}")
        corners, why = detect_corners(gray, self.pattern_size)

        def fb(accepted: bool, reason: str, **kw: Any) -> CoachFeedback:
            return CoachFeedback(
                found=corners is not None,
                accepted=accepted,
                reason=reason,
                missing=self.missing(),
                n_accepted=len(self.accepted),
                coverage=self.coverage,
                corners=corners,
                **kw,
            )

        prev, self._prev = self._prev, corners
        if corners is None:
            return fb(False, f"no board found ({why}): show the whole board, evenly lit, no glare")
        sharp: Any = cv2.estimateChessboardSharpness(
            gray, self.pattern_size, corners.reshape(-1, 1, 2).astype(np.float32)
        )
        edge = float(sharp[0][0])  # OpenCV reports 9999 when it cannot measure
        motion = None if prev is None else float(np.linalg.norm(corners - prev, axis=1).mean())
        tilt, direction, distance = self.board_pose(corners)
        hull = cv2.convexHull(corners.astype(np.float32))
        area = float(cv2.contourArea(hull)) / (size[0] * size[1])
        kw = dict(
            edge_width_px=edge,
            motion_px=motion,
            tilt_deg=tilt,
            tilt_direction=direction,
            distance=distance,
            area_fraction=area,
        )
        if not edge < 1000:
            return fb(
                False,
                "cannot measure sharpness (board too small or very blurry): "
                "bring it closer and focus",
                **kw,
            )
        if not edge <= self.max_edge_width_px:
            return fb(
                False,
                f"blurry (edges {edge:.1f} px wide, need <= "
                f"{self.max_edge_width_px:g}): focus, more light, shorter exposure",
                **kw,
            )
        if motion is None or motion > self.still_px:
            return fb(False, "hold the board still", **kw)
        cells = self._cells(corners)
        new_cells = sum(1 for c in cells if self.counts[c] == 0)
        gains = []
        if new_cells >= self.min_new_cells:
            gains.append(f"{new_cells} new cell(s)")
        if tilt >= self.tilt_min_deg and direction not in self.tilts_seen:
            gains.append(f"new tilt: {tilt:.0f} deg, {direction}")
        if area >= self.close_up_fraction and self.n_close_ups == 0:
            gains.append("first close-up")
        if not gains:
            return fb(
                False,
                "adds nothing new: move to an uncovered part of the image or tilt "
                "the board differently",
                new_cells=new_cells,
                **kw,
            )
        self._keep(corners, tilt, direction, area)
        return fb(True, "; ".join(gains), new_cells=new_cells, **kw)

    def _keep(self, corners: NDArray[np.float64], tilt: float, direction: str, area: float) -> None:
        gx, gy = self.grid
        w, h = self.image_size  # type: ignore[misc]
        cx = np.clip((corners[:, 0] + 0.5) * gx / w, 0, gx - 1).astype(int)
        cy = np.clip((corners[:, 1] + 0.5) * gy / h, 0, gy - 1).astype(int)
        np.add.at(self.counts, (cy, cx), 1)
        if tilt >= self.tilt_min_deg:
            self.tilts_seen.add(direction)
        if area >= self.close_up_fraction:
            self.n_close_ups += 1
        self.accepted.append(corners)

    def remember(
        self, corners: Any, image_size: tuple[int, int], *, T_cam_board: Any = None
    ) -> None:
        """Count a view kept earlier (e.g. when resuming a session) without re-detecting it.

        Parameters
        ----------
        corners : (N, 2) array_like
            Its detected corners.
        image_size : (width, height)
            Size of its image.
        T_cam_board : RigidTransform, optional, keyword-only
            The board's pose if known (from a calibration: ``labkit calibrate`` judges the
            finished collection by the coach's rules with the calibrated poses, which work
            for fisheye lenses too); otherwise estimated with the nominal camera.
        """
        from labkit._validate import check_points

        c = check_points(corners, 2, name="corners")
        n = self.pattern_size[0] * self.pattern_size[1]
        if c.shape[0] != n:
            raise ValueError(
                f"expected {n} corners for a {self.pattern_size} board, got {c.shape[0]}"
            )
        size = check_image_size(image_size)
        if self.image_size is None:
            self.image_size = size
        elif size != self.image_size:
            raise ValueError(f"image size {size} differs from the session's {self.image_size}")
        if T_cam_board is not None:
            tilt, direction, _ = self.tilt_of_pose(T_cam_board.R, T_cam_board.t)
        else:
            tilt, direction, _ = self.board_pose(c)
        area = float(cv2.contourArea(cv2.convexHull(c.astype(np.float32)))) / (size[0] * size[1])
        self._keep(c, tilt, direction, area)

    # -- drawing -------------------------------------------------------------------------
    def overlay(
        self, image: np.ndarray, feedback: CoachFeedback | None = None
    ) -> NDArray[np.uint8]:
        """Draw a BGR preview: coverage heatmap tint, detected corners, the status line."""
        gray = _gray(image)
        bgr = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
        h, w = gray.shape
        gx, gy = self.grid
        cells = (self.counts > 0).astype(np.uint8) * 255
        heat = cv2.resize(cells, (w, h), interpolation=cv2.INTER_NEAREST)
        tint = bgr.copy()
        tint[heat > 0] = (0.6 * tint[heat > 0] + 0.4 * np.array([0, 180, 0])).astype(np.uint8)
        bgr = tint
        for i in range(1, gx):
            cv2.line(bgr, (i * w // gx, 0), (i * w // gx, h - 1), (90, 90, 90), 1)
        for j in range(1, gy):
            cv2.line(bgr, (0, j * h // gy), (w - 1, j * h // gy), (90, 90, 90), 1)
        if feedback is not None and feedback.corners is not None:
            color = (0, 220, 0) if feedback.accepted else (0, 160, 255)
            for u, v in feedback.corners:
                cv2.circle(bgr, (int(round(u)), int(round(v))), 3, color, 1)
        if feedback is not None:
            text = feedback.message[:90]
            cv2.rectangle(bgr, (0, h - 22), (w - 1, h - 1), (0, 0, 0), -1)
            cv2.putText(
                bgr,
                text,
                (4, h - 6),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.42,
                (255, 255, 255),
                1,
                cv2.LINE_AA,
            )
        return bgr
