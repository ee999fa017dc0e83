"""The ``labkit`` command.

Each subcommand lives with the code it drives and registers itself here by name in
:data:`SUBCOMMANDS` as ``"name": "module:function"``; the module must define
``add_arguments(parser)`` and the function ``run(args) -> int``. A module may name
sub-subcommands in its own ``SUBCOMMANDS`` dict (``labkit grade merge``), dispatched the
same way when the second word matches one. Modules are imported
only when their subcommand runs, so ``labkit --help`` is instant.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "SUBCOMMANDS"]

#: name -> (module, one-line help). The module provides ``add_arguments(parser)`` and
#: ``run(args) -> int``. Listed by :data:`GROUPS` in ``labkit --help``.
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "lab": ("labkit.labs_launcher", "open the labs in JupyterLab, on their start page"),
    "check": (
        "labkit.grading.cli_check",
        "run a notebook's public checks in a fresh kernel, as the grader does",
    ),
    "doctor": ("labkit.doctor", "check this machine: versions, Jupyter kernel, serial ports"),
    "release": ("labkit.grading.release", "write student notebooks from the instructor masters"),
    "new-lab": ("labkit.newlab", "scaffold a new lab: master, spec package and tests"),
    "grade": ("labkit.grading.cli_grade", "grade a folder of submissions securely"),
    "gradescope": ("labkit.grading.gradescope", "write a Gradescope autograder bundle"),
    "capture": (
        "labkit.capture.cli",
        "capture frames from a camera with coaching, or a galvo scan",
    ),
    "calibrate": ("labkit.calibtool.cli", "calibrate a camera from a folder of board images"),
}

#: Who each subcommand is for, in the order ``labkit --help`` lists them; a subcommand
#: missing here is listed under "Other".
GROUPS: dict[str, tuple[str, ...]] = {
    "For students": ("lab", "check", "doctor"),
    "For instructors": ("release", "new-lab", "grade", "gradescope"),
    "With a camera or a galvo scanner": ("capture", "calibrate"),
}


def _grouped_help() -> str:
    width = max(len(n) for n in SUBCOMMANDS) + 2
    placed = {n for names in GROUPS.values() for n in names}
    groups = dict(GROUPS)
    other = tuple(n for n in SUBCOMMANDS if n not in placed)
    if other:
        groups["Other"] = other
    parts = []
    for title, names in groups.items():
        rows = [f"  {n:<{width}}{SUBCOMMANDS[n][1]}" for n in names if n in SUBCOMMANDS]
        if rows:
            parts.append(f"{title}:\n" + "\n".join(rows))
    return "\n\n".join(parts)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser; subcommand options are added lazily."""
    parser = argparse.ArgumentParser(
        prog="labkit",
        usage="labkit COMMAND [options]",
        description="labkit: a Jupyter teaching lab kit for camera calibration.\n\n"
        "New here? Start with `labkit lab`: it opens the labs in JupyterLab, on a start\n"
        "page that says what each lab teaches and how checking and hints work.",
        epilog=_grouped_help() + "\n\nRun `labkit COMMAND --help` for the options of a command.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    from labkit import __version__

    parser.add_argument("--version", action="version", version=f"labkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", help=argparse.SUPPRESS)
    for name, (_module, help_text) in SUBCOMMANDS.items():
        sub.add_parser(name, help=help_text, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``labkit`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or argv[0] not in SUBCOMMANDS:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 0
    name = argv[0]
    module_name, help_text = SUBCOMMANDS[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name:
            print(f"labkit {name}: not available in this version of labkit", file=sys.stderr)
            return 2
        raise
    nested: dict[str, tuple[str, str]] = getattr(module, "SUBCOMMANDS", {})
    if len(argv) > 1 and argv[1] in nested:  # e.g. `labkit grade merge ...`
        module_name, help_text = nested[argv[1]]
        module = importlib.import_module(module_name)
        name, argv = f"{name} {argv[1]}", argv[1:]
    sub = argparse.ArgumentParser(prog=f"labkit {name}", description=help_text)
    module.add_arguments(sub)
    args = sub.parse_args(argv[1:])
    return int(module.run(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
