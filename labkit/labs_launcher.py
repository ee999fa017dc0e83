"""``labkit lab``: open the labs in JupyterLab.

- In a clone (``labs/`` next to the package), JupyterLab opens on ``labs/`` itself.
- From an installed wheel (or with ``--dir``), the student notebooks and the data sets
  are first copied into a folder of your own (default ``./labkit-labs``). Your work is
  never overwritten: a notebook you changed is kept, and a newer shipped version of it is
  written next to it as ``NAME.new.ipynb``; a notebook you have not touched is updated.
  ``.labkit-labs.json`` in that folder records what was copied.

Then it runs ``python -m jupyterlab`` there (``--no-browser`` and ``--port`` are passed
on), after printing the address to open, first and plainly: it picks the port and the
token itself, so the URL is known before Jupyter starts, and Jupyter's own log is kept to
warnings. JupyterLab opens on the start page (``index.ipynb``: the labs, what each teaches,
how checking and hints work). The venv's ``bin/`` goes first on the ``PATH`` of JupyterLab
and of its terminals (a non-login shell, which keeps that ``PATH``), so ``labkit check ...``
works in JupyterLab's terminal even when the venv was never activated. ``--no-launch``
prepares the folder and prints the command without running it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import secrets
import shutil
import socket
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
    "launch_env",
    "lab_url",
    "START_PAGE",
]

_PACKAGE_DIR = Path(__file__).resolve().parent
_MANIFEST = ".labkit-labs.json"
#: The labs' start page (``labkit.grading.startpage.START_PAGE``; named here so that
#: ``labkit lab`` imports neither NumPy nor nbformat before JupyterLab starts).
START_PAGE = "index.ipynb"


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


def _free_port(start: int = 8888, tries: int = 50) -> int:
    """Return the first free port from ``start`` on (as Jupyter's own port retries)."""
    for port in range(start, start + tries):
        with socket.socket() as sock:
            try:
                sock.bind(("127.0.0.1", port))
            except OSError:
                continue
            return port
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def lab_url(port: int, token: str, page: str | None = None) -> str:
    """Return the address a student opens: JupyterLab on ``page`` (the start page), with the token.

    Examples
    --------
    >>> lab_url(8888, "abc", "index.ipynb")
    'http://localhost:8888/lab/tree/index.ipynb?token=abc'
    """
    path = f"/lab/tree/{page}" if page else "/lab"
    return f"http://localhost:{port}{path}?token={token}"


def jupyter_command(
    folder: Path,
    *,
    no_browser: bool = False,
    port: int | None = None,
    token: str | None = None,
    start_page: str | None = None,
) -> list[str]:
    """Return the command that opens JupyterLab on ``folder``.

    With ``token`` the server uses it (so the URL can be printed before it starts); with
    ``start_page`` JupyterLab opens that file; Jupyter's log is kept to warnings, and its
    terminals run a non-login shell, which keeps the ``PATH`` of :func:`launch_env`.
    """
    cmd = [sys.executable, "-m", "jupyterlab", f"--ServerApp.root_dir={folder}"]
    if no_browser:
        cmd.append("--no-browser")
    if port is not None:
        cmd.append(f"--port={port}")
    if token is not None:
        cmd.append(f"--IdentityProvider.token={token}")
    if start_page:
        cmd.append(f"--LabApp.default_url=/lab/tree/{start_page}")
    cmd.append("--ServerApp.log_level=WARN")
    if os.name != "nt":
        # a login shell (Jupyter's default when not started from a terminal) re-reads
        # /etc/profile, which resets PATH and loses the venv
        shell = os.environ.get("SHELL") or shutil.which("bash") or "/bin/sh"
        cmd.append(f"--ServerApp.terminado_settings=shell_command={shell}")
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        # containers often run as root; JupyterLab refuses that without this flag
        cmd.append("--allow-root")
    return cmd


def launch_env(environ: dict[str, str] | None = None) -> dict[str, str]:
    """Return the environment for JupyterLab: this Python's ``bin/`` first on ``PATH``.

    So the kernels, and the terminals JupyterLab opens, find ``labkit`` and ``python`` of
    this install even if its venv was never activated.

    Examples
    --------
    >>> env = launch_env({"PATH": "/usr/bin"})
    >>> env["PATH"].split(os.pathsep)[0] == os.path.dirname(sys.executable)
    True
    """
    env = dict(os.environ if environ is None else environ)
    bin_dir = os.path.dirname(sys.executable)
    parts = [p for p in env.get("PATH", "").split(os.pathsep) if p and p != bin_dir]
    env["PATH"] = os.pathsep.join([bin_dir, *parts])
    prefix = os.path.dirname(bin_dir)
    if sys.prefix != sys.base_prefix:  # a venv: say so, as `activate` would
        env["VIRTUAL_ENV"] = prefix
    return env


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
    port = args.port if args.port is not None else _free_port()
    token = os.environ.get("JUPYTER_TOKEN") or secrets.token_hex(24)
    page = START_PAGE if (folder / START_PAGE).is_file() else None
    cmd = jupyter_command(
        folder, no_browser=args.no_browser, port=port, token=token, start_page=page
    )
    if args.no_launch:
        print(" ".join(cmd))
        return 0
    if shutil.which(sys.executable) is None and not Path(sys.executable).exists():
        print("labkit lab: cannot find this Python to start JupyterLab", file=sys.stderr)
        return 1
    url = lab_url(port, token, page)
    print(
        "\nJupyterLab is starting. Open this address in your browser"
        + (" (it opens by itself):" if not args.no_browser else ":")
        + f"\n\n    {url}\n\n"
        "Stop it with Ctrl+C in this window. In JupyterLab, File > New > Terminal opens a "
        "terminal in the labs folder, where `labkit check 00_orientation.ipynb` checks a lab.\n"
        "(Jupyter's own messages follow, warnings only.)\n"
    )
    sys.stdout.flush()
    env = launch_env()
    if os.name == "nt":  # no real exec on Windows: wait for JupyterLab instead
        import subprocess

        return subprocess.call(cmd, env=env)
    try:
        os.execve(cmd[0], cmd, env)
    except OSError as exc:
        print(
            f"labkit lab: could not start JupyterLab ({exc}); install it with "
            "pip install jupyterlab",
            file=sys.stderr,
        )
        return 1
    return 0  # pragma: no cover - execve does not return
