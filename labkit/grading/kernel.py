"""One sandboxed kernel, driven by the judge: start, run cells, call exercises, end.

:class:`SandboxKernel` launches the kernel through the sandbox launcher
(:mod:`labkit.grading.sandbox`), talks to it with jupyter_client's asynchronous client
over IPC sockets, and enforces every time limit on the **submission's own time**
(:class:`OwnClock`): the wall time of the kernel's main thread minus the time it waited
for a CPU (``/proc/PID/schedstat``), minus the time it waited for the judge's reference
oracle, plus the judge's CPU time spent on its requests; and never less than the CPU time
of the whole sandbox (every process and thread the submission starts) plus the oracle's.
A loaded machine therefore neither times out an honest notebook nor lets an endless loop
run longer; a ``sleep`` counts as its own time, and CPU burners started by the notebook
are charged to it. When a limit is reached the kernel is interrupted (``SIGINT``
to its process) and, if it does not answer, killed with its whole sandbox.
"""

from __future__ import annotations

import asyncio
import json
import os
import secrets
import signal
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from labkit.grading import cgroups
from labkit.grading.sandbox import (
    Limits,
    insecure_drop,
    kernel_argv,
    launch_argv,
    outer_ids,
    prepare_own,
    write_config,
)

__all__ = ["OwnClock", "Outcome", "SandboxKernel", "KernelStartError", "process_tree"]

_TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
_POLL = 0.05


class KernelStartError(RuntimeError):
    """The sandboxed kernel did not start (the message says why)."""


def _children_map() -> dict[int, list[int]]:
    out: dict[int, list[int]] = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat") as fh:
                stat = fh.read()
        except OSError:
            continue
        try:
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
        except (IndexError, ValueError):
            continue
        out.setdefault(ppid, []).append(int(name))
    return out


def process_tree(root: int) -> list[int]:
    """PIDs of ``root``'s descendants (not ``root`` itself), parents first."""
    kids = _children_map()
    out, todo = [], [root]
    while todo:
        p = todo.pop(0)
        for c in kids.get(p, []):
            out.append(c)
            todo.append(c)
    return out


class OwnClock:
    """The submission's own time, in seconds since the clock was made.

    The largest of three figures, so that no process or thread of the submission can make
    another one's time free:

    - the main thread's wall time minus its time waiting for a CPU
      (``/proc/PID/schedstat``) and minus its time waiting for the judge's oracle (the
      ``credit``); a ``sleep`` counts;
    - the main thread's CPU time (the credit cannot lower it);
    - the CPU time of every process and thread of the sandbox (its cgroup's CPU
      accounting) plus the judge's CPU time spent on the oracle's answers: CPU burners
      started by the submission make the main thread wait for a CPU, and are charged here.

    Without ``schedstat`` the first figure is the main thread's CPU time.
    """

    def __init__(
        self,
        pid: int,
        credit: Callable[[], tuple[float, float]] = lambda: (0.0, 0.0),
        group_cpu: Callable[[], float | None] = lambda: None,
    ) -> None:
        self.pid = pid
        self.credit_of = credit  # (seconds waiting for the judge, the judge's CPU for them)
        self.group_cpu = group_cpu
        self.schedstat = Path(f"/proc/{pid}/schedstat")
        self.has_schedstat = self._sched() is not None
        self.t0 = time.monotonic()
        sched = self._sched() or (0, 0)
        self.r0, self.w0 = sched
        self.c0 = self._cpu()
        self.credit0, self.oracle0 = credit()
        self.g0 = group_cpu()

    def _sched(self) -> tuple[int, int] | None:
        try:
            f = self.schedstat.read_text().split()
            return int(f[0]), int(f[1])
        except (OSError, IndexError, ValueError):
            return None

    def _cpu(self) -> float:
        try:
            with open(f"/proc/{self.pid}/stat") as fh:
                f = fh.read().rsplit(")", 1)[1].split()
            return (int(f[11]) + int(f[12])) / _TICK
        except (OSError, IndexError, ValueError):
            return 0.0

    def now(self) -> float:
        """Own seconds so far."""
        credit, oracle_cpu = self.credit_of()
        credit -= self.credit0
        oracle_cpu -= self.oracle0
        sched = self._sched() if self.has_schedstat else None
        if sched is not None:
            main_cpu = (sched[0] - self.r0) / 1e9
            main = max(time.monotonic() - self.t0 - (sched[1] - self.w0) / 1e9 - credit, main_cpu)
        elif self.has_schedstat:  # the process is gone
            main = time.monotonic() - self.t0 - credit
        else:
            main = self._cpu() - self.c0
        g = self.group_cpu()
        if g is not None and self.g0 is not None:
            main = max(main, g - self.g0 + oracle_cpu)
        return main

    def wall(self) -> float:
        """Wall seconds so far."""
        return time.monotonic() - self.t0


@dataclass
class Outcome:
    """What became of one cell or one call."""

    status: str  # ok | error | timeout | died
    error: tuple[str, str] | None = None  # (exception name, message) of a failing cell
    reply: dict[str, Any] | None = None  # a call's reply content
    own_seconds: float = 0.0
    backstop: bool = False  # stopped by the wall-clock backstop, not by its own time


@dataclass
class _Stream:
    """IOPub traffic of the current cell (counted, never kept)."""

    bytes: int = 0


def _kernel_env(
    own: Path, secure: bool, oracle: Path | None, python_path: str | None
) -> dict[str, str]:
    home = "/tmp/home" if secure else str(own / "home")
    if not secure:
        (own / "home" / ".mpl").mkdir(parents=True, exist_ok=True)
        (own / "home").chmod(0o777)
    env = {
        "PATH": "/usr/local/bin:/usr/bin:/bin",
        "HOME": home,
        "LANG": "C.UTF-8",
        "LC_ALL": "C.UTF-8",
        "MPLBACKEND": "agg",
        "MPLCONFIGDIR": f"{home}/.mpl",
        "IPYTHONDIR": f"{home}/.ipython",
        "LABKIT_GRADED": "1",
        "LABKIT_GRADING_MODE": "1",  # labkit.grading.grading_mode.ENV
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "PYTHONDONTWRITEBYTECODE": "1",
        "JUPYTER_PLATFORM_DIRS": "1",
        "PYDEVD_DISABLE_FILE_VALIDATION": "1",
        "TMPDIR": "/tmp" if secure else str(own / "home"),
    }
    if oracle is not None:
        env["LABKIT_ORACLE"] = str(oracle)
    if python_path:
        env["PYTHONPATH"] = python_path
    return env


def _copy_mpl_cache(own: Path) -> None:
    try:
        import matplotlib

        cache = Path(matplotlib.get_cachedir())
    except Exception:  # noqa: BLE001 - no cache: matplotlib rebuilds it, only slower
        return
    dst = own / "mpl"
    dst.mkdir(exist_ok=True)
    for f in cache.glob("fontlist-*.json"):
        (dst / f.name).write_bytes(f.read_bytes())


@dataclass
class SandboxKernel:
    """One submission's kernel in its sandbox (see the module docstring)."""

    own: Path
    limits: Limits
    secure: bool
    context: Any
    startup_timeout: float = 60.0
    grace: float = 5.0
    overlays: list[tuple[str, str]] = field(default_factory=list)
    build_root: str | None = None
    oracle_path: Path | None = None
    max_output_bytes: int = 2 * 1024**2
    stderr_path: Path | None = None
    credit: Callable[[], tuple[float, float]] = lambda: (0.0, 0.0)
    # set while running
    proc: asyncio.subprocess.Process | None = None
    kc: Any = None
    kernel_pid: int | None = None
    clock: OwnClock | None = None
    cgroup: cgroups.Cgroup | None = None
    output_bytes: int = 0
    _iopub_task: asyncio.Task[None] | None = None
    _iopub: Any = None
    _idle: set[str] = field(default_factory=set)
    _iopub_monitor: Any = None
    max_reply_bytes: int = 64 * 1024**2  # a graded call's reply (results are far smaller)
    oversized_replies: int = 0

    # ----------------------------------------------------------------- start / stop

    async def start(self) -> None:
        """Launch the sandbox and wait until the kernel answers."""
        from jupyter_client.asynchronous import AsyncKernelClient
        from jupyter_client.connect import write_connection_file

        _copy_mpl_cache(self.own)
        outer = outer_ids() if self.secure else None
        drop = insecure_drop() if not self.secure else None
        prepare_own(self.own, outer or drop)
        conn, _info = write_connection_file(
            fname=str(self.own / "conn.json"), transport="ipc", ip=str(self.own / "k")
        )
        os.chmod(conn, 0o644)
        self.cgroup = cgroups.create(
            cgroups.CgroupLimits(
                processes=self.limits.processes,
                memory_bytes=self.limits.memory_bytes + self.limits.tmp_bytes + 256 * 1024**2,
            )
        )
        cfg = write_config(
            self.own,
            self.limits,
            secure=self.secure,
            overlays=self.overlays,
            cgroup_procs=self.cgroup.procs_files,
            outer=outer,
            drop_to=drop,
        )
        env = _kernel_env(
            self.own, self.secure, self.oracle_path, None if self.secure else self.build_root
        )
        err: Any = subprocess.DEVNULL
        if self.stderr_path is not None:
            err = open(self.stderr_path, "wb")  # noqa: SIM115 - handed to the child
        try:
            self.proc = await asyncio.create_subprocess_exec(
                *launch_argv(cfg, kernel_argv(Path(conn))),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=err,
                env=env,
                cwd=str(self.own),
                start_new_session=True,
            )
        finally:
            if err is not subprocess.DEVNULL:
                err.close()
        kc = AsyncKernelClient(context=self.context)
        kc.load_connection_file(conn)
        import zmq

        kc.start_channels(shell=True, iopub=False, stdin=False, hb=False, control=False)
        self.kc = kc
        # IOPub is only counted, never parsed: a raw SUB socket (see _drain_iopub).
        self._iopub = self.context.socket(zmq.SUB)
        self._iopub.setsockopt(zmq.MAXMSGSIZE, 256 * 1024**2)
        self._iopub.setsockopt(zmq.SUBSCRIBE, b"")
        self._iopub.setsockopt(zmq.LINGER, 0)
        self._iopub_monitor = self._iopub.get_monitor_socket(zmq.EVENT_DISCONNECTED)
        self._iopub.connect(kc._make_url("iopub"))
        self._iopub_task = asyncio.ensure_future(self._drain_iopub())
        deadline = time.monotonic() + self.startup_timeout
        while True:
            if self.proc.returncode is not None:
                raise KernelStartError(self._launch_error())
            if time.monotonic() > deadline:
                raise KernelStartError(
                    f"the kernel did not answer within {self.startup_timeout:g} s"
                )
            try:
                msg_id = kc.kernel_info()
                reply = await self._shell_reply(msg_id, 1.0)
                if reply is not None:
                    break
            except Exception:  # noqa: BLE001 - not up yet
                await asyncio.sleep(0.1)
        self.kernel_pid = self._find_kernel_pid()
        if self.kernel_pid is None:
            raise KernelStartError("the kernel's process was not found")
        group = self.cgroup
        self.clock = OwnClock(
            self.kernel_pid, self.credit, group.cpu_seconds if group is not None else lambda: None
        )

    def _launch_error(self) -> str:
        text = ""
        if self.stderr_path is not None and self.stderr_path.exists():
            lines = [
                ln for ln in self.stderr_path.read_text(errors="replace").splitlines() if ln.strip()
            ]
            text = next(
                (ln for ln in reversed(lines) if "labkit-sandbox" in ln), lines[-1] if lines else ""
            )
        code = self.proc.returncode if self.proc else None
        return f"the sandbox exited (status {code}) before the kernel answered" + (
            f": {text.removeprefix('labkit-sandbox: ')[:300]}" if text else ""
        )

    def _find_kernel_pid(self) -> int | None:
        if self.proc is None:
            return None
        for pid in process_tree(self.proc.pid):
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
            except OSError:
                continue
            if b"ipykernel_launcher" in cmd and b"_sandbox_init" not in cmd:
                return pid
        return None

    async def close(self) -> list[int]:
        """End the kernel and everything it started; return PIDs that survived (none)."""
        if self._iopub_task is not None:
            self._iopub_task.cancel()
            try:
                await self._iopub_task
            except (asyncio.CancelledError, Exception):  # noqa: BLE001
                pass
        for sock in (getattr(self, "_iopub", None),):
            if sock is not None:
                try:
                    sock.disable_monitor()
                except Exception:  # noqa: BLE001
                    pass
                sock.close(linger=0)
        mon = getattr(self, "_iopub_monitor", None)
        if mon is not None:
            mon.close(linger=0)
        if self.kc is not None:
            try:
                self.kc.stop_channels()
            except Exception:  # noqa: BLE001 - closing anyway
                pass
        survivors: list[int] = []
        if self.proc is not None:
            tree = process_tree(self.proc.pid)
            if self.proc.returncode is None:
                try:
                    self.proc.send_signal(signal.SIGKILL)
                except ProcessLookupError:
                    pass
            try:
                await asyncio.wait_for(self.proc.wait(), 10)
            except asyncio.TimeoutError:
                pass
            for pid in tree:  # the sandbox takes its processes with it; belt and braces
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
        if self.cgroup is not None:
            survivors = self.cgroup.close()
        return survivors

    # ----------------------------------------------------------------- messages

    async def _drain_iopub(self) -> None:
        """Count the bytes the notebook outputs; a message over 256 MB counts as a flood."""
        import zmq

        poller = zmq.asyncio.Poller()
        poller.register(self._iopub, zmq.POLLIN)
        poller.register(self._iopub_monitor, zmq.POLLIN)
        while True:
            try:
                events = dict(await poller.poll())
                if self._iopub in events:
                    frames = await self._iopub.recv_multipart(copy=False)
                    self.output_bytes += sum(len(f.buffer) for f in frames[3:])
                    if (
                        bytes(frames[0].buffer).endswith(b".status")
                        and 7 <= len(frames) <= 8
                        and all(len(f.buffer) < 4096 for f in frames)
                    ):
                        self._note_status(frames)
                if self._iopub_monitor in events:
                    await self._iopub_monitor.recv_multipart()
                    self.output_bytes += 256 * 1024**2  # dropped for being too large
            except asyncio.CancelledError:
                raise
            except Exception:  # noqa: BLE001 - a closed socket ends the count
                return

    def _note_status(self, frames: list[Any]) -> None:
        """Remember which requests the kernel has finished (its ``idle`` status)."""
        try:
            delim = next(i for i, f in enumerate(frames) if bytes(f.buffer) == b"<IDS|MSG>")
            parent = json.loads(bytes(frames[delim + 3].buffer))
            content = json.loads(bytes(frames[delim + 5].buffer))
        except (StopIteration, ValueError, IndexError):
            return
        if isinstance(content, dict) and content.get("execution_state") == "idle":
            msg_id = parent.get("msg_id") if isinstance(parent, dict) else None
            if isinstance(msg_id, str):
                self._idle.add(msg_id)
                if len(self._idle) > 10_000:
                    self._idle.clear()

    async def _wait_idle(self, msg_id: str, wall: float) -> None:
        """Wait until the IOPub output of ``msg_id`` has all arrived (its idle status)."""
        end = time.monotonic() + wall
        while msg_id not in self._idle and time.monotonic() < end and self.alive():
            await asyncio.sleep(0.01)

    async def _shell_reply(self, msg_id: str, timeout: float) -> dict[str, Any] | None:
        """Return the reply to ``msg_id`` if it arrives within ``timeout`` s.

        The shell socket is read raw: a message's small parent header is checked first,
        and a reply to anything the judge did not just ask (the kernel holds the session
        key and can send any number of well-signed messages) is dropped unparsed; so is
        one larger than :attr:`max_reply_bytes`. Nothing is kept between calls.
        """
        import zmq

        sock = self.kc.shell_channel.socket
        session = self.kc.session
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return None
            if not await sock.poll(int(left * 1000) + 1):
                return None
            try:
                frames = await sock.recv_multipart(copy=False, flags=zmq.NOBLOCK)
            except zmq.Again:
                continue
            try:
                _idents, rest = session.feed_identities(frames, copy=False)
                if len(rest) < 5 or any(len(f.buffer) > 64 * 1024 for f in rest[:4]):
                    continue
                parent = json.loads(bytes(rest[2].buffer))
                if not isinstance(parent, dict) or parent.get("msg_id") != msg_id:
                    continue  # not the reply being waited for: dropped, never parsed
                if sum(len(f.buffer) for f in rest) > self.max_reply_bytes:
                    self.oversized_replies += 1  # answered, but not read: say so
                    return {
                        "parent_header": parent,
                        "content": {"status": "error", "ename": "reply too large", "evalue": ""},
                        "too_large": True,
                    }
                return session.deserialize(rest, content=True, copy=False)
            except Exception:  # noqa: BLE001 - a malformed or badly signed message is dropped
                continue

    def alive(self) -> bool:
        """Whether the sandbox (and so the kernel) still runs."""
        return self.proc is not None and self.proc.returncode is None

    async def _await(self, msg_id: str, limit: float, wall_limit: float) -> Outcome:
        """Wait for the reply to ``msg_id`` within ``limit`` own seconds; interrupt/kill."""
        assert self.clock is not None
        start_own, start_wall = self.clock.now(), self.clock.wall()
        interrupted_at: float | None = None
        backstop = False
        while True:
            reply = await self._shell_reply(msg_id, _POLL)
            used = self.clock.now() - start_own
            if reply is not None:
                if interrupted_at is not None:
                    return Outcome("timeout", reply=reply, own_seconds=used, backstop=backstop)
                return Outcome("ok", reply=reply, own_seconds=used)
            if not self.alive():
                return Outcome("died", own_seconds=used)
            wall = self.clock.wall() - start_wall
            if interrupted_at is None and (used > limit or wall > wall_limit):
                interrupted_at = used
                backstop = used <= limit
                self.interrupt()
            elif interrupted_at is not None and (
                used - interrupted_at > self.grace or wall > wall_limit + 6 * self.grace
            ):
                await self.kill()
                return Outcome("timeout", own_seconds=used, backstop=backstop)

    def interrupt(self) -> None:
        """Send the kernel SIGINT (the student's code gets a KeyboardInterrupt)."""
        if self.kernel_pid is not None:
            try:
                os.kill(self.kernel_pid, signal.SIGINT)
            except OSError:
                pass

    async def kill(self) -> None:
        """Kill the sandbox now (the kernel and everything in it)."""
        if self.proc is not None and self.proc.returncode is None:
            try:
                self.proc.send_signal(signal.SIGKILL)
            except ProcessLookupError:
                pass
            try:
                await asyncio.wait_for(self.proc.wait(), 10)
            except asyncio.TimeoutError:
                pass

    async def run_cell(self, code: str, limit: float, *, wall_factor: float = 20.0) -> Outcome:
        """Execute ``code`` within ``limit`` own seconds."""
        msg_id = self.kc.execute(
            code, silent=False, store_history=False, allow_stdin=False, stop_on_error=False
        )
        out = await self._await(msg_id, limit, max(limit * wall_factor, limit + 60))
        if out.reply is not None:
            await self._wait_idle(msg_id, 10.0)
            content = out.reply.get("content", {})
            if content.get("status") == "error" and out.status == "ok":
                out.status = "error"
                out.error = (
                    str(content.get("ename", "Error"))[:80],
                    str(content.get("evalue", ""))[:200],
                )
        return out

    async def call(
        self, msg_type: str, content: dict[str, Any], limit: float, *, wall_factor: float = 20.0
    ) -> Outcome:
        """Send a custom shell request (a graded call) and wait for its reply."""
        msg = self.kc.session.msg(msg_type, content)
        self.kc.shell_channel.send(msg)
        return await self._await(
            msg["header"]["msg_id"], limit, max(limit * wall_factor, limit + 60)
        )


def harness_prelude(msg_type: str, entries: list[tuple[str, str]]) -> str:
    """Return the first cell the judge runs: it installs :mod:`labkit.grading._harness`."""
    src = (Path(__file__).with_name("_harness.py")).read_text()
    cfg = json.dumps({"msg_type": msg_type, "entries": [list(e) for e in entries]})
    return (
        "def __labkit_install():\n"
        "    import builtins\n"
        "    g = {'__builtins__': dict(builtins.__dict__), '__labkit_config__': "
        f"{cfg!r}, 'get_ipython': get_ipython, '__name__': '__labkit__'}}\n"
        f"    exec(compile({src!r}, '<labkit-harness>', 'exec'), g)\n"
        "__labkit_install()\n"
        "del __labkit_install\n"
    )


def new_msg_type() -> str:
    """Return a fresh, unguessable message type for one kernel's graded calls."""
    return f"labkit_call_{secrets.token_hex(12)}_request"
