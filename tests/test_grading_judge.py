"""The secure judge end to end (the cheating notebooks are in ``test_grading_hostile.py``)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from labkit.grading.cli_grade import grade_folder
from labkit.grading.judge import Options
from labkit.grading.release import find_repo_root
from labkit.grading.sandbox import probe
from tests.cheats.make import write_all
from tests.conftest import master_ipynb

needs_sandbox = pytest.mark.skipif(not probe().ok, reason=f"sandbox unavailable: {probe().reason}")
FAST = Options(cell_timeout=10, exercise_timeout=10, submission_timeout=90)
_NO_CTX = {
    "instructor": "/none",
    "out": "/none",
    "port": "9",
    "marker": "m",
    "submissions": "/none",
}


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
    (subs / "master.ipynb").write_bytes(master_ipynb("00"))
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


@pytest.mark.slow
def test_rerun_skips_unchanged_and_force_regrades(tmp_path):
    subs = tmp_path / "s"
    src = tmp_path / "src"
    write_all(src, _NO_CTX, names=["correct", "wrong"])
    subs.mkdir()
    for n in ("correct", "wrong"):
        (subs / f"{n}.ipynb").write_bytes((src / f"{n}.ipynb").read_bytes())
    out = tmp_path / "o"
    grade_folder(subs, "00", out, opts=FAST, workers=2)
    m1 = json.loads((out / "grading.json").read_text())
    assert m1["regraded"] == 2
    grade_folder(subs, "00", out, opts=FAST, workers=2)
    m2 = json.loads((out / "grading.json").read_text())
    assert m2["regraded"] == 0 and m2["reused"] == 2 and m2["seed"] == m1["seed"]
    (subs / "wrong.ipynb").write_bytes((src / "correct.ipynb").read_bytes())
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
    (instructor / "m.ipynb").write_bytes(master_ipynb("00"))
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
    write_all(tmp_path / "s", _NO_CTX, names=["correct"])
    (res,) = grade_folder(tmp_path / "s", "00", tmp_path / "o", opts=FAST, workers=1, seed=3)
    assert res.status == "ok" and res.total == 5.0
    assert [e.status for e in res.exercises] == ["passed"] * 4


def _alive_pids(pids: list[int]) -> list[int]:
    """The PIDs that still run (zombies waiting for the machine's init do not count)."""
    alive = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if state != "Z":
            alive.append(pid)
    return alive


@pytest.mark.slow
@needs_sandbox
def test_a_killed_judge_leaves_no_kernel_behind(tmp_path):
    """SIGKILL the grader mid-notebook: the sandbox (and what it started) dies with it."""
    import secrets
    import subprocess
    import sys
    import time

    from labkit.grading.kernel import process_tree
    from tests.cheats.make import SETUP, notebook

    tag = f"900.{secrets.randbelow(10**6):06d}"
    subs = tmp_path / "s"
    subs.mkdir()
    loop = (
        f'import os\nif os.fork() == 0:\n    os.execv("/bin/sleep", ["sleep", "{tag}"])\n'
        "while True:\n    pass\n"
    )
    (subs / "loop.ipynb").write_bytes(notebook([SETUP, loop]))
    code = (
        "from labkit.grading.cli_grade import grade_folder\n"
        "from labkit.grading.judge import Options\n"
        f"grade_folder({str(subs)!r}, '00', {str(tmp_path / 'o')!r}, workers=1,\n"
        "             opts=Options(cell_timeout=600, submission_timeout=900))\n"
    )
    judge = subprocess.Popen([sys.executable, "-c", code], cwd=tmp_path)

    def tagged() -> list[int]:
        return [
            int(p.name)
            for p in Path("/proc").iterdir()
            if p.name.isdigit() and tag.encode() in _cmdline(p)
        ]

    deadline = time.monotonic() + 180
    while not tagged() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert tagged(), "the notebook never started"
    tree = process_tree(judge.pid)
    assert len(tree) >= 5  # worker, launcher, namespaces, init, kernel, ...
    judge.kill()
    judge.wait()
    deadline = time.monotonic() + 10
    while _alive_pids(tree + tagged()) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _alive_pids(tree + tagged()) == []


def _cmdline(p: Path) -> bytes:
    try:
        return (p / "cmdline").read_bytes()
    except OSError:
        return b""
