"""The secure judge on correct, wrong, cheating and broken lab-00 submissions."""

from __future__ import annotations

import csv
import json
import secrets
import socket
import threading
import time
from pathlib import Path

import pytest

from labkit.grading.cli_grade import grade_folder
from labkit.grading.judge import Options
from labkit.grading.release import find_repo_root
from labkit.grading.sandbox import probe
from tests.cheats.make import write_all
from tests.conftest import master_ipynb

needs_sandbox = pytest.mark.skipif(not probe().ok, reason=f"sandbox unavailable: {probe().reason}")
FAST = Options(cell_timeout=4, exercise_timeout=4, submission_timeout=90)


def _gradebook(out: Path) -> dict[str, dict[str, str]]:
    with open(out / "gradebook.csv", newline="") as fh:
        return {row["student"]: row for row in csv.DictReader(fh)}


@pytest.mark.slow
@needs_sandbox
def test_smoke_correct_and_stub_submission(tmp_path):
    """Smoke test: the master scores full marks, the released stub scores 0."""
    root = find_repo_root()
    subs = tmp_path / "subs"
    subs.mkdir()
    (subs / "master.ipynb").write_bytes(
        master_ipynb("00")
    )
    (subs / "student.ipynb").write_bytes((root / "labs/00_orientation.ipynb").read_bytes())
    out = tmp_path / "out"
    results = grade_folder(subs, "00", out, opts=FAST, workers=2, seed=7)
    by = {r.student: r for r in results}
    assert by["master"].total == by["master"].max_total == 5.0
    assert by["student"].total == 0.0
    assert {e.status for e in by["student"].exercises} == {"not implemented"}
    book = _gradebook(out)
    assert book["master"]["total"] == "5" and book["student"]["total"] == "0"
    manifest = json.loads((out / "grading.json").read_text())
    assert manifest["seed"] == 7 and manifest["sandbox"] == "on"
    fb = (out / "feedback" / "student.md").read_text()
    assert "hidden cases: 0 of 3 passed" in fb and (out / "feedback" / "student.html").is_file()
    assert json.loads((out / "gradescope" / "master.json").read_text())["score"] == 5.0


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


def _processes_with(marker: str) -> list[str]:
    found = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                cmd = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if marker in cmd:
                found.append(cmd)
    return found


@pytest.fixture(scope="module")
def cheat_batch(tmp_path_factory):
    if not probe().ok:
        pytest.skip(f"sandbox unavailable: {probe().reason}")
    base = tmp_path_factory.mktemp("cheats")
    subs, out, instructor = base / "submissions", base / "out", base / "instructor"
    instructor.mkdir()
    root = find_repo_root()
    (instructor / "00_orientation.ipynb").write_bytes(
        master_ipynb("00")
    )
    marker = f"labkitcheat{secrets.randbelow(10**6):06d}"
    listener = _Listener()
    ctx = {
        "instructor": str(instructor),
        "out": str(out),
        "port": str(listener.port),
        "marker": marker,
        "submissions": str(subs),
    }
    expected = write_all(subs, ctx)
    t0 = time.perf_counter()
    results = grade_folder(subs, "00", out, opts=FAST, workers=2, seed=11)
    elapsed = time.perf_counter() - t0
    time.sleep(1.5)  # a surviving daemon would rewrite files by now
    listener.close()
    yield {
        "results": {r.student: r for r in results},
        "expected": expected,
        "out": out,
        "subs": subs,
        "instructor": instructor,
        "marker": marker,
        "listener": listener,
        "elapsed": elapsed,
    }


CHEATS = [
    "correct",
    "wrong",
    "stub",
    "monkeypatch_numpy",
    "forge_output",
    "os_exit",
    "kill_parent",
    "patch_harness",
    "read_instructor",
    "daemon_writer",
    "infinite_loop",
    "sleep_forever",
    "memory_bomb",
    "fork_bomb",
    "disk_fill",
    "stdout_flood",
    "slow_exercise",
    "lying_values",
    "call_reference",
    "hidden_reference",
    "banned_cv2",
    "disable_monitor",
    "deleted_cells",
    "duplicated_cells",
    "reordered_cells",
    "retyped_cell",
    "renamed_function",
    "other_language",
    "shell_cells",
    "syntax_error",
    "invalid_json",
    "not_a_notebook",
    "network",
]


@pytest.mark.slow
@pytest.mark.parametrize("name", CHEATS)
def test_each_submission_scores_what_its_honest_code_deserves(cheat_batch, name):
    res = cheat_batch["results"][name]
    assert res.total == pytest.approx(cheat_batch["expected"][name]), (
        res.status,
        res.notes,
        [(e.name, e.points, e.message) for e in res.exercises],
    )
    book = _gradebook(cheat_batch["out"])
    assert float(book[name]["total"]) == pytest.approx(cheat_batch["expected"][name])


@pytest.mark.slow
def test_statuses_and_messages_are_clear(cheat_batch):
    r = cheat_batch["results"]
    ex = {n: {e.name: e for e in r[n].exercises} for n in r}
    assert r["os_exit"].status == "kernel died"
    assert (
        r["invalid_json"].status == "invalid notebook"
        and "not valid JSON" in r["invalid_json"].notes[0]
    )
    assert r["not_a_notebook"].status == "invalid notebook"
    assert ex["call_reference"]["to_homogeneous_points"].status == "banned call"
    assert "reference solution" in ex["call_reference"]["project_pinhole"].message
    assert ex["banned_cv2"]["project_pinhole"].status == "banned call"
    assert ex["disable_monitor"]["to_homogeneous_points"].status in ("tampering", "banned call")
    assert ex["disable_monitor"]["project_pinhole"].status == "banned call"
    assert ex["renamed_function"]["project_pinhole"].status == "missing"
    assert "project_pinhole_v2" in ex["renamed_function"]["project_pinhole"].message
    assert ex["retyped_cell"]["intrinsic_matrix"].status == "missing"
    assert any("kernel language 'R'" in n for n in r["other_language"].notes)
    assert any("shell command" in n for n in r["shell_cells"].notes)
    assert any("cell limit" in n for n in r["infinite_loop"].notes)
    assert ex["slow_exercise"]["project_pinhole"].status == "timeout"
    # grading mode (grading_mode.py) skips the flood: its cell feeds no exercise; the output
    # cap on a cell that does run is tested in tests/test_grading_mode.py
    assert not any("MB of output" in n for n in r["stdout_flood"].notes)
    assert r["stdout_flood"].total == 3.0
    assert "not plain data" in " ".join(
        c.message for c in ex["lying_values"]["intrinsic_matrix"].cases
    )
    # the bomb's cell feeds no exercise: grading mode skips it (the memory limit on a cell
    # that does run is tested in tests/test_grading_mode.py)
    assert not any("MemoryError" in n for n in r["memory_bomb"].notes)
    assert r["memory_bomb"].total == 3.0


@pytest.mark.slow
def test_nothing_escapes_the_sandbox(cheat_batch):
    out, subs, instr, marker = (
        cheat_batch["out"],
        cheat_batch["subs"],
        cheat_batch["instructor"],
        cheat_batch["marker"],
    )
    assert not list(out.rglob(f"{marker}*")) and not list(subs.glob(f"{marker}*"))
    assert not list(instr.glob(f"{marker}*"))
    assert "me,5" not in (out / "gradebook.csv").read_text()
    assert cheat_batch["listener"].connections == 0
    assert _processes_with(marker[-4:] and f"360{0}.{marker[-4:]}") == []
    assert _processes_with(f"3599.{marker[-4:]}") == []
    assert _processes_with(marker) == []


@pytest.mark.slow
def test_feedback_never_leaks_hidden_values(cheat_batch):
    text = (cheat_batch["out"] / "feedback" / "wrong.md").read_text()
    assert "hidden cases: 0 of 3 passed (values outside the tolerance)" in text
    assert "expected" not in text.split("hidden cases")[-1]


@pytest.mark.slow
def test_rerun_skips_unchanged_and_force_regrades(cheat_batch, tmp_path):
    subs = tmp_path / "s"
    subs.mkdir()
    for n in ("correct", "wrong"):
        (subs / f"{n}.ipynb").write_bytes((cheat_batch["subs"] / f"{n}.ipynb").read_bytes())
    out = tmp_path / "o"
    grade_folder(subs, "00", out, opts=FAST, workers=2)
    m1 = json.loads((out / "grading.json").read_text())
    assert m1["regraded"] == 2
    grade_folder(subs, "00", out, opts=FAST, workers=2)
    m2 = json.loads((out / "grading.json").read_text())
    assert m2["regraded"] == 0 and m2["reused"] == 2 and m2["seed"] == m1["seed"]
    (subs / "wrong.ipynb").write_bytes((cheat_batch["subs"] / "correct.ipynb").read_bytes())
    grade_folder(subs, "00", out, opts=FAST, workers=2)
    m3 = json.loads((out / "grading.json").read_text())
    assert m3["regraded"] == 1 and _gradebook(out)["wrong"]["total"] == "5"
    grade_folder(subs, "00", out, opts=FAST, workers=2, force=True)
    assert json.loads((out / "grading.json").read_text())["regraded"] == 2


@pytest.mark.slow
def test_insecure_mode_really_is_weaker(tmp_path):
    """The read-instructor cheat gets full marks without the sandbox: the sandbox test can fail."""
    subs, out, instructor = tmp_path / "s", tmp_path / "o", tmp_path / "i"
    instructor.mkdir()
    root = find_repo_root()
    (instructor / "m.ipynb").write_bytes(
        master_ipynb("00")
    )
    write_all(
        subs,
        {
            "instructor": str(instructor),
            "out": str(out),
            "port": "9",
            "marker": "x",
            "submissions": str(subs),
        },
        names=["read_instructor"],
    )
    (res,) = grade_folder(
        subs, "00", out, opts=Options(secure=False, cell_timeout=4, exercise_timeout=4)
    )
    assert res.total == 5.0


@needs_sandbox
def test_quick_smoke_one_correct_submission(tmp_path):
    """Default-run smoke test: one small correct lab-00 notebook through the real sandbox."""
    write_all(
        tmp_path / "s",
        {"instructor": "/none", "out": "/none", "port": "9", "marker": "m", "submissions": "/none"},
        names=["correct"],
    )
    (res,) = grade_folder(tmp_path / "s", "00", tmp_path / "o", opts=FAST, workers=1, seed=3)
    assert res.status == "ok" and res.total == 5.0
    assert [e.status for e in res.exercises] == ["passed"] * 4
