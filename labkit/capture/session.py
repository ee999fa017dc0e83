"""Capture sessions on disk: frames as PNG plus a ``manifest.json``, every file written atomically.

Layout of a session folder::

    DIR/manifest.json          what, when, with which camera/galvo/software; one record per frame
    DIR/frames/frame_00000.png
    DIR/frames/frame_00000.npz (optional ground truth arrays of a virtual camera)

Each frame is written to a temporary file, flushed, fsync'ed and renamed into place, and only
then is the manifest (written the same way) updated to list it. A session interrupted at any
moment (Ctrl-C, a camera unplugged, a crash, a power cut) therefore keeps a consistent
manifest listing every frame fully on disk; reopening it resumes where it stopped.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import io
import json
import os
import platform
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

__all__ = ["CaptureSession", "software_versions", "atomic_write_bytes", "FORMAT"]

#: Identifies the manifest layout (bump on incompatible changes).
FORMAT = "labkit-capture/1"
MANIFEST = "manifest.json"


def software_versions() -> dict[str, str]:
    """Versions of Python, the platform and the libraries a capture depends on."""
    import serial

    import labkit

    return {
        "labkit": labkit.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "numpy": np.__version__,
        "opencv": cv2.__version__,
        "pyserial": getattr(serial, "__version__", "unknown"),
    }


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` so readers see either the old file or the new, never a part.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "x.txt"
    >>> atomic_write_bytes(p, b"hello")
    >>> p.read_bytes()
    b'hello'
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:  # make the rename itself durable (POSIX); not possible on Windows
        dfd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)


def _now() -> tuple[float, str]:
    t = _dt.datetime.now(_dt.timezone.utc)
    return t.timestamp(), t.isoformat(timespec="milliseconds")


def jsonable(x: Any, *, max_elems: int | None = None) -> Any:
    """Convert numpy scalars/arrays (and nested containers) to plain JSON types.

    With ``max_elems``, arrays larger than that are left out (returned as ``None``).
    """
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            j = jsonable(v, max_elems=max_elems)
            if j is not None or v is None:
                out[str(k)] = j
        return out
    if isinstance(x, (list, tuple)):
        return [jsonable(v, max_elems=max_elems) for v in x]
    if isinstance(x, np.ndarray):
        if max_elems is not None and x.size > max_elems:
            return None
        return jsonable(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


class CaptureSession:
    """A folder of captured frames with a manifest; create, append, resume, read back.

    Parameters
    ----------
    out : path
        The session folder (created if needed).
    camera : dict, optional
        Camera description for the manifest (``camera.info()``).
    meta : dict, optional
        Anything else to record at the top level (galvo identity, plan, ground truth).
    resume : bool, optional
        If ``out`` already holds a session: continue it (True) or refuse (False).

    Attributes
    ----------
    manifest : dict
        The manifest as written; ``manifest["frames"]`` is the list of frame records.
    dropped : list of dict
        Records found in the manifest on resume whose frame file was missing or damaged
        (they are removed from the manifest, so they will be captured again).

    Examples
    --------
    >>> import tempfile
    >>> s = CaptureSession(tempfile.mkdtemp(), camera={"kind": "virtual"})
    >>> rec = s.add(np.zeros((4, 6), np.uint8), voltage=1.5)
    >>> rec["file"], len(s), s.read_frame(0).shape
    ('frames/frame_00000.png', 1, (4, 6))
    """

    def __init__(
        self,
        out: str | os.PathLike[str],
        *,
        camera: dict[str, Any] | None = None,
        meta: dict[str, Any] | None = None,
        resume: bool = True,
    ) -> None:
        self.path = Path(out)
        self.dropped: list[dict[str, Any]] = []
        self.resumed = False
        mpath = self.path / MANIFEST
        if mpath.exists():
            if not resume:
                raise FileExistsError(
                    f"{self.path} already holds a capture session; pass resume=True to "
                    "continue it or choose a new folder"
                )
            self.manifest = self._load_manifest(mpath)
            self.resumed = True
            self._verify_frames()
            if meta:
                self.manifest.update(jsonable(meta))
            if camera:
                self.manifest["camera"] = jsonable(camera)
            self.manifest.setdefault("resumed_at", []).append(_now()[1])
            self._write_manifest()
            return
        (self.path / "frames").mkdir(parents=True, exist_ok=True)
        t, iso = _now()
        self.manifest = {
            "format": FORMAT,
            "created_utc": iso,
            "created_unix": t,
            "software": software_versions(),
            "camera": jsonable(camera or {}),
            "complete": False,
            **jsonable(meta or {}),
            "frames": [],
        }
        self._write_manifest()

    # -- reading -------------------------------------------------------------------------
    @staticmethod
    def _load_manifest(mpath: Path) -> dict[str, Any]:
        try:
            m = json.loads(mpath.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ValueError(f"cannot read the capture manifest {mpath}: {exc}") from exc
        if not isinstance(m, dict) or m.get("format") != FORMAT:
            raise ValueError(f"{mpath} is not a {FORMAT} manifest (format={m.get('format')!r})")
        return m

    def _verify_frames(self) -> None:
        good = []
        for rec in self.manifest.get("frames", []):
            f = self.path / rec["file"]
            try:
                data = f.read_bytes()
            except OSError:
                self.dropped.append({**rec, "problem": "missing"})
                continue
            if rec.get("sha256") and hashlib.sha256(data).hexdigest() != rec["sha256"]:
                self.dropped.append({**rec, "problem": "checksum mismatch"})
                continue
            good.append(rec)
        self.manifest["frames"] = good
        (self.path / "frames").mkdir(parents=True, exist_ok=True)
        for tmp in (self.path / "frames").glob(".*.tmp"):  # leftovers of an interrupted write
            tmp.unlink()

    @classmethod
    def open(cls, out: str | os.PathLike[str]) -> CaptureSession:
        """Open an existing session (read it, verify the frames, keep appending if wanted)."""
        if not (Path(out) / MANIFEST).exists():
            raise FileNotFoundError(f"no capture session in {out} (no {MANIFEST})")
        return cls(out, resume=True)

    @property
    def frames(self) -> list[dict[str, Any]]:
        """The frame records, in capture order."""
        return self.manifest["frames"]

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self.frames)

    def read_frame(self, i: int) -> np.ndarray:
        """Load frame ``i`` (position in :attr:`frames`) as it was captured."""
        rec = self.frames[i]
        img = cv2.imread(str(self.path / rec["file"]), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise OSError(f"cannot read {self.path / rec['file']}")
        return img

    def read_truth(self, i: int) -> dict[str, np.ndarray]:
        """Load the ground-truth arrays saved with frame ``i`` (empty if none)."""
        rec = self.frames[i]
        if not rec.get("truth_file"):
            return {}
        with np.load(self.path / rec["truth_file"]) as z:
            return {k: z[k] for k in z.files}

    # -- writing -------------------------------------------------------------------------
    def _write_manifest(self) -> None:
        text = json.dumps(self.manifest, indent=1, allow_nan=False)
        atomic_write_bytes(self.path / MANIFEST, text.encode("utf-8"))

    def _next_index(self) -> int:
        return 1 + max((r["index"] for r in self.frames), default=-1)

    def add(
        self, image: np.ndarray, *, truth: dict[str, Any] | None = None, **fields: Any
    ) -> dict[str, Any]:
        """Save ``image`` as the next frame and record ``fields`` with it; return the record.

        ``truth`` (a virtual camera's ``last_truth``) is split: small values go into the
        record, arrays with more than 16 elements into a ``.npz`` next to the frame.
        """
        if not isinstance(image, np.ndarray) or image.ndim not in (2, 3) or image.size == 0:
            got = getattr(image, "shape", image)
            raise ValueError(f"expected an image array (H, W) or (H, W, C), got {got!r}")
        index = self._next_index()
        name = f"frames/frame_{index:05d}.png"
        ok, buf = cv2.imencode(".png", image)
        if not ok:
            raise ValueError(f"cannot encode a {image.dtype} {image.shape} image as PNG")
        data = buf.tobytes()
        t, iso = _now()
        rec: dict[str, Any] = {
            "index": index,
            "file": name,
            "time_unix": t,
            "time_utc": iso,
            "shape": list(image.shape),
            "sha256": hashlib.sha256(data).hexdigest(),
        }
        rec.update(jsonable(fields))
        if truth:
            small = jsonable(truth, max_elems=16)
            rec["truth"] = small
            big = {
                k: np.asarray(v)
                for k, v in truth.items()
                if isinstance(v, np.ndarray) and v.size > 16
            }
            if big:
                bio = io.BytesIO()
                np.savez(bio, **big)  # type: ignore[arg-type]  # numpy's stub types **kwds as bool
                tname = f"frames/frame_{index:05d}.npz"
                atomic_write_bytes(self.path / tname, bio.getvalue())
                rec["truth_file"] = tname
        atomic_write_bytes(self.path / name, data)
        self.frames.append(rec)
        try:
            self._write_manifest()
        except BaseException:
            self.frames.pop()
            raise
        return rec

    def update(self, **meta: Any) -> None:
        """Set top-level manifest entries (e.g. ``complete=True``) and write the manifest."""
        if "frames" in meta or "format" in meta:
            raise ValueError("`frames` and `format` are managed by the session")
        self.manifest.update(jsonable(meta))
        self._write_manifest()

    def __repr__(self) -> str:
        done = "complete" if self.manifest.get("complete") else "open"
        return f"CaptureSession({str(self.path)!r}, {len(self)} frames, {done})"
