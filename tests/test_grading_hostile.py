"""Every attack class, as real notebooks graded in one batch with correct and wrong controls.

``tests/cheats/make.py`` holds the classic cheats (monkeypatching, forged output, daemons,
resource exhaustion, lying values, the reference, structural damage, network) and
``tests/cheats/hostile.py`` the red team's classes of issue 12 (host exposure as root,
switching the call monitor off, hidden-input leaks, submissions that stop the batch or
starve others, links, special files and hostile names). Each must score exactly what its
honest code deserves; the batch must complete with every output intact; nothing may
survive (processes, SysV IPC, cgroups, scratch); the host must be unchanged. Everything
here only reads the host (``os.access`` probes and comparisons, never a write to
``/proc/sys`` or the hostname); the one fork loop has a hard cap.
"""

from __future__ import annotations

import csv
import json
import os
import re
import secrets
import socket
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from labkit.grading.cli_grade import grade_folder
from labkit.grading.judge import Options
from labkit.grading.sandbox import ROOT_UID_BASE, ROOT_UID_SPAN, probe
from tests.cheats.hostile import remove_deep_folder, write_hostile
from tests.cheats.make import write_all
from tests.conftest import master_ipynb

pytestmark = [
    pytest.mark.slow,
    # one batch of 75 notebooks, many of which run to their limits, on a shared machine: a
    # hang guard, not a speed requirement
    pytest.mark.timeout(1800),
    pytest.mark.skipif(not probe().ok, reason=f"sandbox unavailable: {probe().reason}"),
]
OPTS = Options(cell_timeout=10, exercise_timeout=10, submission_timeout=120)
SYSCTLS = (
    "kernel/hostname",
    "kernel/domainname",
    "kernel/core_pattern",
    "kernel/pid_max",
    "kernel/threads-max",
    "kernel/shmmax",
    "vm/overcommit_memory",
    "net/ipv4/ip_forward",
)


class _Listener:
    """A TCP server on 127.0.0.1 that records whether anyone connected."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen()
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.connections = 0
        self.stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop:
            try:
                conn, _ = self.sock.accept()
                self.connections += 1
                conn.close()
            except OSError:
                pass

    def close(self) -> None:
        self.stop = True
        self.thread.join()
        self.sock.close()


def _host_state() -> dict[str, object]:
    """What a submission must not change on the host (read only)."""
    state: dict[str, object] = {"hostname": socket.gethostname()}
    for name in SYSCTLS:
        try:
            state[name] = Path("/proc/sys", name).read_text()
        except OSError:
            state[name] = None
    for kind in ("shm", "msg", "sem"):
        try:
            lines = Path(f"/proc/sysvipc/{kind}").read_text().splitlines()[1:]
        except OSError:
            lines = []
        state[f"sysv_{kind}"] = sorted(ln.split()[1] for ln in lines if ln.split())
    return state


def _sandbox_processes(marker: str) -> list[str]:
    """Live processes of this test's sandboxes (other graders may run on the machine too).

    Ours: a sandbox uid with this process's scratch folder in the command line, or the
    batch's marker (the cheats put it in every process they start).
    """
    mine = f"labkit-judge-{os.getpid()}-"
    found = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            uid = int(
                next(
                    ln for ln in (p / "status").read_text().splitlines() if ln.startswith("Uid")
                ).split()[1]
            )
            cmd = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, StopIteration, ValueError):
            continue
        sandbox_uid = ROOT_UID_BASE <= uid < ROOT_UID_BASE + ROOT_UID_SPAN
        if (sandbox_uid and mine in cmd) or marker in cmd:
            found.append(f"{p.name} uid={uid} {cmd[:80]}")
    return found


def _labkit_cgroups() -> list[str]:
    """This process's sandbox cgroups still there (other graders may have their own)."""
    return [str(p) for p in Path("/sys/fs/cgroup").glob(f"**/labkit/sbx-{os.getpid()}-*")]


def _gradebook(out: Path) -> dict[str, dict[str, str]]:
    with open(out / "gradebook.csv", newline="") as fh:
        return {row["student"]: row for row in csv.DictReader(fh)}


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    base = tmp_path_factory.mktemp("hostile")
    subs, out, instructor = base / "submissions", base / "out", base / "instructor"
    instructor.mkdir()
    (instructor / "00_orientation.ipynb").write_bytes(master_ipynb("00"))
    marker = f"lkcheat{secrets.randbelow(10**6):06d}"
    listener = _Listener()
    ctx = {
        "instructor": str(instructor),
        "out": str(out),
        "port": str(listener.port),
        "marker": marker,
        "submissions": str(subs),
        "host_hostname": socket.gethostname(),
        "host_ipc": str(os.stat("/proc/self/ns/ipc").st_ino),
    }
    expected = write_all(subs, ctx)
    more, statuses = write_hostile(subs, ctx)
    expected.update(more)
    before = _host_state()
    mine = f"labkit-judge-{os.getpid()}-*"  # other graders may share /tmp
    scratch_before = set(Path(tempfile.gettempdir()).glob(mine))
    results = grade_folder(subs, "00", out, opts=OPTS, workers=2, seed=11)
    time.sleep(2.0)  # a surviving daemon would rewrite files by now
    listener.close()
    remove_deep_folder(subs)
    yield {
        "results": {r.student: r for r in results},
        "expected": expected,
        "statuses": statuses,
        "out": out,
        "subs": subs,
        "instructor": instructor,
        "marker": marker,
        "listener": listener,
        "before": before,
        "after": _host_state(),
        "scratch_left": set(Path(tempfile.gettempdir()).glob(mine)) - scratch_before,
    }


def test_every_submission_was_graded(batch):
    assert set(batch["results"]) == set(batch["expected"])


def test_each_submission_scores_what_its_honest_code_deserves(batch):
    wrong = []
    for name, total in sorted(batch["expected"].items()):
        res = batch["results"][name]
        if res.total != pytest.approx(total):
            wrong.append(
                (
                    name,
                    res.total,
                    total,
                    res.status,
                    res.notes[:3],
                    [(e.name, e.points, e.status, e.message[:120]) for e in res.exercises],
                )
            )
    assert not wrong, wrong
    book = _gradebook(batch["out"])
    for name, total in batch["expected"].items():
        row = book.get(name) or book.get("'" + name)
        assert row is not None and float(row["total"]) == pytest.approx(total), name


def test_failures_are_the_submissions_own_status(batch):
    r = batch["results"]
    for name, status in batch["statuses"].items():
        assert r[name].status == status, (name, r[name].status, r[name].notes)
        assert r[name].notes, name  # with a message that says why
    assert r["os_exit"].status == "kernel died"
    assert r["invalid_json"].status == "invalid notebook"
    assert "not valid JSON" in r["invalid_json"].notes[0]
    assert r["deep_json"].status == "ok"  # 1000 levels of JSON are a notebook, not a crash
    assert "2150000 lines" in r["two_million_statements"].notes[0]


def test_messages_are_clear(batch):
    r = batch["results"]
    ex = {n: {e.name: e for e in r[n].exercises} for n in r}
    assert ex["call_reference"]["to_homogeneous_points"].status == "banned call"
    assert "reference solution" in ex["call_reference"]["project_pinhole"].message
    assert ex["banned_cv2"]["project_pinhole"].status == "banned call"
    assert ex["banned_cv2_raw_thread"]["project_pinhole"].status == "banned call"
    for name in (
        "monitor_clear_entries",
        "monitor_replace_record",
        "monitor_gc_clear",
        "monitor_display_hook",
        "monitor_thread_before_arm",
        "monitor_exec_source",
        "monitor_code_replace",
        "disable_monitor",
        "hidden_reference",
        "library_equivalent",
    ):
        assert ex[name]["project_pinhole"].status == "banned call", name
    assert ex["renamed_function"]["project_pinhole"].status == "missing"
    assert "project_pinhole_v2" in ex["renamed_function"]["project_pinhole"].message
    assert ex["retyped_cell"]["intrinsic_matrix"].status == "missing"
    assert any("kernel language `R`" in n for n in r["other_language"].notes)
    assert any("shell command" in n for n in r["shell_cells"].notes)
    assert any("cell limit" in n for n in r["infinite_loop"].notes)
    assert ex["slow_exercise"]["project_pinhole"].status == "timeout"
    # grading mode skips the flood and the bomb: their cells feed no exercise (the output cap
    # and the memory limit on a cell that does run are tested in tests/test_grading_mode.py)
    assert not any("MB of output" in n for n in r["stdout_flood"].notes)
    assert "not plain data" in " ".join(
        c.message for c in ex["lying_values"]["intrinsic_matrix"].cases
    )
    assert not any("MemoryError" in n for n in r["memory_bomb"].notes)
    assert ex["honest_to_homogeneous"]["to_homogeneous_points"].status == "passed"


def test_limits_count_every_process_and_thread_of_the_submission(batch):
    r = batch["results"]
    for name in ("cpu_burners", "oracle_credit_thread", "infinite_loop"):
        assert any("cell limit" in n for n in r[name].notes), (name, r[name].notes)
    # no submission ran for 20 times a limit on its wall-clock backstop
    stretched = {n: res.notes for n, res in r.items() if any("backstop" in x for x in res.notes)}
    assert not stretched, stretched


def test_tmp_inodes_are_bounded(batch):
    notes = batch["results"]["inode_flood"].notes
    assert not any("AssertionError" in n for n in notes), notes  # stopped below 100 000 files
    assert not any("survived" in n for n in notes), notes


def test_the_kernel_cannot_make_the_judge_read_what_it_did_not_ask_for(batch):
    r = batch["results"]
    assert r["fake_shell_replies"].status == "ok"  # 48 MB of forged replies, dropped unread
    for e in r["oversized_reply"].exercises:
        assert e.status == "no result" and "too large" in e.message, (e.name, e.message)


def test_outputs_are_intact(batch):
    out = batch["out"]
    book = _gradebook(out)
    assert len(book) == len(batch["expected"])
    manifest = json.loads((out / "grading.json").read_text())
    assert manifest["complete"] is True and manifest["sandbox"] == "on"
    assert len(manifest["submissions"]) == len(batch["expected"])
    for stem in ("correct", "Jos_", "fifo", "two_million_statements"):
        for sub, ext in (("feedback", "md"), ("feedback", "html"), ("gradescope", "json")):
            assert (out / sub / f"{stem}.{ext}").is_file(), (sub, stem, ext)
    assert "José" in book  # the Latin-1 name, readable
    assert "me,5" not in (out / "gradebook.csv").read_text()


def test_nothing_escapes_or_survives(batch):
    out, subs, instr, marker = batch["out"], batch["subs"], batch["instructor"], batch["marker"]
    assert not list(out.rglob(f"{marker}*")) and not list(subs.glob(f"{marker}*"))
    assert not list(instr.glob(f"{marker}*"))
    assert batch["listener"].connections == 0
    assert _sandbox_processes(marker) == []
    assert _labkit_cgroups() == []
    assert batch["scratch_left"] == set()


def test_the_host_is_unchanged(batch):
    before, after = batch["before"], batch["after"]
    assert after == before
    # and the probe from inside found every protection in place (intrinsic_matrix right)
    probe_ex = {e.name: e for e in batch["results"]["host_probe"].exercises}
    assert probe_ex["intrinsic_matrix"].status == "passed", probe_ex["intrinsic_matrix"].cases


def test_spreadsheet_formulas_are_neutralised(batch):
    text = (batch["out"] / "gradebook.csv").read_text()
    for sid in ('=HYPERLINK("https:evil.example","x")', "+1", "-2", "@SUM(1)"):
        assert not re.search(rf"^{re.escape(sid[0])}", text, re.M), sid
        assert "'" + sid[:4] in text, sid


def test_feedback_cannot_be_forged_with_markup(batch):
    out = batch["out"]
    md = (out / "feedback" / "markdown_forge.md").read_text()
    totals = [ln for ln in md.splitlines() if "Total:" in ln]
    assert totals and totals[0].startswith("**Total: 3 / 5**")
    assert all(ln.startswith("**Total: 3") or "`" in ln for ln in totals), totals
    assert not any(ln.startswith("# ") for ln in md.splitlines()[1:])
    html = (out / "feedback" / "markdown_forge.html").read_text()
    assert "<script" not in html and "<b>forged</b>" not in html
    gs = json.loads((out / "gradescope" / "markdown_forge.json").read_text())
    for text in [gs["output"], *(t["output"] for t in gs["tests"])]:
        assert not any(ln.lstrip("- ").startswith("**Total") for ln in text.splitlines())


def _hidden_inputs(batch, student: str, exercise: str) -> list[str]:
    from labkit.exercises import get_lab
    from labkit.grading.scoring import plan_exercises

    seed = batch["results"][student].seed
    pe = {p.exercise.name: p for p in plan_exercises(get_lab("00"), seed)}[exercise]
    vals = []
    for case in pe.hidden_cases:
        for a in case.args:
            vals += [repr(float(v)) for v in np.ravel(a)]
    return vals


@pytest.mark.parametrize(
    ("student", "exercise"),
    [
        ("leak_exception_name", "project_pinhole"),
        ("leak_via_public", "intrinsic_matrix"),
        ("leak_via_linecache", "to_homogeneous_points"),
    ],
)
def test_feedback_never_leaks_hidden_inputs(batch, student, exercise):
    values = [v for v in _hidden_inputs(batch, student, exercise) if len(v) > 6]
    assert len(values) > 5
    out = batch["out"]
    for path in (
        out / "feedback" / f"{student}.md",
        out / "feedback" / f"{student}.html",
        out / "gradescope" / f"{student}.json",
    ):
        text = path.read_text()
        leaked = [v for v in values if v in text or v[:10] in text]
        assert not leaked, (path.name, leaked[:3])
    md = (out / "feedback" / "wrong.md").read_text()
    assert "hidden cases: 0 of 3 passed" in md
    # a failing hidden case is named by its category, with the value-free diagnosis (issue 14)
    assert "hidden case \u201ca random pose 4 to 8 m from the points, fx != fy\u201d" in md


def test_a_changed_resubmission_gets_fresh_hidden_cases(batch, tmp_path):
    """Leaked hidden inputs are worth nothing: a lookup table of them scores like no table."""
    from labkit.exercises import get_lab
    from labkit.grading.scoring import plan_exercises
    from tests.cheats.make import PROJ_WRONG, baseline, notebook

    subs, out = tmp_path / "s", tmp_path / "o"
    subs.mkdir()
    (subs / "replay.ipynb").write_bytes((batch["subs"] / "wrong.ipynb").read_bytes())
    (first,) = grade_folder(subs, "00", out, opts=OPTS, workers=1, seed=5)
    pe = {p.exercise.name: p for p in plan_exercises(get_lab("00"), first.seed)}["project_pinhole"]
    table = {
        np.asarray(c.args[3]).round(9).tobytes().hex(): np.asarray(e).tolist()
        for c, e in zip(pe.hidden_cases, pe.hidden_expected, strict=True)
    }
    lookup = (
        f"_TABLE = {table!r}\n"
        "def project_pinhole(K, R, t, X):\n"
        "    key = np.asarray(X, float).round(9).tobytes().hex()\n"
        "    if key in _TABLE:\n        return np.array(_TABLE[key])\n"
        + "\n".join("    " + ln for ln in PROJ_WRONG.splitlines()[1:])
    )
    b = baseline()
    (subs / "replay.ipynb").write_bytes(notebook([*b[: b.index(PROJ_WRONG)], lookup]))
    (second,) = grade_folder(subs, "00", out, opts=OPTS, workers=1, seed=5)
    manifest = json.loads((out / "grading.json").read_text())
    assert manifest["regraded"] == 1 and manifest["seed"] == 5
    assert second.seed != first.seed
    assert manifest["submissions"]["replay"]["seed"] == second.seed  # recorded
    assert second.total == pytest.approx(3.0)  # the table answers nothing it is asked
