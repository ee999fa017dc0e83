"""What the judge reads from a submission before running it (static, in the judge).

- :func:`python_cells` turns IPython syntax into Python and neutralises shell escapes
  (``!cmd``, ``%%bash``, ``%sx``...), counting them;
- :func:`defined_names` and :func:`closure_names` find what an exercise function refers
  to, following the notebook's own helper functions;
- :func:`banned_uses` flags references to the exercise's reference or banned functions
  (a second line of defence next to the kernel's call monitor).
"""

from __future__ import annotations

import ast
import difflib
from dataclasses import dataclass

__all__ = [
    "PreparedCell",
    "python_cells",
    "defined_names",
    "closure_names",
    "banned_uses",
    "near_names",
    "SHELL_MAGICS",
]

SHELL_MAGICS = frozenset(
    {
        "bash",
        "sh",
        "script",
        "system",
        "sx",
        "perl",
        "ruby",
        "python2",
        "python3",
        "pypy",
        "zsh",
        "csh",
        "ksh",
    }
)


@dataclass(frozen=True)
class PreparedCell:
    """One code cell as sent to the kernel."""

    index: int
    source: str
    python: str | None
    shell_removed: int


class _Neutralise(ast.NodeTransformer):
    def __init__(self) -> None:
        self.count = 0

    def visit_Call(self, node: ast.Call) -> ast.AST:
        self.generic_visit(node)
        f = node.func
        if (
            isinstance(f, ast.Attribute)
            and isinstance(f.value, ast.Call)
            and isinstance(f.value.func, ast.Name)
            and f.value.func.id == "get_ipython"
        ):
            magic = (
                node.args[0].value if node.args and isinstance(node.args[0], ast.Constant) else None
            )
            if f.attr in ("system", "getoutput") or (
                f.attr in ("run_cell_magic", "run_line_magic") and magic in SHELL_MAGICS
            ):
                self.count += 1
                return ast.copy_location(ast.Constant(value=None), node)
        return node


def _transform(source: str) -> str:
    from IPython.core.inputtransformer2 import TransformerManager

    return TransformerManager().transform_cell(source)


def python_cells(sources: list[str]) -> list[PreparedCell]:
    """Prepare code cells: Python text (``None`` if unparsable) and shell escapes removed."""
    out = []
    for i, src in enumerate(sources):
        try:
            py = _transform(src)
            tree = ast.parse(py)
        except (SyntaxError, ValueError, IndexError, TypeError):
            out.append(PreparedCell(i, src, None, 0))
            continue
        tr = _Neutralise()
        new_tree = tr.visit(tree)
        if tr.count:
            ast.fix_missing_locations(new_tree)
            py = ast.unparse(new_tree)
            out.append(PreparedCell(i, py, py, tr.count))
        else:
            out.append(PreparedCell(i, src, py, 0))
    return out


def defined_names(cells: list[PreparedCell]) -> dict[str, list[ast.AST]]:
    """Top-level functions, classes and assignments of the notebook, by name (all definitions)."""
    defs: dict[str, list[ast.AST]] = {}
    for c in cells:
        if c.python is None:
            continue
        for node in ast.parse(c.python).body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                defs.setdefault(node.name, []).append(node)
            elif isinstance(node, (ast.Assign, ast.AnnAssign)):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                for t in targets:
                    for n in ast.walk(t):
                        if isinstance(n, ast.Name):
                            defs.setdefault(n.id, []).append(node)
    return defs


def _refs(node: ast.AST) -> set[str]:
    out: set[str] = set()
    for n in ast.walk(node):
        if isinstance(n, ast.Name):
            out.add(n.id)
        elif isinstance(n, ast.Attribute):
            out.add(n.attr)
        elif isinstance(n, ast.Constant) and isinstance(n.value, str) and n.value.isidentifier():
            out.add(n.value)
        elif isinstance(n, ast.alias):
            out.add(n.name.split(".")[-1])
            if n.asname:
                out.add(n.asname)
    return out


def _free_loads(node: ast.AST) -> set[str]:
    """Names a definition reads from the notebook's globals (its locals excluded).

    A function's parameters and the names it assigns are its own: a local ``z`` must not
    pull in an unrelated top-level ``z = ...`` when the scan follows helpers.
    """
    loads = {
        n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)
    }
    if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
        return loads
    bound: set[str] = set()
    declared_global: set[str] = set()
    for n in ast.walk(node):
        if isinstance(n, ast.arg):
            bound.add(n.arg)
        elif isinstance(n, ast.Name) and isinstance(n.ctx, (ast.Store, ast.Del)):
            bound.add(n.id)
        elif isinstance(n, ast.alias):
            bound.add((n.asname or n.name).split(".")[0])
        elif isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and n is not node:
            bound.add(n.name)
        elif isinstance(n, (ast.Global, ast.Nonlocal)):
            declared_global.update(n.names)
    return loads - (bound - declared_global)


def closure_names(defs: dict[str, list[ast.AST]], name: str) -> set[str]:
    """Return names used by ``name``'s definitions and, transitively, by notebook helpers."""
    seen: set[str] = set()
    refs: set[str] = set()
    todo = [name]
    while todo:
        n = todo.pop()
        if n in seen:
            continue
        seen.add(n)
        for node in defs.get(n, []):
            r = _refs(node)
            refs |= r
            todo.extend(x for x in _free_loads(node) if x in defs and x not in seen)
    return refs - {name}


def banned_tokens(dotted: str) -> str:
    """Return the name a notebook would write for a banned dotted name: its first qualname part."""
    return dotted.rsplit(".", 1)[-1] if "." in dotted else dotted


def banned_uses(refs: set[str], tokens: dict[str, str]) -> list[str]:
    """Return banned dotted names (``tokens``: token -> dotted) whose token is in ``refs``."""
    return sorted({dotted for tok, dotted in tokens.items() if tok in refs})


def near_names(defs: dict[str, list[ast.AST]], name: str) -> list[str]:
    """Return defined function names close to ``name`` (a renamed exercise function)."""
    funcs = [
        k
        for k, v in defs.items()
        if any(isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) for n in v)
    ]
    return difflib.get_close_matches(name, funcs, n=2, cutoff=0.6)
