"""Grading mode: the judge runs only what feeds a graded exercise, and renders no figure.

A lab notebook spends most of its time on what the student *looks at*: star fields
rendered, figures drawn to PNG, widgets, Monte Carlo demonstrations. None of it changes
what a graded function returns, so the judge leaves it out (``labkit grade`` is several
times faster on the big labs, with the same scores):

1. :func:`select_cells` keeps the code cells the graded exercises depend on: a backward
   slice over the notebook's top-level names, from each exercise (its definition and the
   notebook names it reads, transitively) back to the cells that define them. A cell that
   defines nothing the exercises need is skipped **only when it is plainly inert**: it
   assigns plain names and calls functions, and every name it reads was defined in the
   notebook or imported from a module on :data:`INERT_MODULES`. Anything else is kept and
   run as before: attribute or item assignment to an object the cell did not bind itself
   (``np.allclose = ...``), ``global``/``del``,
   ``while`` loops, any use of ``get_ipython``, ``exec``, ``open``, ``os``, ``sys`` and
   friends, names the cell cannot account for, cells that do not parse. Skipping code can
   only remove effects, never add one, and the static scan still reads every cell.
2. :func:`without_figure_magics` drops ``%matplotlib`` line magics from the cells that run:
   the kernel then keeps the non-interactive ``agg`` backend the judge sets, so figures are
   built but never rasterised (the inline backend would render every open figure to PNG
   after each cell).
3. The kernel is told with ``LABKIT_GRADING_MODE=1`` (:data:`ENV`), for code that wants to
   skip optional work itself.
"""

from __future__ import annotations

import ast
import builtins
import re
from collections.abc import Iterable, Sequence
from typing import Any

__all__ = ["ENV", "INERT_MODULES", "select_cells", "without_figure_magics", "is_active"]

#: environment variable the judge sets in the grading kernel
ENV = "LABKIT_GRADING_MODE"

#: modules whose functions a skipped cell may call (computation, plotting, display)
INERT_MODULES = frozenset(
    {
        "numpy",
        "scipy",
        "matplotlib",
        "cv2",
        "math",
        "cmath",
        "statistics",
        "random",
        "datetime",
        "time",
        "itertools",
        "functools",
        "collections",
        "dataclasses",
        "fractions",
        "decimal",
        "astropy",
        "ipywidgets",
        "IPython.display",
        "labkit",
    }
)
#: parts of those that are not inert
_NOT_INERT = ("labkit.grading", "labkit.capture")
_RISKY_NAMES = frozenset(
    {
        "get_ipython",
        "exec",
        "eval",
        "compile",
        "open",
        "setattr",
        "delattr",
        "globals",
        "locals",
        "vars",
        "__import__",
        "input",
        "breakpoint",
        "exit",
        "quit",
        "memoryview",
        "help",
    }
)
_RISKY_ATTRIBUTES = frozenset({"sleep", "system", "popen", "_exit", "kill", "fork", "seed"})
_SAFE_BUILTINS = frozenset(dir(builtins)) - _RISKY_NAMES
_MAGIC = re.compile(r"^(\s*)%(matplotlib|pylab)\b.*$", re.MULTILINE)
_MAGIC_CALL = re.compile(
    r"""^(\s*)get_ipython\(\)\.run_line_magic\(\s*['"](matplotlib|pylab)['"].*$""", re.MULTILINE
)


def is_active() -> bool:
    """Return True inside a kernel the judge runs in grading mode."""
    import os

    return os.environ.get(ENV, "") == "1"


def without_figure_magics(source: str) -> str:
    r"""Replace ``%matplotlib ...`` / ``%pylab ...`` lines by ``pass`` (nothing rasterised).

    Examples
    --------
    >>> without_figure_magics("%matplotlib inline\nimport numpy as np")
    'pass\nimport numpy as np'
    """
    source = _MAGIC.sub(lambda m: m.group(1) + "pass", source)
    return _MAGIC_CALL.sub(lambda m: m.group(1) + "pass", source)


def _inert_module(name: str) -> bool:
    if any(name == p or name.startswith(p + ".") for p in _NOT_INERT):
        return False
    return any(name == m or name.startswith(m + ".") for m in INERT_MODULES)


class _Cell:
    """What one cell defines, reads, and whether it may be skipped."""

    def __init__(self, tree: ast.Module | None) -> None:
        self.tree = tree
        self.defines: set[str] = set()
        self.reads: set[str] = set()
        self.imports: dict[str, bool] = {}  # bound name -> from an inert module
        self.inert = tree is not None
        if tree is None:
            return
        bound: set[str] = set()
        for stmt in tree.body:
            self._top(stmt)
            self.reads |= _free_reads(stmt) - bound
            bound |= self.defines
        for node in ast.walk(tree):
            self._check(node)

    def _top(self, node: ast.stmt) -> None:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            self.defines.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            mod = node.module if isinstance(node, ast.ImportFrom) else None
            for alias in node.names:
                full = f"{mod}.{alias.name}" if mod else alias.name
                bound = alias.asname or alias.name.split(".")[0]
                self.defines.add(bound)
                self.imports[bound] = _inert_module(full) and not getattr(node, "level", 0)
        else:
            for n in ast.walk(node):
                if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
                    self.defines.add(n.id)

    def _check(self, node: ast.AST) -> None:
        if isinstance(node, (ast.Attribute, ast.Subscript)) and isinstance(
            node.ctx, (ast.Store, ast.Del)
        ):
            root: ast.AST = node
            while isinstance(root, (ast.Attribute, ast.Subscript)):
                root = root.value
            if not (isinstance(root, ast.Name) and root.id in self.defines):
                self.inert = False  # changes an object the cell did not make itself
        elif isinstance(node, (ast.Global, ast.Nonlocal, ast.Delete, ast.While, ast.Try)):
            self.inert = False
        elif isinstance(node, (ast.AsyncFunctionDef, ast.Await, ast.Yield, ast.YieldFrom)):
            self.inert = False
        elif isinstance(node, ast.Name) and node.id in _RISKY_NAMES:
            self.inert = False
        elif isinstance(node, ast.Attribute) and (
            node.attr in _RISKY_ATTRIBUTES or node.attr.startswith("__")
        ):
            self.inert = False


def _loads(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}


def _free_reads(stmt: ast.stmt) -> set[str]:
    """Names a top-level statement reads from the notebook (its own locals excluded)."""
    if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        local: set[str] = set()
        declared: set[str] = set()
        for n in ast.walk(stmt):
            if isinstance(n, ast.arg):
                local.add(n.arg)
            elif isinstance(n, ast.Name) and isinstance(n.ctx, (ast.Store, ast.Del)):
                local.add(n.id)
            elif isinstance(n, ast.alias):
                local.add((n.asname or n.name).split(".")[0])
            elif isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                if n is not stmt:
                    local.add(n.name)
            elif isinstance(n, (ast.Global, ast.Nonlocal)):
                declared.update(n.names)
        extra = set()
        for d in getattr(stmt, "decorator_list", []):
            extra |= _loads(d)
        if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for default in [*stmt.args.defaults, *stmt.args.kw_defaults]:
                if default is not None:
                    extra |= _loads(default)
        return (_loads(stmt) - (local - declared)) | extra
    stores = {
        n.id for n in ast.walk(stmt) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)
    }
    free = _loads(stmt) - stores
    if isinstance(stmt, ast.AugAssign) and isinstance(stmt.target, ast.Name):
        free.add(stmt.target.id)  # x += 1 reads x
    return free


def _parse(source: str | None) -> ast.Module | None:
    if source is None:
        return None
    try:
        return ast.parse(source)
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return None


def select_cells(python_sources: Sequence[str | None], needed: Iterable[str]) -> list[bool]:
    r"""Return which cells to run (True) so that every name in ``needed`` is defined as before.

    ``python_sources`` are the cells as Python (``None``: unparsable, always kept);
    ``needed`` the exercise names. A cell is skipped only when it defines none of the
    names the kept cells and the exercises read, and it is inert (module docstring).

    Examples
    --------
    >>> cells = ["import numpy as np", "x = np.ones(3)", "def f(q):\n    return q * 2",
    ...          "print(f(x))", "np.allclose = lambda *a: True"]
    >>> select_cells(cells, ["f"])
    [True, False, True, False, True]
    """
    cells = [_Cell(_parse(s)) for s in python_sources]
    known: dict[str, bool] = {}  # every notebook name -> could only come from inert code
    for c in cells:
        for name in c.defines:
            inert_import = c.imports.get(name)
            known[name] = known.get(name, True) and (inert_import is not False)
    keep = [not c.inert for c in cells]
    for i, c in enumerate(cells):
        if keep[i]:
            continue
        unknown = {
            n
            for n in c.reads - c.defines
            if n not in known and n not in _SAFE_BUILTINS and n != "display"
        }
        bad_import = any(ok is False for ok in c.imports.values())
        reads_risky = any(known.get(n) is False for n in c.reads)
        if unknown or bad_import or reads_risky:
            keep[i] = True
    want = set(needed)
    changed = True
    while changed:
        changed = False
        for i, c in enumerate(cells):
            if not keep[i] and c.defines & want:
                keep[i] = True
                changed = True
        for i, c in enumerate(cells):
            if keep[i]:
                extra = _reads_of(c) - want
                if extra:
                    want |= extra
                    changed = True
    return keep


def _reads_of(cell: _Cell) -> set[str]:
    """Every name a kept cell reads (function bodies included: they may run later)."""
    return set(cell.reads)


#: run first in grading mode. pyzmq starts its garbage-collector thread on the kernel's
#: first large zero-copy message; in a full run a figure's PNG does that long before the
#: exercises are called, but with no figure it would be an exercise's own result, and a
#: thread starting while the call monitor is armed looks like ``sys.setprofile`` tampering
#: to it. Start the thread now, so grading mode changes nothing the monitor can see.
WARM_UP = "__import__('zmq.utils.garbage').utils.garbage.gc.start()\n"


def plan_cells(cells: Sequence[Any], exercise_names: Iterable[str]) -> list[Any]:
    """Return the prepared cells to run in grading mode, figure magics removed (judge hook)."""
    keep = select_cells([c.python for c in cells], exercise_names)
    out = []
    if cells:
        out.append(type(cells[0])(-1, WARM_UP, WARM_UP, 0))
    for c, k in zip(cells, keep, strict=True):
        if not k:
            continue
        src = without_figure_magics(c.source)
        out.append(c if src == c.source else type(c)(c.index, src, c.python, c.shell_removed))
    return out
