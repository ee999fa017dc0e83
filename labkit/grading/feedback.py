"""What the judge writes: gradebook, per-student feedback, Gradescope results, manifest.

Every file is written atomically (a temporary file in the same folder, then
``os.replace``), only by the judge, after the student's kernel is gone, and as each
submission finishes (:func:`write_result`, :func:`write_summary`). Feedback names public
cases and their messages, the exercise's first hint when a case failed (as ``labkit.check``
shows it), and for each failing hidden case its category ("a board tilted 70°") and the
value-free diagnosis (what the student probably did), never inputs or expected values.

Student-controlled text reaches these files only through :mod:`labkit.grading.text`:
as short code spans in messages (so Markdown and HTML show it literally and it cannot
forge a line), escaped in headings, and with a leading ``'`` in a gradebook cell a
spreadsheet would evaluate (``=``, ``+``, ``-``, ``@``).
"""

from __future__ import annotations

import csv
import html
import io
import json
import os
import re
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from labkit.grading.results import SubmissionResult
from labkit.grading.text import clean, csv_cell, md_escape

__all__ = [
    "atomic_write",
    "gradebook_csv",
    "feedback_markdown",
    "feedback_html",
    "gradescope_json",
    "write_outputs",
    "load_manifest",
    "safe_name",
    "write_result",
    "write_summary",
]

MANIFEST = "grading.json"


def atomic_write(path: Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def safe_name(student: str) -> str:
    """Return a file-name-safe version of a student id (ASCII, no leading dot)."""
    name = re.sub(r"[^A-Za-z0-9_.@-]+", "_", student)[:100].lstrip(".")
    return name or "student"


def gradebook_csv(results: Sequence[SubmissionResult]) -> str:
    """One row per submission: student, one column per exercise, total, max, status."""
    names = [e.name for e in results[0].exercises] if results else []
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["student", *names, "total", "max", "status"])
    for r in results:
        pts = {e.name: e.points for e in r.exercises}
        w.writerow(
            [
                csv_cell(clean(r.student, 200)),
                *(f"{pts.get(n, 0.0):g}" for n in names),
                f"{r.total:g}",
                f"{r.max_total:g}",
                csv_cell(r.status),
            ]
        )
    return buf.getvalue()


_STATUS_HELP = {
    "invalid notebook": "The file is not a notebook Jupyter can read (often a truncated upload "
    "or a file saved by another program). Open it in Jupyter, save it (File > Save) and hand it "
    "in again.",
    "no notebook": "No .ipynb file was found in what you handed in; hand in the lab's .ipynb file.",
    "timeout": "Your notebook took longer than the time limit; look for an endless loop or a very "
    "slow cell, and check it runs from top to bottom (Kernel > Restart and Run All).",
    "kernel died": "The Python kernel running your notebook crashed or ran out of memory; check "
    "it runs from top to bottom (Kernel > Restart and Run All) without huge arrays.",
    "symbolic link": "What you handed in is a link to a file, not the notebook itself; hand in "
    "the .ipynb file.",
    "not a regular file": "What you handed in is not a file the grader can read as a notebook; "
    "hand in the .ipynb file.",
    "hard link": "What you handed in is a hard link to a file with other names; hand in a copy "
    "of the .ipynb file.",
    "too complex": "Your notebook is too large or complex for the grader (generated code, "
    "embedded data?); keep only your code and hand it in again.",
}
_NOT_SANDBOXED = (
    "This submission was graded WITHOUT the grading sandbox (the machine did not allow it)."
)


def _status_help(r: SubmissionResult) -> list[str]:
    """Advice for the student on a non-ok status, and on what "code cell N" means."""
    out = []
    if not r.sandboxed:
        out.append(_NOT_SANDBOXED)
    if r.status in _STATUS_HELP:
        out.append(_STATUS_HELP[r.status])
    if any(n.startswith("code cell ") for n in r.notes):
        out.append(
            '("code cell N" counts the code cells of your notebook from the top, starting at '
            "1; markdown cells are not counted.)"
        )
    return out


def _hidden_failures(x: Any) -> list[str]:
    """One line per kind of failing hidden case: its category and diagnosis (and a count)."""
    counts: dict[tuple[str, str], int] = {}
    for c in x.cases:
        if not c.public and not c.passed:
            key = (c.label, c.message)
            counts[key] = counts.get(key, 0) + 1
    return [
        f"hidden case \u201c{label}\u201d{f' (x{n})' if n > 1 else ''} failed"
        + (f" — {message}" if message else "")
        for (label, message), n in counts.items()
    ]


def _hint_line(x: Any) -> str:
    if not getattr(x, "hint", ""):
        return ""
    return f"hint: {x.hint} (more hints: labkit.hint({x.name!r}) in the notebook)"


def _case_lines(x: Any) -> list[str]:
    """One line per public case, the hidden cases' summary and failures, then the hint."""
    lines = []
    for c in x.cases:
        if c.public:
            lines.append(
                f"{'passed' if c.passed else 'FAILED'}: {c.label}"
                + ("" if c.passed else f" — {c.message}")
            )
    hidden = [c for c in x.cases if not c.public]
    if hidden:
        lines.append(f"hidden cases: {sum(c.passed for c in hidden)} of {len(hidden)} passed")
        lines += _hidden_failures(x)
    if _hint_line(x):
        lines.append(_hint_line(x))
    return lines


def feedback_markdown(r: SubmissionResult, lab_title: str = "") -> str:
    """Feedback for one student as Markdown."""
    lines = [f"# Lab {r.lab} feedback: {md_escape(r.student)}", ""]
    if lab_title:
        lines += [f"*{md_escape(lab_title, 200)}*", ""]
    lines += [f"**Total: {r.total:g} / {r.max_total:g}** (status: {r.status})", ""]
    for note in r.notes:
        lines.append(f"- note: {_line(note)}")
    if r.notes:
        lines.append("")
    for advice in _status_help(r):
        lines += [advice, ""]
    for e in r.exercises:
        lines += [
            f"## {e.name} — {e.title}: {e.points:g} / {e.max_points:g}",
            "",
            _line(e.message),
            "",
        ]
        lines += [f"- {_line(line)}" for line in _case_lines(e)]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _line(text: str) -> str:
    """One line of our own text (its student parts are already code spans)."""
    return " ".join(str(text).split())


def _html(text: str) -> str:
    """Escape a message for HTML and show its `code` spans as code."""
    return re.sub(r"`([^`]*)`", r"<code>\1</code>", html.escape(_line(text)))


def feedback_html(r: SubmissionResult, lab_title: str = "") -> str:
    """Feedback for one student as a standalone HTML page."""
    e = html.escape
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>Lab {e(r.lab)} feedback: "
        f"{e(r.student)}"
        "</title><style>body{font-family:sans-serif;max-width:50em;margin:2em auto}"
        ".ok{color:#1a7f37}.bad{color:#cf222e}</style></head><body>",
        f"<h1>Lab {e(r.lab)} feedback: {e(r.student)}</h1>",
    ]
    if lab_title:
        parts.append(f"<p><i>{e(lab_title)}</i></p>")
    parts.append(f"<p><b>Total: {r.total:g} / {r.max_total:g}</b> (status: {e(r.status)})</p>")
    if r.notes:
        parts.append("<ul>" + "".join(f"<li>{_html(n)}</li>" for n in r.notes) + "</ul>")
    parts += [f"<p>{_html(advice)}</p>" for advice in _status_help(r)]
    for x in r.exercises:
        parts.append(
            f"<h2>{e(x.name)} — {e(x.title)}: {x.points:g} / "
            f"{x.max_points:g}</h2><p>{_html(x.message)}</p><ul>"
        )
        for c in x.cases:
            if c.public:
                cls = "ok" if c.passed else "bad"
                parts.append(
                    f"<li class='{cls}'>{'passed' if c.passed else 'failed'}: {e(c.label)}"
                    + ("" if c.passed else f" — {_html(c.message)}")
                    + "</li>"
                )
        hidden = [c for c in x.cases if not c.public]
        if hidden:
            parts.append(
                f"<li>hidden cases: {sum(c.passed for c in hidden)} of {len(hidden)} passed</li>"
            )
            parts += [f"<li class='bad'>{_html(line)}</li>" for line in _hidden_failures(x)]
        if _hint_line(x):
            parts.append(f"<li>{_html(_hint_line(x))}</li>")
        parts.append("</ul>")
    parts.append("</body></html>\n")
    return "".join(parts)


def gradescope_json(r: SubmissionResult) -> dict[str, Any]:
    """Gradescope's ``results.json`` for one submission."""
    tests = []
    for x in r.exercises:
        tests.append(
            {
                "name": f"{x.name}: {x.title}",
                "score": x.points,
                "max_score": x.max_points,
                "output": "\n\n".join(
                    [_line(x.message), *(f"- {_line(c)}" for c in _case_lines(x))]
                ),
                "output_format": "md",
                "visibility": "visible",
                "status": "passed" if x.points >= x.max_points else "failed",
            }
        )
    out = "\n\n".join([*(f"- note: {_line(n)}" for n in r.notes), *map(_line, _status_help(r))])
    return {
        "score": r.total,
        "output": out or f"status: {r.status}",
        "output_format": "md",
        "tests": tests,
        "visibility": "visible",
        "stdout_visibility": "hidden",
        "extra_data": {"sandboxed": r.sandboxed, "status": r.status},
    }


def load_manifest(out_dir: Path) -> dict[str, Any]:
    """Return the previous run's manifest (seed, results by student), or an empty one."""
    p = Path(out_dir) / MANIFEST
    if not p.is_file():
        return {}
    try:
        return json.loads(p.read_text())
    except ValueError:
        return {}


def write_result(out_dir: Path, r: SubmissionResult, lab_title: str) -> None:
    """Write one submission's feedback (Markdown, HTML) and Gradescope JSON."""
    out_dir = Path(out_dir)
    stem = safe_name(r.student)
    atomic_write(out_dir / "feedback" / f"{stem}.md", feedback_markdown(r, lab_title))
    atomic_write(out_dir / "feedback" / f"{stem}.html", feedback_html(r, lab_title))
    atomic_write(
        out_dir / "gradescope" / f"{stem}.json", json.dumps(gradescope_json(r), indent=1) + "\n"
    )


def write_summary(
    out_dir: Path,
    results: Sequence[SubmissionResult],
    *,
    lab: str,
    seed: int,
    extra: dict[str, Any] | None = None,
) -> None:
    """Write the gradebook and the manifest for ``results`` (so far, or all)."""
    out_dir = Path(out_dir)
    atomic_write(out_dir / "gradebook.csv", gradebook_csv(results))
    manifest = {
        "lab": lab,
        "seed": seed,
        **(extra or {}),
        "submissions": {r.student: r.to_dict() for r in results},
    }
    atomic_write(out_dir / MANIFEST, json.dumps(manifest, indent=1, sort_keys=True) + "\n")


def write_outputs(
    out_dir: Path,
    results: Sequence[SubmissionResult],
    *,
    lab: str,
    lab_title: str,
    seed: int,
    extra: dict[str, Any] | None = None,
) -> None:
    """Write gradebook, feedback (md + html), Gradescope JSON and the manifest into ``out_dir``."""
    for r in results:
        write_result(out_dir, r, lab_title)
    write_summary(out_dir, results, lab=lab, seed=seed, extra=extra)
