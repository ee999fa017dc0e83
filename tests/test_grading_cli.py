"""The `labkit grade` and `labkit check` commands."""

from __future__ import annotations

import json
import os

import pytest

from labkit.cli import main
from labkit.grading import cli_grade
from labkit.grading.release import find_repo_root
from labkit.grading.sandbox import SandboxStatus, probe


def test_grade_refuses_without_sandbox_and_explains(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(
        cli_grade,
        "probe",
        lambda: SandboxStatus(False, "user namespaces are off", "sudo sysctl kernel.x=0"),
    )
    (tmp_path / "subs").mkdir()
    rc = main(["grade", str(tmp_path / "subs"), "--lab", "00", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert (
        rc == 3
        and "user namespaces are off" in err
        and "sudo sysctl" in err
        and "--insecure" in err
    )
    assert not (tmp_path / "out").exists()
    rc = main(
        [
            "grade",
            str(tmp_path / "subs"),
            "--lab",
            "00",
            "--out",
            str(tmp_path / "out"),
            "--insecure",
            "--no-progress",
        ]
    )
    assert rc == 0 and "WITHOUT the sandbox" in capsys.readouterr().err
    manifest = json.loads((tmp_path / "out" / "grading.json").read_text())
    assert manifest["sandbox"] == "OFF (--insecure)" and manifest["submissions"] == {}
    assert (tmp_path / "out" / "gradebook.csv").read_text().startswith("student,")


def test_grade_rejects_bad_folders(tmp_path, capsys):
    subs = tmp_path / "subs"
    subs.mkdir()
    assert main(["grade", str(subs), "--lab", "00", "--out", str(subs / "out")]) == 2
    assert "must not be inside" in capsys.readouterr().err
    assert main(["grade", str(tmp_path / "nope"), "--lab", "00", "--out", str(tmp_path / "o")]) == 2
    assert main(["grade", str(subs), "--lab", "77", "--out", str(tmp_path / "o")]) == 2
    import labkit

    pkg = str(__import__("pathlib").Path(labkit.__file__).parent)
    assert main(["grade", str(subs), "--lab", "00", "--out", pkg + "/_grades"]) == 2
    assert "visible inside the sandbox" in capsys.readouterr().err


def test_lab_of_notebook(tmp_path):
    from labkit.grading.cli_check import lab_of_notebook

    p = tmp_path / "whatever.ipynb"
    p.write_text(json.dumps({"metadata": {"labkit": {"lab": "03"}}, "cells": []}))
    assert lab_of_notebook(p) == "03"
    q = tmp_path / "02_zhang.ipynb"
    q.write_text("not json")
    assert lab_of_notebook(q) == "02"


def test_the_labs_the_notebooks_name_never_stop_the_batch(tmp_path):
    """Lab detection reads every notebook in the judge: nothing in one may raise there."""
    cases = {
        "digits_5000": {"labkit": {"lab": "1" * 5000}},  # int() refuses > 4300 digits
        "arabic_indic": {"labkit": {"lab": "\u0660\u0664"}},  # str.isdigit() says yes
        "not_a_dict": {"labkit": ["04"]},
        "fine": {"kernelspec": {"name": "python3"}, "labkit": {"lab": "04", "v": 1}},
    }
    items = []
    for name, meta in cases.items():
        p = tmp_path / f"{name}.ipynb"
        p.write_text(json.dumps({"metadata": meta, "cells": []}))
        items.append((name, p))
    deep = tmp_path / "deep.ipynb"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    items.append(("deep", deep))
    fifo = tmp_path / "01_fifo.ipynb"
    os.mkfifo(fifo)
    items.append(("fifo", fifo))
    assert cli_grade._labs_of(items) == {"fine": "04"}


@pytest.mark.slow
@pytest.mark.skipif(not probe().ok, reason="sandbox unavailable")
def test_check_command_on_student_and_master(capsys):
    root = find_repo_root()
    assert main(["check", str(root / "labs" / "00_orientation.ipynb")]) == 1
    out = capsys.readouterr().out
    assert "[TODO] to_homogeneous_points" in out and "still raises NotImplementedError" in out
    assert main(["check", str(root / "instructor" / "source" / "00_orientation.py")]) == 0
    out = capsys.readouterr().out
    assert "[PASS] project_pinhole" in out and "Hidden cases will also be graded" in out
