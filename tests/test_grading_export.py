"""``labkit grade export``: the gradebook in Canvas's and Moodle's import formats."""

from __future__ import annotations

import csv
import io
import json

import pytest

from labkit.grading.export import ExportError, canvas_csv, export, moodle_csv, spreadsheet_safe


def _manifest() -> dict:
    def sub(points: list[float], status: str = "ok") -> dict:
        return {
            "status": status,
            "exercises": [
                {"name": f"ex{i}", "points": p, "max_points": 2.0} for i, p in enumerate(points)
            ],
        }

    return {
        "lab": "04",
        "seed": 1,
        "entries": {"zoe": "zoe.ipynb", "=cmd": "=cmd.ipynb", "adam": "adam"},
        "submissions": {
            "zoe": sub([2.0, 1.5]),
            "=cmd": sub([0.0, 0.0], "kernel died"),
            "adam": sub([2.0, 2.0]),
        },
    }


def _rows(text: str) -> list[list[str]]:
    assert text.endswith("\r\n")  # RFC 4180 line ends, as both LMS export them
    return list(csv.reader(io.StringIO(text)))


def test_canvas_file_has_canvas_columns_and_a_points_possible_row():
    rows = _rows(canvas_csv(_manifest()))
    assert rows[0] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section", "Lab 04"]
    assert rows[1] == ["    Points Possible", "", "", "", "", "4"]
    # sorted like the gradebook; the id in the chosen column; a formula-looking id defused
    assert rows[2:] == [
        ["", "", "", "'=cmd", "", "0"],
        ["", "", "", "adam", "", "4"],
        ["", "", "", "zoe", "", "3.5"],
    ]
    rows = _rows(canvas_csv(_manifest(), assignment="Lab 04 (1234)", id_column="sis_user_id"))
    assert rows[0][5] == "Lab 04 (1234)" and rows[3][2] == "adam" and rows[3][3] == ""
    with pytest.raises(ExportError, match="--canvas-id must be one of"):
        canvas_csv(_manifest(), id_column="email")


def test_moodle_file_has_an_identifier_a_grade_and_its_feedback():
    rows = _rows(moodle_csv(_manifest()))
    assert rows[0] == ["ID number", "Lab 04", "Feedback: Lab 04"]
    assert rows[1][:2] == ["'=cmd", "0"] and rows[1][2].startswith("status: kernel died.")
    assert rows[3] == ["zoe", "3.5", "ex0: 2/2; ex1: 1.5/2"]
    rows = _rows(moodle_csv(_manifest(), item="Lab 4 posture", id_column="email"))
    assert rows[0] == ["Email address", "Lab 4 posture", "Feedback: Lab 4 posture"]


def test_spreadsheet_safe_defuses_formula_cells_only():
    for cell in ("=1+2", "+1", "-2", "@SUM(A1)", "\t=1", "\r=1"):
        assert spreadsheet_safe(cell) == "'" + cell
    for cell in ("alice", "a=b", "", "1.5"):
        assert spreadsheet_safe(cell) == cell


def test_export_command_writes_the_file_and_explains_a_wrong_folder(tmp_path, capsys):
    from labkit.cli import main

    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "grading.json").write_text(json.dumps(_manifest()))
    dest = tmp_path / "canvas.csv"
    rc = main(["grade", "export", str(tmp_path / "out"), "--format", "canvas", "--out", str(dest)])
    assert rc == 0 and "3 student(s)" in capsys.readouterr().out
    assert dest.read_bytes().startswith(b"Student,ID,SIS User ID,SIS Login ID,Section,Lab 04\r\n")
    assert export(tmp_path / "out", "moodle", tmp_path / "m.csv") == 3
    assert main(["grade", "export", str(tmp_path), "--format", "moodle", "--out", "x.csv"]) == 2
    assert "holds no grading.json" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["grade", "export", str(tmp_path / "out"), "--format", "blackboard", "--out", "x"])
