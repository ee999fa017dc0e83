"""Master notebooks -> student notebooks (``labkit release``).

A master ``instructor/source/NN_name.py`` (a jupytext percent file: diffable, linted, and
opened as a notebook in JupyterLab; an ``NN_name.ipynb`` master works too) holds the
solutions between
``### BEGIN SOLUTION`` and ``### END SOLUTION`` lines. The release replaces each such
region by a stub that raises ``NotImplementedError`` pointing at ``labkit.hint``
(keeping the indentation), drops cells tagged ``instructor-only``, strips outputs and
execution counts, normalises metadata and cell ids, and writes JSON with sorted keys, so
the same master always gives the same bytes (CI checks that ``labs/`` is up to date).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import nbformat

__all__ = [
    "BEGIN",
    "END",
    "INSTRUCTOR_TAG",
    "ReleaseError",
    "strip_solutions",
    "release_notebook",
    "read_master",
    "master_notebook_bytes",
    "release_bytes",
    "find_repo_root",
    "find_masters",
    "release_all",
    "write_bundle",
    "add_arguments",
    "run",
]

BEGIN = "### BEGIN SOLUTION"
END = "### END SOLUTION"
INSTRUCTOR_TAG = "instructor-only"
_KEEP_CELL_METADATA = ("tags", "editable", "deletable", "jupyter")
_MASTER_RE = re.compile(r"^(\d\d)_[A-Za-z0-9_]+\.(py|ipynb)$")
_DATASET_RE = re.compile(r"dataset_path\(\s*['\"]([A-Za-z0-9_.-]+)['\"]")


class ReleaseError(ValueError):
    """A master notebook that cannot be released (bad markers, missing exercises)."""


def _stub_line(indent: str, name: str | None, markdown: bool) -> str:
    if markdown:
        return f"{indent}_Write your answer here._"
    where = f"labkit.hint({name!r})" if name else "labkit.hint(...) with the exercise name"
    msg = f"not implemented yet: write your code here (stuck? run {where})"
    line = f'{indent}raise NotImplementedError("{msg}")'
    if len(line) <= 100:
        return line
    # wrapped as ruff format would, so that the stub fits a cell (lines <= 100)
    return f'{indent}raise NotImplementedError(\n{indent}    "{msg}"\n{indent})'


def _enclosing_name(
    lines: list[str], begin_index: int, indent: str, region: list[str]
) -> str | None:
    """Return the enclosing function (a less indented ``def`` above), else an assigned name."""
    for line in reversed(lines[:begin_index]):
        m = re.match(r"^(\s*)(?:async\s+)?def\s+([A-Za-z_]\w*)\s*\(", line)
        if m and len(m.group(1)) < len(indent):
            return m.group(2)
    for line in region:
        m = re.match(r"^\s*([A-Za-z_]\w*)\s*(?::[^=]*)?=(?!=)", line)
        if m:
            return m.group(1)
    return None


def strip_solutions(source: str, *, markdown: bool = False, where: str = "cell") -> tuple[str, int]:
    r"""Replace every solution region of one cell by a stub.

    Parameters
    ----------
    source : str
        The cell's source.
    markdown : bool, optional
        A markdown cell: the region becomes "_Write your answer here._".
    where : str, optional
        Names the cell in error messages.

    Returns
    -------
    (str, int)
        The new source and the number of regions replaced.

    Raises
    ------
    ReleaseError
        On nested, unterminated or unopened markers.

    Examples
    --------
    >>> src = "def f(x):\n    ### BEGIN SOLUTION\n    return 2 * x\n    ### END SOLUTION\n"
    >>> print(strip_solutions(src)[0])
    def f(x):
        raise NotImplementedError("not implemented yet: ... labkit.hint('f'))")
    <BLANKLINE>
    """
    lines = source.split("\n")
    out: list[str] = []
    n = 0
    i = 0
    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if stripped.startswith(END):
            raise ReleaseError(f"{where}, line {i + 1}: '{END}' without a matching '{BEGIN}'")
        if not stripped.startswith(BEGIN):
            out.append(line)
            i += 1
            continue
        indent = line[: len(line) - len(line.lstrip())]
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith(END):
            if lines[j].strip().startswith(BEGIN):
                raise ReleaseError(
                    f"{where}, line {j + 1}: nested '{BEGIN}' (the one on line {i + 1} "
                    "is not closed yet); close each region before opening the next"
                )
            j += 1
        if j == len(lines):
            raise ReleaseError(
                f"{where}, line {i + 1}: '{BEGIN}' is never closed; add a '{END}' line"
            )
        name = _enclosing_name(lines, i, indent + " ", lines[i + 1 : j])
        out.append(_stub_line(indent, name, markdown))
        n += 1
        i = j + 1
    return "\n".join(out), n


def _source(cell: Any) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else str(src)


def release_notebook(
    master: Any,
    *,
    lab_number: str | None = None,
    where: str = "notebook",
    footer: str | None = None,
) -> Any:
    """Return the student version of a master notebook (an ``nbformat`` node; input unchanged).

    ``footer``, if given, is appended as a last Markdown cell (the link to the next lab).
    """
    cells = []
    for k, cell in enumerate(master.get("cells", [])):
        meta = dict(cell.get("metadata", {}))
        tags = [t for t in meta.get("tags", []) if t != INSTRUCTOR_TAG]
        if INSTRUCTOR_TAG in meta.get("tags", []):
            continue
        ctype = cell.get("cell_type")
        src, _n = strip_solutions(
            _source(cell), markdown=ctype == "markdown", where=f"{where}, cell {k}"
        )
        new_meta = {key: meta[key] for key in _KEEP_CELL_METADATA if key in meta}
        if tags:
            new_meta["tags"] = tags
        else:
            new_meta.pop("tags", None)
        if ctype == "code":
            new = nbformat.v4.new_code_cell(source=src, metadata=new_meta)
        elif ctype == "markdown":
            new = nbformat.v4.new_markdown_cell(source=src, metadata=new_meta)
        else:
            new = nbformat.v4.new_raw_cell(source=src, metadata=new_meta)
        cells.append(new)
    if footer:
        cells.append(nbformat.v4.new_markdown_cell(source=footer))
    prefix = f"lab{lab_number}" if lab_number else "cell"
    for i, cell in enumerate(cells):
        digest = hashlib.sha1(f"{cell.cell_type}\0{cell.source}".encode()).hexdigest()[:8]
        cell["id"] = f"{prefix}-{i:03d}-{digest}"
    nb = nbformat.v4.new_notebook(cells=cells)
    nb.nbformat, nb.nbformat_minor = 4, 5
    nb.metadata = nbformat.from_dict(
        {
            "kernelspec": {
                "display_name": "Python 3 (ipykernel)",
                "language": "python",
                "name": "python3",
            },
            "language_info": {"name": "python"},
        }
    )
    if lab_number:
        nb.metadata["labkit"] = {"lab": lab_number}
    return nb


def read_master(master_path: Path) -> Any:
    """Read a master as an ``nbformat`` notebook: a percent ``.py`` file or an ``.ipynb``.

    Examples
    --------
    >>> from labkit.grading.release import find_repo_root
    >>> root = find_repo_root()
    >>> nb = read_master(root / "instructor/source/00_orientation.py")
    >>> nb.cells[0].cell_type
    'markdown'
    """
    master_path = Path(master_path)
    try:
        if master_path.suffix == ".py":
            import jupytext

            return jupytext.read(master_path, fmt="py:percent")
        return nbformat.read(master_path, as_version=4)
    except Exception as exc:  # noqa: BLE001 - jupytext/nbformat raise several types
        raise ReleaseError(f"{master_path.name}: not a readable notebook ({exc})") from exc


def master_notebook_bytes(master_path: Path) -> bytes:
    """Return the master as ``.ipynb`` bytes (solutions kept), e.g. to grade it as a submission."""
    nb = read_master(master_path)
    nb.metadata.pop("jupytext", None)
    return (nbformat.writes(nb) + "\n").encode("utf-8")


def release_bytes(master_path: Path) -> bytes:
    """Release one master file and return the student notebook's exact bytes."""
    master_path = Path(master_path)
    m = _MASTER_RE.match(master_path.name)
    number = m.group(1) if m else None
    master = read_master(master_path)
    footer = None
    if number is not None:
        from labkit.exercises import lab_modules
        from labkit.grading.startpage import navigation_markdown

        footer = navigation_markdown(number, sorted(set(lab_modules()) | {number}))
    nb = release_notebook(master, lab_number=number, where=master_path.name, footer=footer)
    if number is not None:
        _check_exercises(master, number, master_path.name)
    nbformat.validate(nb)
    return (nbformat.writes(nb) + "\n").encode("utf-8")


def _check_exercises(master: Any, number: str, where: str) -> None:
    """Every exercise of the lab's spec must be defined and checked in the master."""
    from labkit.exercises import get_lab

    try:
        lab = get_lab(number)
    except KeyError:
        return  # a master without a spec yet: nothing to check against
    code = "\n".join(_source(c) for c in master.get("cells", []) if c.get("cell_type") == "code")
    for ex in lab.exercises:
        if ex.kind == "function" and not re.search(rf"^\s*def\s+{ex.name}\s*\(", code, re.M):
            raise ReleaseError(
                f"{where}: exercise {ex.name!r} of lab {number} has no `def {ex.name}(` cell"
            )
        if not re.search(rf"labkit\.check\(\s*['\"]{ex.name}['\"]", code):
            raise ReleaseError(
                f"{where}: exercise {ex.name!r} has no `labkit.check({ex.name!r})` cell"
            )


def find_repo_root(start: Path | None = None) -> Path | None:
    """Return the clone holding ``instructor/source`` (``start``/cwd upwards, or labkit's)."""
    here = Path(start or Path.cwd()).resolve()
    for d in (here, *here.parents):
        if (d / "instructor" / "source").is_dir():
            return d
    pkg_root = Path(__file__).resolve().parents[2]
    if (pkg_root / "instructor" / "source").is_dir():
        return pkg_root
    return None


def find_masters(source_dir: Path) -> dict[str, Path]:
    """Lab number -> master path, for every ``NN_name.py`` (or ``.ipynb``) in ``source_dir``."""
    found: dict[str, Path] = {}
    for p in sorted(Path(source_dir).glob("*")):
        if not p.is_file():
            continue
        m = _MASTER_RE.match(p.name)
        if m:
            if m.group(1) in found:
                raise ReleaseError(
                    f"two masters for lab {m.group(1)}: {found[m.group(1)].name}, {p.name}"
                )
            found[m.group(1)] = p
    return found


def _atomic_write(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        # mkstemp creates 0600; student notebooks are meant to be shared: honour the umask
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@dataclass(frozen=True)
class Released:
    """One written student notebook."""

    lab: str
    path: Path
    changed: bool


def release_all(source_dir: Path, out_dir: Path, labs: list[str] | None = None) -> list[Released]:
    """Release the masters of ``labs`` (default: all) from ``source_dir`` into ``out_dir``."""
    masters = find_masters(source_dir)
    wanted = sorted(masters) if not labs else [f"{int(n):02d}" for n in labs]
    missing = [n for n in wanted if n not in masters]
    if missing:
        raise ReleaseError(
            f"no master notebook for lab(s) {', '.join(missing)} in {source_dir} "
            f"(found: {', '.join(sorted(masters)) or 'none'})"
        )
    done = []
    for n in wanted:
        data = release_bytes(masters[n])
        target = Path(out_dir) / f"{masters[n].stem}.ipynb"
        changed = not target.is_file() or target.read_bytes() != data
        if changed:
            _atomic_write(target, data)
        done.append(Released(n, target, changed))
    from labkit.grading.startpage import START_PAGE, start_page_bytes

    index, data = Path(out_dir) / START_PAGE, start_page_bytes(sorted(masters))
    changed = not index.is_file() or index.read_bytes() != data
    if changed:
        _atomic_write(index, data)
    done.append(Released("index", index, changed))
    return done


def datasets_used(notebook_bytes: bytes) -> list[str]:
    """Names passed as string literals to ``dataset_path(...)`` in a notebook's code cells."""
    import json

    nb = json.loads(notebook_bytes.decode("utf-8"))
    code = "\n".join(
        "".join(c["source"]) if isinstance(c.get("source"), list) else str(c.get("source", ""))
        for c in nb.get("cells", [])
        if c.get("cell_type") == "code"
    )
    return sorted(set(_DATASET_RE.findall(code)))


def write_bundle(source_dir: Path, bundle_dir: Path, labs: list[str] | None = None) -> list[Path]:
    """Write what students get: ``labs/`` and the data sets they use, no instructor files."""
    bundle_dir = Path(bundle_dir)
    released = release_all(source_dir, bundle_dir / "labs", labs)
    names: set[str] = set()
    for r in released:
        names.update(datasets_used(r.path.read_bytes()))
    written = [r.path for r in released]
    if names:
        from labkit.data import dataset_path

        for name in sorted(names):
            src = dataset_path(name)
            dst = bundle_dir / "data" / name
            if dst.exists():
                shutil.rmtree(dst)
            shutil.copytree(src, dst)
            written.append(dst)
    readme = bundle_dir / "README.md"
    _atomic_write(
        readme,
        (
            b"# labkit labs\n\nInstall labkit (`pip install labkit`), then open the "
            b"notebooks in `labs/` "
            b"with JupyterLab (`jupyter lab labs/`). In each lab, write your code where a "
            b"cell raises "
            b"`NotImplementedError`, run the `labkit.check(...)` cell below it, and ask "
            b'`labkit.hint("name")` when stuck.\n'
        ),
    )
    written.append(readme)
    return written


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``labkit release``."""
    parser.add_argument(
        "--lab",
        action="append",
        metavar="NN",
        help="lab number to release (repeatable; default: every master)",
    )
    parser.add_argument(
        "--source",
        type=Path,
        default=None,
        help="folder of master notebooks (default: instructor/source of this clone)",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: the clone's labs/)"
    )
    parser.add_argument(
        "--bundle",
        type=Path,
        default=None,
        metavar="DIR",
        help="write a student bundle (labs/ + data sets used, no instructor files) to DIR",
    )
    parser.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 if the output folder differs from a fresh release",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``labkit release``."""
    root = find_repo_root()
    source = args.source or (root / "instructor" / "source" if root else None)
    if source is None or not Path(source).is_dir():
        print(
            "labkit release: no instructor/source folder found. Run it from a clone of the "
            "course repository, or pass --source DIR.",
            file=sys.stderr,
        )
        return 2
    try:
        if args.bundle is not None:
            if args.out is not None or args.check:
                print(
                    "labkit release: --bundle writes its notebooks into DIR/labs; it cannot be "
                    "combined with --out or --check (run them as two commands)",
                    file=sys.stderr,
                )
                return 2
            written = write_bundle(Path(source), args.bundle, args.lab)
            bundle = Path(args.bundle)
            nbs = [p.name for p in written if p.suffix == ".ipynb"]
            data = [p.name for p in written if p.parent == bundle / "data"]
            print(
                f"wrote student bundle {bundle}: {len(nbs)} notebook(s) in {bundle / 'labs'}, "
                f"data sets: {', '.join(data) or 'none'}, README.md; give students the whole "
                "folder (they also need labkit installed)"
            )
            return 0
        out = args.out or (Path(source).parents[1] / "labs")
        if args.check:
            masters = find_masters(Path(source))
            wanted = sorted(masters) if not args.lab else [f"{int(n):02d}" for n in args.lab]
            stale = [
                f"{masters[n].stem}.ipynb"
                for n in wanted
                if not (out / f"{masters[n].stem}.ipynb").is_file()
                or (out / f"{masters[n].stem}.ipynb").read_bytes() != release_bytes(masters[n])
            ]
            from labkit.grading.startpage import START_PAGE, start_page_bytes

            index = out / START_PAGE
            if not index.is_file() or index.read_bytes() != start_page_bytes(sorted(masters)):
                stale.append(START_PAGE)
            if stale:
                print(
                    f"out of date in {out}: {', '.join(stale)}; run `labkit release`",
                    file=sys.stderr,
                )
                return 1
            print(f"{out} is up to date")
            return 0
        for r in release_all(Path(source), out, args.lab):
            what = "start page" if r.lab == "index" else f"lab {r.lab}"
            print(f"{what}: {r.path} ({'written' if r.changed else 'unchanged'})")
    except ReleaseError as exc:
        print(f"labkit release: {exc}", file=sys.stderr)
        return 1
    return 0
