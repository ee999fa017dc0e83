"""Capture helpers: cameras, a serial galvo driver, capture sessions and capture coaching.

- :func:`open_camera` — one call for a device index/path, a video file, a folder or glob of
  images, or a :class:`VirtualCamera` (renders a board, a laser stripe or a star field
  through a known camera model, with ground truth). Nothing blocks past ``timeout_s``.
- :class:`GalvoController` — the labkit galvo line protocol (``docs/galvo-protocol.md``) over
  pyserial (device paths, ptys, ``socket://``); :class:`SimulatedGalvo` answers it on a real
  pseudo-terminal with injectable latency and faults.
- :class:`CaptureSession` — frames (PNG) + ``manifest.json``, written atomically, resumable;
  :func:`scan` steps a galvo (and a stage) and records a session.
- :class:`~labkit.capture.laser.VirtualScanner` — the galvo laser-plane bench in software.
- :class:`CaptureCoach` — board detection, coverage, tilt, sharpness and stillness checks
  that decide which frames are worth keeping for a calibration;
  :mod:`labkit.capture.coach_widget` shows it as a live ipywidgets panel (``CoachPanel``,
  or ``virtual_board_panel()`` to practise with a board moved by sliders).
- ``labkit capture camera|scan`` — the same from the shell (:mod:`labkit.capture.cli`).
"""

from __future__ import annotations

from labkit.capture.camera import (
    Camera,
    CameraError,
    CameraTimeoutError,
    DeviceCamera,
    EndOfStream,
    ImageFilesCamera,
    VideoFileCamera,
    open_camera,
)
from labkit.capture.coach import CaptureCoach, CoachFeedback
from labkit.capture.galvo import GalvoController, GalvoError, GalvoIdentity, GalvoRangeError
from labkit.capture.laser import LaserPlaneModel, SimulatedStage, StripeScene, VirtualScanner
from labkit.capture.scan import parse_range, scan
from labkit.capture.session import CaptureSession
from labkit.capture.simulated_galvo import SimulatedGalvo
from labkit.capture.virtual import BoardScene, StarFieldScene, VirtualCamera, coverage_poses

__all__ = [
    "Camera",
    "CameraError",
    "CameraTimeoutError",
    "EndOfStream",
    "DeviceCamera",
    "VideoFileCamera",
    "ImageFilesCamera",
    "open_camera",
    "VirtualCamera",
    "BoardScene",
    "StarFieldScene",
    "coverage_poses",
    "GalvoController",
    "GalvoError",
    "GalvoRangeError",
    "GalvoIdentity",
    "SimulatedGalvo",
    "CaptureSession",
    "scan",
    "parse_range",
    "LaserPlaneModel",
    "StripeScene",
    "SimulatedStage",
    "VirtualScanner",
    "CaptureCoach",
    "CoachFeedback",
]
