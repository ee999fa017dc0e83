"""``labkit gradescope --lab NN --out autograder.zip``: a Gradescope autograder bundle.

The zip holds ``setup.sh`` (installs Python and labkit, from a bundled wheel when one was
built) and ``run_autograder`` (grades ``/autograder/submission``'s notebook into
``/autograder/results/results.json`` with the same judge as ``labkit grade``). Gradescope
containers often forbid user namespaces; ``run_autograder`` then grades without the
sandbox (the container is per submission) and says so in the results. For local tests the
root folder and the Python can be changed with ``LABKIT_GRADESCOPE_ROOT`` and
``LABKIT_PYTHON``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import secrets
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

__all__ = ["add_arguments", "run", "write_bundle", "grade_one"]

_SETUP = """#!/usr/bin/env bash
# Gradescope runs this once when the autograder image is built.
set -euo pipefail
if [ "${LABKIT_SETUP_SKIP_INSTALL:-0}" = "1" ]; then exit 0; fi
apt-get update -q && apt-get install -y -q python3 python3-pip python3-venv util-linux
python3 -m venv /opt/labkit-venv
WHEEL=$(ls /autograder/source/wheels/labkit-*.whl 2>/dev/null | head -n 1 || true)
if [ -n "$WHEEL" ]; then
  /opt/labkit-venv/bin/pip install -q "$WHEEL"
else
  /opt/labkit-venv/bin/pip install -q "labkit=={version}"
fi
"""

_RUN = """#!/usr/bin/env bash
# Gradescope runs this for every submission.
set -uo pipefail
ROOT="${{LABKIT_GRADESCOPE_ROOT:-/autograder}}"
PY="${{LABKIT_PYTHON:-/opt/labkit-venv/bin/python}}"
mkdir -p "$ROOT/results"
exec "$PY" -m labkit.grading.gradescope --run --lab {lab} --root "$ROOT"
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``labkit gradescope``."""
    parser.add_argument("--lab", required=True, metavar="NN", help="lab number")
    parser.add_argument("--out", type=Path, default=Path("autograder.zip"), help="zip to write")
    parser.add_argument(
        "--no-wheel",
        action="store_true",
        help="do not bundle a labkit wheel (setup.sh then installs labkit from PyPI)",
    )
    parser.add_argument("--run", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--root", type=Path, default=Path("/autograder"), help=argparse.SUPPRESS)


class WheelBuildError(RuntimeError):
    """``pip wheel`` could not build labkit from the clone (the message says how to fix it)."""


def _build_wheel(dest: Path) -> Path | None:
    """Build a labkit wheel from this clone into ``dest``; None when not run from a clone."""
    from labkit.grading.release import find_repo_root

    root = find_repo_root()
    if root is None or not (root / "pyproject.toml").is_file():
        return None
    # first offline, with this environment's setuptools; then in an isolated build
    # environment (pip fetches setuptools and wheel from the package index)
    failures = []
    for isolation in (["--no-build-isolation"], []):
        cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-q"]
        res = subprocess.run([*cmd, "-w", str(dest), str(root)], capture_output=True, text=True)
        wheels = sorted(dest.glob("labkit-*.whl"))
        if res.returncode == 0 and wheels:
            return wheels[0]
        failures.append(_pip_error(res.stdout + res.stderr, res.returncode))
    raise WheelBuildError(
        f"could not build a labkit wheel from {root} with pip ({'; then: '.join(failures)}). "
        f"Fix: `{sys.executable} -m pip install wheel 'setuptools>=68'` and run again, or pass "
        "--no-wheel to let setup.sh install labkit from PyPI instead"
    )


def _pip_error(output: str, returncode: int) -> str:
    """Return the most telling line of a failed ``pip wheel``."""
    lines = [ln.strip() for ln in output.splitlines()]
    errors = [
        ln
        for ln in lines
        if ln.startswith("error:") and "subprocess-exited" not in ln and "-failed" not in ln
    ] or [ln for ln in lines if ln.startswith("ERROR:")]
    return errors[0] if errors else f"pip exited with status {returncode}"


def write_bundle(lab_number: str, out: Path, *, wheel: bool = True) -> Path:
    """Write the autograder zip for one lab."""
    from labkit import __version__
    from labkit.exercises import get_lab
    from labkit.grading.feedback import atomic_write

    lab = get_lab(lab_number)
    out = Path(out)
    with tempfile.TemporaryDirectory(prefix="labkit-gs-") as tmp:
        whl = _build_wheel(Path(tmp)) if wheel else None
        zpath = Path(tmp) / "autograder.zip"
        with zipfile.ZipFile(zpath, "w", zipfile.ZIP_DEFLATED) as z:
            for name, text in (
                ("setup.sh", _SETUP.replace("{version}", __version__)),
                ("run_autograder", _RUN.format(lab=lab.number)),
            ):
                info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
                info.external_attr = 0o755 << 16
                z.writestr(info, text)
            z.writestr(
                zipfile.ZipInfo("labkit-lab.json", date_time=(2020, 1, 1, 0, 0, 0)),
                json.dumps({"lab": lab.number, "title": lab.title, "labkit": __version__}) + "\n",
            )
            if whl is not None:
                z.write(whl, f"wheels/{whl.name}")
        atomic_write(out, zpath.read_bytes())
    return out


def _subreaper() -> None:
    """Make this process the reaper of every orphan it leaves, so none can escape it."""
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0)  # PR_SET_CHILD_SUBREAPER
    except (OSError, AttributeError):
        pass


def _kill_leftovers() -> int:
    """Kill every process this one still has below it; return how many there were."""
    import os
    import signal
    import time

    from labkit.grading.kernel import process_tree

    found = 0
    for _ in range(50):
        tree = process_tree(os.getpid())
        if not tree:
            break
        found = max(found, len(tree))
        for pid in tree:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        while True:
            try:
                done, _ = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if done == 0:
                break
        time.sleep(0.05)
    return found


def grade_one(lab_number: str, root: Path) -> dict:
    """Grade the notebook in ``root/submission`` into ``root/results/results.json``.

    With the sandbox when the container allows it; otherwise (or with
    ``LABKIT_SANDBOX=off``, for local tests) without it, but the kernel still runs in its
    own session under a child subreaper, as an unprivileged user where possible, every
    process it leaves is killed before the results are written, the results are written
    last and atomically, and they say that grading was not sandboxed.
    """
    import os

    from labkit.exercises import get_lab
    from labkit.grading.feedback import atomic_write, gradescope_json
    from labkit.grading.judge import Options, grade_batch, make_plan
    from labkit.grading.sandbox import probe
    from labkit.grading.submissions import notebooks_in

    _subreaper()
    lab = get_lab(lab_number)
    sub = root / "submission"
    nbs = notebooks_in(sub) if sub.is_dir() and not sub.is_symlink() else []
    preferred = [p for p in nbs if p.name.startswith(f"{lab.number}_")]
    path: Path | None = (preferred or nbs)[0] if (preferred or nbs) else None
    status = probe()
    secure = status.ok and os.environ.get("LABKIT_SANDBOX", "").lower() != "off"
    seed = secrets.randbelow(2**31)
    plan = make_plan(lab, seed)
    items = [("submission", path)]
    try:
        (res,) = asyncio.run(grade_batch(items, plan, Options(secure=secure), workers=1, root=sub))
    finally:
        leftovers = _kill_leftovers()
    if not secure:
        why = status.reason if not status.ok else "switched off with LABKIT_SANDBOX=off"
        res.notes.append(f"graded WITHOUT the sandbox ({why[:200]})")
    if leftovers:
        res.notes.append(f"{leftovers} process(es) left behind by the notebook were killed")
    res.notes.append(f"hidden-case seed {res.seed}")
    if path is None:
        found = ", ".join(sorted(p.name for p in sub.iterdir())[:20]) if sub.is_dir() else "nothing"
        from labkit.grading.text import code

        res.notes.append(f"no .ipynb notebook found in the submission (found: {code(found, 200)})")
    out = gradescope_json(res)
    atomic_write(root / "results" / "results.json", json.dumps(out, indent=1) + "\n")
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``labkit gradescope``."""
    if args.run:
        grade_one(args.lab, args.root)
        return 0
    from labkit import __version__
    from labkit.exercises import get_lab

    try:
        lab = get_lab(args.lab)
        path = write_bundle(args.lab, args.out, wheel=not args.no_wheel)
    except KeyError as exc:
        print(f"labkit gradescope: {exc.args[0]}", file=sys.stderr)
        return 2
    except WheelBuildError as exc:
        print(f"labkit gradescope: {exc}", file=sys.stderr)
        return 1
    with zipfile.ZipFile(path) as z:
        wheels = [n for n in z.namelist() if n.startswith("wheels/")]
    how = (
        f"setup.sh installs the bundled {wheels[0].removeprefix('wheels/')}"
        if wheels
        else f"no wheel bundled: setup.sh runs `pip install labkit=={__version__}` from PyPI"
    )
    print(
        f"wrote {path}: upload it as the autograder of the Gradescope assignment for lab "
        f"{lab.number} ({how})"
    )
    return 0


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python -m labkit.grading.gradescope")
    add_arguments(parser)
    raise SystemExit(run(parser.parse_args()))
