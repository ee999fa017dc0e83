"""``labkit lab``: open the labs in JupyterLab.

- In a clone (``labs/`` next to the package), JupyterLab opens on ``labs/`` itself.
- From an installed wheel (or with ``--dir``), the student notebooks and the data sets
  are first copied into a folder of your own (default ``./labkit-labs``). Your work is
  never overwritten: a notebook you changed is kept, and a newer shipped version of it is
  written next to it as ``NAME.new.ipynb``; a notebook you have not touched is updated.
  ``.labkit-labs.json`` in that folder records what was copied.

Then it runs ``python -m jupyterlab`` there (``--no-browser`` and ``--port`` are passed
on). ``--no-launch`` prepares the folder and prints the command without running it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "add_arguments",
    "run",
    "shipped_labs_dir",
    "prepare_folder",
    "PrepareReport",
    "jupyter_command",
]

_PACKAGE_DIR = Path(__file__).resolve().parent
_MANIFEST = ".labkit-labs.json"


def _clone_root() -> Path | None:
    root = _PACKAGE_DIR.parent
    if (root / "labs").is_dir() and (root / "pyproject.toml").is_file():
        return root
    return None


def shipped_labs_dir() -> Path:
    """Return the folder holding the student notebooks that came with this labkit.

    ``labs/`` in a clone, ``labkit/_labs`` in an installed wheel.

    Raises
    ------
    FileNotFoundError
        If neither exists (a broken install); the message says how to fix it.
    """
    root = _clone_root()
    if root is not None:
        return root / "labs"
    installed = _PACKAGE_DIR / "_labs"
    if installed.is_dir() and any(installed.glob("*.ipynb")):
        return installed
    raise FileNotFoundError(
        "this labkit has no lab notebooks (neither labs/ in a clone nor labkit/_labs in the "
        "installed package); reinstall it: pip install --force-reinstall labkit"
    )


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass
class PrepareReport:
    """What :func:`prepare_folder` did, file by file (paths relative to the folder)."""

    copied: list[str] = field(default_factory=list)
    updated: list[str] = field(default_factory=list)
    kept: list[str] = field(default_factory=list)
    new_versions: list[str] = field(default_factory=list)
    unchanged: list[str] = field(default_factory=list)


def _files(src: Path, data_dirs: list[Path]) -> list[tuple[Path, str]]:
    files = [(p, p.name) for p in sorted(src.glob("*.ipynb"))]
    files += [(p, p.name) for p in sorted(src.glob("*.md"))]
    for d in data_dirs:
        for p in sorted(d.rglob("*")):
            if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".py":
                files.append((p, f"data/{d.name}/{p.relative_to(d).as_posix()}"))
    return files


def prepare_folder(target: Path, *, source: Path | None = None, data: bool = True) -> PrepareReport:
    """Copy the shipped notebooks (and data sets) into ``target`` without losing work.

    Parameters
    ----------
    target : pathlib.Path
        The student's folder; created if missing.
    source : pathlib.Path, optional
        Where the shipped notebooks are (default :func:`shipped_labs_dir`).
    data : bool, keyword-only
        Also copy the data sets into ``target/data/``.

    Returns
    -------
    PrepareReport

    Notes
    -----
    For each shipped file: missing in ``target`` -> copied; identical -> left; changed
    by the student (its hash differs from the one recorded when it was copied) -> kept,
    and if a different version has been shipped since, it is written as ``NAME.new.EXT``; not
    changed by the student but shipped anew -> updated.
    """
    from labkit.data import dataset_path, list_datasets

    src = shipped_labs_dir() if source is None else Path(source)
    target = Path(target)
    target.mkdir(parents=True, exist_ok=True)
    manifest_path = target / _MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
        recorded: dict[str, str] = dict(manifest.get("files", {}))
    except (OSError, ValueError):
        recorded = {}
    data_dirs = [dataset_path(n) for n in list_datasets()] if data else []
    report = PrepareReport()
    for path, rel in _files(src, data_dirs):
        dst = target / rel
        new_hash = _sha256(path)
        if not dst.exists():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, dst)
            recorded[rel] = new_hash
            report.copied.append(rel)
            continue
        have = _sha256(dst)
        if have == new_hash:
            recorded[rel] = new_hash
            report.unchanged.append(rel)
        elif recorded.get(rel) == have:  # the student never touched it: safe to update
            shutil.copyfile(path, dst)
            recorded[rel] = new_hash
            report.updated.append(rel)
        else:  # the student's work: keep it, offer the shipped version next to it
            report.kept.append(rel)
            if recorded.get(rel) == new_hash:
                continue  # nothing new was shipped since it was copied
            side = dst.with_name(f"{dst.stem}.new{dst.suffix}")
            if not side.exists() or _sha256(side) != new_hash:
                shutil.copyfile(path, side)
                report.new_versions.append(side.relative_to(target).as_posix())
    tmp = manifest_path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"files": recorded}, indent=1, sort_keys=True), encoding="utf-8")
    os.replace(tmp, manifest_path)
    return report


def jupyter_command(
    folder: Path, *, no_browser: bool = False, port: int | None = None
) -> list[str]:
    """Return the command that opens JupyterLab on ``folder``."""
    cmd = [sys.executable, "-m", "jupyterlab", f"--ServerApp.root_dir={folder}"]
    if no_browser:
        cmd.append("--no-browser")
    if port is not None:
        cmd.append(f"--port={port}")
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        # containers often run as root; JupyterLab refuses that without this flag
        cmd.append("--allow-root")
    return cmd


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``labkit lab``."""
    parser.add_argument(
        "--dir",
        type=Path,
        default=None,
        help="your labs folder (default: labs/ in a clone, else ./labkit-labs); "
        "the notebooks are copied there without overwriting your work",
    )
    parser.add_argument(
        "--no-browser", action="store_true", help="do not open a browser (passed to JupyterLab)"
    )
    parser.add_argument("--port", type=int, default=None, help="port for JupyterLab")
    parser.add_argument(
        "--no-launch",
        action="store_true",
        help="prepare the folder and print the command, but do not start JupyterLab",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``labkit lab``."""
    try:
        src = shipped_labs_dir()
    except FileNotFoundError as exc:
        print(f"labkit lab: {exc}", file=sys.stderr)
        return 1
    in_clone = _clone_root() is not None
    if args.dir is None and in_clone:
        folder = src
        print(f"labkit lab: opening the labs in this clone: {folder}")
    else:
        folder = (args.dir if args.dir is not None else Path.cwd() / "labkit-labs").resolve()
        try:
            rep = prepare_folder(folder, source=src)
        except OSError as exc:
            print(
                f"labkit lab: cannot prepare {folder}: {exc}; choose another folder with --dir",
                file=sys.stderr,
            )
            return 1
        print(f"labkit lab: your labs folder is {folder}")
        if rep.copied:
            print(f"  copied {len(rep.copied)} file(s)")
        if rep.updated:
            print(f"  updated {len(rep.updated)} untouched file(s) to the new version")
        for name in rep.new_versions:
            print(f"  kept your work; the new shipped version is {name}")
    cmd = jupyter_command(folder, no_browser=args.no_browser, port=args.port)
    if args.no_launch:
        print(" ".join(cmd))
        return 0
    if shutil.which(sys.executable) is None and not Path(sys.executable).exists():
        print("labkit lab: cannot find this Python to start JupyterLab", file=sys.stderr)
        return 1
    sys.stdout.flush()
    if os.name == "nt":  # no real exec on Windows: wait for JupyterLab instead
        import subprocess

        return subprocess.call(cmd)
    try:
        os.execv(cmd[0], cmd)
    except OSError as exc:
        print(
            f"labkit lab: could not start JupyterLab ({exc}); install it with "
            "pip install jupyterlab",
            file=sys.stderr,
        )
        return 1
    return 0  # pragma: no cover - execv does not return
