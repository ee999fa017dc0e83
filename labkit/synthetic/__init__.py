r"""Seeded virtual cameras, targets, poses, observations and rendered images: ground truth.

Every lab first shows its estimator recovering a known truth to machine precision on
noise-free data made here, then adds noise. All randomness comes from an explicit
``rng: np.random.Generator`` so a seed reproduces a scene bit for bit. The capture helpers
(:mod:`labkit.capture.virtual`, :mod:`labkit.capture.laser`) render their frames with these.

- :mod:`~labkit.synthetic.boards` :func:`make_chessboard` planar board corners (OpenCV's
  order), :func:`make_rig_points` the same board at several known heights (a non-planar rig
  for the DLT).
- :mod:`~labkit.synthetic.cameras` :func:`make_camera` a plausible pinhole camera,
  optionally with one of the :data:`DISTORTION_PRESETS`.
- :mod:`~labkit.synthetic.poses` :func:`look_at`, :func:`make_board_poses` random but
  well-conditioned board poses ``T_cam_board``, :func:`make_coverage_poses` a scripted
  calibration session.
- :mod:`~labkit.synthetic.observations` :func:`synthesize_views` the pixels a camera sees,
  with optional Gaussian noise.
- :mod:`~labkit.synthetic.images` :func:`render_board_image` an anti-aliased chessboard
  image through any labkit camera model, with the true corner pixels; :class:`RayCache` for
  fast repeated frames.
- :mod:`~labkit.synthetic.sky` :func:`render_sky` stars (directions and magnitudes) seen by
  a posed camera, with ground truth.
- :mod:`~labkit.synthetic.laser` laser stripes of a galvo scanner on a flat target.

Conventions: pixel (0, 0) is the centre of the top-left pixel; camera x right, y down,
z forward; the board's z axis points away from the camera that faces it.
"""

from __future__ import annotations

from labkit.synthetic.boards import make_chessboard, make_rig_points
from labkit.synthetic.cameras import DISTORTION_PRESETS, make_camera
from labkit.synthetic.images import (
    BACKGROUND,
    BLACK,
    WHITE,
    RayCache,
    checker_albedo,
    render_board_image,
)
from labkit.synthetic.observations import synthesize_views
from labkit.synthetic.poses import look_at, make_board_poses, make_coverage_poses

__all__ = [
    "make_chessboard",
    "make_rig_points",
    "make_camera",
    "DISTORTION_PRESETS",
    "look_at",
    "make_board_poses",
    "make_coverage_poses",
    "synthesize_views",
    "render_board_image",
    "RayCache",
    "checker_albedo",
    "BLACK",
    "WHITE",
    "BACKGROUND",
]
