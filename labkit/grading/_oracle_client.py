"""Inside the sandbox: what a removed reference does when it is called (asks the judge).

The grading build of labkit (:mod:`labkit.grading.build`) replaces the body of every
reference implementation and banned labkit function of the lab being graded with a call
of :func:`call`, so their code is not in the sandbox at all. :func:`call` sends the
qualified name and the arguments, as plain data, to the judge over the socket named by
``LABKIT_ORACLE``. The judge decides: while the notebook runs (scaffolding, plots,
demonstrations) it computes the value in its own process and sends it back; while an
exercise is graded it refuses that exercise's reference and banned names and records
the attempt. This file is copied into the build as ``labkit/_grading_oracle.py``; it uses
only the standard library and numpy.
"""

import base64
import dataclasses
import datetime as _dt
import importlib
import io
import json
import os
import socket
import struct
import threading

import numpy as _np

__all__ = ["ReferenceUnavailable", "call"]

_lock = threading.Lock()
_conn: list = []  # the one connection to the judge
_MAX = 512 * 1024**2


class ReferenceUnavailable(RuntimeError):  # noqa: N818 - the name says what the student sees
    """A reference or banned function was called while grading did not allow it."""


def _enc(x, depth=0):
    if depth > 24:
        raise TypeError("a value nested too deeply")
    if x is None:
        return {"t": "none"}
    if isinstance(x, (bool, _np.bool_)):
        return {"t": "bool", "v": bool(x)}
    if isinstance(x, (int, _np.integer)):
        return {"t": "int", "v": int(x)}
    if isinstance(x, (float, _np.floating)):
        return {"t": "float", "v": float(x)}
    if isinstance(x, str):
        return {"t": "str", "v": x}
    if isinstance(x, (list, tuple)):
        kind = "tuple" if isinstance(x, tuple) else "list"
        return {"t": kind, "v": [_enc(v, depth + 1) for v in x]}
    if isinstance(x, dict):
        return {"t": "dict", "v": {str(k): _enc(v, depth + 1) for k, v in x.items()}}
    if isinstance(x, (_dt.datetime, _dt.date, _dt.time)):
        return {"t": type(x).__name__, "v": x.isoformat()}
    if isinstance(x, _dt.timedelta):
        return {"t": "timedelta", "v": [x.days, x.seconds, x.microseconds]}
    if isinstance(x, _np.ndarray) or (isinstance(x, _np.generic) and not isinstance(x, str)):
        arr = _np.ascontiguousarray(_np.asarray(x))
        if arr.dtype.hasobject or arr.dtype.kind not in "biufUSMm":
            raise TypeError(f"an array of dtype {arr.dtype}")
        return {
            "t": "ndr",
            "d": arr.dtype.str,
            "s": list(arr.shape),
            "b": base64.b64encode(arr.tobytes()).decode("ascii"),
        }
    if isinstance(x, type) and x.__module__.startswith("labkit"):
        return {"t": "cls", "c": f"{x.__module__}:{x.__qualname__}"}
    t = type(x)
    if dataclasses.is_dataclass(x) and t.__module__.startswith("labkit"):
        fields = {
            f.name: _enc(getattr(x, f.name), depth + 1) for f in dataclasses.fields(x) if f.init
        }
        return {"t": "obj", "c": f"{t.__module__}:{t.__qualname__}", "v": fields}
    raise TypeError(f"a {t.__name__}")


def _cls(name):
    mod, _, qual = name.partition(":")
    if not mod.startswith("labkit"):
        raise TypeError(name)
    obj = importlib.import_module(mod)
    for part in qual.split("."):
        obj = getattr(obj, part)
    return obj


def _dec(x):
    t = x["t"]
    if t == "none":
        return None
    if t in ("bool", "int", "float", "str"):
        return x["v"]
    if t == "list":
        return [_dec(v) for v in x["v"]]
    if t == "tuple":
        return tuple(_dec(v) for v in x["v"])
    if t == "dict":
        return {k: _dec(v) for k, v in x["v"].items()}
    if t == "nd":
        return _np.load(io.BytesIO(base64.b64decode(x["npy"])), allow_pickle=False)
    if t == "ndr":
        raw = base64.b64decode(x["b"])
        return _np.frombuffer(raw, dtype=_np.dtype(x["d"])).reshape(x["s"]).copy()
    if t in ("datetime", "date", "time"):
        return getattr(_dt, t).fromisoformat(x["v"])
    if t == "timedelta":
        return _dt.timedelta(days=x["v"][0], seconds=x["v"][1], microseconds=x["v"][2])
    if t == "cls":
        return _cls(x["c"])
    if t == "obj":
        return _cls(x["c"])(**{k: _dec(v) for k, v in x["v"].items()})
    raise TypeError(t)


def _recv_exact(sock, n):
    chunks, got = [], 0
    while got < n:
        b = sock.recv(min(n - got, 1 << 20))
        if not b:
            raise ConnectionError("the judge closed the connection")
        chunks.append(b)
        got += len(b)
    return b"".join(chunks)


def _frame(header, body):
    h = json.dumps(header).encode()
    return struct.pack(">I", len(h)) + h + struct.pack(">I", len(body)) + body


def _exchange(header, body):
    with _lock:
        if not _conn:
            path = os.environ.get("LABKIT_ORACLE", "")
            if not path:
                raise ReferenceUnavailable("this function is not available here (no judge)")
            s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            s.connect(path)
            _conn.append(s)
        s = _conn[0]
        try:
            s.sendall(_frame(header, body))
            (hl,) = struct.unpack(">I", _recv_exact(s, 4))
            reply = json.loads(_recv_exact(s, hl))
            (bl,) = struct.unpack(">I", _recv_exact(s, 4))
            if bl > _MAX:
                raise ConnectionError("answer too large")
            data = _recv_exact(s, bl)
        except BaseException:  # an interrupt mid-answer leaves the stream unusable
            _conn.clear()
            try:
                s.close()
            except OSError:
                pass
            raise
        return reply, data


def _raise_from(error):
    """Re-raise the reference's own error (a built-in or labkit exception) or explain."""
    kind, sep, msg = error.partition("\n")
    if sep:
        mod, _, qual = kind.partition(":")
        cls = None
        if mod == "builtins":
            import builtins

            cls = getattr(builtins, qual, None)
        elif mod.startswith("labkit"):
            try:
                cls = _cls(kind)
            except Exception:  # noqa: BLE001
                cls = None
        if isinstance(cls, type) and issubclass(cls, Exception):
            try:
                err = cls(msg)
            except Exception:  # noqa: BLE001
                err = None
            if err is not None:
                raise err
        raise ReferenceUnavailable(f"{qual}: {msg}")
    raise ReferenceUnavailable(error)


def call(name, args, kwargs):
    """Return ``name(*args, **kwargs)`` as computed by the judge, or raise why not."""
    try:
        body = json.dumps({"args": _enc(tuple(args)), "kwargs": _enc(dict(kwargs))}).encode()
    except TypeError as exc:
        raise ReferenceUnavailable(
            f"`{name}` is computed by the grader while the lab is graded, and it can only "
            f"be sent plain data and labkit's own value objects (this call passed {exc.args[0]})"
        ) from None
    try:
        reply, data = _exchange({"fn": name}, body)
    except (OSError, ValueError) as exc:
        raise ReferenceUnavailable(f"`{name}`: the grader did not answer ({exc})") from None
    if not reply.get("ok"):
        _raise_from(str(reply.get("error", f"`{name}` is not available")))
    return _dec(json.loads(data))
