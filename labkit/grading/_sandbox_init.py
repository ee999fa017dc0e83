"""The grading sandbox's launcher: namespaces, an allow-list root, no privileges, the kernel.

The judge runs ``python -I -S _sandbox_init.py CONFIG.json -- KERNEL ARGV...`` (standard
library only: fast, no site packages, no labkit import). Three processes:

``L`` (the launcher, the judge's child)
    dies with the judge (``PR_SET_PDEATHSIG``), joins the submission's cgroups (``pids``,
    ``memory``, ``cpuacct``), opens every path to bind while it still may (``O_PATH``), drops
    supplementary groups, and writes the user-namespace maps of its child: in-sandbox root
    is an unprivileged outer uid (a fresh high uid when the grader runs as root, the
    grader's own uid otherwise), so nothing in the sandbox has any right on the host.
``C``
    creates the user namespace, becomes in-namespace root, then creates new mount, PID,
    network, UTS, IPC and cgroup namespaces.
``G`` (PID 1 of the new PID namespace)
    names the host ``labkit-sandbox``, builds a tmpfs root holding only the system
    directories, the Python installation, the grading build of labkit (its references
    absent) and its data, read-only, a minimal ``/etc`` (no ``shadow``, no secrets), a fresh
    ``/proc`` (``hidepid=2``) with ``/proc/sys`` read-only, a size-limited ``/tmp``; pivots
    into it, detaches the host's file system, and starts the kernel with resource limits,
    ``no_new_privs`` and no capabilities. It reaps orphans; when it ends, the PID namespace
    and every process in it end, and the IPC namespace with its SysV objects goes.

With ``"mode": "insecure"`` (``labkit grade --insecure``, Gradescope containers without user
namespaces) only this applies: its own session, a child subreaper that kills every
descendant when the kernel ends, resource limits, and, when the grader is root and the
Python installation allows it, an unprivileged uid.
``"probe": true`` runs a short program in place of the kernel that reports, as JSON, what
holds inside (``labkit doctor``, :func:`labkit.grading.sandbox.probe`).
"""

import ctypes
import json
import os
import platform
import resource
import select
import signal
import sys
import time

CLONE_NEWNS, CLONE_NEWCGROUP, CLONE_NEWUTS = 0x00020000, 0x02000000, 0x04000000
CLONE_NEWIPC, CLONE_NEWUSER, CLONE_NEWPID, CLONE_NEWNET = (
    0x08000000,
    0x10000000,
    0x20000000,
    0x40000000,
)
PR_SET_PDEATHSIG, PR_SET_DUMPABLE, PR_SET_CHILD_SUBREAPER, PR_SET_NO_NEW_PRIVS = 1, 4, 36, 38
MS_RDONLY, MS_NOSUID, MS_NODEV, MS_NOEXEC = 1, 2, 4, 8
MS_REMOUNT, MS_BIND, MS_REC, MS_PRIVATE = 32, 4096, 16384, 1 << 18
MS_NOATIME, MS_NODIRATIME, MS_RELATIME = 1024, 2048, 1 << 21
MNT_DETACH = 2
_ST_TO_MS = (
    (1, MS_RDONLY),
    (2, MS_NOSUID),
    (4, MS_NODEV),
    (8, MS_NOEXEC),
    (1024, MS_NOATIME),
    (2048, MS_NODIRATIME),
    (4096, MS_RELATIME),
)
_SYS_PIVOT_ROOT = {"x86_64": 155, "aarch64": 41, "arm64": 41, "riscv64": 41, "ppc64le": 203}
HOSTNAME = "labkit-sandbox"

_libc = ctypes.CDLL(None, use_errno=True)


class SetupError(RuntimeError):
    """A step of the sandbox could not be taken (the message says which and why)."""


def _check(ret, what):
    if ret != 0:
        err = ctypes.get_errno()
        raise SetupError(f"{what}: {os.strerror(err)} (errno {err})")


def _prctl(option, arg):
    _check(
        _libc.prctl(
            ctypes.c_int(option),
            ctypes.c_ulong(arg),
            ctypes.c_ulong(0),
            ctypes.c_ulong(0),
            ctypes.c_ulong(0),
        ),
        f"prctl({option})",
    )


def _unshare(flags, what):
    _check(_libc.unshare(ctypes.c_int(flags)), f"unshare({what})")


def _enc(s):
    return None if s is None else s.encode()


def _mount(src, dst, fstype, flags, data=None):
    ret = _libc.mount(_enc(src), _enc(dst), _enc(fstype), ctypes.c_ulong(flags), _enc(data))
    _check(ret, f"mount {src} -> {dst} ({fstype}, flags={flags})")


def _remount_ro(path):
    st = os.statvfs(path).f_flag
    flags = MS_REMOUNT | MS_BIND | MS_RDONLY
    for st_bit, ms_bit in _ST_TO_MS:
        if st & st_bit:
            flags |= ms_bit
    _mount(None, path, None, flags)


def _die_with_parent(expected_parent, alive_fd=None):
    """Die with the parent; if it is already gone, now.

    In a new PID namespace the parent is outside it (``getppid()`` is 0): a pipe whose write
    end only the parent holds (``alive_fd``, its read end) tells whether it still lives.
    """
    _prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if alive_fd is not None:
        if select.select([alive_fd], [], [], 0)[0]:  # readable: EOF, the parent is gone
            os._exit(1)
        return
    if os.getppid() != expected_parent:  # the parent died before we asked
        print(
            f"labkit-sandbox: parent {expected_parent} is gone (now {os.getppid()})",
            file=sys.stderr,
            flush=True,
        )
        os._exit(1)


def _write(path, text):
    with open(path, "w") as fh:
        fh.write(text)


# ------------------------------------------------------------------------------ limits


def _limits(lim):
    for name, value in (
        ("RLIMIT_AS", lim["as"]),
        ("RLIMIT_CPU", lim["cpu"]),
        ("RLIMIT_NPROC", lim["nproc"]),
        ("RLIMIT_FSIZE", lim["fsize"]),
        ("RLIMIT_NOFILE", lim["nofile"]),
        ("RLIMIT_CORE", 0),
    ):
        v = int(value)
        which = getattr(resource, name)
        try:
            resource.setrlimit(which, (v, v))
        except (ValueError, OSError):
            _soft, hard = resource.getrlimit(which)
            resource.setrlimit(which, (min(v, hard) if hard >= 0 else v, hard))


def _close_other_fds(keep=(0, 1, 2)):
    for name in os.listdir("/proc/self/fd"):
        fd = int(name)
        if fd not in keep:
            try:
                os.close(fd)
            except OSError:
                pass


# ------------------------------------------------------------------------------ secure


def _launcher(cfg, kernel_argv):
    """Process L: cgroups, bind sources, the child's uid/gid maps; then wait for it."""
    _die_with_parent(cfg["judge_pid"])
    for procs in cfg.get("cgroup_procs", []):
        _write(procs, str(os.getpid()))
    if os.geteuid() == 0:
        os.setgroups([])
    go_r, go_w = os.pipe()
    ready_r, ready_w = os.pipe()
    me = os.getpid()
    pid = os.fork()
    if pid == 0:
        os.close(go_w)
        os.close(ready_r)
        try:
            _namespaces(cfg, kernel_argv, me, go_r, ready_w)
        except BaseException as exc:  # report why, never fall through into the launcher
            print(f"labkit-sandbox: {exc}", file=sys.stderr, flush=True)
            os._exit(70)
        os._exit(0)
    os.close(go_r)
    os.close(ready_w)
    if os.read(ready_r, 1) != b"u":  # the child could not create its user namespace
        _, status = os.waitpid(pid, 0)
        return os.waitstatus_to_exitcode(status) & 0xFF or 70
    outer_uid, outer_gid = cfg["outer_uid"], cfg["outer_gid"]
    try:
        _write(f"/proc/{pid}/uid_map", f"0 {outer_uid} 1\n")
        _write(f"/proc/{pid}/setgroups", "deny\n")
        _write(f"/proc/{pid}/gid_map", f"0 {outer_gid} 1\n")
    except OSError as exc:
        print(f"labkit-sandbox: cannot map the sandbox's user: {exc}", file=sys.stderr)
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        return 71
    os.write(go_w, b"g")
    os.close(go_w)

    def forward(signum, _frame):
        os.kill(pid, signal.SIGKILL)

    signal.signal(signal.SIGTERM, forward)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # interrupts go to the kernel itself
    while True:
        try:
            _, status = os.waitpid(pid, 0)
            return os.waitstatus_to_exitcode(status) & 0xFF
        except ChildProcessError:
            return 0
        except InterruptedError:
            continue


def _namespaces(cfg, kernel_argv, launcher_pid, go_r, ready_w):
    """Process C: user namespace (mapped by L), then the other namespaces; fork G."""
    _die_with_parent(launcher_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _unshare(CLONE_NEWUSER, "user namespace")
    os.write(ready_w, b"u")
    os.close(ready_w)
    if os.read(go_r, 1) != b"g":
        os._exit(71)
    os.close(go_r)
    _unshare(
        CLONE_NEWNS | CLONE_NEWPID | CLONE_NEWNET | CLONE_NEWUTS | CLONE_NEWIPC | CLONE_NEWCGROUP,
        "mount/pid/net/uts/ipc/cgroup namespaces",
    )
    # Open what to bind while still the host's uid (it may sit under a private home such as
    # /root); in the new mount namespace, so G can bind it from /proc/self/fd.
    fds = {}
    for src in [b[0] for b in cfg["binds"]] + [o[0] for o in cfg.get("overlays", [])]:
        if src not in fds and os.path.exists(src):
            fds[src] = os.open(src, os.O_PATH)
            os.set_inheritable(fds[src], True)
    cfg["fds"] = fds
    os.setresgid(0, 0, 0)
    os.setresuid(0, 0, 0)  # in-namespace root: the unprivileged outer uid on the host
    _die_with_parent(launcher_pid)  # a change of credentials clears the death signal
    _prctl(PR_SET_DUMPABLE, 1)  # keeps /proc/self/fd usable for the bind sources
    alive_r, alive_w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(alive_w)
        try:
            code = _init(cfg, kernel_argv, alive_r)
        except BaseException as exc:
            print(f"labkit-sandbox: {exc}", file=sys.stderr, flush=True)
            os._exit(72)
        os._exit(code)
    os.close(alive_r)
    for fd in cfg["fds"].values():
        os.close(fd)
    while True:
        try:
            _, status = os.waitpid(pid, 0)
            os._exit(os.waitstatus_to_exitcode(status) & 0xFF)
        except InterruptedError:
            continue


def _bind_fd(fd, dst, *, readonly=True, is_dir=True, recursive=True):
    if is_dir:
        os.makedirs(dst, exist_ok=True)
    else:
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        if not os.path.lexists(dst):
            open(dst, "w").close()
    _mount(f"/proc/self/fd/{fd}", dst, None, MS_BIND | (MS_REC if recursive else 0))
    if readonly:
        _remount_ro(dst)


def _minimal_etc(root):
    """Write a fresh /etc: synthetic passwd/group/hosts, the loader cache; no secrets."""
    etc = root + "/etc"
    os.makedirs(etc, exist_ok=True)
    files = {
        "passwd": "root:x:0:0:sandbox:/tmp/home:/bin/sh\n"
        "nobody:x:65534:65534:nobody:/nonexistent:/usr/sbin/nologin\n",
        "group": "root:x:0:\nnogroup:x:65534:\n",
        "hosts": f"127.0.0.1\tlocalhost {HOSTNAME}\n::1\tlocalhost\n",
        "hostname": HOSTNAME + "\n",
        "nsswitch.conf": "passwd: files\ngroup: files\nhosts: files\n",
    }
    for name, text in files.items():
        _write(f"{etc}/{name}", text)
    for name in ("ld.so.cache", "ld.so.conf", "localtime", "timezone", "mime.types", "os-release"):
        src = "/etc/" + name
        try:
            with open(src, "rb") as fi:  # follows symlinks (localtime, os-release)
                data = fi.read(8 * 1024**2)
        except OSError:
            continue
        with open(f"{etc}/{name}", "wb") as fo:
            fo.write(data)
    if os.path.isdir("/etc/ld.so.conf.d"):
        os.makedirs(etc + "/ld.so.conf.d", exist_ok=True)
        for name in os.listdir("/etc/ld.so.conf.d"):
            try:
                with open("/etc/ld.so.conf.d/" + name, "rb") as fi:
                    data = fi.read(65536)
            except OSError:
                continue
            with open(f"{etc}/ld.so.conf.d/{name}", "wb") as fo:
                fo.write(data)
    os.chmod(etc, 0o755)


def _build_root(cfg):
    own = cfg["own"]
    root = os.path.join(own, ".root")
    fds = cfg["fds"]
    os.makedirs(root, exist_ok=True)
    _mount(None, "/", None, MS_REC | MS_PRIVATE)
    _mount("none", root, "tmpfs", MS_NOSUID | MS_NODEV, "size=8m,nr_inodes=16384,mode=755")
    for link, target in cfg["symlinks"].items():
        os.makedirs(os.path.dirname(root + link), exist_ok=True)
        if not os.path.lexists(root + link):
            os.symlink(target, root + link)
    # The writable /tmp first: the Python installation or labkit itself may live under /tmp
    # (a CI clone, a venv in a temporary folder); their read-only binds go on top of it.
    os.makedirs(root + "/tmp", exist_ok=True)
    _mount(
        "none",
        root + "/tmp",
        "tmpfs",
        MS_NOSUID | MS_NODEV,
        # inodes bounded like bytes: empty files cost kernel memory outside every limit
        f"size={int(cfg['tmp_bytes'])},nr_inodes=65536,mode=1777",
    )
    shadowed = {dst for _src, dst in cfg.get("overlays", [])}
    for src, is_dir in cfg["binds"]:
        if src in fds and src != own and src not in shadowed:
            _bind_fd(fds[src], root + src, is_dir=is_dir)
    for src, dst in cfg.get("overlays", []):  # the grading build over every copy of labkit
        if src in fds:
            _bind_fd(fds[src], root + dst)
    _minimal_etc(root)
    os.makedirs(root + "/dev", exist_ok=True)
    for dev in ("null", "zero", "full", "random", "urandom"):
        if os.path.exists("/dev/" + dev):
            dst = root + "/dev/" + dev
            open(dst, "w").close()
            _mount("/dev/" + dev, dst, None, MS_BIND)
    os.makedirs(root + "/dev/shm", exist_ok=True)
    _mount(
        "none",
        root + "/dev/shm",
        "tmpfs",
        MS_NOSUID | MS_NODEV,
        "size=16m,nr_inodes=4096,mode=1777",
    )
    os.makedirs(root + "/proc", exist_ok=True)
    try:
        _mount("proc", root + "/proc", "proc", MS_NOSUID | MS_NODEV | MS_NOEXEC, "hidepid=2")
    except SetupError:  # older kernels refuse the option inside a user namespace
        _mount("proc", root + "/proc", "proc", MS_NOSUID | MS_NODEV | MS_NOEXEC)
    try:  # no nested user namespaces (less kernel surface); ignored where not allowed
        _write(root + "/proc/sys/user/max_user_namespaces", "0\n")
    except OSError:
        pass
    _mount(root + "/proc/sys", root + "/proc/sys", None, MS_BIND | MS_REC)
    _remount_ro(root + "/proc/sys")
    for masked in ("sysrq-trigger", "kcore", "keys", "timer_list"):
        path = root + "/proc/" + masked
        if os.path.exists(path):
            try:
                _mount("/dev/null" if masked != "keys" else "/dev/null", path, None, MS_BIND)
            except SetupError:
                pass
    # Not recursive: the new root is mounted inside ``own`` (``own/.root``) and must not
    # appear inside itself (with the host's view of labkit under it).
    _bind_fd(fds[own], root + own, readonly=False, recursive=False)
    for fd in fds.values():
        os.close(fd)
    cfg["fds"] = {}
    _pivot(root)


def _pivot(root):
    number = _SYS_PIVOT_ROOT.get(platform.machine())
    if number is None:  # unknown architecture: chroot (the kernel has no capability to undo it)
        os.chroot(root)
        os.chdir("/")
        _remount_ro("/")
        return
    old = root + "/.oldroot"
    os.makedirs(old, exist_ok=True)
    _check(_libc.syscall(ctypes.c_long(number), _enc(root), _enc(old)), "pivot_root")
    os.chdir("/")
    _check(_libc.umount2(_enc("/.oldroot"), ctypes.c_int(MNT_DETACH)), "umount the host's root")
    os.rmdir("/.oldroot")
    _remount_ro("/")


def _prepare_home(cfg):
    for d in ("/tmp/home", "/tmp/work", "/tmp/home/.mpl"):
        os.makedirs(d, exist_ok=True)
    src = os.path.join(cfg["own"], "mpl")
    if os.path.isdir(src):
        for name in os.listdir(src):
            with (
                open(os.path.join(src, name), "rb") as fi,
                open("/tmp/home/.mpl/" + name, "wb") as fo,
            ):
                fo.write(fi.read())
    os.chdir("/tmp/work")


def _socket_paths(connection_file):
    for _ in range(3000):
        try:
            with open(connection_file) as fh:
                info = json.load(fh)
            break
        except (OSError, ValueError):
            time.sleep(0.01)
    else:
        return []
    ip = info["ip"]
    return [
        f"{ip}-{info[k]}"
        for k in ("shell_port", "iopub_port", "stdin_port", "control_port", "hb_port")
    ]


def _exec_unprivileged(cfg, argv):
    """In the kernel's process: limits, no new privileges, no capabilities; exec."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    os.environ["JPY_PARENT_PID"] = "1"  # its parent is our PID 1; it ends with the judge
    _limits(cfg["limits"])
    setpriv = cfg["setpriv"]
    os.execv(
        setpriv,
        [setpriv, "--no-new-privs", "--bounding-set=-all", "--inh-caps=-all", "--", *argv],
    )


def _init(cfg, kernel_argv, alive_fd):
    """Process G, PID 1 of the sandbox: root file system, then the kernel; reap orphans."""
    _die_with_parent(None, alive_fd)
    os.close(alive_fd)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # interrupts are for the kernel, not for us
    _check(_libc.sethostname(_enc(HOSTNAME), ctypes.c_size_t(len(HOSTNAME))), "sethostname")
    _build_root(cfg)
    _prepare_home(cfg)
    _prctl(PR_SET_DUMPABLE, 0)  # nothing in the sandbox may trace or read PID 1 from now on
    if cfg.get("probe"):
        kernel_argv = [sys.executable, "-I", "-S", "-c", _PROBE]
    conn = next((a for a in kernel_argv if a.endswith(".json")), None)
    pid = os.fork()
    if pid == 0:
        _exec_unprivileged(cfg, kernel_argv)
    sockets = _socket_paths(conn) if conn and not cfg.get("probe") else []
    deadline = time.monotonic() + 120
    while sockets and time.monotonic() < deadline:
        if all(os.path.exists(s) for s in sockets):
            break
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status) & 0xFF
        time.sleep(0.005)
    if not cfg.get("probe"):
        _remount_ro(cfg["own"])  # sockets made (or too late: then the kernel cannot bind)
    while True:  # PID 1: reap every orphan until the kernel itself exits
        try:
            done, status = os.waitpid(-1, 0)
        except ChildProcessError:
            return 0
        except InterruptedError:
            continue
        if done == pid:
            return os.waitstatus_to_exitcode(status) & 0xFF


# What the probe reports from inside the finished sandbox (run as the kernel would be).
_PROBE = r"""
import json, os, resource, socket
def rd(p):
    try:
        with open(p) as f:
            return f.read()
    except OSError as e:
        return None
out = {"uid": os.getuid(), "uid_map": rd("/proc/self/uid_map"), "hostname": socket.gethostname()}
out["ns"] = {n: os.stat("/proc/self/ns/" + n).st_ino for n in
             ("user", "mnt", "pid", "net", "uts", "ipc", "cgroup")}
out["proc_sys_writable"] = os.access("/proc/sys/kernel/hostname", os.W_OK)
out["proc_sys_readonly"] = bool(os.statvfs("/proc/sys").f_flag & os.ST_RDONLY)
out["etc"] = sorted(os.listdir("/etc"))
out["shadow"] = os.path.exists("/etc/shadow")
out["nproc"] = resource.getrlimit(resource.RLIMIT_NPROC)[0]
out["cgroup"] = rd("/proc/self/cgroup")
status = rd("/proc/self/status") or ""
out["cap_eff"] = next((l.split()[1] for l in status.splitlines() if l.startswith("CapEff")), "?")
out["no_new_privs"] = next((l.split()[1] for l in status.splitlines()
                            if l.startswith("NoNewPrivs")), "?")
out["interfaces"] = [n for _, n in socket.if_nameindex()]
out["pid"] = os.getpid()
out["root_writable"] = os.access("/", os.W_OK)
out["tmp_writable"] = os.access("/tmp", os.W_OK)
print("labkit-sandbox-probe " + json.dumps(out), flush=True)
"""


# ------------------------------------------------------------------------------ insecure


def _kill_descendants(me):
    """SIGKILL every process whose parent chain leads to ``me`` (we are their subreaper)."""
    for _ in range(50):
        children = []
        for name in os.listdir("/proc"):
            if not name.isdigit():
                continue
            try:
                with open(f"/proc/{name}/stat") as fh:
                    stat = fh.read()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            if ppid == me:
                children.append(int(name))
        if not children:
            return
        for child in children:
            try:
                os.kill(child, signal.SIGKILL)
            except OSError:
                pass
        while True:
            try:
                done, _ = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if done == 0:
                break
        time.sleep(0.02)


def _insecure(cfg, kernel_argv):
    """No namespaces: own session, subreaper, limits, an unprivileged uid where possible."""
    _die_with_parent(cfg["judge_pid"])
    for procs in cfg.get("cgroup_procs", []):
        _write(procs, str(os.getpid()))
    if os.getsid(0) != os.getpid():  # its own session (the judge usually made it one)
        os.setsid()
    _prctl(PR_SET_CHILD_SUBREAPER, 1)
    work = os.path.join(cfg["own"], "work")
    os.makedirs(work, exist_ok=True)
    drop = cfg.get("drop_to")
    me = os.getpid()
    pid = os.fork()
    if pid == 0:
        os.chdir(work)
        if drop:
            os.setgroups([])
            os.setresgid(drop[1], drop[1], drop[1])
            os.setresuid(drop[0], drop[0], drop[0])
            _die_with_parent(me)
        _prctl(PR_SET_NO_NEW_PRIVS, 1)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        _limits(cfg["limits"])
        if cfg.get("probe"):
            kernel_argv = [sys.executable, "-I", "-S", "-c", _PROBE]
        os.execv(kernel_argv[0], kernel_argv)

    def stop(signum, _frame):
        _kill_descendants(me)
        os._exit(0)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    code = 0
    while True:
        try:
            done, status = os.waitpid(-1, 0)
        except ChildProcessError:
            break
        except InterruptedError:
            continue
        if done == pid:
            code = os.waitstatus_to_exitcode(status) & 0xFF
            break
    _kill_descendants(me)  # whatever the kernel left behind (daemons included) goes with it
    return code


def main(argv):
    cfg_path = argv[1]
    kernel_argv = argv[argv.index("--") + 1 :]
    with open(cfg_path) as fh:
        cfg = json.load(fh)
    if cfg["mode"] == "insecure":
        return _insecure(cfg, kernel_argv)
    return _launcher(cfg, kernel_argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
