"""Judge workers: every slow step of one submission, in its own process with its own limits.

The judge's event loop only moves bytes. Everything that can take long for a crafted
submission runs in that submission's **worker**: reading the file (no links, no special
files, a size limit), parsing the notebook JSON, the static scan, the hidden cases and
the reference's answers (from the submission's own seed), the reference oracle's
computations, and decoding and comparing the kernel's answers. A worker has an address
space limit and a CPU-time limit (and each request a CPU-time budget): a notebook of two
million statements, a 1000-deep JSON or a reply claiming a 2**45-element array costs its
own worker, never the judge or another submission.

Workers are forked from one **fork server** per batch (started with labkit and the lab
already imported, so a worker costs a fork, not a Python start-up). The fork server
dies with the judge, a worker with the fork server.

Run as ``python -m labkit.grading.worker CONFIG.json CONTROL_FD``.
"""

from __future__ import annotations

import asyncio
import ctypes
import hashlib
import json
import os
import resource
import selectors
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from labkit.grading.oracle import frame, read_frame

__all__ = ["WorkerPool", "SubmissionWorker", "WorkerError"]

_STACK = 512 * 1024**2
#: More code than any lab notebook needs: beyond it a notebook is refused, not scanned.
MAX_CODE_BYTES = 4 * 10**6
MAX_CODE_LINES = 200_000
_PR_SET_PDEATHSIG = 1


class WorkerError(RuntimeError):
    """A worker failed a request or died (the message says which limit or why)."""


class _OpLimit(Exception):
    pass


# ------------------------------------------------------------------------- worker side


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    chunks, got = [], 0
    while got < n:
        b = sock.recv(min(n - got, 1 << 20))
        if not b:
            raise EOFError
        chunks.append(b)
        got += len(b)
    return b"".join(chunks)


def _recv_frame(sock: socket.socket) -> tuple[dict[str, Any], bytes]:
    (hl,) = struct.unpack(">I", _recv_exact(sock, 4))
    header = json.loads(_recv_exact(sock, hl))
    (bl,) = struct.unpack(">I", _recv_exact(sock, 4))
    return header, _recv_exact(sock, bl)


def _die_with_parent() -> None:
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)


def _import_value_modules() -> None:
    """Import labkit's modules whose value classes the oracle may receive (not the UI)."""
    import importlib
    import pkgutil

    import labkit

    skip = (
        "labkit.widgets",
        "labkit.capture",
        "labkit.plots",
        "labkit.grading",
        "labkit.cli",
        "labkit.calibtool.cli",
        "labkit.doctor",
        "labkit.newlab",
        "labkit.labs_launcher",
    )
    todo = [(list(labkit.__path__), "labkit.")]
    while todo:
        path, prefix = todo.pop()
        for info in pkgutil.iter_modules(path, prefix):
            if info.name.startswith(skip) or info.name.split(".")[-1].startswith("_"):
                continue
            try:
                mod = importlib.import_module(info.name)
            except Exception:  # noqa: BLE001 - an optional part that does not import here
                continue
            if info.ispkg:
                todo.append((list(getattr(mod, "__path__", [])), info.name + "."))


class _Context:
    """What the fork server prepares once for all workers of a batch."""

    def __init__(self, cfg: dict[str, Any]) -> None:
        from labkit.exercises import get_lab
        from labkit.grading import scoring, static_scan  # noqa: F401 - imported before forking

        self.cfg = cfg
        self.lab = get_lab(cfg["lab"])
        self.public = scoring.public_plan(self.lab)
        self.stubs: dict[str, frozenset[str]] = {
            name: frozenset(exs) for name, exs in cfg.get("stubs", {}).items()
        }
        _import_value_modules()
        for name in sorted(self.stubs):  # import what the oracle will call, before forking
            try:
                from labkit.grading.oracle import resolve_real

                resolve_real(name)
            except Exception:  # noqa: BLE001 - reported when called
                pass
        try:
            from IPython.core.inputtransformer2 import TransformerManager  # noqa: F401
        except ImportError:
            pass
        # the submission's own state, filled by "prepare" and the oracle
        self.planned: list[Any] = []
        self.static: dict[str, list[str]] = {}
        self.near: dict[str, list[str]] = {}
        self.phase = "\0notebook"
        from labkit.grading.oracle import Tripwires

        self.wires = Tripwires()  # armed while an exercise is graded
        self.refused: dict[str, list[str]] = {}
        self.calls = 0


def _notebook_cells(data: bytes) -> tuple[list[str] | None, list[str]]:
    """Code cell sources, and notes; ``None`` if the file is not a usable notebook."""
    from labkit.grading.text import code

    notes: list[str] = []
    try:
        raw = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        return None, ["invalid notebook: not UTF-8 text"]
    except RecursionError:
        return None, ["invalid notebook: its JSON is nested too deeply"]
    except ValueError as exc:
        return None, [f"invalid notebook: not valid JSON ({str(exc)[:80]})"]
    if not isinstance(raw, dict) or not isinstance(raw.get("cells"), list):
        return None, ["invalid notebook: no list of cells"]
    meta: dict[str, Any] = raw["metadata"] if isinstance(raw.get("metadata"), dict) else {}
    ks: dict[str, Any] = meta["kernelspec"] if isinstance(meta.get("kernelspec"), dict) else {}
    li: dict[str, Any] = (
        meta["language_info"] if isinstance(meta.get("language_info"), dict) else {}
    )
    lang = ks.get("language") or li.get("name")
    if lang and str(lang).lower() != "python":
        notes.append(
            f"the notebook's metadata names kernel language {code(lang, 40)}; "
            "it was graded with the grader's own Python kernel"
        )
    sources = []
    for cell in raw["cells"]:
        if not isinstance(cell, dict) or cell.get("cell_type") != "code":
            continue
        src = cell.get("source", "")
        if isinstance(src, list):
            src = "".join(s for s in src if isinstance(s, str))
        if isinstance(src, str):
            sources.append(src)
    return sources, notes


def _prepare(ctx: _Context, h: dict[str, Any]) -> tuple[dict[str, Any], bytes]:
    from labkit.grading import scoring, static_scan
    from labkit.grading.submissions import SubmissionFileError, read_notebook

    root = Path(h["root"]) if h.get("root") else None
    try:
        data = read_notebook(Path(h["path"]), int(h["max_bytes"]), root=root)
    except SubmissionFileError as exc:
        return {"ok": True, "status": exc.status, "notes": [exc.message], "sha256": ""}, b""
    sha = hashlib.sha256(data).hexdigest()
    seed = (
        0 if h.get("public_only") else scoring.submission_seed(h["batch_seed"], h["student"], sha)
    )
    out: dict[str, Any] = {"ok": True, "status": "ok", "sha256": sha, "seed": seed, "notes": []}
    sources, notes = _notebook_cells(data)
    out["notes"] += notes
    if sources is None:
        out["status"] = "invalid notebook"
        return out, b""
    size = sum(len(src) for src in sources)
    lines = sum(src.count("\n") for src in sources)
    if size > MAX_CODE_BYTES or lines > MAX_CODE_LINES:
        out["status"] = "too complex"
        out["notes"].append(
            f"the notebook holds {size / 1e6:.1f} MB of code in {lines} lines (the grader takes "
            f"at most {MAX_CODE_BYTES // 10**6} MB and {MAX_CODE_LINES} lines); keep only your "
            "code (no generated code or pasted data) and hand it in again"
        )
        return out, b""
    cells = static_scan.python_cells(sources)
    n_shell = sum(c.shell_removed for c in cells)
    if n_shell:
        out["notes"].append(f"{n_shell} shell command(s) (`!cmd`, `%%bash`, ...) were skipped")
    defs = static_scan.defined_names(cells)
    banned = {ex.name: [ex.reference_name, *ex.banned] for ex in ctx.lab.exercises}
    ctx.static = static_scan.resolved_uses(cells, banned, defs=defs)
    ctx.near = {ex.name: static_scan.near_names(defs, ex.name) for ex in ctx.lab.exercises}
    ctx.planned = scoring.plan_exercises(
        ctx.lab, seed, public_only=bool(h.get("public_only")), public=ctx.public
    )
    payloads = {
        pe.exercise.name: {
            "kind": pe.exercise.kind,
            "public": pe.payload(False) if pe.public_cases else None,
            "hidden": pe.payload(True) if pe.hidden_cases else None,
        }
        for pe in ctx.planned
    }
    if h.get("grading_mode", True):  # only what the exercises depend on (grading_mode.py)
        from labkit.grading import grading_mode

        cells = grading_mode.plan_cells(cells, [ex.name for ex in ctx.lab.exercises])
    body = json.dumps({"cells": [[c.index, c.source] for c in cells], "payloads": payloads})
    return out, body.encode()


def _score(ctx: _Context, body: bytes) -> tuple[dict[str, Any], bytes]:
    from labkit.grading import scoring

    data = json.loads(body)
    replies = data["replies"]
    fallback = str(data["fallback"])
    out = []
    for pe in ctx.planned:
        name = pe.exercise.name
        r = replies.get(name, {})

        def rep(x: Any) -> scoring.Reply | None:
            return (
                None if x is None else scoring.Reply(x["status"], x.get("text"), x.get("nonce", ""))
            )

        er = scoring.score_exercise(
            pe,
            rep(r.get("public")),
            rep(r.get("hidden")),
            static_hits=ctx.static.get(name, []),
            refused=sorted(set(ctx.refused.get(name, []))),
            fallback=fallback,
            near=ctx.near.get(name, []),
        )
        out.append(asdict(er))
    return {"ok": True}, json.dumps(out).encode()


def _on_prof(signum: int, frame: Any) -> None:
    raise _OpLimit


class _Credit:
    """The seconds the kernel spent waiting for the oracle, minus the CPU they cost here.

    Written to a small file the judge reads whenever it looks at the kernel's own time:
    two doubles, the credit and the oracle's CPU time so far (charged to the submission,
    whichever of its threads asked).
    """

    def __init__(self, path: str | None) -> None:
        self.total = 0.0
        self.cpu = 0.0
        self.fd = os.open(path, os.O_WRONLY | os.O_CLOEXEC) if path else None

    def add(self, seconds: float, cpu: float = 0.0) -> None:
        self.total += max(0.0, seconds)
        self.cpu += max(0.0, cpu)
        if self.fd is not None:
            os.pwrite(self.fd, struct.pack("<dd", self.total, self.cpu), 0)


class _Oracle:
    """The sandbox's oracle connections, served without blocking the judge's requests."""

    def __init__(self, ctx: _Context, budget: float, credit: _Credit) -> None:
        self.ctx, self.budget, self.credit = ctx, budget, credit
        self.buffers: dict[socket.socket, bytearray] = {}

    def accept(self, listener: socket.socket, sel: selectors.BaseSelector) -> None:
        try:
            conn, _ = listener.accept()
        except OSError:
            return
        from labkit.grading.oracle import MAX_CONNECTIONS

        if len(self.buffers) >= MAX_CONNECTIONS:
            conn.close()
            return
        conn.setblocking(False)
        self.buffers[conn] = bytearray()
        sel.register(conn, selectors.EVENT_READ, "oracle")

    def drop(self, conn: socket.socket, sel: selectors.BaseSelector) -> None:
        self.buffers.pop(conn, None)
        try:
            sel.unregister(conn)
        except (KeyError, ValueError):
            pass
        conn.close()

    def readable(self, conn: socket.socket, sel: selectors.BaseSelector) -> None:
        from labkit.grading.oracle import MAX_HEADER, MAX_REQUEST

        try:
            data = conn.recv(1 << 20)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self.drop(conn, sel)
            return
        buf = self.buffers[conn]
        buf += data
        while len(buf) >= 4:
            (hl,) = struct.unpack(">I", buf[:4])
            if hl > MAX_HEADER or len(buf) > 8 + MAX_HEADER + MAX_REQUEST:
                self.drop(conn, sel)
                return
            if len(buf) < 8 + hl:
                return
            (bl,) = struct.unpack(">I", buf[4 + hl : 8 + hl])
            if bl > MAX_REQUEST:
                self.drop(conn, sel)
                return
            if len(buf) < 8 + hl + bl:
                return
            try:
                header = json.loads(bytes(buf[4 : 4 + hl]))
            except ValueError:
                self.drop(conn, sel)
                return
            body = bytes(buf[8 + hl : 8 + hl + bl])
            del buf[: 8 + hl + bl]
            reply = self.answer(header if isinstance(header, dict) else {}, body)
            try:
                conn.setblocking(True)
                conn.settimeout(60)
                conn.sendall(reply)
                conn.setblocking(False)
            except OSError:
                self.drop(conn, sel)
                return

    def answer(self, header: dict[str, Any], body: bytes) -> bytes:
        from labkit.grading.oracle import MAX_CALLS, UNKNOWN, decide, evaluate

        t0, c0 = time.monotonic(), _cpu()
        ctx = self.ctx
        name = str(header.get("fn", ""))
        ctx.calls += 1
        reason = decide(ctx.stubs, ctx.phase, name)
        if reason is None and ctx.calls > MAX_CALLS:
            reason = f"more than {MAX_CALLS} calls of the grader's functions"
        grading = not ctx.phase.startswith("\0")
        if reason is not None:
            if grading:
                # only names the grader knows: the name is student-controlled text
                ctx.refused.setdefault(ctx.phase, []).append(name if name in ctx.stubs else UNKNOWN)
            out = frame({"ok": False, "error": reason})
        else:
            wires = ctx.wires if grading else None
            n_tripped = len(ctx.wires.tripped)
            signal.setitimer(signal.ITIMER_PROF, self.budget)
            try:
                ok, error, data = evaluate(name, body, ctx.stubs, wires)
            except _OpLimit:
                ok, error, data = False, f"`{name}` took longer than the grader allows", b""
            except MemoryError:
                ok, error, data = False, f"`{name}` needed more memory than the grader has", b""
            finally:
                signal.setitimer(signal.ITIMER_PROF, 0)
            if grading and len(ctx.wires.tripped) > n_tripped:  # reached a refused function
                ctx.refused.setdefault(ctx.phase, []).extend(ctx.wires.tripped[n_tripped:])
            out = frame({"ok": ok, "error": error}, data)
        cpu = _cpu() - c0
        self.credit.add((time.monotonic() - t0) - cpu, cpu)
        return out


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _judge_request(
    ctx: _Context, header: dict[str, Any], body: bytes, budgets: dict[str, float]
) -> bytes:
    """Answer one request of the judge (prepare, phase, score) within its CPU budget."""
    op = header.get("op")
    c0 = _cpu()
    signal.setitimer(signal.ITIMER_PROF, budgets.get(str(op), 60.0))
    try:
        if op == "prepare":
            rh, rb = _prepare(ctx, header)
        elif op == "phase":
            from labkit.grading.oracle import refused_in

            ctx.phase = str(header["phase"])
            if ctx.phase.startswith("\0"):
                ctx.wires.remove()
            else:
                ctx.wires.install(refused_in(ctx.stubs, ctx.phase))
            rh, rb = {"ok": True}, b""
        elif op == "score":
            rh, rb = _score(ctx, body)
        else:
            rh, rb = {"ok": False, "error": f"unknown request {op!r}"}, b""
    except _OpLimit:
        rh, rb = {"ok": False, "error": "limit", "limit": "time"}, b""
    except MemoryError:
        rh, rb = {"ok": False, "error": "limit", "limit": "memory"}, b""
    except RecursionError:
        rh, rb = {"ok": False, "error": "limit", "limit": "depth"}, b""
    except Exception as exc:  # noqa: BLE001 - reported to the judge as this request's failure
        rh, rb = {"ok": False, "error": f"{type(exc).__name__}: {str(exc)[:300]}"}, b""
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
    rh["cpu"] = _cpu() - c0
    return frame(rh, rb)


def _serve_submission(
    sock: socket.socket, ctx: _Context, limits: dict[str, Any], listener: socket.socket | None
) -> None:
    """Serve one submission: the judge's requests, and the sandbox's oracle calls."""
    _die_with_parent()
    resource.setrlimit(resource.RLIMIT_AS, (int(limits["memory"]),) * 2)
    cpu = int(limits["cpu"])
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 10))
    sys.setrecursionlimit(200_000)
    signal.signal(signal.SIGPROF, _on_prof)
    budgets = {"prepare": 120.0, "score": 120.0, "phase": 10.0}
    oracle = _Oracle(ctx, float(limits.get("oracle_cpu", 30)), _Credit(limits.get("credit")))
    sel = selectors.DefaultSelector()
    sel.register(sock, selectors.EVENT_READ, "judge")
    if listener is not None:
        listener.setblocking(False)
        sel.register(listener, selectors.EVENT_READ, "listen")
    while True:
        for key, _mask in sel.select():
            if key.data == "judge":
                try:
                    header, body = _recv_frame(sock)
                except (EOFError, OSError):
                    return
                if header.get("op") == "exit":
                    return
                try:
                    sock.sendall(_judge_request(ctx, header, body, budgets))
                except OSError:
                    return
            elif key.data == "listen" and listener is not None:
                oracle.accept(listener, sel)
            else:
                conn = key.fileobj
                assert isinstance(conn, socket.socket)
                oracle.readable(conn, sel)


def _fork_server(cfg_path: str, control_fd: int) -> None:
    """Run the batch's fork server: prepare once, fork one worker per submission."""
    cfg = json.loads(Path(cfg_path).read_text())
    _die_with_parent()
    if os.getppid() != int(cfg["judge_pid"]):
        os._exit(1)
    control = socket.socket(fileno=control_fd)
    ctx = _Context(cfg)
    control.sendall(frame({"ok": True, "ready": True}))
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
    while True:
        try:
            msg, fds, _flags, _addr = socket.recv_fds(control, 1 << 16, 1)
        except OSError:
            return
        if not msg:
            return
        while True:  # reap finished workers
            try:
                done, _ = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if done == 0:
                break
        (hl,) = struct.unpack(">I", msg[:4])
        header = json.loads(msg[4 : 4 + hl])
        if header.get("op") == "exit":
            return
        listener = socket.socket(fileno=fds[0]) if fds else None
        a, b = socket.socketpair()
        pid = os.fork()
        if pid == 0:
            try:
                control.close()
                a.close()
                _serve_submission(b, ctx, header.get("limits", {}), listener)
            finally:
                os._exit(0)
        b.close()
        if listener is not None:
            listener.close()
        socket.send_fds(control, [frame({"ok": True, "pid": pid})], [a.fileno()])
        a.close()


# ------------------------------------------------------------------------- judge side


class SubmissionWorker:
    """The judge's handle on one submission's worker process."""

    def __init__(self, pid: int, sock: socket.socket) -> None:
        self.pid = pid
        self.sock = sock
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None
        self.lock = asyncio.Lock()
        self.dead = ""

    async def open(self) -> None:
        """Wrap the socket in asyncio streams."""
        self.reader, self.writer = await asyncio.open_connection(sock=self.sock, limit=1 << 20)

    async def request(
        self, header: dict[str, Any], body: bytes = b"", *, wall: float = 900.0
    ) -> tuple[dict[str, Any], bytes]:
        """Send one request and wait for its answer (raises :class:`WorkerError`)."""
        if self.dead:
            raise WorkerError(self.dead)
        assert self.reader is not None and self.writer is not None
        async with self.lock:
            try:
                self.writer.write(frame(header, body))
                await self.writer.drain()
                rh, rb = await asyncio.wait_for(read_frame(self.reader), wall)
            except asyncio.TimeoutError:
                self.kill()
                self.dead = "the judge's worker for this submission did not answer in time"
                raise WorkerError(self.dead) from None
            except (asyncio.IncompleteReadError, ConnectionError, ValueError, OSError):
                self.kill()
                self.dead = "the judge's worker for this submission ran out of time or memory"
                raise WorkerError(self.dead) from None
        if not rh.get("ok") and rh.get("error") == "limit":
            raise WorkerError(f"limit:{rh.get('limit', '?')}")
        return rh, rb

    def kill(self) -> None:
        """Kill the worker process."""
        try:
            os.kill(self.pid, signal.SIGKILL)
        except OSError:
            pass

    async def close(self) -> None:
        """Ask the worker to exit, then make sure it has."""
        if not self.dead and self.writer is not None:
            try:
                self.writer.write(frame({"op": "exit"}))
                await asyncio.wait_for(self.writer.drain(), 2)
            except (OSError, asyncio.TimeoutError, ConnectionError):
                pass
        if self.writer is not None:
            self.writer.close()
        await asyncio.sleep(0)
        self.kill()


class WorkerPool:
    """The batch's fork server, and workers spawned from it on demand."""

    def __init__(self, scratch: Path, cfg: dict[str, Any]) -> None:
        self.scratch = scratch
        self.cfg = {**cfg, "judge_pid": os.getpid()}
        self.proc: subprocess.Popen[bytes] | None = None
        self.control: socket.socket | None = None
        self._lock = threading.Lock()

    def start(self) -> None:
        """Start the fork server and wait until it is ready (labkit imported)."""
        cfg_path = self.scratch / "worker.json"
        cfg_path.write_text(json.dumps(self.cfg))
        ours, theirs = socket.socketpair()
        env = {
            **os.environ,
            "OPENBLAS_NUM_THREADS": "1",
            "OMP_NUM_THREADS": "1",
            "MKL_NUM_THREADS": "1",
            "MPLBACKEND": "agg",
            "PYTHONDONTWRITEBYTECODE": "1",
        }
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "labkit.grading.worker", str(cfg_path), str(theirs.fileno())],
            pass_fds=[theirs.fileno()],
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
            preexec_fn=None,
        )
        theirs.close()
        self.control = ours
        ours.settimeout(300)
        try:
            header, _ = _recv_frame(ours)
        except (TimeoutError, EOFError, OSError) as exc:
            raise WorkerError(f"the judge's worker process did not start ({exc})") from None
        ours.settimeout(None)
        if not header.get("ready"):
            raise WorkerError("the judge's worker process did not start")

    def _spawn_blocking(
        self, limits: dict[str, Any], listener: socket.socket | None
    ) -> tuple[int, socket.socket]:
        assert self.control is not None
        with self._lock:
            socket.send_fds(
                self.control,
                [frame({"op": "spawn", "limits": limits})],
                [listener.fileno()] if listener is not None else [],
            )
            msg, fds, _flags, _addr = socket.recv_fds(self.control, 65536, 1)
        (hl,) = struct.unpack(">I", msg[:4])
        header = json.loads(msg[4 : 4 + hl])
        if not fds:
            raise WorkerError("no worker socket received")
        return int(header["pid"]), socket.socket(fileno=fds[0])

    async def spawn(
        self, limits: dict[str, Any], listener: socket.socket | None = None
    ) -> SubmissionWorker:
        """Return a fresh worker for one submission (serving the oracle on ``listener``)."""
        loop = asyncio.get_running_loop()
        pid, sock = await loop.run_in_executor(None, self._spawn_blocking, limits, listener)
        w = SubmissionWorker(pid, sock)
        await w.open()
        return w

    def close(self) -> None:
        """Stop the fork server (its workers die with it)."""
        if self.control is not None:
            try:
                socket.send_fds(self.control, [frame({"op": "exit"})], [])
            except OSError:
                pass
            self.control.close()
        if self.proc is not None:
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def _big_stack() -> None:
    """Re-exec once with a large stack, so a deep (honest) syntax tree can be scanned."""
    soft, hard = resource.getrlimit(resource.RLIMIT_STACK)
    if os.environ.get("LABKIT_WORKER_STACK") == "1":
        return
    want = _STACK if hard == resource.RLIM_INFINITY else min(_STACK, hard)
    if soft != resource.RLIM_INFINITY and soft < want:
        try:
            resource.setrlimit(resource.RLIMIT_STACK, (want, hard))
        except (ValueError, OSError):
            return
        os.environ["LABKIT_WORKER_STACK"] = "1"
        os.execv(sys.executable, [sys.executable, "-m", "labkit.grading.worker", *sys.argv[1:]])


if __name__ == "__main__":
    _big_stack()
    time.sleep(0)
    _fork_server(sys.argv[1], int(sys.argv[2]))
