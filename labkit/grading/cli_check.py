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

__all__ = ["add_arguments", "run", "lab_of_notebook", "find_notebook"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``labkit check``."""
    parser.add_argument(
        "notebook",
        type=Path,
        help="a lab notebook, e.g. 00_orientation.ipynb (looked for here and in labs/), or a "
        "lab number such as 00",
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


def find_notebook(arg: Path, cwd: Path | None = None) -> Path | None:
    """Find the notebook a student means, from wherever they type the command.

    ``arg`` as given; else its file name here or in ``labs/`` (so
    ``labkit check labs/00_orientation.ipynb`` also works from inside ``labs/``, which is
    where JupyterLab's terminal opens, and ``labkit check 00_orientation.ipynb`` from the
    clone's root); a lab number (``00``) finds ``NN_*.ipynb`` there.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> _ = (d / "00_orientation.ipynb").write_text("{}")
    >>> find_notebook(Path("labs/00_orientation.ipynb"), d).name
    '00_orientation.ipynb'
    >>> find_notebook(Path("0"), d).name
    '00_orientation.ipynb'
    >>> find_notebook(Path("nothing.ipynb"), d) is None
    True
    """
    here = Path.cwd() if cwd is None else Path(cwd)
    if (here / arg).is_file():
        return here / arg
    folders = [here, here / "labs"]
    from labkit.grading.release import find_repo_root

    root = find_repo_root(here)
    if root is not None:
        folders.append(root / "labs")
    text = str(arg)
    if text.isdigit():
        pattern = f"{int(text):02d}_*.ipynb"
        for folder in folders:
            hits = sorted(p for p in folder.glob(pattern) if ".new." not in p.name)
            if hits:
                return hits[0]
        return None
    for folder in folders:
        candidate = folder / Path(text).name
        if candidate.is_file():
            return candidate
    return None


def run(args: argparse.Namespace) -> int:
    """Run ``labkit check``."""
    from labkit.exercises import get_lab

    found = find_notebook(args.notebook)
    if found is None:
        print(
            f"labkit check: no notebook {args.notebook} here ({Path.cwd()}) or in labs/; give "
            "the notebook's path, e.g. `labkit check 00_orientation.ipynb` from the labs folder",
            file=sys.stderr,
        )
        return 2
    if found.resolve() != (Path.cwd() / args.notebook).resolve():
        print(f"labkit check: checking {found}")
    args.notebook = found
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
        if not ok and e.hint and e.status != "not implemented":
            print(f"  hint: {e.hint}  (more hints: labkit.hint({e.name!r}))")
    done = [e for e in res.exercises if e.status == "passed"]
    print(
        f"{len(done)} of {len(res.exercises)} exercises pass their public cases "
        f"({sum(e.max_points for e in done):g} of {res.max_total:g} points)."
    )
    if all_ok:
        print("All public cases pass. Hidden cases will also be graded when you hand in.")
    return 0 if all_ok else 1
