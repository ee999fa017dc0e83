"""What the judge reads from a submission before running it (static; in a judge worker).

- :func:`python_cells` turns IPython syntax into Python and neutralises shell escapes
  (``!cmd``, ``%%bash``, ``%sx``...), counting them;
- :func:`defined_names` and :func:`closure_names` find what an exercise function refers
  to, following the notebook's own helper functions;
- :func:`resolved_uses` resolves what each name and attribute chain in that closure refers
  to (imports, aliases, ``getattr(module, "name")``, the notebook's own definitions) and
  returns the banned dotted names it reaches: a notebook's own helper called
  ``to_homogeneous`` is the student's code, ``from labkit.geometry import to_homogeneous``
  is the library's. A deterrent next to the real defence (the references are absent from
  the sandbox and the judge refuses them while their exercise is graded).

Everything walks syntax trees iteratively (``ast.walk``), never recursively, so an honest
cell with a 5000-term sum or deeply nested brackets cannot crash the scan.
"""

from __future__ import annotations

import ast
import difflib
import importlib
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

__all__ = [
    "PreparedCell",
    "python_cells",
    "defined_names",
    "closure_names",
    "resolved_uses",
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
    """One code cell as sent to the kernel (``python`` is None if it does not parse)."""

    index: int
    source: str
    python: str | None
    shell_removed: int


def _is_shell_call(node: ast.AST) -> bool:
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    if not (
        isinstance(f, ast.Attribute)
        and isinstance(f.value, ast.Call)
        and isinstance(f.value.func, ast.Name)
        and f.value.func.id == "get_ipython"
    ):
        return False
    magic = node.args[0].value if node.args and isinstance(node.args[0], ast.Constant) else None
    return f.attr in ("system", "getoutput") or (
        f.attr in ("run_cell_magic", "run_line_magic") and magic in SHELL_MAGICS
    )


def _neutralise(py: str, tree: ast.Module) -> tuple[str, int]:
    """Replace every shell-escape call's source text by ``None`` (no unparse, no recursion)."""
    spans = []
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Call)
            and _is_shell_call(node)
            and node.end_lineno is not None
            and node.end_col_offset is not None
        ):
            spans.append((node.lineno, node.col_offset, node.end_lineno, node.end_col_offset))
    if not spans:
        return py, 0
    spans.sort()
    outer: list[tuple[int, int, int, int]] = []
    for s in spans:
        if outer and (s[0], s[1]) < (outer[-1][2], outer[-1][3]):
            continue  # inside the previous one
        outer.append(s)
    lines = py.encode("utf-8").splitlines(keepends=True)
    starts = [0]
    for ln in lines:
        starts.append(starts[-1] + len(ln))
    data = b"".join(lines)
    for l0, c0, l1, c1 in reversed(outer):  # AST offsets are UTF-8 byte offsets
        a, b = starts[l0 - 1] + c0, starts[l1 - 1] + c1
        data = data[:a] + b"None" + data[b:]
    return data.decode("utf-8"), len(outer)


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
            new, count = _neutralise(py, tree)
        except (SyntaxError, ValueError, IndexError, TypeError, RecursionError, MemoryError):
            out.append(PreparedCell(i, src, None, 0))
            continue
        out.append(PreparedCell(i, new if count else src, new, count))
    return out


def _trees(cells: list[PreparedCell]) -> list[ast.Module]:
    trees = []
    for c in cells:
        if c.python is None:
            continue
        try:
            trees.append(ast.parse(c.python))
        except (SyntaxError, ValueError, RecursionError, MemoryError):
            continue
    return trees


def defined_names(cells: list[PreparedCell]) -> dict[str, list[ast.AST]]:
    """Top-level definitions of the notebook by name, in notebook order.

    Functions, classes, assignments and imports (an import binds its alias).
    """
    defs: dict[str, list[ast.AST]] = {}
    for tree in _trees(cells):
        for node in tree.body:
            for name in _bound_names(node):
                defs.setdefault(name, []).append(node)
    return defs


def _bound_names(node: ast.AST) -> list[str]:
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return [node.name]
    if isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
        targets = node.targets if isinstance(node, ast.Assign) else [node.target]
        return [n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)]
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return [(a.asname or a.name).split(".")[0] for a in node.names if a.name != "*"]
    return []


def _free_loads(node: ast.AST) -> set[str]:
    """Names a definition reads from the notebook's globals (its locals excluded)."""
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
    """Return the notebook names ``name``'s definitions use, following helpers transitively."""
    seen: set[str] = set()
    todo = [name]
    while todo:
        n = todo.pop()
        if n in seen:
            continue
        seen.add(n)
        for node in defs.get(n, [])[-1:]:  # the last definition is the one that runs
            todo.extend(x for x in _free_loads(node) if x in defs and x not in seen)
            if isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
                todo.extend(x for x in _loads_in(node) if x in defs and x not in seen)
    return seen


def _loads_in(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}


# ------------------------------------------------------------------------- resolution


def _import_bindings(node: ast.AST) -> dict[str, str]:
    """Alias -> dotted origin for every import statement inside ``node`` (any depth)."""
    out: dict[str, str] = {}
    for n in ast.walk(node):
        if isinstance(n, ast.Import):
            for a in n.names:
                if a.asname:
                    out[a.asname] = a.name
                else:
                    out[a.name.split(".")[0]] = a.name.split(".")[0]
        elif isinstance(n, ast.ImportFrom) and n.module and not n.level:
            for a in n.names:
                if a.name != "*":
                    out[a.asname or a.name] = f"{n.module}.{a.name}"
    return out


def _chain(node: ast.AST) -> tuple[str, list[str]] | None:
    """``a.b.c`` (or ``getattr(a.b, "c")``) -> ("a", ["b", "c"]); None if not a plain chain."""
    parts: list[str] = []
    while True:
        if isinstance(node, ast.Attribute):
            parts.append(node.attr)
            node = node.value
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id == "getattr"
            and len(node.args) >= 2
            and isinstance(node.args[1], ast.Constant)
            and isinstance(node.args[1].value, str)
        ):
            parts.append(node.args[1].value)
            node = node.args[0]
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, (ast.Attribute, ast.Name))
            and (node.func.attr if isinstance(node.func, ast.Attribute) else node.func.id)
            in ("import_module", "__import__")
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            return "\0module", [*node.args[0].value.split("."), *reversed(parts)]
        elif isinstance(node, ast.Name):
            return node.id, list(reversed(parts))
        else:
            return None


class _Resolver:
    """Dotted names -> objects, importing only inside the packages the banned names live in."""

    def __init__(self, banned: Iterable[str]) -> None:
        self.roots = {b.split(".")[0] for b in banned}
        self.cache: dict[str, Any] = {}

    def obj(self, dotted: str) -> Any:
        if dotted in self.cache:
            return self.cache[dotted]
        parts = dotted.split(".")
        result: Any = None
        if parts[0] in self.roots:
            for i in range(len(parts), 0, -1):
                mod_name = ".".join(parts[:i])
                try:
                    mod = sys.modules.get(mod_name) or importlib.import_module(mod_name)
                except Exception:  # noqa: BLE001 - not a module: try a shorter prefix
                    continue
                obj: Any = mod
                try:
                    for p in parts[i:]:
                        obj = getattr(obj, p)
                except Exception:  # noqa: BLE001 - no such attribute: unresolved
                    obj = None
                result = obj
                break
        self.cache[dotted] = result
        return result


def _same(a: Any, b: Any) -> bool:
    if a is None or b is None:
        return False
    if a is b:
        return True
    fa, fb = getattr(a, "__func__", a), getattr(b, "__func__", b)
    return fa is fb


def resolved_uses(
    cells: list[PreparedCell],
    exercises: dict[str, list[str]],
    *,
    defs: dict[str, list[ast.AST]] | None = None,
) -> dict[str, list[str]]:
    """Exercise -> banned dotted names its code (with its notebook helpers) refers to.

    ``exercises`` maps each exercise name to its banned dotted names (reference first).
    """
    defs = defined_names(cells) if defs is None else defs
    stars = [
        n.module
        for tree in _trees(cells)
        for n in tree.body
        if isinstance(n, ast.ImportFrom) and n.module and any(a.name == "*" for a in n.names)
    ]
    all_banned = {b for names in exercises.values() for b in names}
    res = _Resolver(all_banned)
    banned_objs = {b: res.obj(b) for b in all_banned}
    out: dict[str, list[str]] = {}
    for ex, banned in exercises.items():
        hits: set[str] = set()
        for name in closure_names(defs, ex):
            nodes = defs.get(name, [])[-1:]
            for node in nodes:
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    continue  # an imported name counts where it is used (resolved there)
                hits |= _hits_in(node, defs, banned, banned_objs, res.obj, stars)
        out[ex] = sorted(hits)
    return out


def _hits_in(
    node: ast.AST,
    defs: dict[str, list[ast.AST]],
    banned: list[str],
    banned_objs: dict[str, Any],
    resolve: Callable[[str], Any],
    stars: list[str],
) -> set[str]:
    local_imports = _import_bindings(node)
    top_imports = {}
    for n, nodes in defs.items():
        last = nodes[-1]
        if isinstance(last, (ast.Import, ast.ImportFrom)):
            top_imports.update({k: v for k, v in _import_bindings(last).items() if k == n})
    hits: set[str] = set()
    dotted_seen: set[str] = set()
    for sub in ast.walk(node):
        if not isinstance(sub, (ast.Attribute, ast.Name, ast.Call)):
            continue
        ch = _chain(sub)
        if ch is None:
            continue
        root, rest = ch
        if root == "\0module":
            dotted_seen.add(".".join(rest))
            continue
        origin = local_imports.get(root) or top_imports.get(root)
        if origin is None:
            if root not in defs and isinstance(sub, ast.Name):
                # maybe from a ``from module import *``
                dotted_seen.update(f"{m}.{root}" for m in stars)
            continue  # a local, a notebook definition (followed separately) or a builtin
        dotted_seen.add(".".join([origin, *rest]))
    for dotted in dotted_seen:
        parts = dotted.split(".")
        prefixes = [".".join(parts[:i]) for i in range(len(parts), 0, -1)]
        for b in banned:
            if any(p == b or p.startswith(b + ".") for p in prefixes):
                hits.add(b)
                continue
            bo = banned_objs.get(b)
            if bo is None or isinstance(bo, type(sys)):
                continue
            if any(_same(resolve(p), bo) for p in prefixes if p.split(".")[0] in {b.split(".")[0]}):
                hits.add(b)
    return hits


def near_names(defs: dict[str, list[ast.AST]], name: str) -> list[str]:
    """Return defined function names close to ``name`` (a renamed exercise function)."""
    funcs = [
        k
        for k, v in defs.items()
        if any(isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) for n in v)
    ]
    return difflib.get_close_matches(name, funcs, n=2, cutoff=0.6)
