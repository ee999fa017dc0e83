"""The reference oracle: the only way the sandbox reaches a removed reference.

Inside the sandbox, the grading build's stubs (:mod:`labkit.grading._oracle_client`)
send ``(qualified name, plain-data arguments)`` over a Unix socket in the submission's
own folder, served by that submission's judge worker (:mod:`labkit.grading.worker`), which
:func:`decide` s by the phase the judge tells it before each graded call:

- while the notebook runs: answer (the scaffolding gets its values from the judge);
- while exercise E is graded: refuse E's reference and banned names and record the attempt
  (the exercise scores 0 as a banned call); answer anything else, but with every refused
  name replaced by a :class:`Tripwires` tripwire in the worker, so that a permitted
  function whose real code reaches a refused one is refused too. Other exercises'
  references stay available (an honest E may use the library's version of an earlier
  step, as the 2026 grading allowed; refusing them scored honest code 0);
- between graded calls: refuse everything.

The value is computed by :func:`evaluate` in the worker (its own time and memory limits),
with the real labkit, on arguments decoded by :func:`labkit.grading.wire.decode` (no
pickle). The time the kernel spends waiting is credited back to its own-time clock and the
worker's CPU time charged instead (through a small shared counter the judge reads).
"""

from __future__ import annotations

import asyncio
import importlib
import json
import struct
from collections.abc import Container
from typing import Any

from labkit.grading import wire

__all__ = [
    "Tripwires",
    "decide",
    "evaluate",
    "frame",
    "read_frame",
    "refused_in",
    "resolve_real",
    "NOTEBOOK",
    "BETWEEN",
    "UNKNOWN",
]

NOTEBOOK = "\0notebook"
BETWEEN = "\0between"
MAX_HEADER = 64 * 1024
MAX_BODY = 512 * 1024**2  # what the judge's worker may answer
MAX_REQUEST = 64 * 1024**2  # what a sandbox may send
MAX_CALLS = 20_000
MAX_CONNECTIONS = 8
UNKNOWN = "\0unknown"  # recorded for a request of a name the grader does not compute


async def read_frame(
    reader: asyncio.StreamReader, max_body: int = MAX_BODY
) -> tuple[dict[str, Any], bytes]:
    """Read one ``[len][JSON header][len][body]`` frame."""
    (hl,) = struct.unpack(">I", await reader.readexactly(4))
    if hl > MAX_HEADER:
        raise ValueError("header too large")
    header = json.loads(await reader.readexactly(hl))
    if not isinstance(header, dict):
        raise ValueError("malformed header")
    (bl,) = struct.unpack(">I", await reader.readexactly(4))
    if bl > max_body:
        raise ValueError("body too large")
    return header, await reader.readexactly(bl)


def frame(header: dict[str, Any], body: bytes = b"") -> bytes:
    """Encode one frame."""
    h = json.dumps(header).encode()
    return struct.pack(">I", len(h)) + h + struct.pack(">I", len(body)) + body


def decide(
    stubs: dict[str, frozenset[str]] | dict[str, set[str]],
    phase: str,
    name: str,
) -> str | None:
    """Why ``name`` is refused in ``phase``, or None if the judge may compute it.

    ``stubs`` maps each removed function to the exercises it is banned in; ``phase`` is
    :data:`NOTEBOOK`, :data:`BETWEEN` or the name of the exercise being graded.
    """
    if name not in stubs:
        return "this is not something the grader computes"
    if phase == BETWEEN:
        return f"`{name}` is not available while the notebook is being graded"
    if phase != NOTEBOOK and phase in stubs[name]:
        return (
            f"`{name}` is not available while `{phase}` is graded: it is that "
            "exercise's reference solution or a banned shortcut"
        )
    return None


def refused_in(
    stubs: dict[str, frozenset[str]] | dict[str, set[str]],
    phase: str,
) -> list[str]:
    """Every stub :func:`decide` refuses while exercise ``phase`` is graded."""
    return sorted(n for n in stubs if decide(stubs, phase, n) is not None)


# ------------------------------------------------------------------------- worker side


_REAL: dict[str, tuple[Any, str]] = {}


def resolve_real(name: str) -> tuple[Any, str]:
    """Return the real labkit object behind a stub's qualified name, and how to call it."""
    if name in _REAL:
        return _REAL[name]
    _REAL[name] = found = _find_real(name)
    return found


def _find_real(name: str) -> tuple[Any, str]:
    parts = name.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            mod = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        owner: Any = mod
        rest = parts[i:]
        suffix = ""
        if rest[-1] in ("fset", "fdel") and len(rest) > 1:
            suffix, rest = rest[-1], rest[:-1]
        for p in rest[:-1]:
            owner = getattr(owner, p)
        raw = owner.__dict__[rest[-1]] if isinstance(owner, type) else getattr(owner, rest[-1])
        return raw, suffix
    raise LookupError(name)


def _call(raw: Any, suffix: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    if isinstance(raw, property):
        fn = {"": raw.fget, "fset": raw.fset, "fdel": raw.fdel}[suffix]
        if fn is None:
            raise TypeError("no such accessor")
        return fn(*args, **kwargs)
    if isinstance(raw, (staticmethod, classmethod)):
        return raw.__func__(*args, **kwargs)
    func = getattr(raw, "func", None)  # functools.cached_property
    if func is not None and not callable(raw):
        return func(*args, **kwargs)
    return raw(*args, **kwargs)


def evaluate(
    name: str, body: bytes, allowed: Container[str], wires: Tripwires | None = None
) -> tuple[bool, str, bytes]:
    """Compute a stub's real value for the sandbox (in the judge worker).

    With ``wires`` armed, a computation that reaches a refused function is refused: the
    message names it and ``wires.tripped`` records it.
    """
    if name not in allowed:
        return False, f"`{name[:120]}` is not something the grader computes", b""
    try:
        node = json.loads(body)
        args = wire.decode(node["args"], objects=True)
        kwargs = wire.decode(node["kwargs"], objects=True)
    except (ValueError, KeyError, TypeError, RecursionError, wire.WireError) as exc:
        return False, f"`{name}` got arguments the grader cannot read ({str(exc)[:120]})", b""
    if not isinstance(args, tuple) or not isinstance(kwargs, dict):
        return False, f"`{name}`: malformed call", b""
    n_tripped = len(wires.tripped) if wires is not None else 0
    try:
        raw, suffix = resolve_real(name)
        value = _call(raw, suffix, args, kwargs)
    except Tripped:
        pass
    except Exception as exc:  # noqa: BLE001 - the reference's own error goes back to the caller
        t = type(exc)
        kind = f"{t.__module__}:{t.__qualname__}"
        if wires is None or len(wires.tripped) == n_tripped:
            return False, f"{kind}\n{str(exc)[:300]}", b""
    if wires is not None and len(wires.tripped) > n_tripped:
        via = ", ".join(f"`{n}`" for n in sorted(set(wires.tripped[n_tripped:])))
        return False, f"`{name}` is not available now: it relies on {via}", b""
    try:
        out = json.dumps(wire.encode(value, objects=True)).encode()
    except (TypeError, ValueError) as exc:
        return (
            False,
            f"`{name}` returned something the grader cannot send into the sandbox ({exc})",
            b"",
        )
    return True, "", out


class Tripped(BaseException):
    """Raised by a tripwire: a permitted function reached a refused one.

    A ``BaseException``, so the real code's own ``except Exception`` cannot swallow it.
    """


class Tripwires:
    """Replace refused functions in the worker's real labkit while an exercise is graded.

    Every binding of each refused object in labkit's modules (module globals, including
    names imported from elsewhere) and class members is swapped for a function that
    records the name and raises :class:`Tripped`; :meth:`remove` puts the originals back.
    """

    def __init__(self) -> None:
        self.tripped: list[str] = []
        self._saved: list[tuple[dict[str, Any] | type, str, Any]] = []

    def _wire(self, name: str, raw: Any) -> Any:
        def tripwire(*_a: Any, **_k: Any) -> Any:
            self.tripped.append(name)
            raise Tripped(name)

        if isinstance(raw, property):
            return property(tripwire, tripwire, tripwire)
        if isinstance(raw, staticmethod):
            return staticmethod(tripwire)
        if isinstance(raw, classmethod):
            return classmethod(tripwire)
        return tripwire

    def install(self, names: list[str]) -> None:
        """Arm a tripwire for each of ``names`` (qualified, as the stubs are named)."""
        import sys

        self.remove()
        self.tripped = []
        targets: dict[int, tuple[str, Any]] = {}
        for name in names:
            try:
                raw, _suffix = resolve_real(name)
            except Exception:  # noqa: BLE001 - not importable here: nothing to guard
                continue
            owner = _owner(name)
            if isinstance(owner, type):
                attr = name.rsplit(".", 1)[1]
                if attr in ("fset", "fdel"):
                    continue
                self._saved.append((owner, attr, raw))
                setattr(owner, attr, self._wire(name, raw))
                continue
            if isinstance(raw, type):  # a banned class: its members are stubs of their own
                continue
            targets[id(raw)] = (name, raw)
        if not targets:
            return
        for mname, mod in list(sys.modules.items()):
            if not (mname == "labkit" or mname.startswith("labkit.")):
                continue
            d = getattr(mod, "__dict__", None)
            if not isinstance(d, dict):
                continue
            for key, value in list(d.items()):
                hit = targets.get(id(value))
                if hit is not None and hit[1] is value:
                    self._saved.append((d, key, value))
                    d[key] = self._wire(hit[0], value)

    def remove(self) -> None:
        """Put every original back."""
        for where, key, value in reversed(self._saved):
            if isinstance(where, dict):
                where[key] = value
            else:
                setattr(where, key, value)
        self._saved = []


def _owner(name: str) -> Any:
    parts = name.split(".")
    if parts[-1] in ("fset", "fdel"):
        parts = parts[:-1]
    for i in range(len(parts) - 1, 0, -1):
        try:
            owner: Any = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for p in parts[i:-1]:
            owner = getattr(owner, p)
        return owner
    return None
