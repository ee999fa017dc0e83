"""The grading build of labkit: the lab's reference implementations are not in it.

While lab NN is graded, the sandbox sees this build in place of every copy of labkit.
It is labkit's own source with the body of each of these replaced by a call to the
judge (:mod:`labkit.grading._oracle_client`):

- every exercise's ``reference`` and every banned name inside labkit (read from the
  lab's spec at grading time, so it follows the functions wherever a refactor moves
  them); a banned class loses every method and property (construction and ``repr``
  stay, so its objects can still be made and shown);
- the private helpers (``_name``) that only those use, so the core of a reference is
  not one import away either.

Nothing of them is left to call, copy, ``exec`` or ``code.replace``: their source is
gone from the files and from the byte code. Notebook scaffolding that needs one gets
its value from the judge (which refuses it while that exercise is graded). Names that
cannot be removed (not defined in labkit's source) are listed in
:attr:`GradingBuild.kept` and stay under the in-kernel monitor only.
"""

from __future__ import annotations

import ast
import compileall
import importlib
import inspect
import shutil
import sys
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Stub", "GradingBuild", "make_build", "stub_targets"]

#: Members of a banned class that stay (making, comparing and showing its objects).
KEPT_DUNDERS = frozenset(
    {
        "__init__",
        "__post_init__",
        "__new__",
        "__repr__",
        "__str__",
        "__eq__",
        "__ne__",
        "__hash__",
        "__setattr__",
        "__delattr__",
        "__getattr__",
        "__getattribute__",
        "__getstate__",
        "__setstate__",
        "__reduce__",
        "__reduce_ex__",
        "__init_subclass__",
        "__class_getitem__",
        "__copy__",
        "__deepcopy__",
        "__format__",
        "__dir__",
        "__sizeof__",
        "__repr_html__",
        "_repr_html_",
    }
)


@dataclass(frozen=True)
class Stub:
    """One removed function: its qualified name, what it was, when the judge refuses it."""

    name: str
    kind: str  # function | method | property | classmethod | staticmethod | cached_property
    exercises: frozenset[str]


@dataclass
class GradingBuild:
    """A grading build: where it is, what was removed, what could not be."""

    lab: str
    root: Path  # the folder holding the ``labkit`` package
    stubs: dict[str, Stub] = field(default_factory=dict)
    kept: list[str] = field(default_factory=list)

    @property
    def package(self) -> Path:
        """The build's ``labkit`` package directory."""
        return self.root / "labkit"

    def banned_for(self, exercise: str) -> set[str]:
        """Qualified names the judge refuses while ``exercise`` is graded."""
        return {n for n, s in self.stubs.items() if exercise in s.exercises}


# --------------------------------------------------------------------------- targets


def _resolve(dotted: str) -> tuple[Any, Any, str] | None:
    """(object, owner, attribute) for a dotted name (owner: its module or class)."""
    parts = dotted.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            mod = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        owner: Any = mod
        try:
            for p in parts[i:-1]:
                owner = getattr(owner, p)
            attr = parts[-1]
            obj = inspect.getattr_static(owner, attr)
        except AttributeError:
            return None
        return obj, owner, attr
    return None


def _definition(obj: Any, owner: Any, attr: str) -> tuple[str, str] | None:
    """Return (module, qualname) where ``obj`` is defined in source, or None."""
    if isinstance(owner, type):
        if attr in owner.__dict__:
            return owner.__module__, f"{owner.__qualname__}.{attr}"
        for base in owner.__mro__[1:]:
            if attr in base.__dict__:
                return base.__module__, f"{base.__qualname__}.{attr}"
        return None
    target = getattr(obj, "__func__", obj)
    mod, qual = getattr(target, "__module__", None), getattr(target, "__qualname__", None)
    if isinstance(mod, str) and isinstance(qual, str) and "<" not in qual:
        return mod, qual
    return None


def stub_targets(lab: Any) -> tuple[dict[tuple[str, str], set[str]], list[str]]:
    """Return ``{(module, qualname): exercises}`` to remove for ``lab``, and names that cannot be.

    From each exercise's ``reference`` and its banned names that live in labkit.
    """
    targets: dict[tuple[str, str], set[str]] = {}
    kept: list[str] = []
    for ex in lab.exercises:
        names = [ex.reference_name, *(b for b in ex.banned if b.split(".")[0] == "labkit")]
        for dotted in names:
            found = _resolve(dotted)
            where = _definition(*found) if found is not None else None
            if where is None or not where[0].startswith("labkit"):
                kept.append(dotted)
                continue
            targets.setdefault(where, set()).add(ex.name)
    return targets, sorted(set(kept))


# --------------------------------------------------------------------------- source


def _find(tree: ast.Module, qual: str) -> ast.AST | None:
    node: ast.AST = tree
    for part in qual.split("."):
        body = getattr(node, "body", [])
        nxt = [
            n
            for n in body
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
            and n.name == part
        ]
        if not nxt:
            return None
        node = nxt[0]  # the first definition with that name (a property, not its setter)
    return node


def _decorator_kind(fn: ast.FunctionDef | ast.AsyncFunctionDef, in_class: bool) -> str:
    for d in fn.decorator_list:
        name = d.attr if isinstance(d, ast.Attribute) else getattr(d, "id", "")
        if name in ("property", "cached_property", "classmethod", "staticmethod"):
            return name
        if name in ("setter", "deleter"):
            return f"property_{name}"
    return "method" if in_class else "function"


def _call_args(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> tuple[str, str]:
    a = fn.args
    pos = [x.arg for x in [*a.posonlyargs, *a.args]]
    if a.vararg:
        pos.append("*" + a.vararg.arg)
    kw = [f"{x.arg!r}: {x.arg}" for x in a.kwonlyargs]
    if a.kwarg:
        kw.append("**" + a.kwarg.arg)
    args = "(" + ", ".join(pos) + ("," if len(pos) == 1 else "") + ")"
    return args, "{" + ", ".join(kw) + "}"


@dataclass
class _Edit:
    start: tuple[int, int]  # (line, col) of the body's first statement
    end: tuple[int, int]
    text: list[str]  # body lines (without indentation)


def _body_start(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> tuple[int, int]:
    first = fn.body[0]
    line, col = first.lineno, first.col_offset
    decos = getattr(first, "decorator_list", [])
    if decos:
        line, col = min((d.lineno, d.col_offset - 1) for d in decos)
    return line, col


def _stub_body(
    name: str, kind: str, fn: ast.FunctionDef | ast.AsyncFunctionDef, lab: str
) -> list[str]:
    args, kwargs = _call_args(fn)
    return [
        f'"""Not available while lab {lab} is graded (the judge computes it when allowed)."""',
        "from labkit._grading_oracle import call as _labkit_oracle_call",
        f"return _labkit_oracle_call({name!r}, {args}, {kwargs})",
    ]


def _apply(source: str, edits: list[_Edit]) -> str:
    lines = source.splitlines(keepends=True)
    raw = [ln.encode("utf-8") for ln in lines]
    starts = [0]
    for ln in raw:
        starts.append(starts[-1] + len(ln))
    data = b"".join(raw)

    def off(pos: tuple[int, int]) -> int:
        return starts[pos[0] - 1] + pos[1]

    for e in sorted(edits, key=lambda e: e.start, reverse=True):
        a, b = off(e.start), off(e.end)
        indent = " " * e.start[1]
        line_start = starts[e.start[0] - 1]
        own_line = not data[line_start:a].strip()
        if own_line:
            text = e.text[0] + "".join("\n" + indent + t for t in e.text[1:])
        else:  # ``def f(x): return x`` on one line
            text = "; ".join(t for t in e.text[1:])
        data = data[:a] + text.encode("utf-8") + data[b:]
    return data.decode("utf-8")


def _references(tree: ast.Module) -> list[tuple[str, tuple[ast.AST, ...]]]:
    """Every name a module refers to, with the chain of definitions it appears in."""
    out: list[tuple[str, tuple[ast.AST, ...]]] = []
    stack: list[tuple[ast.AST, tuple[ast.AST, ...]]] = [(tree, ())]
    while stack:
        node, chain = stack.pop()
        if isinstance(node, ast.Name):
            out.append((node.id, chain))
        elif isinstance(node, ast.Attribute):
            out.append((node.attr, chain))
        elif isinstance(node, ast.alias):
            out.append((node.name.split(".")[-1], chain))
            if node.asname:
                out.append((node.asname, chain))
        inner = (
            (*chain, node)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
            else chain
        )
        stack.extend((child, inner) for child in ast.iter_child_nodes(node))
    return out


def _private_helpers(
    trees: dict[str, ast.Module], removed: dict[int, set[str]]
) -> list[tuple[str, ast.AST, set[str]]]:
    """Module-level ``_helpers`` used only from removed code, with their exercises.

    ``removed`` maps ``id(node)`` of each removed definition to its exercises (updated).
    """
    by_name: dict[str, list[tuple[ast.AST, ...]]] = {}
    for tree in trees.values():
        for name, chain in _references(tree):
            by_name.setdefault(name, []).append(chain)
    found: list[tuple[str, ast.AST, set[str]]] = []
    changed = True
    while changed:
        changed = False
        for mod, tree in trees.items():
            for top in tree.body:
                if (
                    not isinstance(top, (ast.FunctionDef, ast.AsyncFunctionDef))
                    or not top.name.startswith("_")
                    or top.name.startswith("__")
                    or id(top) in removed
                ):
                    continue
                exercises: set[str] = set()
                outside = used = False
                for chain in by_name.get(top.name, []):
                    if top in chain:
                        continue
                    used = True
                    hit = [removed[id(n)] for n in chain if id(n) in removed]
                    if not hit:
                        outside = True
                        break
                    for exs in hit:
                        exercises |= exs
                if used and not outside:
                    removed[id(top)] = exercises
                    found.append((mod, top, exercises))
                    changed = True
    return found


def make_build(
    lab: Any, dest: Path, *, source: Path | None = None, compile: bool = True
) -> GradingBuild:
    """Write the grading build for ``lab`` into ``dest`` (``dest/labkit``) and compile it.

    ``compile=False`` skips writing byte code (the sandbox then compiles on import: slower).
    """
    import labkit

    src_pkg = Path(source or Path(labkit.__file__).resolve().parent)
    dest = Path(dest)
    pkg = dest / "labkit"
    if pkg.exists():
        shutil.rmtree(pkg)
    shutil.copytree(src_pkg, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo"))
    shutil.copy2(Path(__file__).with_name("_oracle_client.py"), pkg / "_grading_oracle.py")
    build = GradingBuild(lab=str(lab.number), root=dest)
    targets, build.kept = stub_targets(lab)

    # Parse every module of the package once (for the helpers' cross-references).
    trees: dict[str, ast.Module] = {}
    sources: dict[str, str] = {}
    for path in sorted(src_pkg.rglob("*.py")):
        rel = path.relative_to(src_pkg.parent).with_suffix("")
        mod = ".".join(rel.parts)
        if mod.endswith(".__init__"):
            mod = mod[: -len(".__init__")]
        text = path.read_text(encoding="utf-8")
        sources[mod] = text
        trees[mod] = ast.parse(text)

    removed: dict[int, set[str]] = {}
    plan: dict[str, list[tuple[ast.AST, str, set[str], bool]]] = {}
    for (mod, qual), exercises in sorted(targets.items()):
        tree = trees.get(mod)
        node = _find(tree, qual) if tree is not None else None
        if node is None:
            build.kept.append(f"{mod}.{qual}")
            continue
        removed.setdefault(id(node), set()).update(exercises)
        if isinstance(node, ast.ClassDef):
            for member in node.body:
                if (
                    isinstance(member, (ast.FunctionDef, ast.AsyncFunctionDef))
                    and member.name not in KEPT_DUNDERS
                ):
                    plan.setdefault(mod, []).append(
                        (member, f"{mod}.{qual}.{member.name}", exercises, True)
                    )
        else:
            plan.setdefault(mod, []).append((node, f"{mod}.{qual}", exercises, "." in qual))
    for mod, node, exercises in _private_helpers(trees, removed):
        assert isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        plan.setdefault(mod, []).append((node, f"{mod}.{node.name}", exercises, False))

    for mod, items in plan.items():
        edits, seen = [], set()
        for node, name, exercises, in_class in items:
            assert isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            kind = _decorator_kind(node, in_class)
            stub_name = name + (".fset" if kind == "property_setter" else "")
            stub_name += ".fdel" if kind == "property_deleter" else ""
            if (node.lineno, node.col_offset) in seen:
                prev = build.stubs[stub_name]
                build.stubs[stub_name] = Stub(stub_name, prev.kind, prev.exercises | exercises)
                continue
            seen.add((node.lineno, node.col_offset))
            old = build.stubs.get(stub_name)
            build.stubs[stub_name] = Stub(
                stub_name, kind, frozenset(exercises | (old.exercises if old else set()))
            )
            edits.append(
                _Edit(
                    _body_start(node),
                    (node.end_lineno or node.lineno, node.end_col_offset or 0),
                    _stub_body(stub_name, kind, node, build.lab),
                )
            )
        # nested removals (a method inside a removed function) are covered by the outer one
        edits = [
            e
            for e in edits
            if not any(o is not e and o.start <= e.start and e.end <= o.end for o in edits)
        ]
        new = _apply(sources[mod], edits)
        ast.parse(new)  # the build must stay valid Python
        rel = Path(*mod.split(".")[1:])
        out = pkg / rel / "__init__.py" if (pkg / rel).is_dir() else pkg / rel.with_suffix(".py")
        out.write_text(new, encoding="utf-8")
    if compile:
        compileall.compile_dir(str(pkg), quiet=1, workers=1)
    build.kept = sorted(set(build.kept))
    return build


def check_absent(build: GradingBuild, names: Iterable[str]) -> list[str]:
    """Return the names whose original source text is still in the build (should be none)."""
    left = []
    for name in names:
        found = _resolve(name)
        if found is None:
            continue
        try:
            src = inspect.getsource(getattr(found[0], "__func__", found[0]))
        except (OSError, TypeError):
            continue
        body = src.strip().splitlines()[-1].strip()
        if len(body) > 20 and any(
            body in p.read_text(encoding="utf-8") for p in build.package.rglob("*.py")
        ):
            left.append(name)
    return left


if __name__ == "__main__":  # pragma: no cover - a developer's look at a build
    from labkit.exercises import get_lab

    b = make_build(get_lab(sys.argv[1]), Path(sys.argv[2]))
    for s in sorted(b.stubs):
        print(s, sorted(b.stubs[s].exercises))
    print("kept:", b.kept)
