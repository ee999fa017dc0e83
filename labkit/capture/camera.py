"""One way to open any camera: a device, a video file, a folder or glob of images, a virtual camera.

:func:`open_camera` returns a :class:`Camera`: a context manager with :meth:`Camera.read`
(one frame, or a clear :class:`CameraError`) and :meth:`Camera.frames` (an iterator that stops
at the end of a finite source). Every device call runs under a timeout in a helper thread,
because OpenCV's ``VideoCapture`` can block forever on a missing or wedged device: nothing
here hangs longer than ``timeout_s``.
"""

from __future__ import annotations

import glob as _glob
import os
import re
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

import cv2
import numpy as np

__all__ = [
    "Camera",
    "CameraError",
    "CameraTimeoutError",
    "EndOfStream",
    "DeviceCamera",
    "VideoFileCamera",
    "ImageFilesCamera",
    "open_camera",
    "IMAGE_EXTENSIONS",
]

#: File name endings read as still images (everything else that is a file is tried as video).
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp")

T = TypeVar("T")


class CameraError(RuntimeError):
    """The camera cannot deliver a frame; the message says which camera and what to check."""


class CameraTimeoutError(CameraError):
    """A camera call did not return within the timeout."""


class EndOfStream(CameraError):
    """A finite source (video file, image folder, scripted virtual camera) has no more frames."""


def call_with_timeout(fn: Callable[[], T], timeout_s: float, what: str) -> T:
    """Run ``fn()`` in a daemon thread; raise `CameraTimeoutError` if it takes longer.

    A call that times out is abandoned (its thread keeps running in the background, so a
    wedged driver can never block the caller or the interpreter's exit).

    Examples
    --------
    >>> call_with_timeout(lambda: 42, 1.0, "answer")
    42
    """
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["value"] = fn()
        except BaseException as exc:  # re-raised in the caller's thread
            box["error"] = exc

    thread = threading.Thread(target=target, name=f"labkit-camera: {what}", daemon=True)
    thread.start()
    thread.join(timeout_s)
    if thread.is_alive():
        raise CameraTimeoutError(f"{what} did not return within {timeout_s:g} s")
    if "error" in box:
        raise box["error"]
    return box["value"]


def _check_timeout(timeout_s: Any) -> float:
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float)):
        raise TypeError(f"expected `timeout_s` in seconds, got {type(timeout_s).__name__}")
    if not np.isfinite(timeout_s) or timeout_s <= 0:
        raise ValueError(f"expected `timeout_s` > 0, got {timeout_s!r}")
    return float(timeout_s)


def _check_dim(v: Any, name: str) -> int | None:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0:
        raise ValueError(f"expected `{name}` as a positive int (pixels) or None, got {v!r}")
    return int(v)


class Camera:
    """Base class: a source of frames (``uint8`` gray ``(H, W)`` or BGR ``(H, W, 3)``).

    Subclasses implement :meth:`_read`. Every successful :meth:`read` updates
    :attr:`frame_index` (0-based count of frames delivered) and :attr:`last_timestamp`
    (``time.time()`` when the frame arrived).
    """

    kind = "camera"

    def __init__(self, source: str, *, timeout_s: float = 5.0) -> None:
        self.source = source
        self.timeout_s = _check_timeout(timeout_s)
        self.frame_index = -1
        self.last_timestamp: float | None = None
        self._closed = False

    # subclasses
    def _read(self) -> np.ndarray:
        raise NotImplementedError

    def _close(self) -> None:
        pass

    # public API
    def read(self) -> np.ndarray:
        """Return the next frame.

        Raises
        ------
        EndOfStream
            A finite source has no more frames.
        CameraTimeoutError
            The device did not deliver a frame within ``timeout_s``.
        CameraError
            The camera is closed, vanished, or the frame cannot be decoded.
        """
        if self._closed:
            raise CameraError(f"{self.kind} {self.source!r} is closed")
        frame = self._read()
        self.frame_index += 1
        self.last_timestamp = time.time()
        return frame

    def frames(self, max_frames: int | None = None) -> Iterator[np.ndarray]:
        """Yield frames until the source ends (or ``max_frames`` were yielded)."""
        n = 0
        while max_frames is None or n < max_frames:
            try:
                frame = self.read()
            except EndOfStream:
                return
            n += 1
            yield frame

    @property
    def size(self) -> tuple[int, int] | None:
        """``(width, height)`` of the frames if known."""
        return None

    def info(self) -> dict[str, Any]:
        """JSON-ready description for a capture manifest."""
        return {"kind": self.kind, "source": str(self.source), "size": self.size}

    def close(self) -> None:
        """Release the camera (safe to call twice)."""
        if not self._closed:
            self._closed = True
            self._close()

    @property
    def closed(self) -> bool:
        """True once :meth:`close` was called."""
        return self._closed

    def __enter__(self) -> Camera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __iter__(self) -> Iterator[np.ndarray]:
        return self.frames()

    def __repr__(self) -> str:
        return f"{type(self).__name__}(source={self.source!r}, size={self.size})"


def _fit(frame: np.ndarray, width: int | None, height: int | None) -> np.ndarray:
    """Resize to ``width`` x ``height`` (one of them may be None: keep the aspect)."""
    if width is None and height is None:
        return frame
    h, w = frame.shape[:2]
    if width is None:
        width = max(1, round(w * height / h))
    if height is None:
        height = max(1, round(h * width / w))
    if (w, h) == (width, height):
        return frame
    return cv2.resize(frame, (width, height), interpolation=cv2.INTER_AREA)


class DeviceCamera(Camera):
    """A live camera (device index, ``/dev/video*`` path or stream URL) via ``cv2.VideoCapture``.

    Opening and every read run under ``timeout_s``. ``width``/``height`` request a capture mode;
    the mode actually delivered is in :attr:`size` (it may differ: cameras support few modes).
    """

    kind = "device"

    def __init__(
        self,
        source: int | str,
        *,
        width: int | None = None,
        height: int | None = None,
        timeout_s: float = 5.0,
        backend: int | None = None,
    ) -> None:
        super().__init__(str(source), timeout_s=timeout_s)
        self._device = source
        self._broken: str | None = None
        self._size: tuple[int, int] | None = None
        width, height = _check_dim(width, "width"), _check_dim(height, "height")
        api = cv2.CAP_ANY if backend is None else backend

        def do_open() -> Any:
            cap = cv2.VideoCapture(source, api)
            if not cap.isOpened():
                cap.release()
                return None
            if width is not None:
                cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
            if height is not None:
                cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
            return cap

        what = f"opening camera {source!r}"
        try:
            cap = call_with_timeout(do_open, self.timeout_s, what)
        except CameraTimeoutError:
            self._closed = True
            raise CameraTimeoutError(
                f"{what} did not finish within {self.timeout_s:g} s: the device is missing or "
                "wedged. Unplug and replug it, or close other programs using it"
            ) from None
        if cap is None:
            self._closed = True
            raise CameraError(
                f"no camera at {source!r}: OpenCV could not open it. Check that it is plugged "
                "in, not used by another program, and the index/path (`labkit doctor` lists "
                "video devices)"
            )
        self._cap = cap

    @property
    def size(self) -> tuple[int, int] | None:
        """Size of the last frame delivered (None before the first)."""
        return self._size

    def _read(self) -> np.ndarray:
        if self._broken:
            raise CameraError(f"camera {self.source!r} is unusable: {self._broken}")

        def grab() -> Any:
            return self._cap.read()

        try:
            ok, frame = call_with_timeout(grab, self.timeout_s, f"reading camera {self.source!r}")
        except CameraTimeoutError as exc:
            self._broken = f"a read timed out after {self.timeout_s:g} s"
            raise CameraTimeoutError(
                f"{exc}: the camera stopped delivering frames (unplugged, or a cable/USB "
                "bandwidth problem?). Reopen it with open_camera"
            ) from None
        if not ok or frame is None:
            self._broken = "it stopped delivering frames"
            raise CameraError(
                f"camera {self.source!r} stopped delivering frames after {self.frame_index + 1} "
                "frame(s): was it unplugged? Reopen it with open_camera"
            )
        self._size = (int(frame.shape[1]), int(frame.shape[0]))
        return frame

    def _close(self) -> None:
        cap = self._cap
        if self._broken:  # its thread may still be stuck inside the driver: don't join it
            threading.Thread(target=cap.release, daemon=True).start()
        else:
            cap.release()


class VideoFileCamera(Camera):
    """Frames of a video file read by OpenCV (any container/codec its FFmpeg backend reads)."""

    kind = "video"

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        width: int | None = None,
        height: int | None = None,
        timeout_s: float = 5.0,
    ) -> None:
        super().__init__(str(path), timeout_s=timeout_s)
        self._w, self._h = _check_dim(width, "width"), _check_dim(height, "height")
        if not os.path.isfile(self.source):
            self._closed = True
            raise CameraError(f"video file {self.source!r} does not exist")
        cap = call_with_timeout(
            lambda: cv2.VideoCapture(self.source), self.timeout_s, f"opening video {self.source!r}"
        )
        if not cap.isOpened():
            cap.release()
            self._closed = True
            raise CameraError(
                f"OpenCV cannot read the video {self.source!r} (unknown container or codec?); "
                "convert it (e.g. MJPG in .avi) or extract the frames into a folder of PNGs"
            )
        self._cap = cap
        self.n_frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) or None
        self.fps = float(cap.get(cv2.CAP_PROP_FPS)) or None

    def _read(self) -> np.ndarray:
        ok, frame = call_with_timeout(
            self._cap.read, self.timeout_s, f"reading video {self.source!r}"
        )
        if not ok or frame is None:
            raise EndOfStream(f"end of video {self.source!r} after {self.frame_index + 1} frame(s)")
        return _fit(frame, self._w, self._h)

    @property
    def size(self) -> tuple[int, int] | None:
        """Frame size after any resizing (from the container before the first frame)."""
        if self._w or self._h:
            return None if not (self._w and self._h) else (self._w, self._h)
        w = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        h = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        return (w, h) if w and h else None

    def info(self) -> dict[str, Any]:
        """Manifest entry, with the frame count and rate of the file."""
        return {**super().info(), "n_frames": self.n_frames, "fps": self.fps}

    def _close(self) -> None:
        self._cap.release()


def _natural_key(path: str) -> list[Any]:
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", path)]


class ImageFilesCamera(Camera):
    """Frames read one by one from image files (a folder, a glob pattern or a list).

    Files are taken in natural order (``img2.png`` before ``img10.png``). A file that has
    disappeared or cannot be decoded raises `CameraError` naming it.
    """

    kind = "images"

    def __init__(
        self,
        paths: Sequence[str | os.PathLike[str]],
        *,
        source: str | None = None,
        width: int | None = None,
        height: int | None = None,
        loop: bool = False,
        timeout_s: float = 5.0,
    ) -> None:
        files = [str(p) for p in paths]
        super().__init__(
            source if source is not None else f"{len(files)} image files", timeout_s=timeout_s
        )
        if not files:
            self._closed = True
            raise CameraError(
                f"no image files found for {self.source!r} "
                f"(looked for {', '.join(IMAGE_EXTENSIONS)})"
            )
        self.paths = files
        self.loop = bool(loop)
        self._w, self._h = _check_dim(width, "width"), _check_dim(height, "height")
        self._next = 0
        self._size: tuple[int, int] | None = None
        self.last_path: str | None = None

    def _read(self) -> np.ndarray:
        if self._next >= len(self.paths):
            if not self.loop:
                raise EndOfStream(f"no more images in {self.source!r} ({len(self.paths)} read)")
            self._next = 0
        path = self.paths[self._next]
        if not os.path.exists(path):
            raise CameraError(f"image file {path!r} disappeared while reading {self.source!r}")
        frame = cv2.imread(path, cv2.IMREAD_UNCHANGED)
        if frame is None:
            raise CameraError(f"cannot decode image file {path!r} (corrupt or not an image?)")
        if frame.ndim == 3 and frame.shape[2] == 4:
            frame = cv2.cvtColor(frame, cv2.COLOR_BGRA2BGR)
        if frame.dtype != np.uint8:
            frame = cv2.convertScaleAbs(frame, alpha=255.0 / max(1.0, float(frame.max())))
        frame = _fit(frame, self._w, self._h)
        self._next += 1
        self.last_path = path
        self._size = (int(frame.shape[1]), int(frame.shape[0]))
        return frame

    @property
    def size(self) -> tuple[int, int] | None:
        """Size of the last frame delivered (None before the first)."""
        return self._size

    def info(self) -> dict[str, Any]:
        """Manifest entry, with the number of files."""
        return {**super().info(), "n_frames": len(self.paths)}


def _image_files_in(folder: str) -> list[str]:
    files = [
        os.path.join(folder, f)
        for f in os.listdir(folder)
        if f.lower().endswith(IMAGE_EXTENSIONS) and not f.startswith(".")
    ]
    return sorted(files, key=_natural_key)


def open_camera(
    source: Any,
    *,
    width: int | None = None,
    height: int | None = None,
    timeout_s: float = 5.0,
    loop: bool = False,
) -> Camera:
    """Open a camera from whatever describes it.

    Parameters
    ----------
    source : int, str, path, list of paths or Camera
        - ``0``, ``"1"``, ``"/dev/video2"``, ``"rtsp://..."``: a live device or stream
          (OpenCV ``VideoCapture``);
        - a video file (``.avi``, ``.mp4``, ...);
        - a folder of images, a glob pattern (``"shots/*.png"``) or a list of image files;
        - ``"virtual"``: a :class:`~labkit.capture.VirtualCamera` showing a chessboard at
          varied poses (no hardware needed);
        - a :class:`Camera` (a :class:`~labkit.capture.VirtualCamera`, say): returned as is.
    width, height : int, optional
        Requested frame size. Devices are asked for that mode (see ``camera.size`` for what
        they deliver); frames from files are resized (which scales the intrinsics too).
    timeout_s : float, optional
        Longest wait for opening a device or for one frame.
    loop : bool, optional
        Restart image folders at the end instead of stopping.

    Returns
    -------
    Camera

    Raises
    ------
    CameraError
        Nothing matches ``source``, or the device cannot be opened (within ``timeout_s``).

    Examples
    --------
    >>> with open_camera("virtual") as cam:
    ...     cam.read().shape
    (480, 640)
    """
    if isinstance(source, Camera):
        return source
    timeout_s = _check_timeout(timeout_s)
    width, height = _check_dim(width, "width"), _check_dim(height, "height")
    if isinstance(source, (int, np.integer)) and not isinstance(source, bool):
        return DeviceCamera(int(source), width=width, height=height, timeout_s=timeout_s)
    if isinstance(source, (list, tuple)):
        return ImageFilesCamera(source, width=width, height=height, loop=loop, timeout_s=timeout_s)
    if isinstance(source, Path):
        source = str(source)
    if not isinstance(source, str):
        raise TypeError(
            "expected `source` as a device index, a path, a glob pattern, 'virtual' or a "
            f"Camera, got {type(source).__name__}"
        )
    s = source.strip()
    if s.isdigit():
        return DeviceCamera(int(s), width=width, height=height, timeout_s=timeout_s)
    if s == "virtual" or s.startswith("virtual:"):
        from labkit.capture.virtual import VirtualCamera

        return VirtualCamera.demo(s.partition(":")[2] or "board")
    if s.startswith("/dev/") or "://" in s:
        return DeviceCamera(s, width=width, height=height, timeout_s=timeout_s)
    if os.path.isdir(s):
        return ImageFilesCamera(
            _image_files_in(s), source=s, width=width, height=height, loop=loop, timeout_s=timeout_s
        )
    if os.path.isfile(s):
        if s.lower().endswith(IMAGE_EXTENSIONS):
            return ImageFilesCamera(
                [s], source=s, width=width, height=height, loop=loop, timeout_s=timeout_s
            )
        return VideoFileCamera(s, width=width, height=height, timeout_s=timeout_s)
    if any(c in s for c in "*?["):
        files = sorted(
            (f for f in _glob.glob(s) if f.lower().endswith(IMAGE_EXTENSIONS)), key=_natural_key
        )
        return ImageFilesCamera(
            files, source=s, width=width, height=height, loop=loop, timeout_s=timeout_s
        )
    raise CameraError(
        f"no camera, video file, image folder or images match {source!r}: give a device "
        "index (0), a device path (/dev/video0), a video file, a folder, a glob pattern "
        "('shots/*.png') or 'virtual'"
    )
