"""``labkit check NOTEBOOK``: run a notebook's public checks from the shell.

The notebook runs in a fresh kernel (sandboxed when possible) and each exercise's public
cases are judged exactly as ``labkit.check`` would in Jupyter; hidden cases are not run.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import re
import sys
import tempfile
from pathlib import Path

from labkit.grading.judge import Options, grade_batch, make_plan
from labkit.grading.sandbox import probe

__all__ = ["add_arguments", "run", "lab_of_notebook"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``labkit check``."""
    parser.add_argument(
        "notebook", type=Path, help="a lab notebook, e.g. labs/00_orientation.ipynb"
    )
    parser.add_argument(
        "--lab", default=None, metavar="NN", help="lab number (default: from the notebook)"
    )
    parser.add_argument(
        "--timeout", type=float, default=120.0, help="seconds for the whole notebook"
    )


def lab_of_notebook(path: Path) -> str | None:
    """Return the lab number from the metadata (``labkit.lab``) or the file name (``NN_*``)."""
    try:
        meta = json.loads(path.read_text(encoding="utf-8")).get("metadata", {})
        number = meta.get("labkit", {}).get("lab")
        if isinstance(number, str) and number.isdigit():
            return number
    except (OSError, ValueError, AttributeError):
        pass
    m = re.match(r"^(\d\d)_", Path(path).name)
    return m.group(1) if m else None


def run(args: argparse.Namespace) -> int:
    """Run ``labkit check``."""
    from labkit.exercises import get_lab

    if not args.notebook.is_file():
        print(f"labkit check: no such file {args.notebook}", file=sys.stderr)
        return 2
    number = args.lab or lab_of_notebook(args.notebook)
    if number is None:
        print("labkit check: cannot tell which lab this is; pass --lab NN", file=sys.stderr)
        return 2
    lab = get_lab(number)
    plan = make_plan(lab, 0, public_only=True)
    opts = Options(secure=probe().ok, submission_timeout=args.timeout)
    with tempfile.TemporaryDirectory(prefix="labkit-check-") as tmp:
        path = args.notebook
        if path.suffix == ".py":  # a jupytext percent master: check it as a notebook
            from labkit.grading.release import ReleaseError, master_notebook_bytes

            try:
                data = master_notebook_bytes(path)
            except ReleaseError as exc:
                print(f"labkit check: {exc}", file=sys.stderr)
                return 2
            path = Path(tmp) / f"{args.notebook.stem}.ipynb"
            path.write_bytes(data)
        (res,) = asyncio.run(grade_batch([(args.notebook.stem, path)], plan, opts))
    print(f"lab {lab.number}: {lab.title}")
    for note in res.notes:
        print(f"  note: {note}")
    all_ok = True
    for e in res.exercises:
        ok = e.status == "passed"
        all_ok &= ok
        mark = "PASS" if ok else ("TODO" if e.status == "not implemented" else "FAIL")
        plural = "" if e.max_points == 1 else "s"
        print(f"[{mark}] {e.name} — {e.title} ({e.max_points:g} point{plural})")
        if e.status in ("passed", "partial", "failed"):
            for c in e.cases:
                print(
                    f"  {'ok  ' if c.passed else 'FAIL'} {c.label}"
                    + ("" if c.passed else f": {c.message}")
                )
        else:
            print(f"  {e.message}")
    if all_ok:
        print("All public cases pass. Hidden cases will also be graded when you hand in.")
    return 0 if all_ok else 1
