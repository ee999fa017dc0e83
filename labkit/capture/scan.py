"""Galvo scans: step the voltage (and a linear stage), wait, grab a frame, record everything.

:func:`scan` writes a :class:`~labkit.capture.CaptureSession`. It can be interrupted at any
point and called again with the same arguments: frames already on disk are kept and only
the missing (position, voltage) pairs are captured.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from labkit._validate import check_positive
from labkit.capture.session import CaptureSession

__all__ = ["scan", "parse_range", "read_scan", "ScanFrames"]


def parse_range(text: str) -> list[float]:
    """Parse ``"start:stop:count"`` (inclusive, like ``numpy.linspace``) or ``"a,b,c"``.

    Examples
    --------
    >>> parse_range("-10:10:5")
    [-10.0, -5.0, 0.0, 5.0, 10.0]
    >>> parse_range("0, 2.5")
    [0.0, 2.5]
    """
    text = text.strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ValueError(f"expected 'start:stop:count', got {text!r}")
        try:
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ValueError(
                f"expected 'start:stop:count' with a whole count, got {text!r}"
            ) from None
        if n < 1:
            raise ValueError(f"expected a count >= 1 in {text!r}")
        return [float(v) for v in np.linspace(a, b, n)]
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"expected numbers separated by commas, got {text!r}") from None


def _describe(obj: Any, method: str) -> Any:
    fn = getattr(obj, method, None)
    if fn is None:
        return None
    out = fn()
    return out.as_dict() if hasattr(out, "as_dict") else out


def scan(
    galvo: Any,
    camera: Any,
    voltages: ArrayLike,
    *,
    settle_s: float,
    out: str | os.PathLike[str],
    stage: Any = None,
    positions: ArrayLike | None = None,
    discard_frames: int = 0,
    readback: bool = True,
    resume: bool = True,
    meta: dict[str, Any] | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> CaptureSession:
    """Capture one frame per voltage (and per stage position) into a session folder.

    Parameters
    ----------
    galvo : GalvoController
        Anything with ``set_voltage(v) -> applied`` (and optionally ``get_voltage``,
        ``get_range``, ``identify``).
    camera : Camera
        Anything with ``read()``; a ``last_truth`` attribute (virtual cameras) is recorded.
    voltages : (V,) array_like
        Control voltages, in the order to visit them. All are checked against the galvo's
        range before anything moves.
    settle_s : float
        Wait after each voltage step before grabbing (mirror settling, exposure).
    out : path
        Session folder (see :class:`~labkit.capture.CaptureSession`).
    stage : object, optional
        A linear stage with ``move_to(position)``; needs ``positions``.
    positions : (P,) array_like, optional
        Stage positions; the full voltage sweep is taken at each.
    discard_frames : int, optional
        Frames to read and drop after settling (live cameras buffer old frames).
    readback : bool, optional
        Also record ``galvo.get_voltage()`` with each frame.
    resume : bool, optional
        Continue an interrupted session in ``out`` (the plan must be the same).
    meta : dict, optional
        Extra manifest entries (e.g. a virtual bench's ground truth).
    progress : callable, optional
        Called with each new frame record.

    Returns
    -------
    CaptureSession
        With ``manifest["complete"] = True``.

    Raises
    ------
    ValueError
        Bad voltages/positions, a voltage outside the galvo's range, or a session in
        ``out`` with a different plan.

    Notes
    -----
    On an exception (a camera unplugged, a galvo error, Ctrl-C) every frame captured so far
    is on disk and listed in the manifest; the exception says how to resume.
    """
    v = np.asarray(voltages, dtype=np.float64).reshape(-1)
    if v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError(f"expected a non-empty list of finite `voltages`, got {voltages!r}")
    settle_s = check_positive(settle_s, name="settle_s", allow_zero=True)
    if (stage is None) != (positions is None):
        raise ValueError("give `stage` and `positions` together (or neither)")
    pos = None if positions is None else np.asarray(positions, dtype=np.float64).reshape(-1)
    if pos is not None and (pos.size == 0 or not np.all(np.isfinite(pos))):
        raise ValueError(f"expected a non-empty list of finite `positions`, got {positions!r}")
    if hasattr(galvo, "get_range"):
        lo, hi = galvo.get_range()
        bad = v[(v < lo) | (v > hi)]
        if bad.size:
            raise ValueError(
                f"{bad.size} voltage(s) outside the galvo's range {lo:g}..{hi:g} V, first "
                f"{bad[0]:g}; nothing was moved"
            )
    plan = {
        "voltages": v.tolist(),
        "positions": None if pos is None else pos.tolist(),
        "settle_s": settle_s,
        "discard_frames": int(discard_frames),
    }
    g_range = list(galvo.get_range()) if hasattr(galvo, "get_range") else None
    info: dict[str, Any] = {
        "kind": "galvo-scan",
        "plan": plan,
        "galvo": {
            "port": getattr(galvo, "port", None),
            "identity": _describe(galvo, "identify"),
            "range": g_range,
        },
        "stage": _describe(stage, "info") if stage is not None else None,
        **(meta or {}),
    }
    session = CaptureSession(out, camera=_describe(camera, "info"), meta=None, resume=resume)
    if session.resumed:
        old = session.manifest.get("plan")
        if old is not None and old != plan:
            raise ValueError(
                f"{out} holds a scan with a different plan (voltages/positions/settling); "
                "resume it with the same arguments or choose a new folder"
            )
    session.update(**info, complete=False)
    done = {(r.get("position_index"), r.get("voltage_index")) for r in session.frames}
    pos_list: list[float | None] = [None] if pos is None else [float(p) for p in pos]
    try:
        for pi, p in enumerate(pos_list):
            todo = [vi for vi in range(v.size) if ((None if p is None else pi), vi) not in done]
            if not todo:
                continue
            if p is not None:
                stage.move_to(p)
            for vi in todo:
                applied = galvo.set_voltage(float(v[vi]))
                if settle_s:
                    time.sleep(settle_s)
                for _ in range(int(discard_frames)):
                    camera.read()
                frame = camera.read()
                rec_fields: dict[str, Any] = {
                    "voltage_index": vi,
                    "voltage": float(v[vi]),
                    "voltage_applied": applied,
                    "position_index": None if p is None else pi,
                    "position": p,
                }
                if readback and hasattr(galvo, "get_voltage"):
                    rec_fields["voltage_readback"] = galvo.get_voltage()
                truth = getattr(camera, "last_truth", None)
                rec = session.add(frame, truth=truth, **rec_fields)
                if progress is not None:
                    progress(rec)
    except BaseException as exc:
        if hasattr(exc, "add_note"):
            exc.add_note(
                f"capture session {out}: {len(session)} frame(s) are safely on disk; call "
                "scan() again with the same arguments to capture the rest"
            )
        raise
    session.update(complete=True)
    return session


@dataclass(frozen=True)
class ScanFrames:
    """The frames of a galvo scan session (:func:`read_scan`).

    Attributes
    ----------
    images : list of ndarray
        The frames, in capture order.
    volts : (S,) ndarray
        The voltage the galvo reported as applied (``voltage_applied``; the DAC's
        quantised value), else the one asked for.
    positions : (S,) ndarray
        Stage readings (NaN without a stage).
    manifest : dict
        The session's manifest (plan, galvo, camera, a virtual bench's truth).
    """

    images: list[Any]
    volts: Any
    positions: Any
    manifest: dict[str, Any]

    def __len__(self) -> int:
        return len(self.images)


def read_scan(path: str | os.PathLike[str], *, grey: bool = True) -> ScanFrames:
    """Read a scan written by :func:`scan` (or ``labkit capture scan``): frames, volts, positions.

    Parameters
    ----------
    path : path
        The session folder.
    grey : bool, keyword-only
        Convert colour frames to grey (a laser's colour channel may be better: pass
        ``grey=False`` and pick it).

    Raises
    ------
    ValueError
        If the folder holds no galvo scan.
    """
    import cv2

    session = CaptureSession.open(path)
    if session.manifest.get("kind") != "galvo-scan":
        raise ValueError(f"{path} holds no galvo scan (kind {session.manifest.get('kind')!r})")
    images, volts, positions = [], [], []
    for i, rec in enumerate(session.frames):
        img = session.read_frame(i)
        if grey and img.ndim == 3:
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        images.append(img)
        applied = rec.get("voltage_applied")
        volts.append(float(rec["voltage"] if applied is None else applied))
        p = rec.get("position")
        positions.append(float("nan") if p is None else float(p))
    return ScanFrames(images, np.array(volts), np.array(positions), dict(session.manifest))
