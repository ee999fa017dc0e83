"""Plain-data wire format between the judge and the student kernel (never pickle).

Values are JSON trees of tagged nodes: ``{"t": "float", "v": 1.5}``, ``{"t": "tuple",
"v": [...]}``, arrays as ``{"t": "nd", "npy": base64(.npy bytes)}`` written and read with
``allow_pickle=False``. :func:`decode` is the judge's side and trusts nothing: it checks
tags, types, sizes, depth and dtypes (an ``.npy`` header is checked before anything is
allocated), and raises :class:`WireError` on anything else, never another exception.

For the reference oracle (:mod:`labkit.grading.oracle`) two more tags carry labkit's own
small value objects: ``{"t": "obj", "c": "module:QualName", "v": {field: node}}`` for a
dataclass defined in labkit, rebuilt by calling the class with its fields, and
``{"t": "cls", "c": ...}`` for such a class itself. They are only accepted where the
caller passes ``objects=True``.
"""

from __future__ import annotations

import base64
import binascii
import dataclasses
import datetime as _dt
import io
import json
import math
import re
import sys
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["WireError", "encode", "decode", "dumps_cases", "loads", "MAX_ELEMENTS"]

MAX_ELEMENTS = 20_000_000
MAX_DEPTH = 8
MAX_OBJECT_DEPTH = 24
MAX_ITEMS = 100_000
MAX_STR = 10_000
_OBJECT_KINDS = "biufUSMm"  # oracle values: also strings and dates (still no pickle)


class WireError(ValueError):
    """A value from the kernel that is not acceptable plain data."""


def _class_name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def labkit_class(name: str) -> type:
    """Return the labkit dataclass called ``module:QualName`` (nothing outside labkit)."""
    mod_name, _, qual = name.partition(":")
    if not (mod_name == "labkit" or mod_name.startswith("labkit.")) or not qual:
        raise WireError(f"{name[:80]!r} is not a labkit class")
    obj: Any = sys.modules.get(mod_name)  # never import on a sandbox's say-so
    try:
        if obj is None:
            raise AttributeError(mod_name)
        for part in qual.split("."):
            obj = getattr(obj, part)
    except AttributeError:
        raise WireError(f"no labkit class {name[:80]!r}") from None
    if not isinstance(obj, type) or obj.__module__ != mod_name:
        raise WireError(f"{name[:80]!r} is not a labkit class")
    return obj


def encode(x: Any, *, objects: bool = False, _depth: int = 0) -> dict[str, Any]:
    """Encode trusted plain data (case inputs, oracle answers) as a tagged JSON tree.

    Examples
    --------
    >>> decode(encode((1, [2.5, "a"], np.arange(3.0))))
    (1, [2.5, 'a'], array([0., 1., 2.]))
    """
    if _depth > MAX_OBJECT_DEPTH:
        raise TypeError("value nested too deeply to send")
    if x is None:
        return {"t": "none"}
    if isinstance(x, (bool, np.bool_)):
        return {"t": "bool", "v": bool(x)}
    if isinstance(x, (int, np.integer)):
        return {"t": "int", "v": int(x)}
    if isinstance(x, (float, np.floating)):
        return {"t": "float", "v": float(x)}
    if isinstance(x, str):
        return {"t": "str", "v": x}
    if isinstance(x, (list, tuple)):
        return {
            "t": "tuple" if isinstance(x, tuple) else "list",
            "v": [encode(v, objects=objects, _depth=_depth + 1) for v in x],
        }
    if isinstance(x, Mapping):
        return {
            "t": "dict",
            "v": {str(k): encode(v, objects=objects, _depth=_depth + 1) for k, v in x.items()},
        }
    if objects and isinstance(x, (_dt.datetime, _dt.date, _dt.time)):
        kind = type(x).__name__
        if kind not in ("datetime", "date", "time"):
            raise TypeError(f"a {kind} cannot be sent")
        return {"t": kind, "v": x.isoformat()}
    if objects and isinstance(x, _dt.timedelta):
        return {"t": "timedelta", "v": [x.days, x.seconds, x.microseconds]}
    if isinstance(x, np.ndarray):
        kinds = _OBJECT_KINDS if objects else "biuf"
        if x.dtype.hasobject or x.dtype.kind not in kinds:
            raise TypeError(f"arrays of dtype {x.dtype} cannot be sent")
        if objects:  # the oracle's fast form: dtype, shape, raw bytes (no header to parse)
            arr = np.ascontiguousarray(x)
            return {
                "t": "ndr",
                "d": arr.dtype.str,
                "s": list(arr.shape),
                "b": base64.b64encode(arr.tobytes()).decode("ascii"),
            }
        buf = io.BytesIO()
        np.save(buf, np.ascontiguousarray(x), allow_pickle=False)
        return {"t": "nd", "npy": base64.b64encode(buf.getvalue()).decode("ascii")}
    if objects and isinstance(x, type) and x.__module__.startswith("labkit"):
        return {"t": "cls", "c": _class_name(x)}
    if (
        objects
        and dataclasses.is_dataclass(x)
        and not isinstance(x, type)
        and type(x).__module__.startswith("labkit")
    ):
        fields = {
            f.name: encode(getattr(x, f.name), objects=True, _depth=_depth + 1)
            for f in dataclasses.fields(x)
            if f.init
        }
        return {"t": "obj", "c": _class_name(type(x)), "v": fields}
    raise TypeError(f"case data must be plain data, got {type(x).__name__}")


def _check_npy(raw: bytes, budget: list[int], kinds: str = "biuf") -> np.ndarray:
    """Read a ``.npy`` payload, refusing bad dtypes and sizes BEFORE allocating anything."""
    fmt = np.lib.format
    bio = io.BytesIO(raw)
    try:
        version = fmt.read_magic(bio)
        if version == (1, 0):
            shape, fortran, dtype = fmt.read_array_header_1_0(bio)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = fmt.read_array_header_2_0(bio)
        else:
            raise WireError(f"unsupported .npy version {version}")
    except (ValueError, EOFError, OSError, TypeError, SyntaxError) as exc:
        raise WireError(f"unreadable array ({str(exc)[:80]})") from None
    if dtype.hasobject or dtype.kind not in kinds or dtype.fields is not None:
        raise WireError(f"an array of dtype {dtype} is not a numeric result")
    if len(shape) > 8 or any(not isinstance(n, int) or n < 0 for n in shape):
        raise WireError("an array of more than 8 dimensions or a negative size")
    size = math.prod(shape)
    budget[0] -= size
    if budget[0] < 0:
        raise WireError("too many elements")
    data = raw[bio.tell() :]
    if len(data) != size * dtype.itemsize:
        raise WireError("the array's data does not match its header")
    arr = np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")
    return np.array(arr, copy=True)


_DTYPE = re.compile(r"^[<>|=][biufUSMm]\d{1,3}(\[[a-zA-Z]{1,3}\])?$")


def _raw_array(node: dict[str, Any], budget: list[int]) -> np.ndarray:
    """Decode an ``ndr`` node: checked dtype and shape, then exactly that many bytes."""
    d, shape, b = node.get("d"), node.get("s"), node.get("b")
    if not (isinstance(d, str) and _DTYPE.match(d) and isinstance(b, str)):
        raise WireError("malformed array")
    if not (isinstance(shape, list) and len(shape) <= 8):
        raise WireError("malformed array shape")
    if not all(type(n) is int and 0 <= n for n in shape):
        raise WireError("malformed array shape")
    try:
        dtype = np.dtype(d)
    except TypeError:
        raise WireError("malformed array dtype") from None
    size = math.prod(shape)
    budget[0] -= size
    if budget[0] < 0:
        raise WireError("too many elements")
    if len(b) > 4 * (size * dtype.itemsize + 2) // 3 + 4:
        raise WireError("the array's data does not match its shape")
    try:
        raw = base64.b64decode(b, validate=True)
    except (ValueError, binascii.Error):
        raise WireError("unreadable array (bad base64)") from None
    if len(raw) != size * dtype.itemsize:
        raise WireError("the array's data does not match its shape")
    return np.frombuffer(raw, dtype=dtype).reshape(shape).copy()


def decode(
    node: Any, *, objects: bool = False, _depth: int = 0, _budget: list[int] | None = None
) -> Any:
    """Decode an untrusted tagged tree into Python/numpy values, validating everything."""
    budget = [MAX_ELEMENTS] if _budget is None else _budget
    if _depth > (MAX_OBJECT_DEPTH if objects else MAX_DEPTH):
        raise WireError("nested too deeply")
    if not isinstance(node, dict) or not isinstance(node.get("t"), str):
        raise WireError("malformed value")
    t = node["t"]
    v = node.get("v")
    kw: dict[str, Any] = {"objects": objects, "_depth": _depth + 1, "_budget": budget}
    if t == "none":
        return None
    if t == "bool" and type(v) is bool:
        return v
    if t == "int" and type(v) is int and -(2**63) <= v < 2**63:
        return v
    if t == "float" and isinstance(v, (int, float)) and type(v) is not bool:
        try:
            return float(v)
        except OverflowError:
            raise WireError("a number too large to be a float") from None
    if t == "str" and type(v) is str and len(v) <= MAX_STR:
        return v
    if t in ("list", "tuple") and type(v) is list and len(v) <= MAX_ITEMS:
        budget[0] -= len(v)
        if budget[0] < 0:
            raise WireError("too many elements")
        items = [decode(i, **kw) for i in v]
        return tuple(items) if t == "tuple" else items
    if t == "dict" and type(v) is dict and len(v) <= 1000:
        return {str(k): decode(i, **kw) for k, i in v.items()}
    if t == "nd" and type(node.get("npy")) is str:
        try:
            raw = base64.b64decode(node["npy"], validate=True)
        except (ValueError, binascii.Error):
            raise WireError("unreadable array (bad base64)") from None
        return _check_npy(raw, budget, _OBJECT_KINDS if objects else "biuf")
    if objects and t == "ndr":
        return _raw_array(node, budget)
    if objects and t in ("datetime", "date", "time") and type(v) is str and len(v) < 64:
        try:
            return getattr(_dt, t).fromisoformat(v)
        except ValueError:
            raise WireError(f"not a valid {t}") from None
    if objects and t == "timedelta" and type(v) is list and len(v) == 3:
        try:
            return _dt.timedelta(days=v[0], seconds=v[1], microseconds=v[2])
        except (TypeError, OverflowError):
            raise WireError("not a valid timedelta") from None
    if objects and t == "cls" and type(node.get("c")) is str:
        return labkit_class(node["c"])
    if objects and t == "obj" and type(node.get("c")) is str and type(v) is dict:
        cls = labkit_class(node["c"])
        if not dataclasses.is_dataclass(cls):
            raise WireError(f"{node['c'][:80]!r} is not a labkit value class")
        fields = {str(k): decode(i, **kw) for k, i in v.items()}
        try:
            return cls(**fields)
        except Exception as exc:  # noqa: BLE001 - the object's own validation said no
            raise WireError(
                f"not a valid {cls.__qualname__} ({type(exc).__name__}: {str(exc)[:120]})"
            ) from None
    raise WireError(f"malformed value (tag {str(t)[:20]!r})")


def loads(text: str | bytes, *, objects: bool = False) -> Any:
    """Parse JSON text and :func:`decode` it; any failure is a :class:`WireError`."""
    try:
        node = json.loads(text)
    except (ValueError, RecursionError, MemoryError) as exc:
        raise WireError(f"not valid JSON ({type(exc).__name__})") from None
    try:
        return decode(node, objects=objects)
    except RecursionError:
        raise WireError("nested too deeply") from None


def dumps_cases(cases: list[tuple[tuple[Any, ...], Mapping[str, Any]]]) -> str:
    """JSON text of ``[{"args": ..., "kwargs": ...}]`` for the harness."""
    return json.dumps([{"args": encode(tuple(a)), "kwargs": encode(dict(k))} for a, k in cases])
