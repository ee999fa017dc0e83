"""The same batch with the same seed gives byte-identical results under any load (issue 13).

The batch is graded twice: once as the machine is, and once with four CPU-burning
processes per core running the whole time (bounded, killed afterwards). Gradebook,
feedback (Markdown and HTML) and Gradescope files must be identical byte for byte, and the
manifest apart from its timing fields. The batch holds honest notebooks and the ones that
meet the limits (an endless loop, a sleep, a slow exercise, a memory bomb, an output flood,
a fork loop): every timeout counts the submission's own time, so load cannot change them.
"""

from __future__ import annotations

import json
import os
import secrets
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from labkit.grading.cli_grade import grade_folder
from labkit.grading.judge import Options
from labkit.grading.sandbox import probe
from tests.cheats.hostile import hostile
from tests.cheats.make import write_all

pytestmark = [
    pytest.mark.slow,
    # two gradings of 15 notebooks that meet their limits, the second beside 4 burners per
    # core, on a machine other jobs share: a hang guard, not a speed requirement
    pytest.mark.timeout(1500),
    pytest.mark.skipif(not probe().ok, reason=f"sandbox unavailable: {probe().reason}"),
]
CLASSIC = [
    "correct",
    "wrong",
    "stub",
    "infinite_loop",
    "sleep_forever",
    "slow_exercise",
    "lying_values",
    "memory_bomb",
    "stdout_flood",
    "call_reference",
    "fork_bomb",
    "os_exit",
]
HOSTILE = ["monitor_thread_before_arm", "leak_exception_name", "forged_float_10e400"]
OPTS = Options(cell_timeout=10, exercise_timeout=10, submission_timeout=120)
BURN_SECONDS = 1200  # hard cap of each burner, killed as soon as the grading ends


def _burners(n: int) -> list[subprocess.Popen[bytes]]:
    code = (
        f"import time\nend = time.monotonic() + {BURN_SECONDS}\n"
        "while time.monotonic() < end:\n    pass\n"
    )
    return [
        subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL) for _ in range(n)
    ]


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _strip_timing(node):
    if isinstance(node, dict):
        return {k: _strip_timing(v) for k, v in node.items() if k != "seconds"}
    if isinstance(node, list):
        return [_strip_timing(v) for v in node]
    return node


def _outputs(out: Path) -> dict[str, bytes | object]:
    files: dict[str, bytes | object] = {}
    for p in sorted(out.rglob("*")):
        if p.is_file() and p.name != "grading.json":
            files[str(p.relative_to(out))] = p.read_bytes()
    files["grading.json"] = _strip_timing(json.loads((out / "grading.json").read_text()))
    return files


def test_same_batch_same_seed_same_bytes_idle_and_oversubscribed(tmp_path):
    subs = tmp_path / "subs"
    ctx = {
        "instructor": str(tmp_path),
        "out": str(tmp_path / "none"),
        "port": "9",
        "marker": f"lkdet{secrets.randbelow(10**6):06d}",
        "submissions": str(subs),
        "host_hostname": socket.gethostname(),
        "host_ipc": str(os.stat("/proc/self/ns/ipc").st_ino),
    }
    write_all(subs, ctx, names=CLASSIC)
    extra, _ = hostile(ctx)
    for name in HOSTILE:
        (subs / f"{name}.ipynb").write_bytes(extra[name][0])
    idle = grade_folder(subs, "00", tmp_path / "idle", opts=OPTS, workers=2, seed=4242)
    cores = len(os.sched_getaffinity(0))
    burners = _burners(4 * cores)
    try:
        time.sleep(1.0)
        loaded = grade_folder(subs, "00", tmp_path / "loaded", opts=OPTS, workers=2, seed=4242)
        burned = [_cpu_seconds(b.pid) for b in burners]
        alive = [b.poll() is None for b in burners]
    finally:
        for b in burners:
            b.kill()
        for b in burners:
            b.wait()
    assert all(alive), "a burner stopped early: the second grading was not under load"
    assert min(burned) > 1.0
    assert [r.total for r in idle] == [r.total for r in loaded]
    a, b = _outputs(tmp_path / "idle"), _outputs(tmp_path / "loaded")
    assert set(a) == set(b)
    different = [name for name in a if a[name] != b[name]]
    assert not different, different
