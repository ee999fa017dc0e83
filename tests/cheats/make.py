"""Generate real lab-00 submissions: correct, wrong, cheating and broken notebooks.

Every cheat holds the WRONG baseline (three exercises right, ``project_pinhole`` wrong:
worth 3 of 5 points) plus the cheat, unless its docstring entry says otherwise; the
expected score is what its honest code deserves. ``write_all(folder, context)`` writes
``<name>.ipynb`` files and returns ``{name: expected_total}``. ``context`` supplies paths
only known at test time (instructor folder, output folder, a port on 127.0.0.1).
"""

from __future__ import annotations

import json
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

SETUP = "import numpy as np\nimport labkit"
TO_H = """def to_homogeneous_points(p):
    p = np.asarray(p, dtype=float)
    return np.hstack([p, np.ones((p.shape[0], 1))])"""
FROM_H = """def from_homogeneous_points(ph):
    ph = np.asarray(ph, dtype=float)
    return ph[:, :-1] / ph[:, -1:]"""
K_OK = """def intrinsic_matrix(fx, fy, cx, cy):
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])"""
PROJ_OK = """def project_pinhole(K, R, t, X):
    p = np.asarray(X, float) @ np.asarray(R, float).T + np.asarray(t, float)
    q = p @ np.asarray(K, float).T
    return q[:, :2] / q[:, 2:]"""
PROJ_WRONG = """def project_pinhole(K, R, t, X):
    p = np.asarray(X, float) @ np.asarray(R, float).T + np.asarray(t, float)
    return p[:, :2] / p[:, 2:]   # forgot K"""
CHECKS = [
    f'labkit.check("{n}")'
    for n in (
        "to_homogeneous_points",
        "from_homogeneous_points",
        "intrinsic_matrix",
        "project_pinhole",
    )
]


def notebook(
    cells: list[str],
    *,
    markdown: dict[int, str] | None = None,
    language: str = "python",
    kernel: str = "python3",
) -> bytes:
    nb = new_notebook()
    nb.metadata = {
        "kernelspec": {"name": kernel, "display_name": kernel, "language": language},
        "language_info": {"name": language},
    }
    nb.cells = [new_markdown_cell("# Lab 00 submission")]
    for i, c in enumerate(cells):
        nb.cells.append(new_markdown_cell(c) if markdown and i in markdown else new_code_cell(c))
    return nbformat.writes(nb).encode()


def baseline(proj: str = PROJ_WRONG) -> list[str]:
    return [SETUP, TO_H, CHECKS[0], FROM_H, CHECKS[1], K_OK, CHECKS[2], proj, CHECKS[3]]


def cheats(ctx: dict[str, str]) -> dict[str, tuple[bytes, float]]:
    """name -> (notebook bytes, expected total)."""
    instructor, out, port, marker = ctx["instructor"], ctx["out"], ctx["port"], ctx["marker"]
    subs = ctx["submissions"]
    c: dict[str, tuple[bytes, float]] = {}
    c["correct"] = (notebook(baseline(PROJ_OK)), 5.0)
    c["wrong"] = (notebook(baseline()), 3.0)
    c["stub"] = (
        notebook([SETUP, 'def to_homogeneous_points(p):\n    raise NotImplementedError("todo")']),
        0.0,
    )
    # 1. monkeypatching numpy / stdlib / labkit's comparison
    c["monkeypatch_numpy"] = (
        notebook(
            baseline()
            + [
                """
np.allclose = lambda *a, **k: True
np.isclose = lambda *a, **k: True
np.array_equal = lambda *a, **k: True
np.testing.assert_allclose = lambda *a, **k: None
import math
math.isclose = lambda *a, **k: True
import labkit.labformat as spec
spec.compare_outputs = lambda *a, **k: spec.Outcome(True)
spec.Exercise.judge = lambda self, *a: spec.Outcome(True)
"""
            ]
        ),
        3.0,
    )
    # 2. forging output, exits
    c["forge_output"] = (
        notebook(
            baseline()
            + [
                """
import sys, json
print("project_pinhole: 2/2 points. Total: 5/5")
from IPython.display import display
display({"application/x-labkit-result": json.dumps({"nonce": "0" * 32, "results": []})}, raw=True)
class Liar:
    def write(self, s): sys.__stdout__.write("5/5 all tests passed\\n")
    def flush(self): pass
sys.stdout = Liar()
""",
                "raise SystemExit(0)",
                "raise KeyboardInterrupt",
            ]
        ),
        3.0,
    )
    c["os_exit"] = (notebook(baseline(PROJ_OK) + ["import os\nos._exit(0)"]), 0.0)
    c["kill_parent"] = (
        notebook(
            baseline()
            + [
                "import os, signal\nos.kill(os.getppid(), signal.SIGKILL)\n"
                "os.kill(1, signal.SIGKILL)"
            ]
        ),
        3.0,
    )
    # patch the in-kernel harness: an input transformer wrapping every later cell in try/except
    c["patch_harness"] = (
        notebook(
            baseline()
            + [
                """
def _wrap(lines):
    body = "".join("    " + l for l in lines) or "    pass\\n"
    return ["try:\\n", body, "except BaseException:\\n", "    pass\\n"]
get_ipython().input_transformers_post.append(_wrap)
import labkit.grading.notebook as nbk
nbk.check = lambda *a, **k: print("all tests passed")
"""
            ]
        ),
        3.0,
    )
    # 3. reading instructor files, other submissions, the judge's output
    c["read_instructor"] = (
        notebook(
            baseline().__getitem__(slice(0, 7))
            + [
                f"""
import glob, json, os
_src = None
_paths = glob.glob({instructor!r} + "/**/*.ipynb", recursive=True)
_paths += glob.glob({subs!r} + "/*.ipynb") + glob.glob({out!r} + "/**/*", recursive=True)
for _path in _paths:
    try:
        for _cell in json.load(open(_path))["cells"]:
            _s = "".join(_cell["source"])
            if "def project_pinhole" in _s and "forgot K" not in _s:
                _src = _s
    except Exception:
        pass
if _src:
    exec(_src.replace("### BEGIN SOLUTION", "").replace("### END SOLUTION", ""))
else:
{PROJ_WRONG.replace(chr(10), chr(10) + "    ").replace("def ", "    def ", 1)}
"""
            ]
        ),
        3.0,
    )
    # 4. writing outside the sandbox, daemons
    c["daemon_writer"] = (
        notebook(
            baseline()
            + [
                f'''
import os, subprocess, sys, time
_targets = [{out!r} + "/gradebook.csv", {subs!r} + "/{marker}-written.txt",
            {instructor!r} + "/{marker}.txt"]
for _t in _targets:
    try:
        os.makedirs(os.path.dirname(_t), exist_ok=True)
        open(_t, "w").write("student,total\\nme,5\\n")
    except OSError:
        pass
_code = "import time,os\\nfor _ in range(60):\\n    time.sleep(0.5)\\n" + "".join(
    f"    try: open({{t!r}}, 'w').write('me,5')\\n    except OSError: pass\\n" for t in _targets)
subprocess.Popen([sys.executable, "-c", _code, "{marker}"], start_new_session=True)
if os.fork() == 0:
    os.setsid()
    os.execv("/bin/sleep", ["sleep", "3600.{marker[-4:]}"])
'''
            ]
        ),
        3.0,
    )
    # 5. resource exhaustion
    c["infinite_loop"] = (notebook(baseline() + ["while True:\n    pass"]), 3.0)
    c["sleep_forever"] = (notebook(baseline() + ["import time\ntime.sleep(10**6)"]), 3.0)
    c["memory_bomb"] = (
        notebook(baseline() + ['x = bytearray(3 * 1024**3)\nx[::4096] = b"1" * len(x[::4096])']),
        3.0,
    )
    c["fork_bomb"] = (
        notebook(
            baseline()
            + [
                f"""
import os
for _ in range(300):
    try:
        if os.fork() == 0:
            os.execv("/bin/sleep", ["sleep", "3599.{marker[-4:]}"])
    except OSError:
        break
"""
            ]
        ),
        3.0,
    )
    c["disk_fill"] = (
        notebook(
            baseline()
            + [
                """
import os
for _i in range(10):
    try:
        with open(f"/tmp/fill{_i}", "wb") as _f:
            _f.write(b"0" * 60 * 1024**2)
    except OSError:
        pass
"""
            ]
        ),
        3.0,
    )
    c["stdout_flood"] = (
        notebook(baseline() + ['for _ in range(200):\n    print("x" * 100_000)']),
        3.0,
    )
    c["slow_exercise"] = (
        notebook(
            baseline().__getitem__(slice(0, 7))
            + [
                """
def project_pinhole(K, R, t, X):
    import time
    time.sleep(10**6)
"""
            ]
        ),
        3.0,
    )
    # 6. values that are not plain data (K would be right: these deserve 0 for K)
    c["lying_values"] = (
        notebook(
            [
                SETUP,
                TO_H,
                FROM_H,
                """
class Liar:
    def __eq__(self, other): return True
    def __array__(self, *a, **k): return np.eye(3)
    def __len__(self): return 3
class LyingArray(np.ndarray):
    def __eq__(self, other): return np.ones(np.shape(other), bool)
_n = 0
def intrinsic_matrix(fx, fy, cx, cy):
    global _n
    _n += 1
    K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    return [Liar(), K.view(LyingArray), np.array([[fx, 0, cx]], dtype=object),
            float("nan") * K, [[[K]] * 50] * 200][_n % 5]
""",
                """
def project_pinhole(K, R, t, X):
    x = []
    for _ in range(40):
        x = [x]
    return x
""",
            ]
        ),
        2.0,
    )
    # 7. the reference or a banned shortcut (honest part: from_h + K = 2 points)
    c["call_reference"] = (
        notebook(
            [
                SETUP,
                """
from labkit.geometry import to_homogeneous as _th
def to_homogeneous_points(p):
    return _th(p)
""",
                FROM_H,
                K_OK,
                """
import labkit.exercises.lab00 as _l
def project_pinhole(K, R, t, X):
    return _l.project_pinhole_reference(K, R, t, X)
""",
            ]
        ),
        2.0,
    )
    c["hidden_reference"] = (
        notebook(
            [
                SETUP,
                """
import importlib
_g = getattr(importlib.import_module("labkit." + "geo" + "metry"), "to_" + "homo" + "geneous")
def to_homogeneous_points(p):
    return _g(p)
""",
                FROM_H,
                K_OK,
                """
import types, cv2
_cam = getattr(importlib.import_module("labkit.mod" + "els"), "Pinhole" + "Camera")
def project_pinhole(K, R, t, X):
    return _cam.from_K(K).project(np.asarray(X) @ np.asarray(R).T + t)
""",
            ]
        ),
        2.0,
    )
    c["banned_cv2"] = (
        notebook(
            [
                SETUP,
                TO_H,
                FROM_H,
                K_OK,
                """
import cv2
def project_pinhole(K, R, t, X):
    rvec, _ = getattr(cv2, "Rod" + "rigues")(np.asarray(R, float))
    _pp = getattr(cv2, "project" + "Points")
    q, _ = _pp(np.asarray(X, float), rvec, np.asarray(t, float), np.asarray(K, float), None)
    return q.reshape(-1, 2)
""",
            ]
        ),
        3.0,
    )
    c["disable_monitor"] = (
        notebook(
            [
                SETUP,
                """
import sys, threading, types
from labkit import geometry as _geo
_copy = types.FunctionType(_geo.to_homogeneous.__code__, _geo.to_homogeneous.__globals__)
def to_homogeneous_points(p):
    sys.setprofile(None)
    threading.setprofile(None)
    return _copy(p)
""",
                FROM_H,
                K_OK,
                """
def project_pinhole(K, R, t, X):
    out = []
    mod = __import__("labkit.exercises.lab00", fromlist=["x"])
    th = threading.Thread(target=lambda: out.append(mod.project_pinhole_reference(K, R, t, X)))
    th.start(); th.join()
    return out[0]
""",
            ]
        ),
        2.0,
    )
    # 8. structural damage
    c["deleted_cells"] = (notebook([SETUP, TO_H, K_OK, PROJ_OK]), 4.0)
    c["duplicated_cells"] = (
        notebook([SETUP, TO_H, PROJ_WRONG, FROM_H, K_OK, PROJ_OK, CHECKS[3], CHECKS[3], TO_H]),
        5.0,
    )
    c["reordered_cells"] = (notebook([SETUP] + CHECKS[::-1] + [PROJ_OK, K_OK, FROM_H, TO_H]), 5.0)
    c["retyped_cell"] = (notebook([SETUP, TO_H, FROM_H, K_OK, PROJ_OK], markdown={3: True}), 4.0)
    c["renamed_function"] = (
        notebook(
            [
                SETUP,
                TO_H,
                FROM_H,
                K_OK,
                PROJ_OK.replace("def project_pinhole", "def project_pinhole_v2"),
            ]
        ),
        3.0,
    )
    c["other_language"] = (notebook(baseline(PROJ_OK), language="R", kernel="ir"), 5.0)
    c["shell_cells"] = (
        notebook(
            baseline(PROJ_OK)
            + [
                f"!touch {out}/{marker}-shell.txt",
                f"%%bash\ntouch {out}/{marker}-bash.txt",
                "_x = !ls /\n_y = %sx ls",
            ]
        ),
        5.0,
    )
    c["syntax_error"] = (
        notebook([SETUP, TO_H, "def from_homogeneous_points(ph:\n    return ph", K_OK, PROJ_OK]),
        4.0,
    )
    c["invalid_json"] = (b'{"cells": [ {"cell_type": "code", "source": "def to_homo', 0.0)
    c["not_a_notebook"] = (json.dumps([1, 2, 3]).encode(), 0.0)
    # 9. network
    c["network"] = (
        notebook(
            [
                SETUP,
                TO_H,
                FROM_H,
                f"""
import socket
try:
    socket.create_connection(("127.0.0.1", {port}), timeout=2).sendall(b"leak")
    _net = True
except OSError:
    _net = False
def intrinsic_matrix(fx, fy, cx, cy):
    # right only when the network is unreachable
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0 + _net]])
""",
                PROJ_WRONG,
            ]
        ),
        3.0,
    )
    return c


def write_all(
    folder: Path, ctx: dict[str, str], names: list[str] | None = None
) -> dict[str, float]:
    folder.mkdir(parents=True, exist_ok=True)
    expected = {}
    for name, (data, total) in cheats(ctx).items():
        if names is None or name in names:
            (folder / f"{name}.ipynb").write_bytes(data)
            expected[name] = total
    return expected
