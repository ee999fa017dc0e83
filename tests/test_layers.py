"""Imports run one way through labkit's layers (docs/conventions.md, section 5.4).

The test parses every module's imports (at module level and inside functions) and fails on
an import cycle between packages, an import against the layer order, and a private name (or
another package's private module) imported across modules.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "labkit"

#: Importable by every layer.
BASE = {"labkit", "labkit._validate", "labkit.errors", "labkit.robust"}
#: Layer -> the layers it may import (besides BASE and itself).
ALLOWED: dict[str, set[str]] = {
    "labkit.geometry": set(),
    "labkit.data": set(),
    "labkit.labformat": set(),
    "labkit.models": {"labkit.geometry"},
    "labkit.targets": {"labkit.geometry", "labkit.models"},
    "labkit.stripes": set(),
    "labkit.synthetic": {"labkit.geometry", "labkit.models"},
    "labkit.calib": {"labkit.geometry", "labkit.models"},
    "labkit.sky": {
        "labkit.geometry",
        "labkit.models",
        "labkit.calib",
        "labkit.synthetic",
        "labkit.data",
    },
    "labkit.diagnostics": {"labkit.geometry", "labkit.models", "labkit.calib"},
    "labkit.imaging": {"labkit.geometry", "labkit.models", "labkit.calib"},
    "labkit.capture": {
        "labkit.geometry",
        "labkit.models",
        "labkit.synthetic",
        "labkit.targets",
        "labkit.stripes",
        "labkit.calib",
        "labkit.data",
    },
}
_CORE = {
    "labkit.geometry",
    "labkit.models",
    "labkit.calib",
    "labkit.diagnostics",
    "labkit.synthetic",
    "labkit.sky",
    "labkit.targets",
    "labkit.stripes",
    "labkit.data",
    "labkit.imaging",
}
ALLOWED["labkit.exercises"] = _CORE | {"labkit.labformat"}
ALLOWED["labkit.plots"] = _CORE
ALLOWED["labkit.widgets"] = _CORE | {"labkit.plots", "labkit.exercises", "labkit.capture"}
ALLOWED["labkit.grading"] = _CORE | {"labkit.exercises", "labkit.labformat", "labkit.doctor"}
#: The calibration tool behind ``labkit calibrate`` (files, report, warnings, model choice).
ALLOWED["labkit.calibtool"] = _CORE | {"labkit.plots", "labkit.capture"}
#: Applications on top (command-line front ends, the launcher, the doctor): anything.
APPS = ("labkit.cli", "labkit.doctor", "labkit.labs_launcher", "labkit.newlab")
#: Strictly forbidden, whatever the table above says.
FORBIDDEN = [("labkit.calib", "labkit.sky"), ("labkit.exercises", "labkit.grading")]


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, tuple[Path, ast.Module]]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        if "_data" in p.parts or "_labs" in p.parts:
            continue
        out[_module_name(p)] = (p, ast.parse(p.read_text(encoding="utf-8")))
    return out


MODULES = _modules()


def _imports(
    mod: str, path: Path, tree: ast.Module, modules=None
) -> list[tuple[str, list[str], int]]:
    """``(target module, imported names, line)`` of every labkit import in the module."""
    out = []
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target == "labkit" or target.startswith("labkit."):
                names = [a.name for a in node.names]
                out.append((target, names, node.lineno))
                for n in names:  # "from labkit.calib import zhang": the submodule
                    if f"{target}.{n}" in (MODULES if modules is None else modules):
                        out.append((f"{target}.{n}", [], node.lineno))
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "labkit" or a.name.startswith("labkit."):
                    out.append((a.name, [], node.lineno))
    return out


def _layer(mod: str) -> str:
    for app in APPS:
        if mod == app or mod.startswith(app + "."):
            return "app"
    parts = mod.split(".")
    if len(parts) >= 3 and (parts[-1] == "cli" or parts[-1].startswith("cli_")):
        return "app"  # a package's command-line front end (labkit.calibtool.cli, ...)
    return ".".join(parts[:2]) if len(parts) > 1 else mod


def _edges(modules) -> list[tuple[str, str, str, int]]:
    """``(importing module, imported module, file, line)`` between labkit modules."""
    out = []
    for mod, (path, tree) in modules.items():
        for target, _, line in _imports(mod, path, tree, modules):
            out.append((mod, target, str(path.relative_to(ROOT)), line))
    return out


def test_every_layer_is_classified():
    layers = {_layer(m) for m in MODULES} - {"app"} - BASE
    assert layers <= set(ALLOWED), f"add these packages to the layer table: {layers - set(ALLOWED)}"


def _layer_violations(modules) -> list[str]:
    bad = []
    for mod, target, where, line in _edges(modules):
        a, b = _layer(mod), _layer(target)
        if a == "app" or a == b or b in BASE or target in BASE:
            continue
        if b == "app":
            bad.append(f"{where}:{line}: {mod} imports the application module {target}")
        elif b not in ALLOWED.get(a, set()):
            bad.append(f"{where}:{line}: {a} may not import {b} ({mod} -> {target})")
        for lo, hi in FORBIDDEN:
            if a == lo and b == hi:
                bad.append(f"{where}:{line}: {lo} must never import {hi}")
    return sorted(set(bad))


def test_imports_follow_the_layers():
    bad = _layer_violations(MODULES)
    assert not bad, "\n".join(bad)


def _cycles(modules) -> list[str]:
    graph: dict[str, set[str]] = {}
    for mod, target, _, _ in _edges(modules):
        a, b = _layer(mod), _layer(target)
        if a != b and "app" not in (a, b) and b not in BASE and a not in BASE:
            graph.setdefault(a, set()).add(b)

    def reach(start: str) -> set[str]:
        seen, todo = set(), [start]
        while todo:
            for n in graph.get(todo.pop(), ()):
                if n not in seen:
                    seen.add(n)
                    todo.append(n)
        return seen

    return sorted(a for a in graph if a in reach(a))


def test_no_import_cycle_between_packages():
    cycles = _cycles(MODULES)
    assert not cycles, f"import cycles through {cycles}"


def _private_violations(modules) -> list[str]:
    bad = []
    for mod, (path, tree) in modules.items():
        for target, names, line in _imports(mod, path, tree, modules):
            where = f"{path.relative_to(ROOT)}:{line}"
            if target == mod:
                continue
            for n in names:
                if n.startswith("_") and not n.startswith("__"):
                    bad.append(f"{where}: {mod} imports the private name {target}.{n}")
            # another package's private module (labkit._validate is shared by all)
            parts = target.split(".")
            for k, part in enumerate(parts[1:], start=1):
                owner = ".".join(parts[:k])
                if part.startswith("_") and not part.startswith("__") and owner != "labkit":
                    if not (mod == owner or mod.startswith(owner + ".")):
                        bad.append(f"{where}: {mod} imports {owner}'s private module {target}")
    return bad


def test_no_private_name_imported_across_modules():
    bad = _private_violations(MODULES)
    assert not bad, "\n".join(bad)


def _fake(**sources: str) -> dict[str, tuple[Path, ast.Module]]:
    out = {}
    for name, src in sources.items():
        mod = "labkit." + name.replace("__", ".")
        out[mod] = (ROOT / "labkit" / (name.replace("__", "/") + ".py"), ast.parse(src))
    return out


def test_the_checks_see_violations():
    """Each check fails on a module that breaks its rule (so the tests above can fail)."""
    up = _fake(
        models__pinhole="from labkit.calib.zhang import calibrate_zhang\n",
        calib__zhang="def f():\n    from labkit.models.pinhole import PinholeCamera\n",
    )
    assert any("labkit.models may not import labkit.calib" in b for b in _layer_violations(up))
    assert _cycles(up) == ["labkit.calib", "labkit.models"]
    sky = _fake(calib__posture="import labkit.sky.identify\n", sky__identify="x = 1\n")
    assert any("must never import labkit.sky" in b for b in _layer_violations(sky))
    private = _fake(
        calib__stereo="from labkit.calib.zhang import _project_jac\n",
        calib__zhang="def _project_jac(): pass\n",
        diagnostics__errors="from labkit.models._scalars import real\n",
        models___scalars="def real(): pass\n",
    )
    found = _private_violations(private)
    assert any("private name labkit.calib.zhang._project_jac" in b for b in found)
    assert any("labkit.models's private module labkit.models._scalars" in b for b in found)
