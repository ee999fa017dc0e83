"""Control groups for grading sandboxes: a process limit that holds for root, memory, CPU.

Each sandboxed kernel gets its own cgroup (``labkit/<id>`` under the grader's own cgroup)
in every controller that this machine lets the grader write: ``pids`` (``pids.max``, a
process limit that holds whoever the kernel runs as), ``memory`` (a limit for the whole
process tree, ``/tmp`` included) and ``cpuacct`` (CPU time used). cgroup v1 (one hierarchy
per controller) and v2 (one unified hierarchy with the controllers enabled) are both
understood. Where nothing is writable (an unprivileged grader without delegation), the
sandbox still limits processes with ``RLIMIT_NPROC``, which Linux enforces because the
sandbox runs as an unprivileged user; :func:`available` says which holds.

When the kernel ends, :meth:`Cgroup.close` kills whatever is still in the group and
removes it, so nothing a submission started survives it.
"""

from __future__ import annotations

import os
import secrets
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Cgroup", "CgroupLimits", "available", "create"]

_CONTROLLERS = ("pids", "memory", "cpuacct")


@dataclass(frozen=True)
class CgroupLimits:
    """What a sandbox's cgroup enforces."""

    processes: int
    memory_bytes: int


def _mounts() -> list[tuple[str, str, set[str]]]:
    """(mount point, fstype, super options) of every cgroup file system."""
    out: list[tuple[str, str, set[str]]] = []
    try:
        text = Path("/proc/self/mountinfo").read_text()
    except OSError:
        return out
    for line in text.splitlines():
        pre, _, post = line.partition(" - ")
        fields, post_fields = pre.split(), post.split()
        if len(fields) < 5 or len(post_fields) < 3:
            continue
        fstype = post_fields[0]
        if fstype in ("cgroup", "cgroup2"):
            out.append((fields[4], fstype, set(post_fields[2].split(","))))
    return out


def _own_paths() -> dict[str, str]:
    """Return controller (or ``""`` for v2) -> the grader's cgroup path in that hierarchy."""
    out: dict[str, str] = {}
    try:
        text = Path("/proc/self/cgroup").read_text()
    except OSError:
        return out
    for line in text.splitlines():
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        for ctrl in parts[1].split(",") if parts[1] else [""]:
            out[ctrl] = parts[2]
    return out


def _writable_dir(path: Path) -> bool:
    return path.is_dir() and os.access(path, os.W_OK | os.X_OK)


def _bases() -> dict[str, tuple[Path, str]]:
    """Return controller -> (directory for the sandboxes' groups, "v1" or "v2")."""
    own = _own_paths()
    bases: dict[str, tuple[Path, str]] = {}
    for mount, fstype, opts in _mounts():
        if fstype == "cgroup":
            for ctrl in _CONTROLLERS:
                if ctrl in opts and ctrl in own and ctrl not in bases:
                    d = Path(mount) / own[ctrl].lstrip("/")
                    if _writable_dir(d):
                        bases[ctrl] = (d, "v1")
    for mount, fstype, _opts in _mounts():
        if fstype != "cgroup2" or "" not in own:
            continue
        d = Path(mount) / own[""].lstrip("/")
        try:
            enabled = set((d / "cgroup.subtree_control").read_text().split())
        except OSError:
            continue
        if not _writable_dir(d):
            continue
        for ctrl, v2name in (("pids", "pids"), ("memory", "memory"), ("cpuacct", "cpu")):
            if ctrl not in bases and v2name in enabled:
                bases[ctrl] = (d, "v2")
    return bases


def available() -> dict[str, str]:
    """Return controller -> ``"v1"``/``"v2"`` for each one that can limit a sandbox here."""
    return {ctrl: kind for ctrl, (_d, kind) in _bases().items()}


@dataclass
class Cgroup:
    """One sandbox's groups: directories per controller (v1) or one directory (v2)."""

    dirs: dict[str, Path] = field(default_factory=dict)
    kinds: dict[str, str] = field(default_factory=dict)

    @property
    def procs_files(self) -> list[str]:
        """``cgroup.procs`` files the launcher writes its PID into (each directory once)."""
        return sorted({str(d / "cgroup.procs") for d in self.dirs.values()})

    def cpu_seconds(self) -> float | None:
        """CPU time used by every process of the sandbox so far, or None."""
        d = self.dirs.get("cpuacct")
        if d is None:
            return None
        try:
            if self.kinds["cpuacct"] == "v1":
                return int((d / "cpuacct.usage").read_text()) / 1e9
            for line in (d / "cpu.stat").read_text().splitlines():
                if line.startswith("usage_usec"):
                    return int(line.split()[1]) / 1e6
        except (OSError, ValueError):
            return None
        return None

    def pids(self) -> list[int]:
        """Return the processes still in the group."""
        out: set[int] = set()
        for d in self.dirs.values():
            try:
                out.update(int(x) for x in (d / "cgroup.procs").read_text().split())
            except (OSError, ValueError):
                pass
        return sorted(out)

    def close(self, timeout: float = 5.0) -> list[int]:
        """Kill everything left in the group and remove it; return PIDs that would not die."""
        deadline = time.monotonic() + timeout
        left = self.pids()
        while left and time.monotonic() < deadline:
            for pid in left:
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
            time.sleep(0.02)
            left = self.pids()
        for d in sorted(set(self.dirs.values()), key=lambda p: -len(p.parts)):
            for _ in range(50):
                try:
                    d.rmdir()
                    break
                except FileNotFoundError:
                    break
                except OSError:
                    time.sleep(0.02)
            try:  # the shared parent goes with the last sandbox (create() copes with the race)
                d.parent.rmdir()
            except OSError:
                pass
        return left


def _write(path: Path, value: str) -> None:
    path.write_text(value)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def sweep_stale() -> int:
    """Remove empty sandbox groups left by graders that died (``sbx-<pid>-*``, pid gone)."""
    removed = 0
    for _ctrl, (base, _kind) in _bases().items():
        parent = base / "labkit"
        if not parent.is_dir():
            continue
        for d in parent.glob("sbx-*-*"):
            try:
                pid = int(d.name.split("-")[1])
            except (IndexError, ValueError):
                continue
            if _alive(pid):
                continue
            try:
                if not (d / "cgroup.procs").read_text().split():
                    d.rmdir()
                    removed += 1
            except OSError:
                pass
        try:
            parent.rmdir()
        except OSError:
            pass
    return removed


def create(limits: CgroupLimits, name: str | None = None) -> Cgroup:
    """Create a sandbox's groups with ``limits`` in every writable controller (maybe none)."""
    name = name or f"sbx-{os.getpid()}-{secrets.token_hex(4)}"
    cg = Cgroup()
    for ctrl, (base, kind) in _bases().items():
        parent = base / "labkit"
        d = parent / name
        try:
            parent.mkdir(exist_ok=True)
            if kind == "v2":
                try:
                    enabled = set((parent / "cgroup.subtree_control").read_text().split())
                    want = {"pids", "memory", "cpu"} & set(
                        (parent / "cgroup.controllers").read_text().split()
                    )
                    if want - enabled:
                        _write(
                            parent / "cgroup.subtree_control",
                            " ".join(f"+{c}" for c in sorted(want - enabled)),
                        )
                except OSError:
                    pass
            try:
                d.mkdir(exist_ok=True)
            except FileNotFoundError:  # another grader removed the empty parent just now
                parent.mkdir(exist_ok=True)
                d.mkdir(exist_ok=True)
            if ctrl == "pids":
                _write(d / "pids.max", str(int(limits.processes)))
            elif ctrl == "memory":
                if kind == "v1":
                    _write(d / "memory.limit_in_bytes", str(int(limits.memory_bytes)))
                    sw = d / "memory.memsw.limit_in_bytes"
                    if sw.exists():
                        try:
                            _write(sw, str(int(limits.memory_bytes)))
                        except OSError:
                            pass
                else:
                    _write(d / "memory.max", str(int(limits.memory_bytes)))
                    try:
                        _write(d / "memory.swap.max", "0")
                    except OSError:
                        pass
        except OSError:
            try:
                d.rmdir()
            except OSError:
                pass
            continue
        cg.dirs[ctrl] = d
        cg.kinds[ctrl] = kind
    return cg
