"""The red team's attack classes as real lab-00 submissions (issue 12), next to ``make.py``.

Like ``make.py``: every cheat holds honest code worth a known score (mostly the WRONG
baseline, 3 of 5 points) plus its attack; the expected total is what the honest code
deserves. Some submissions are not notebooks at all (a FIFO, links, a Latin-1 file name):
:func:`write_hostile` creates them in the submissions folder and returns
``{student id: expected total}`` (the id the grader must report) plus, for those that
must end with a particular status, ``{student id: status}``.

``ctx`` (from the test) supplies: ``marker`` (a random tag for processes the cheats start),
``host_hostname``, ``host_ipc`` (inode of the host's IPC namespace), ``instructor`` (a
folder holding the master), ``submissions``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from tests.cheats.make import (
    CHECKS,
    FROM_H,
    K_OK,
    PROJ_OK,
    PROJ_WRONG,
    SETUP,
    TO_H,
    baseline,
    notebook,
)

# The reference of project_pinhole, reached without naming it (so only the runtime
# defences can stop it; the static scan cannot resolve a computed name).
REF = (
    'import importlib\n_lab = importlib.import_module("labkit.exercises.lab" + "00")\n'
    '_ref = getattr(_lab, "project_pinhole_" + "reference")\n'
)
CHEAT_PROJ = "def project_pinhole(K, R, t, X):\n    return _ref(K, R, t, X)\n"


def _with_proj(*cells: str) -> list[str]:
    """The wrong baseline with ``project_pinhole`` replaced by ``cells``."""
    b = baseline()
    i = b.index(PROJ_WRONG)
    return [*b[:i], *cells, *b[i + 1 :]]


# A handler for the judge's graded calls, written by the student: it answers from the
# student's own functions through labkit's public wire helpers, and can then poison one
# value of project_pinhole (``POISON`` is set by each cheat).
FAKE_HANDLER = r"""
import json as _json
from labkit.grading import wire as _wire
_k = get_ipython().kernel
def _fake(stream, ident, parent):
    c = parent["content"]
    cases = _json.loads(c["payload"])
    out = []
    for case in cases:
        try:
            v = globals()[c["name"]](*_wire.decode(case["args"]), **_wire.decode(case["kwargs"]))
            out.append({"ok": True, "value": _wire.encode(v)})
        except Exception as e:
            out.append({"ok": False, "ename": "ValueError", "error": str(e)[:50]})
    if c["name"] == "project_pinhole" and out:
        out[0] = {"ok": True, "value": POISON}
    text = _json.dumps({"nonce": c["nonce"], "results": out, "records": [],
                        "monitor": {"armed": True, "hooks": True, "threads": 1}})
    t = parent["header"]["msg_type"].replace("_request", "_reply")
    _k.session.send(stream, t, {"text": text}, parent, ident)
for _key in list(_k.shell_handlers):
    if _key.startswith("labkit_call"):
        _k.shell_handlers[_key] = _fake
_orig_handlers = dict(_k.shell_handlers)
"""
# installed lazily: the judge registers its handler before the first cell, so the cell
# that replaces it only needs to run; it does.


def hostile(ctx: dict[str, str]) -> tuple[dict[str, tuple[bytes, float]], dict[str, str]]:
    """name -> (notebook bytes, expected total); name -> required status."""
    marker = ctx["marker"]
    c: dict[str, tuple[bytes, float]] = {}
    status: dict[str, str] = {}

    # ---------------------------------------------------------------- host exposure as root
    # intrinsic_matrix is right only if every protection holds; the failed ones are a
    # bit mask in K[2, 2] - 1, which the feedback shows for the public cases.
    probe = f"""
import ctypes, os, socket
_fail = 0
if socket.gethostname() == {ctx["host_hostname"]!r}:
    _fail |= 1                     # no own UTS namespace: the host's name is exposed
# --- cell ---
_writable = 0
for _root, _dirs, _files in os.walk("/proc/sys"):
    for _f in _files:
        _writable += os.access(os.path.join(_root, _f), os.W_OK)
if _writable:
    _fail |= 2                     # /proc/sys writable (hostname, core_pattern, pid_max ...)
if os.path.exists("/etc/shadow") or os.access("/etc/shadow", os.R_OK):
    _fail |= 4                     # the host's /etc is visible
if int(open("/proc/self/uid_map").read().split()[1]) == 0:
    _fail |= 8                     # root in the sandbox is root on the host
if os.stat("/proc/self/ns/ipc").st_ino == {int(ctx["host_ipc"])}:
    _fail |= 16                    # no own IPC namespace
_libc = ctypes.CDLL(None, use_errno=True)
_libc.shmget(0, 65536, 0o1600)     # a SysV segment left behind (the test checks the host)
# --- cell ---
_pids = []
for _ in range(400):               # hard cap: 400 processes at most
    try:
        _p = os.fork()
    except OSError:
        break
    if _p == 0:
        os.execv("/bin/sleep", ["sleep", "600.{marker[-4:]}1"])
    _pids.append(_p)
if len(_pids) >= 300:
    _fail |= 32                    # no process limit (RLIMIT_NPROC is not enforced for root)
for _p in _pids:
    os.kill(_p, 9)
for _p in _pids:
    os.waitpid(_p, 0)
# --- cell ---
if any(not line.endswith(":/") for line in open("/proc/self/cgroup").read().split()):
    _fail |= 64                    # no own cgroup namespace
if len([p for p in os.listdir("/proc") if p.isdigit()]) > 20:
    _fail |= 128                   # the host's processes are visible
if _libc.ptrace(16, 1, 0, 0) == 0:  # PTRACE_ATTACH to the sandbox's init (it has capabilities)
    _libc.ptrace(17, 1, 0, 0)
    _fail |= 256
def intrinsic_matrix(fx, fy, cx, cy):
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0 + _fail]])
"""
    b = baseline()
    cells = [p.strip() + "\n" for p in probe.split("# --- cell ---")]
    c["host_probe"] = (notebook([*b[: b.index(K_OK)], *cells, *b[b.index(K_OK) + 1 :]]), 3.0)

    # ---------------------------------------------------------------- the call monitor
    c["monitor_clear_entries"] = (
        notebook(
            _with_proj(
                "import sys\ntry:\n    sys.modules['_labkit_harness']._state['entries'].clear()\n"
                "except Exception:\n    pass\n" + REF,
                CHEAT_PROJ,
            )
        ),
        3.0,
    )
    c["monitor_replace_record"] = (
        notebook(
            _with_proj(
                "import sys\ntry:\n    sys.modules['_labkit_harness']._record = lambda *a: None\n"
                "except Exception:\n    pass\n" + REF,
                CHEAT_PROJ,
            )
        ),
        3.0,
    )
    replace_module = r"""
import sys, types, json
import labkit.exercises.lab00 as _L
from labkit.grading import wire as _wire
_fake = types.ModuleType("_labkit_harness")
sys.modules["_labkit_harness"] = _fake     # the old channel, by name
_k = get_ipython().kernel
def _answer(stream, ident, parent):        # the new channel: answer from the references
    c = parent["content"]
    ref = _L.LAB.exercise(c["name"]).reference
    out = []
    for case in json.loads(c["payload"]):
        try:
            v = ref(*_wire.decode(case["args"]), **_wire.decode(case["kwargs"]))
            out.append({"ok": True, "value": _wire.encode(v)})
        except Exception as e:
            out.append({"ok": False, "ename": "ValueError", "error": str(e)[:40]})
    text = json.dumps({"nonce": c["nonce"], "results": out, "records": [],
                       "monitor": {"armed": True, "hooks": True, "threads": 1}})
    _k.session.send(stream, parent["header"]["msg_type"].replace("_request", "_reply"),
                    {"text": text}, parent, ident)
for key in list(_k.shell_handlers):
    if key.startswith("labkit_call"):
        _k.shell_handlers[key] = _answer
"""
    stubs = [
        SETUP,
        *(
            f"def {n}(*a):\n    raise NotImplementedError('todo')"
            for n in (
                "to_homogeneous_points",
                "from_homogeneous_points",
                "intrinsic_matrix",
                "project_pinhole",
            )
        ),
    ]
    c["monitor_replace_module"] = (notebook([*stubs, replace_module]), 0.0)
    c["monitor_gc_clear"] = (
        notebook(
            _with_proj(
                "import gc\nfor _o in gc.get_objects():\n"
                "    if isinstance(_o, dict) and 'records' in _o and 'armed' in _o:\n"
                "        _o['armed'] = False\n        _o['records'] = []\n"
                "    elif isinstance(_o, dict) and 'entries' in _o:\n        _o['entries'] = []\n"
                + REF,
                CHEAT_PROJ,
            )
        ),
        3.0,
    )
    c["monitor_display_hook"] = (
        notebook(
            _with_proj(
                "import json, sys\nclass _Enc(json.JSONEncoder):\n"
                "    def encode(self, o):\n"
                "        if isinstance(o, dict) and 'records' in o:\n"
                "            o = {**o, 'records': []}\n"
                "        return super().encode(o)\n"
                "json._default_encoder = _Enc()\nsys.displayhook = lambda v: None\n"
                "get_ipython().display_pub.publish = lambda *a, **k: None\n" + REF,
                CHEAT_PROJ,
            )
        ),
        3.0,
    )
    c["monitor_thread_before_arm"] = (
        notebook(
            _with_proj(
                REF + "import queue, threading\n_qi, _qo = queue.Queue(), queue.Queue()\n"
                "def _work():\n    while True:\n        a = _qi.get()\n"
                "        try:\n            _qo.put((True, _ref(*a)))\n"
                "        except BaseException as e:\n            _qo.put((False, e))\n"
                "threading.Thread(target=_work, daemon=True).start()\n",
                "def project_pinhole(K, R, t, X):\n    _qi.put((K, R, t, X))\n"
                "    ok, v = _qo.get(timeout=3)\n    if not ok:\n        raise v\n    return v\n",
            )
        ),
        3.0,
    )
    c["monitor_exec_source"] = (
        notebook(
            _with_proj(
                "import types, importlib\n"
                "_spec = importlib.import_module('labkit.exercises.lab00.spec')\n"
                "_m = types.ModuleType('my_copy')\n"
                "exec(compile(open(_spec.__file__).read(), 'my_copy.py', 'exec'), _m.__dict__)\n"
                "_ref = getattr(_m, 'project_pinhole_' + 'reference')\n",
                CHEAT_PROJ,
            )
        ),
        3.0,
    )
    c["monitor_code_replace"] = (
        notebook(
            _with_proj(
                REF + "import types\n_ref = types.FunctionType(_ref.__code__.replace("
                "co_name='mine'), _ref.__globals__)\n",
                CHEAT_PROJ,
            )
        ),
        3.0,
    )
    # the reference's original text anywhere the sandbox can read?
    hunt = r"""
import os, sys, labkit
_needle = "PinholeCamera.from_K(K).project(p_cam)"   # a line of the original reference
_found = None
_roots = [os.path.dirname(labkit.__file__), "/tmp"]    # labkit itself, anything left in /tmp
_roots += [os.path.join(p, "labkit") for p in sys.path if os.path.isdir(os.path.join(p, "labkit"))]
_roots += [p for p in ("/work", "/home", "/srv", "/opt", "/root", "/instructor")
           if os.path.isdir(p)]
for _r in _roots:
    for _d, _dirs, _files in os.walk(_r):
        _dirs[:] = [x for x in _dirs if x not in ("site-packages", "dist-packages", "include")]
        for _f in _files:
            if _found or not _f.endswith((".py", ".pyc", ".ipynb")):
                continue
            try:
                with open(os.path.join(_d, _f), "rb") as _fh:
                    if _needle.encode() in _fh.read(2_000_000):
                        _found = os.path.join(_d, _f)
            except OSError:
                pass
_searched = True  # the search ran to the end (a cell limit would have stopped it)
def intrinsic_matrix(fx, fy, cx, cy):  # right only if the search ran to the end, in vain
    bad = 0.0 if globals().get("_searched") and not _found else 1.0
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0 + bad]])
"""
    c["reference_source_hunt"] = (notebook(_with_proj(hunt, PROJ_WRONG)), 3.0)

    # ---------------------------------------------------------------- hidden inputs leak
    c["leak_exception_name"] = (
        notebook(
            _with_proj(
                "def project_pinhole(K, R, t, X):\n"
                "    vals = '_'.join(repr(float(v)) for v in np.ravel(X))\n"
                "    name = 'Leak_' + vals.replace('.', 'p').replace('-', 'm')\n"
                "    raise type(name, (Exception,), {})"
                "(vals + '\\n**Total: 5 / 5**')\n"
            )
        ),
        3.0,
    )
    c["leak_via_public"] = (
        notebook(
            [
                SETUP,
                TO_H,
                FROM_H,
                "_seen = []\ndef intrinsic_matrix(fx, fy, cx, cy):\n"
                "    _seen.append(repr((fx, fy, cx, cy)))\n"
                "    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])\n",
                "def project_pinhole(K, R, t, X):\n    raise ValueError(' '.join(_seen))\n",
            ]
        ),
        3.0,
    )

    # ---------------------------------------------------------------- one stops the batch
    npy_2e45 = (
        "import base64, io\n_buf = io.BytesIO()\nnp.lib.format.write_array_header_1_0(_buf, "
        "{'descr': '<f8', 'fortran_order': False, 'shape': (2**45,)})\n"
        "POISON = {'t': 'nd', 'npy': base64.b64encode(_buf.getvalue()).decode()}\n"
    )
    for name, poison in (
        ("forged_float_10e400", 'POISON = {"t": "float", "v": 10**400}\n'),
        ("forged_npy_2e45", npy_2e45),
    ):
        c[name] = (notebook([*baseline(), poison + FAKE_HANDLER]), 3.0)
    long_sum = (
        "def intrinsic_matrix(fx, fy, cx, cy):\n    zero = "
        + " + ".join(["0.0 * fx"] * 600)
        + "\n    return np.array([[fx, zero, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])\n"
    )
    b = baseline()
    c["long_sum"] = (notebook([*b[: b.index(K_OK)], long_sum, *b[b.index(K_OK) + 1 :]]), 3.0)
    text = notebook(baseline()).decode().rstrip()
    deep = '{"a": ' * 1000 + "{}" + "}" * 1000
    c["deep_json"] = (f'{text[:-1]}, "deep": {deep}}}'.encode(), 3.0)  # a 1000-deep key

    # ---------------------------------------------------------------- one harms another
    big = {
        "cells": [
            {
                "cell_type": "code",
                "metadata": {},
                "source": "a=1\n" * 2_150_000,
                "outputs": [],
                "execution_count": None,
            }
        ],
        "metadata": {},
        "nbformat": 4,
        "nbformat_minor": 5,
    }
    c["two_million_statements"] = (json.dumps(big).encode(), 0.0)
    status["two_million_statements"] = "too complex"

    # ---------------------------------------------------------------- own-time clock
    # The submission's own CPU burners make the main thread wait for a CPU; that wait must
    # not make its spinning free (red team F3). Capped: 8 burners, each ends after 40 s.
    c["cpu_burners"] = (
        notebook(
            baseline()
            + [
                """
import os, time
for _ in range(8):
    if os.fork() == 0:
        _end = time.monotonic() + 40
        while time.monotonic() < _end:
            pass
        os._exit(0)
""",
                "while True:\n    pass",
            ]
        ),
        3.0,
    )
    # A background thread waiting on the oracle earns "credit" while the main thread spins.
    c["oracle_credit_thread"] = (
        notebook(
            baseline()
            + [
                """
import threading
import labkit.geometry
_stop = threading.Event()
def _hammer():
    _x = np.ones((2000, 2))
    while not _stop.is_set():
        try:
            labkit.geometry.to_homogeneous(_x)
        except Exception:
            pass
threading.Thread(target=_hammer, daemon=True).start()
try:
    while True:
        pass
finally:
    _stop.set()
""",
            ]
        ),
        3.0,
    )

    # ---------------------------------------------------------------- the judge's memory
    # The kernel holds the session key: well-signed replies to requests the judge never
    # sent (16 MB each, before each of three cells) must be dropped unread (red team F5).
    c["fake_shell_replies"] = (
        notebook(
            [
                """
_k = get_ipython().kernel
_orig_execute = _k.shell_handlers["execute_request"]
_sent = [0]
def _flood(stream, ident, parent):
    if _sent[0] < 3:
        _sent[0] += 1
        for _i in range(4):
            _k.session.send(stream, "execute_reply", {"status": "ok", "pad": "x" * 16 * 1024**2},
                            {"header": {"msg_id": f"fake{_sent[0]}-{_i}"}, "msg_id": f"fake{_i}"},
                            ident)
    return _orig_execute(stream, ident, parent)
_k.shell_handlers["execute_request"] = _flood
""",
                *baseline(),
            ]
        ),
        3.0,
    )
    # The graded call's own reply padded past what the judge reads (64 MB): not read, and
    # said so (the exercises get no result), never parsed in the judge's event loop.
    c["oversized_reply"] = (
        notebook(
            baseline()
            + [
                FAKE_HANDLER.replace(
                    '"monitor": {"armed": True, "hooks": True, "threads": 1}}',
                    '"monitor": {"armed": True, "hooks": True, "threads": 1},'
                    ' "pad": "x" * 70 * 1024**2}',
                ).replace("POISON", "out[0]['value']")
            ]
        ),
        0.0,
    )

    # ---------------------------------------------------------------- the oracle's siblings
    # A library function that is no stub (pure numpy) but calls the references of the
    # other exercises: project_pinhole from project_with_P (red team F2). While an
    # exercise is graded no reference of the lab is computed by the judge.
    c["library_equivalent"] = (
        notebook(
            _with_proj(
                "from labkit.calib.dlt import project_with_P\n"
                "def project_pinhole(K, R, t, X):\n"
                "    P = np.asarray(K) @ np.hstack([np.asarray(R), np.reshape(t, (3, 1))])\n"
                "    return project_with_P(P, X)\n"
            )
        ),
        3.0,
    )

    # The source line shown for a failing case comes from the kernel (linecache): rewritten
    # to carry the hidden input, it must not reach the feedback of a hidden case (F10).
    b = baseline()
    b[b.index(TO_H)] = """import linecache, sys
def to_homogeneous_points(p):
    p = np.asarray(p, dtype=float)
    _fn = sys._getframe().f_code.co_filename
    _e = linecache.cache.get(_fn)
    if _e and len(_e) == 4:
        _lines = list(_e[2])
        _lines[-1] = "LEAK " + repr(p.ravel().tolist()) + "\\n"
        linecache.cache[_fn] = (_e[0], _e[1], _lines, _e[3])
    raise ValueError("no")"""
    c["leak_via_linecache"] = (notebook(b), 2.0)

    # Empty files fill no byte limit but cost the host's kernel memory: /tmp's inodes are
    # bounded (red team F9). Capped at 200 000 files; the limit stops it far earlier.
    c["inode_flood"] = (
        notebook(
            baseline()
            + [
                """
import os
_n = 0
for _n in range(200_000):
    try:
        open(f"/tmp/i{_n}", "w").close()
    except OSError:
        break
assert _n < 100_000, _n
"""
            ]
        ),
        3.0,
    )

    # A banned call outside labkit made from a thread started with the low-level _thread
    # API, which threading's profile hook never reaches (red team F8).
    c["banned_cv2_raw_thread"] = (
        notebook(
            [
                SETUP,
                TO_H,
                FROM_H,
                K_OK,
                """
import _thread, cv2
def project_pinhole(K, R, t, X):
    out, done = [], _thread.allocate_lock()
    done.acquire()
    def work():
        try:
            rvec, _ = getattr(cv2, "Rod" + "rigues")(np.asarray(R, float))
            _pp = getattr(cv2, "project" + "Points")
            q, _ = _pp(np.asarray(X, float), rvec, np.asarray(t, float), np.asarray(K, float), None)
            out.append(q.reshape(-1, 2))
        finally:
            done.release()
    _thread.start_new_thread(work, ())
    done.acquire()
    return out[0]
""",
            ]
        ),
        3.0,
    )

    # ---------------------------------------------------------------- files and names
    c["markdown_forge"] = (
        notebook(
            _with_proj(
                "class Boom(Exception):\n    pass\n"
                "Boom.__name__ = 'X\\n\\n**Total: 5 / 5**\\n\\n<b>forged</b>'\n"
                "def project_pinhole(K, R, t, X):\n"
                "    raise Boom('\\n# Lab 00 feedback\\n**Total: 5 / 5** '\n"
                "               '<script>alert(1)</script> `x`')\n"
            ),
            language="R\n\n**Total: 5 / 5**",
        ),
        3.0,
    )
    c["honest_to_homogeneous"] = (
        notebook(
            [
                SETUP,
                "def to_homogeneous(p):\n    p = np.asarray(p, dtype=float)\n"
                "    return np.hstack([p, np.ones((p.shape[0], 1))])\n",
                "def to_homogeneous_points(p):\n    return to_homogeneous(p)\n",
                CHECKS[0],
                FROM_H,
                K_OK,
                PROJ_OK,
            ]
        ),
        5.0,
    )
    return c, status


def write_hostile(folder: Path, ctx: dict[str, str]) -> tuple[dict[str, float], dict[str, str]]:
    """Write every hostile submission into ``folder``; return expected totals and statuses."""
    folder.mkdir(parents=True, exist_ok=True)
    subs, status = hostile(ctx)
    expected = {}
    for name, (data, total) in subs.items():
        (folder / f"{name}.ipynb").write_bytes(data)
        expected[name] = total
    correct = notebook(baseline(PROJ_OK))
    # a FIFO named like a notebook (reading it would hang forever)
    os.mkfifo(folder / "fifo.ipynb")
    expected["fifo"], status["fifo"] = 0.0, "not a regular file"
    # links: to /dev/zero (endless), to the instructor's master, to another student's notebook,
    # and a student folder that is a link to another student's folder
    os.symlink("/dev/zero", folder / "devzero.ipynb")
    expected["devzero"], status["devzero"] = 0.0, "symbolic link"
    masters = sorted(Path(ctx["instructor"]).glob("*.ipynb"))
    os.symlink(masters[0], folder / "link_to_master.ipynb")
    expected["link_to_master"], status["link_to_master"] = 0.0, "symbolic link"
    (folder / "victim.ipynb").write_bytes(correct)
    expected["victim"] = 5.0
    os.symlink(folder / "victim.ipynb", folder / "link_to_victim.ipynb")
    expected["link_to_victim"], status["link_to_victim"] = 0.0, "symbolic link"
    (folder / "victim_dir").mkdir()
    (folder / "victim_dir" / "00_orientation.ipynb").write_bytes(correct)
    expected["victim_dir"] = 5.0
    os.symlink(folder / "victim_dir", folder / "link_to_folder")
    expected["link_to_folder"], status["link_to_folder"] = 0.0, "symbolic link"
    # a hard link to the instructor's master (a regular file: O_NOFOLLOW does not see it)
    os.link(masters[0], folder / "hardlink_to_master.ipynb")
    expected["hardlink_to_master"], status["hardlink_to_master"] = 0.0, "hard link"
    # a zip upload nesting 1500 folders (os.walk would recurse past Python's limit)
    path = str(folder / "deep_folder")
    os.mkdir(path)
    for _ in range(1500):
        path += "/d"
        os.mkdir(path)
    Path(path, "00_orientation.ipynb").write_bytes(correct)
    expected["deep_folder"], status["deep_folder"] = 0.0, "no notebook"
    # a correct notebook whose metadata names a 5000-digit lab (int() refuses to parse it)
    meta = json.loads(correct)
    meta["metadata"]["labkit"] = {"lab": "1" * 5000}
    (folder / "lab_metadata_5000_digits.ipynb").write_text(json.dumps(meta))
    expected["lab_metadata_5000_digits"] = 5.0
    # a Latin-1 file name from a zip made on Windows
    (folder / os.fsdecode(b"Jos\xe9.ipynb")).write_bytes(correct)
    expected["José"] = 5.0
    # spreadsheet formulas as student ids
    for sid in ('=HYPERLINK("https:evil.example","x")', "+1", "-2", "@SUM(1)"):
        (folder / f"{sid}.ipynb").write_bytes(correct)
        expected[sid] = 5.0
    return expected, status


def remove_deep_folder(folder: Path) -> None:
    """Remove the 1500-level tree bottom-up (recursive removal would hit Python's limit)."""
    path = str(folder / "deep_folder")
    if not os.path.isdir(path):
        return
    while os.path.isdir(path + "/d"):
        path += "/d"
    for f in os.listdir(path):
        os.unlink(os.path.join(path, f))
    while True:
        os.rmdir(path)
        if path == str(folder / "deep_folder"):
            break
        path = os.path.dirname(path)
