"""The reference oracle: the only way the sandbox reaches a removed reference.

Inside the sandbox, the grading build's stubs (:mod:`labkit.grading._oracle_client`)
send ``(qualified name, plain-data arguments)`` over a Unix socket in the submission's
own folder. :class:`OracleServer` (in the judge, one per submission) decides by the
phase the judge is in, which it alone knows:

- while the notebook runs: answer (the scaffolding gets its values from the judge);
- while exercise E is graded: refuse E's reference and banned names and record the
  attempt (the exercise scores 0 as a banned call), answer anything else;
- between graded calls: refuse everything.

The value is computed by :func:`evaluate` in the submission's judge worker (its own
time and memory limits), with the real labkit, on arguments decoded by
:func:`labkit.grading.wire.decode` (no pickle). The time the kernel spends waiting is
credited back to its own-time clock and the worker's CPU time charged instead.
"""

from __future__ import annotations

import asyncio
import importlib
import json
import os
import struct
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from labkit.grading import wire

__all__ = ["OracleServer", "evaluate", "NOTEBOOK", "BETWEEN"]

NOTEBOOK = "\0notebook"
BETWEEN = "\0between"
MAX_HEADER = 64 * 1024
MAX_BODY = 512 * 1024**2
MAX_CALLS = 100_000


async def read_frame(reader: asyncio.StreamReader) -> tuple[dict[str, Any], bytes]:
    """One ``[len][JSON header][len][body]`` frame."""
    (hl,) = struct.unpack(">I", await reader.readexactly(4))
    if hl > MAX_HEADER:
        raise ValueError("header too large")
    header = json.loads(await reader.readexactly(hl))
    if not isinstance(header, dict):
        raise ValueError("malformed header")
    (bl,) = struct.unpack(">I", await reader.readexactly(4))
    if bl > MAX_BODY:
        raise ValueError("body too large")
    return header, await reader.readexactly(bl)


def frame(header: dict[str, Any], body: bytes = b"") -> bytes:
    """Encode one frame."""
    h = json.dumps(header).encode()
    return struct.pack(">I", len(h)) + h + struct.pack(">I", len(body)) + body


Compute = Callable[[str, bytes], Awaitable[tuple[bool, str, bytes, float]]]


@dataclass
class OracleServer:
    """One submission's oracle endpoint (see the module docstring)."""

    path: Path
    stubs: dict[str, frozenset[str]]  # qualified name -> exercises it is banned in
    compute: Compute
    credit: Callable[[float], None] = lambda s: None
    phase: str = NOTEBOOK
    refused: dict[str, list[str]] = field(default_factory=dict)  # exercise -> names
    calls: int = 0
    _server: asyncio.AbstractServer | None = None

    async def start(self) -> None:
        """Listen on :attr:`path`.

        The socket is writable by anyone; only the sandbox can reach it (it lies in the
        submission's own folder, which only the sandbox's user may enter).
        """
        self._server = await asyncio.start_unix_server(self._serve, path=str(self.path))
        os.chmod(self.path, 0o666)

    async def close(self) -> None:
        """Stop answering."""
        self.phase = BETWEEN
        if self._server is not None:
            self._server.close()
            try:
                await asyncio.wait_for(self._server.wait_closed(), 2)
            except (asyncio.TimeoutError, Exception):  # noqa: BLE001 - closing anyway
                pass

    def decide(self, name: str) -> str | None:
        """Why ``name`` is refused right now, or None if it may be computed."""
        if name not in self.stubs:
            return f"`{name[:120]}` is not something the grader computes"
        if self.phase == BETWEEN:
            return f"`{name}` is not available while the notebook is being graded"
        if self.phase != NOTEBOOK and self.phase in self.stubs[name]:
            return (
                f"`{name}` is not available while `{self.phase}` is graded: it is that "
                "exercise's reference solution or a banned shortcut"
            )
        return None

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            while True:
                try:
                    header, body = await read_frame(reader)
                except (asyncio.IncompleteReadError, ConnectionError, ValueError):
                    return
                t0 = time.monotonic()
                name = str(header.get("fn", ""))
                self.calls += 1
                reason = self.decide(name)
                if reason is None and self.calls > MAX_CALLS:
                    reason = f"more than {MAX_CALLS} calls of the grader's functions"
                cpu = 0.0
                if reason is not None:
                    if self.phase not in (NOTEBOOK, BETWEEN):
                        self.refused.setdefault(self.phase, []).append(name)
                    reply, data = {"ok": False, "error": reason}, b""
                else:
                    ok, error, data, cpu = await self.compute(name, body)
                    reply = {"ok": ok, "error": error}
                writer.write(frame(reply, data))
                await writer.drain()
                self.credit(max(0.0, time.monotonic() - t0 - cpu))
        except (ConnectionError, asyncio.CancelledError):
            return
        finally:
            writer.close()


# ------------------------------------------------------------------------- worker side


def _real(name: str) -> tuple[Any, str]:
    """Return the real labkit object behind a stub's qualified name, and how to call it."""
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
        return fn(*args, **kwargs)
    if isinstance(raw, (staticmethod, classmethod)):
        return raw.__func__(*args, **kwargs)
    func = getattr(raw, "func", None)  # functools.cached_property
    if func is not None and not callable(raw):
        return func(*args, **kwargs)
    return raw(*args, **kwargs)


def evaluate(name: str, body: bytes, allowed: set[str]) -> tuple[bool, str, bytes]:
    """Compute a stub's real value for the sandbox (in the judge worker)."""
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
    try:
        raw, suffix = _real(name)
        value = _call(raw, suffix, args, kwargs)
    except Exception as exc:  # noqa: BLE001 - the reference's own error goes back to the caller
        t = type(exc)
        kind = f"{t.__module__}:{t.__qualname__}"
        return False, f"{kind}\n{str(exc)[:300]}", b""
    try:
        out = json.dumps(wire.encode(value, objects=True)).encode()
    except (TypeError, ValueError) as exc:
        return (
            False,
            f"`{name}` returned something the grader cannot send into the sandbox ({exc})",
            b"",
        )
    return True, "", out
