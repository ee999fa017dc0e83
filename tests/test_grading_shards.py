"""Shards, merge and resume (``labkit grade --shard K/N``, ``labkit grade merge``)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from labkit.grading.shards import (
    MergeError,
    Shard,
    merge_folders,
    parse_shard,
    select_shard,
    shard_of,
)
from tests.cheats.make import PROJ_OK, baseline, notebook

ROOT = Path(__file__).resolve().parents[1]


def test_parse_shard_accepts_k_of_n_and_explains_mistakes():
    assert parse_shard("3/8") == Shard(3, 8) and str(parse_shard(" 1 / 1 ")) == "1/1"
    with pytest.raises(ValueError, match="0-based task index i is shard i"):
        parse_shard("0/4")
    with pytest.raises(ValueError, match="between 1 and N=4"):
        parse_shard("5/4")
    with pytest.raises(ValueError, match="K/N with whole numbers"):
        parse_shard("2of4")
    with pytest.raises(ValueError, match="N must be 1 or more"):
        parse_shard("0/0")


def test_shards_partition_any_set_of_students_stably():
    students = [f"s{i:03d}" for i in range(200)] + ["=cmd", "ünïcode", "a b"]
    items = [(s, None) for s in students]
    for n in (1, 3, 7):
        slices = [select_shard(items, Shard(k, n)) for k in range(1, n + 1)]
        got = sorted(s for sl in slices for s, _ in sl)
        assert got == sorted(students)  # every student in exactly one shard
        assert all(sl for sl in slices)  # none empty for 200 students
    # the slice depends on the id only: a student handed in late moves nobody else
    before = {s: shard_of(s, 5) for s in students}
    assert {s: shard_of(s, 5) for s in [*students, "late"] if s != "late"} == before
    assert select_shard(items, None) == items


def _submissions(folder: Path) -> None:
    """Seven lab-00 notebooks (files and a sub-folder), scores 5, 3 and 0."""
    folder.mkdir(parents=True)
    right = notebook(baseline(PROJ_OK))
    wrong = notebook(baseline())
    stub = notebook(
        [
            "import numpy as np",
            "def intrinsic_matrix(fx, fy, cx, cy):\n    raise NotImplementedError",
        ]
    )
    for name, data in [("ana", right), ("ben", wrong), ("chloe", stub), ("dev", right),
                       ("eve", wrong), ("a-b", right)]:  # fmt: skip
        (folder / f"{name}.ipynb").write_bytes(data)
    (folder / "zed").mkdir()
    (folder / "zed" / "00_orientation.ipynb").write_bytes(wrong)


def _tree(folder: Path) -> dict[str, bytes]:
    """Every output file but the manifest (which holds timings), by relative path."""
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != "grading.json"
    }


def _manifest_without_timing(folder: Path) -> dict:
    m = json.loads((folder / "grading.json").read_text())
    for k in ("regraded", "reused", "shard", "merged_from"):
        m.pop(k, None)
    for r in m["submissions"].values():
        r.pop("seconds")
    return m


@pytest.mark.slow
def test_three_shards_and_a_merge_equal_one_run(tmp_path):
    from labkit.grading.cli_grade import grade_folder
    from labkit.grading.judge import Options
    from labkit.grading.sandbox import probe

    opts = Options(secure=probe().ok, cell_timeout=20, exercise_timeout=20)
    subs = tmp_path / "subs"
    _submissions(subs)
    one = grade_folder(subs, "00", tmp_path / "one", opts=opts, workers=2, seed=99)
    assert [r.student for r in one] == ["a-b", "ana", "ben", "chloe", "dev", "eve", "zed"]
    shard_dirs = []
    for k in (2, 1, 3):  # in any order, as a batch engine runs them
        d = tmp_path / f"shard{k}"
        part = grade_folder(subs, "00", d, opts=opts, workers=2, seed=99, shard=Shard(k, 3))
        assert all(shard_of(r.student, 3) == k for r in part)
        assert json.loads((d / "grading.json").read_text())["shard"] == f"{k}/3"
        shard_dirs.append(d)
    merged = merge_folders(shard_dirs, tmp_path / "merged")
    assert [r.total for r in merged] == [r.total for r in one] == [5, 5, 3, 0, 5, 3, 3]
    assert _tree(tmp_path / "merged") == _tree(tmp_path / "one")
    for name in ("gradebook.csv", "similarity.html", "similarity.csv", "feedback/zed.md",
                 "gradescope/a-b.json"):  # fmt: skip
        assert (tmp_path / "merged" / name).is_file()
    assert _manifest_without_timing(tmp_path / "merged") == _manifest_without_timing(
        tmp_path / "one"
    )
    with pytest.raises(MergeError, match="shard\\(s\\) 3/3 missing"):
        merge_folders(shard_dirs[:2], tmp_path / "partial")
    with pytest.raises(MergeError, match="both shard 2/3"):
        merge_folders([*shard_dirs, shard_dirs[0]], tmp_path / "twice")
    other = tmp_path / "other-seed"
    grade_folder(subs, "00", other, opts=opts, workers=2, seed=7, shard=Shard(1, 3))
    with pytest.raises(MergeError, match="different seed"):
        merge_folders([shard_dirs[0], other, shard_dirs[2]], tmp_path / "mixed")
    with pytest.raises(MergeError, match="run without --shard"):
        merge_folders([tmp_path / "one", shard_dirs[0]], tmp_path / "bad")


def _labkit(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "labkit.cli", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


@pytest.mark.slow
def test_a_killed_run_resumes_and_grades_only_what_is_missing(tmp_path):
    subs, out = tmp_path / "subs", tmp_path / "out"
    _submissions(subs)
    insecure = [] if _sandbox_ok() else ["--insecure"]
    cmd = ["grade", str(subs), "--lab", "00", "--out", str(out), "--seed", "3",
           "--shard", "1/1", "--workers", "1", "--no-progress", *insecure]  # fmt: skip
    proc = _labkit(*cmd)
    manifest = out / "grading.json"

    def graded() -> int:
        try:
            return len(json.loads(manifest.read_text())["submissions"])
        except (OSError, ValueError, KeyError):
            return 0

    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None and graded() < 2:
        time.sleep(0.05)
    assert proc.poll() is None, f"the run ended before it could be killed: {proc.communicate()}"
    kernels = _descendants(proc.pid)
    proc.send_signal(signal.SIGTERM)  # a batch engine's preemption: stop like Ctrl-C
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "run the same command again" in stderr
    end = time.monotonic() + 20
    while any(map(_alive, kernels)) and time.monotonic() < end:
        time.sleep(0.2)
    assert not [p for p in kernels if _alive(p)], "kernels left behind"
    done = graded()
    assert 2 <= done < 7 and json.loads(manifest.read_text())["complete"] is False
    with pytest.raises(MergeError, match="did not finish"):
        merge_folders([out], tmp_path / "m")
    again = _labkit(*cmd)
    stdout, stderr = again.communicate(timeout=600)
    assert again.returncode == 0, stderr
    manifest = json.loads((out / "grading.json").read_text())
    assert manifest["reused"] == done and manifest["regraded"] == 7 - done
    assert manifest["complete"] is True
    assert f"graded {7 - done}, unchanged and kept {done}" in stdout
    gradebook = (out / "gradebook.csv").read_text().splitlines()
    assert gradebook[0].startswith("student,") and len(gradebook) == 8


def _descendants(pid: int) -> list[int]:
    """Processes started by ``pid`` (children, grandchildren...), read from /proc."""
    parent = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parent[int(stat.parent.name)] = int(fields[1])
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def _sandbox_ok() -> bool:
    from labkit.grading.sandbox import probe

    return probe().ok


def test_grade_refuses_a_shard_without_a_seed(tmp_path, capsys):
    from labkit.cli import main

    (tmp_path / "subs").mkdir()
    rc = main(["grade", str(tmp_path / "subs"), "--lab", "00", "--out", str(tmp_path / "o"),
               "--shard", "2/4"])  # fmt: skip
    assert rc == 2 and "--shard 2/4 needs --seed" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["grade", str(tmp_path / "subs"), "--lab", "00", "--out", "o", "--shard", "0/4"])
    assert "shard i+1/N" in capsys.readouterr().err


def test_merge_command_explains_what_is_wrong(tmp_path, capsys):
    from labkit.cli import main

    (tmp_path / "empty").mkdir()
    assert main(["grade", "merge", str(tmp_path / "empty"), "--out", str(tmp_path / "m")]) == 2
    assert "no grading.json" in capsys.readouterr().err
