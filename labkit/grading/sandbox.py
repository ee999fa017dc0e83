"""The grading sandbox, seen from the judge: what to launch, and what holds on this machine.

Each submission's kernel runs as ``python -I -S labkit/grading/_sandbox_init.py CONFIG --
python -m ipykernel_launcher -f CONN`` (see :mod:`labkit.grading._sandbox_init`): its own
user namespace whose root is an unprivileged user outside, and its own mount, PID,
network, UTS, IPC and cgroup namespaces; an allow-list root (system, Python, the grading
build of labkit, its data; no instructor files, submissions, outputs or ``$HOME``), a
minimal ``/etc``, ``/proc/sys`` read-only, resource limits, cgroup limits where the machine
allows them, no capabilities.

:func:`probe` runs the same chain once with a small program in place of the kernel and
checks, from inside, every guarantee ``docs/grading-security.md`` promises. Where one does
not hold it says why and how to fix it, and ``labkit grade`` refuses (unless
``--insecure``).
"""

from __future__ import annotations

import functools
import json
import os
import secrets
import shutil
import site
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from labkit.grading import cgroups

__all__ = [
    "Limits",
    "Feature",
    "SandboxStatus",
    "probe",
    "allowed_paths",
    "labkit_copies",
    "kernel_argv",
    "launch_argv",
    "write_config",
    "outer_ids",
]

_INIT = Path(__file__).with_name("_sandbox_init.py")
_SYSTEM = ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32", "/opt/conda")
#: First outer uid of the sandboxes when the grader runs as root (a range no account uses).
ROOT_UID_BASE = 1_600_000_000
ROOT_UID_SPAN = 1 << 24
_NOBODY = 65534


@dataclass(frozen=True)
class Limits:
    """Resource limits of one sandboxed kernel."""

    memory_bytes: int = 2 * 1024**3
    cpu_seconds: int = 300
    processes: int = 256
    file_bytes: int = 50 * 1024**2
    open_files: int = 512
    tmp_bytes: int = 256 * 1024**2


@dataclass(frozen=True)
class Feature:
    """One guarantee of the sandbox and whether it holds here."""

    name: str
    ok: bool
    detail: str
    required: bool = True
    fix: str = ""


@dataclass(frozen=True)
class SandboxStatus:
    """Whether the sandbox can be set up with every promised guarantee, and if not why."""

    ok: bool
    reason: str = ""
    fix: str = ""
    features: tuple[Feature, ...] = field(default_factory=tuple)


def _under(path: Path, roots: list[Path]) -> bool:
    return any(path == r or r in path.parents for r in roots)


def _python_paths() -> list[Path]:
    cands: list[Path] = []
    for p in {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix}:
        cands.append(Path(p))
    cands.append(Path(sys.executable).resolve().parent)
    for key in ("stdlib", "platstdlib", "purelib", "platlib"):
        cands.append(Path(sysconfig.get_paths()[key]))
    cands.extend(Path(p) for p in site.getsitepackages())
    return cands


def allowed_paths() -> list[str]:
    """Read-only paths bound into the sandbox: system, Python, labkit and its data."""
    import labkit
    from labkit.data import data_roots

    cands: list[Path] = [Path(p) for p in _SYSTEM]
    cands += _python_paths()
    cands.append(Path(labkit.__file__).resolve().parent)
    cands.extend(r.resolve() for r in data_roots())
    real: list[Path] = []
    for c in cands:
        if c.is_symlink() and str(c) in _SYSTEM:
            continue  # recreated as a symlink (merged /usr)
        c = c.resolve()
        if c.exists() and c not in real:
            real.append(c)
    real.sort(key=lambda p: len(p.parts))
    keep: list[Path] = []
    for p in real:
        if not _under(p, keep):
            keep.append(p)
    return [str(p) for p in keep]


def labkit_copies() -> list[str]:
    """Every ``labkit`` package directory a sandboxed Python could import or read.

    The one this judge runs, and any other installation under the bound paths (a wheel in
    the system's site-packages, say). The grading build is mounted over each of them.
    """
    import labkit

    found = [Path(labkit.__file__).resolve().parent]
    roots = [Path(p) for p in allowed_paths()]
    for sp in _python_paths() + [Path("/usr/lib"), Path("/usr/local/lib")]:
        for pattern in ("labkit", "python3*/site-packages/labkit", "python3*/dist-packages/labkit"):
            for cand in sp.glob(pattern) if sp.is_dir() else []:
                cand = cand.resolve()
                if (cand / "__init__.py").is_file() and _under(cand, roots) and cand not in found:
                    found.append(cand)
    return [str(p) for p in found]


def _symlinks() -> dict[str, str]:
    out = {}
    for p in _SYSTEM:
        path = Path(p)
        if path.is_symlink():
            out[p] = str(path.readlink())
    return out


def outer_ids() -> tuple[int, int]:
    """Return the host uid/gid of the sandbox's root: fresh and unprivileged for a root grader."""
    if os.geteuid() == 0:
        x = ROOT_UID_BASE + secrets.randbelow(ROOT_UID_SPAN)
        return x, x
    return os.geteuid(), os.getegid()


def _readable_by_others(path: Path) -> bool:
    """Whether an unprivileged user can traverse to and read ``path``."""
    try:
        p = path.resolve()
        for parent in [*reversed(p.parents), p]:
            mode = parent.stat().st_mode
            if not mode & 0o001:
                return False
        return bool(p.stat().st_mode & 0o004)
    except OSError:
        return False


def insecure_drop() -> tuple[int, int] | None:
    """Return the uid/gid a kernel runs as without the sandbox: nobody when the grader is root.

    None when the grader is not root, or when the Python installation is not readable by
    other users (it lives under ``/root``): the kernel then keeps the grader's uid.
    """
    if os.geteuid() != 0:
        return None
    if not _readable_by_others(Path(sys.executable)):
        return None
    return _NOBODY, _NOBODY


def write_config(
    own: Path,
    limits: Limits,
    *,
    secure: bool,
    probe: bool = False,
    overlays: list[tuple[str, str]] | None = None,
    cgroup_procs: list[str] | None = None,
    outer: tuple[int, int] | None = None,
    drop_to: tuple[int, int] | None = None,
) -> Path:
    """Write the configuration read by ``_sandbox_init.py`` into ``own``.

    ``overlays`` are ``(grading build, labkit path)`` pairs mounted over every copy of
    labkit; ``cgroup_procs`` the ``cgroup.procs`` files the launcher joins; ``outer`` the
    host uid/gid of the sandbox's root (default :func:`outer_ids`).
    """
    uid, gid = outer or outer_ids()
    binds = [(p, Path(p).is_dir()) for p in allowed_paths()] if secure else []
    binds.append((str(own), True))
    cfg = {
        "mode": "secure" if secure else "insecure",
        "own": str(own),
        "probe": probe,
        "judge_pid": os.getpid(),
        "binds": binds,
        "overlays": overlays or [],
        "symlinks": _symlinks(),
        "tmp_bytes": limits.tmp_bytes,
        "setpriv": shutil.which("setpriv") or "/usr/bin/setpriv",
        "outer_uid": uid,
        "outer_gid": gid,
        "drop_to": list(drop_to) if drop_to else None,
        "cgroup_procs": cgroup_procs or [],
        "limits": {
            "as": limits.memory_bytes,
            "cpu": limits.cpu_seconds,
            "nproc": limits.processes,
            "fsize": limits.file_bytes,
            "nofile": limits.open_files,
        },
    }
    path = own / "sandbox.json"
    path.write_text(json.dumps(cfg))
    os.chmod(path, 0o644)
    return path


def kernel_argv(connection_file: Path) -> list[str]:
    """Return the sandboxed kernel's own command line."""
    return [
        sys.executable,
        "-m",
        "ipykernel_launcher",
        "-f",
        str(connection_file),
        "--HistoryManager.enabled=False",
        "--IPKernelApp.capture_fd_output=False",
    ]


def launch_argv(config: Path, argv: list[str]) -> list[str]:
    """Return the launcher's command line wrapping ``argv``."""
    return [sys.executable, "-I", "-S", str(_INIT), str(config), "--", *argv]


def prepare_own(own: Path, outer: tuple[int, int] | None) -> None:
    """Give the sandbox's user the right to create its sockets in ``own``."""
    os.chmod(own, 0o700)
    if outer is not None and os.geteuid() == 0:
        os.chown(own, *outer)


def _host_namespaces() -> dict[str, int]:
    out = {}
    for n in ("user", "mnt", "pid", "net", "uts", "ipc", "cgroup"):
        try:
            out[n] = os.stat(f"/proc/self/ns/{n}").st_ino
        except OSError:
            out[n] = -1
    return out


def _schedstat_ok() -> bool:
    try:
        parts = Path(f"/proc/{os.getpid()}/schedstat").read_text().split()
        return len(parts) == 3
    except OSError:
        return False


def _evaluate(facts: dict, host: dict[str, int], cg: dict[str, str]) -> list[Feature]:
    """Turn the probe's report from inside into the guarantees it shows."""
    feats: list[Feature] = []
    ns = facts.get("ns", {})
    for n, what in (
        ("user", "user namespace"),
        ("mnt", "mount namespace (allow-list root, instructor files absent)"),
        ("pid", "PID namespace (every process ends with the kernel)"),
        ("net", "network namespace (no network)"),
        ("uts", "UTS namespace (the host's name cannot be changed)"),
        ("ipc", "IPC namespace (no SysV IPC objects outlive the kernel)"),
        ("cgroup", "cgroup namespace"),
    ):
        ok = n in ns and ns[n] != host.get(n)
        feats.append(Feature(f"{n} namespace", ok, what if ok else f"no own {what}"))
    try:
        outer = int(str(facts.get("uid_map", "")).split()[1])
    except (IndexError, ValueError):
        outer = -1
    feats.append(
        Feature(
            "unprivileged uid",
            outer > 0,
            f"sandbox root is uid {outer} on the host"
            if outer > 0
            else "sandbox root is host root",
            fix="run the grader as root or as a normal user with user namespaces enabled",
        )
    )
    feats.append(
        Feature(
            "read-only /proc/sys",
            bool(facts.get("proc_sys_readonly")) and not facts.get("proc_sys_writable"),
            "fresh /proc (hidepid=2), /proc/sys read-only",
        )
    )
    etc = facts.get("etc", [])
    feats.append(
        Feature(
            "minimal /etc",
            not facts.get("shadow") and "shadow" not in etc and len(etc) < 20,
            f"/etc holds {', '.join(etc)}",
        )
    )
    feats.append(
        Feature(
            "no capabilities",
            facts.get("cap_eff") == "0000000000000000" and facts.get("no_new_privs") == "1",
            f"CapEff {facts.get('cap_eff')}, NoNewPrivs {facts.get('no_new_privs')}",
        )
    )
    feats.append(
        Feature(
            "no network",
            facts.get("interfaces") in (["lo"], []),
            f"interfaces: {facts.get('interfaces')}",
        )
    )
    nproc = facts.get("nproc", -1)
    has_pids = "pids" in cg
    feats.append(
        Feature(
            "process limit",
            has_pids or (outer > 0 and 0 < nproc < 10**6),
            (f"cgroup pids.max ({cg['pids']})" if has_pids else "no pids cgroup")
            + (f"; RLIMIT_NPROC {nproc}, enforced (unprivileged uid)" if outer > 0 else ""),
        )
    )
    feats.append(
        Feature(
            "memory cgroup",
            "memory" in cg,
            f"memory limit for the whole sandbox ({cg['memory']})"
            if "memory" in cg
            else "memory limited per process only (RLIMIT_AS): run the grader as root or "
            "delegate a cgroup",
            required=False,
        )
    )
    feats.append(
        Feature(
            "CPU accounting",
            "cpuacct" in cg,
            f"cpuacct ({cg['cpuacct']}): the CPU time of every process the notebook starts "
            "counts toward its limits"
            if "cpuacct" in cg
            else "no cpuacct cgroup: CPU burners a notebook starts count only against the "
            "wall-clock backstop (20 times each limit); run the grader as root or delegate a "
            "cgroup",
            required=False,
        )
    )
    sched = _schedstat_ok()
    feats.append(
        Feature(
            "own-time clock",
            sched,
            "timeouts count the submission's own time (/proc/PID/schedstat)"
            if sched
            else "no /proc/PID/schedstat: timeouts count CPU time with a wall-clock backstop",
            required=False,
        )
    )
    return feats


@functools.lru_cache(maxsize=1)
def probe() -> SandboxStatus:
    """Run the whole sandbox chain once (cached) and check every promised guarantee."""
    if shutil.which("setpriv") is None:
        return SandboxStatus(
            False,
            "`setpriv` is not installed",
            "install util-linux (Debian/Ubuntu: `sudo apt install util-linux`)",
        )
    cg_avail = cgroups.available()
    with tempfile.TemporaryDirectory(prefix="labkit-probe-") as tmp:
        own = Path(tmp)
        outer = outer_ids()
        prepare_own(own, outer)
        cg = cgroups.create(cgroups.CgroupLimits(processes=64, memory_bytes=512 * 1024**2))
        try:
            cfg = write_config(
                own,
                Limits(),
                secure=True,
                probe=True,
                outer=outer,
                cgroup_procs=cg.procs_files,
            )
            res = subprocess.run(
                launch_argv(cfg, ["true"]),
                capture_output=True,
                text=True,
                timeout=60,
                stdin=subprocess.DEVNULL,
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            return SandboxStatus(False, f"could not start the sandbox: {exc}", _FIX)
        finally:
            cg.close()
    line = next(
        (ln for ln in res.stdout.splitlines() if ln.startswith("labkit-sandbox-probe ")), None
    )
    if res.returncode != 0 or line is None:
        err = [ln for ln in (res.stderr or res.stdout).strip().splitlines() if ln.strip()]
        detail = err[-1] if err else f"exit status {res.returncode}"
        detail = detail.removeprefix("labkit-sandbox: ")
        return SandboxStatus(False, f"the sandbox cannot be set up: {detail}", _fix_for(detail))
    facts = json.loads(line.split(" ", 1)[1])
    feats = _evaluate(facts, _host_namespaces(), cg_avail)
    missing = [f for f in feats if f.required and not f.ok]
    if missing:
        return SandboxStatus(
            False,
            "a guarantee of the sandbox does not hold here: "
            + "; ".join(f"{f.name}: {f.detail}" for f in missing),
            " ".join(sorted({f.fix for f in missing if f.fix})) or _FIX,
            tuple(feats),
        )
    return SandboxStatus(True, "", "", tuple(feats))


def _fix_for(detail: str) -> str:
    if "user namespace" in detail or "Operation not permitted" in detail:
        return _FIX
    if "Permission denied" in detail:
        return (
            "The sandbox's unprivileged user cannot read a path it needs (the Python "
            "installation, labkit or its data). Install them where other users can read them "
            "(not under a private home such as /root). " + _FIX_TAIL
        )
    return _FIX


_FIX_TAIL = (
    "As a last resort `labkit grade --insecure` grades WITHOUT the sandbox (only for trusted "
    "submissions)."
)
_FIX = (
    "Unprivileged user namespaces are disabled on this machine. On Ubuntu 23.10 and later, "
    "AppArmor restricts them: run `sudo sysctl kernel.apparmor_restrict_unprivileged_userns=0` "
    "(add it to /etc/sysctl.d/ to keep it), or grade on a machine or CI runner that allows them. "
    "On other distributions check `sysctl kernel.unprivileged_userns_clone` (must be 1) and "
    "`sysctl user.max_user_namespaces` (must be > 0). Inside Docker, run the container with "
    "`--security-opt seccomp=unconfined` (and `--security-opt apparmor=unconfined`) or use "
    "Gradescope. " + _FIX_TAIL
)
