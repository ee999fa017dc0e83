"""``labkit grade export OUT --format canvas|moodle --out FILE``: the gradebook for an LMS.

Both files hold one row per graded student with the lab's total (and, for Moodle, a
feedback text), read from the grading folder's ``grading.json``.

**Canvas** (Grades > Import). Canvas reads the columns of its own gradebook export::

    Student,ID,SIS User ID,SIS Login ID,Section,<assignment>
        Points Possible,,,,,<max>

Canvas matches a row to a student by ``ID`` (Canvas user id), ``SIS User ID`` or ``SIS
Login ID``; the student id that labkit knows (the submission's file or folder name) goes
into the column named by ``--canvas-id`` (default ``SIS Login ID``), the others stay
empty. The assignment column is named ``--assignment`` (default ``Lab NN``); to update an
existing Canvas assignment, give the name as Canvas exports it, with its id in brackets,
e.g. ``--assignment "Lab 04 (12345)"``; a new name makes Canvas create an assignment.

**Moodle** (Grades > Import > CSV file). Moodle reads the columns of its own grade export
(``First name``, ``Last name``, ``ID number``, ``Institution``, ``Department``, ``Email
address``, one column per grade item, ``Feedback: <item>``, ``Last downloaded from this
course``) and lets the instructor map them: under "Identify user by", map the identifier
column (``--moodle-id``: ``ID number`` by default, or ``Email address`` or ``Username``)
to the matching user field, and under "Grade item mappings" map the grade column to the
lab's grade item and the feedback column to "Feedback for" that item.

Cells are written so a spreadsheet never runs them as formulas (a leading ``=``, ``+``,
``-``, ``@``, tab or carriage return gets a ``'`` in front, see OWASP "CSV injection").
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path
from typing import Any

__all__ = ["FORMATS", "spreadsheet_safe", "canvas_csv", "moodle_csv", "export", "ExportError"]

FORMATS = ("canvas", "moodle")
CANVAS_ID_COLUMNS = {"id": "ID", "sis_user_id": "SIS User ID", "sis_login_id": "SIS Login ID"}
MOODLE_ID_COLUMNS = {"idnumber": "ID number", "email": "Email address", "username": "Username"}


class ExportError(ValueError):
    """The grading folder cannot be exported (the message says why)."""


def spreadsheet_safe(cell: str) -> str:
    """Neutralise a cell a spreadsheet would run as a formula.

    Examples
    --------
    >>> spreadsheet_safe("=HYPERLINK(1)"), spreadsheet_safe("alice")
    ("'=HYPERLINK(1)", 'alice')
    """
    return "'" + cell if cell[:1] in ("=", "+", "-", "@", "\t", "\r") else cell


def _rows(manifest: dict[str, Any]) -> list[dict[str, Any]]:
    subs = manifest.get("submissions")
    if not isinstance(subs, dict):
        raise ExportError("grading.json holds no submissions")
    raw = manifest.get("entries")
    entries: dict[str, Any] = raw if isinstance(raw, dict) else {}
    rows = []
    for student, r in subs.items():
        exs = r.get("exercises", []) if isinstance(r, dict) else []
        total = sum(float(e.get("points", 0.0)) for e in exs)
        max_total = sum(float(e.get("max_points", 0.0)) for e in exs)
        parts = [f"{e.get('name')}: {float(e.get('points', 0)):g}/{float(e.get('max_points', 0)):g}"
                 for e in exs]  # fmt: skip
        status = str(r.get("status", "ok"))
        rows.append(
            {
                "student": str(student),
                "key": str(entries.get(student, student)),
                "total": total,
                "max": max_total,
                "status": status,
                "feedback": ("" if status == "ok" else f"status: {status}. ") + "; ".join(parts),
            }
        )
    rows.sort(key=lambda d: d["key"])
    return rows


def _write(header: list[str], rows: list[list[str]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\r\n", quoting=csv.QUOTE_MINIMAL)
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def canvas_csv(
    manifest: dict[str, Any], *, assignment: str | None = None, id_column: str = "sis_login_id"
) -> str:
    """Return the Canvas gradebook-import CSV of a grading manifest."""
    if id_column not in CANVAS_ID_COLUMNS:
        raise ExportError(f"--canvas-id must be one of {', '.join(CANVAS_ID_COLUMNS)}")
    rows = _rows(manifest)
    name = assignment or f"Lab {manifest.get('lab', '?')}"
    header = ["Student", "ID", "SIS User ID", "SIS Login ID", "Section", name]
    col = header.index(CANVAS_ID_COLUMNS[id_column])
    max_total = max((r["max"] for r in rows), default=0.0)
    out = [["    Points Possible", "", "", "", "", f"{max_total:g}"]]
    for r in rows:
        line = ["", "", "", "", "", f"{r['total']:g}"]
        line[col] = spreadsheet_safe(r["student"])
        out.append(line)
    return _write(header, out)


def moodle_csv(
    manifest: dict[str, Any], *, item: str | None = None, id_column: str = "idnumber"
) -> str:
    """Return the Moodle grade-import CSV of a grading manifest."""
    if id_column not in MOODLE_ID_COLUMNS:
        raise ExportError(f"--moodle-id must be one of {', '.join(MOODLE_ID_COLUMNS)}")
    rows = _rows(manifest)
    name = item or f"Lab {manifest.get('lab', '?')}"
    ident = MOODLE_ID_COLUMNS[id_column]
    header = [ident, name, f"Feedback: {name}"]
    out = [
        [spreadsheet_safe(r["student"]), f"{r['total']:g}", spreadsheet_safe(r["feedback"])]
        for r in rows
    ]
    return _write(header, out)


def export(
    grading_folder: Path,
    fmt: str,
    dest: Path,
    *,
    assignment: str | None = None,
    canvas_id: str = "sis_login_id",
    moodle_id: str = "idnumber",
) -> int:
    """Write the LMS file; returns the number of students in it."""
    from labkit.grading.feedback import atomic_write, load_manifest

    manifest = load_manifest(Path(grading_folder))
    if not manifest:
        raise ExportError(
            f"{grading_folder} holds no grading.json: pass the --out folder of `labkit grade` "
            "(or of `labkit grade merge`)"
        )
    if fmt == "canvas":
        text = canvas_csv(manifest, assignment=assignment, id_column=canvas_id)
    elif fmt == "moodle":
        text = moodle_csv(manifest, item=assignment, id_column=moodle_id)
    else:
        raise ExportError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    atomic_write(Path(dest), text)
    return len(manifest.get("submissions", {}))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``labkit grade export``."""
    parser.add_argument("folder", type=Path, help="the --out folder of `labkit grade`")
    parser.add_argument("--format", required=True, choices=FORMATS, help="the LMS")
    parser.add_argument("--out", required=True, type=Path, help="CSV file to write")
    parser.add_argument(
        "--assignment",
        default=None,
        help='column name of the grade (default "Lab NN"; for Canvas, "Name (id)" updates '
        "that existing assignment)",
    )
    parser.add_argument(
        "--canvas-id",
        choices=sorted(CANVAS_ID_COLUMNS),
        default="sis_login_id",
        help="Canvas column that holds the student id (default sis_login_id)",
    )
    parser.add_argument(
        "--moodle-id",
        choices=sorted(MOODLE_ID_COLUMNS),
        default="idnumber",
        help="Moodle identifier column for the student id (default idnumber)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``labkit grade export``."""
    try:
        n = export(
            args.folder,
            args.format,
            args.out,
            assignment=args.assignment,
            canvas_id=args.canvas_id,
            moodle_id=args.moodle_id,
        )
    except ExportError as exc:
        print(f"labkit grade export: {exc}", file=sys.stderr)
        return 2
    print(f"{args.format}: {n} student(s) written to {args.out}")
    return 0
