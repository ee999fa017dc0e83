"""Code-health figures of the labkit package (for the architecture step's before/after).

Run from the repository root: ``python scripts/code_metrics.py [--json]``. Prints the lines
in ``labkit/``, the longest functions, import cycles between labkit modules, private names
imported across modules, and the places that write the Brown-Conrady radial polynomial.
"""

from __future__ import annotations

import ast
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "labkit"


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def files() -> list[Path]:
    return sorted(p for p in PKG.rglob("*.py") if "_data" not in p.parts and "_labs" not in p.parts)


def functions(tree: ast.AST, mod: str):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield f"{mod}:{node.name}", node.end_lineno - node.lineno + 1


def imports(tree: ast.AST, mod: str, is_pkg: bool):
    """Yield (target module, imported names) of labkit imports at module level or anywhere."""
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("labkit"):
                yield target, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("labkit"):
                    yield a.name, []


# Lines that write (part of) the Brown-Conrady model, in any of the spellings the kit has
# used: the radial polynomial 1 + k1 r^2 + ... (expanded or Horner), its derivative by r^2,
# and the coefficient columns x r^2, x r^4, x r^6 of its linear form.
_BC_PATTERNS = [
    r"1(\.0)?\s*\+\s*k1\s*\*\s*r2",
    r"k1\s*\*\s*r2\s*\+\s*k2\s*\*\s*r(2\s*\*\*\s*2|4)",
    r"1(\.0)?\s*\+\s*r2\s*\*\s*\(\s*k1",
    r"k1\s*\+\s*(2\s*\*\s*k2\s*\*\s*r2|r2\s*\*\s*\(\s*2\s*\*\s*k2)",
    r"\b\w+\s*\*\s*r2\s*\*\*\s*[23]\b",
    r"\b\w+\s*\*\s*r4\s*\*\s*r2\b",
    r"\b(x|y|xx|yy|xn|yn)\s*\*\s*r[46]\b",
]
# The pinhole projection with skew, u = fx x_d + s y_d + cx, however its operands are named.
_PROJ_PATTERN = re.compile(
    r"(\bfx|self\.fx|x\[0\])\s*\*\s*[\w\[\]:, ]+\s*\+\s*(\bs|self\.skew|x\[4\])\s*\*"
)


def _enclosing(tree: ast.AST) -> dict[int, str]:
    """Line number -> name of the innermost function containing it."""
    out: dict[int, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for ln in range(node.lineno, (node.end_lineno or node.lineno) + 1):
                if ln not in out or node.lineno > out[ln][0]:
                    out[ln] = (node.lineno, node.name)  # type: ignore[assignment]
    return {k: v[1] for k, v in out.items()}  # type: ignore[index]


def _model_sites(paths: dict[str, Path]) -> tuple[list[str], list[str]]:
    """Functions writing the Brown-Conrady model, and those writing the pinhole projection."""
    bc_re = [re.compile(p) for p in _BC_PATTERNS]
    bc: list[str] = []
    proj: list[str] = []
    for p in paths.values():
        if p.name == "mistakes.py":  # catalogued wrong answers, self-contained by design
            continue
        text = p.read_text(encoding="utf-8")
        where = _enclosing(ast.parse(text))
        for i, line in enumerate(text.splitlines(), 1):
            code = line.split("#")[0]
            if code.lstrip().startswith((">>>", "...")) or code.strip().startswith(('"', "'")):
                continue  # doctests and strings (hints, messages) are not code
            code = code.replace("d[0]", "k1")
            site = f"{p.relative_to(ROOT)}:{where.get(i, '<module>')}"
            if any(r.search(code) for r in bc_re) and site not in bc:
                bc.append(site)
            if _PROJ_PATTERN.search(code) and site not in proj:
                proj.append(site)
    return bc, proj


def main() -> int:
    mods: dict[str, ast.AST] = {}
    paths: dict[str, Path] = {}
    for p in files():
        m = module_name(p)
        mods[m] = ast.parse(p.read_text(encoding="utf-8"))
        paths[m] = p
    lines = sum(len(p.read_text(encoding="utf-8").splitlines()) for p in paths.values())
    funcs = sorted((f for m, t in mods.items() for f in functions(t, m)), key=lambda x: -x[1])
    graph: dict[str, set[str]] = {m: set() for m in mods}
    private: list[str] = []
    for m, t in mods.items():
        is_pkg = paths[m].name == "__init__.py"
        for target, names in imports(t, m, is_pkg):
            # resolve "from labkit.x import y" where y is a submodule
            tgts = [target]
            for n in names:
                if f"{target}.{n}" in mods:
                    tgts.append(f"{target}.{n}")
            for tg in tgts:
                if tg in mods and tg != m:
                    graph[m].add(tg)
            for n in names:
                if n.startswith("_") and not n.startswith("__") and f"{target}.{n}" not in mods:
                    private.append(f"{m} <- {target}.{n}")

    # package-level cycles (labkit.a.* <-> labkit.b.*), the layering that matters
    def top(m: str) -> str:
        parts = m.split(".")
        return ".".join(parts[:2]) if len(parts) > 1 else m

    pgraph: dict[str, set[str]] = {}
    for m, ts in graph.items():
        for t in ts:
            a, b = top(m), top(t)
            if a != b and a != "labkit" and b != "labkit":
                pgraph.setdefault(a, set()).add(b)
    cycles = sorted(
        {tuple(sorted((a, b))) for a, bs in pgraph.items() for b in bs if a in pgraph.get(b, set())}
    )
    bc, proj = _model_sites(paths)
    report = {
        "lines": lines,
        "modules": len(mods),
        "longest_functions": funcs[:8],
        "package_import_cycles": [list(c) for c in cycles],
        "private_cross_module_imports": private,
        "brown_conrady_radial_polynomial_sites": bc,
        "brown_conrady_files": sorted({b.split(":")[0] for b in bc}),
        "pinhole_projection_sites": proj,
    }
    if "--json" in sys.argv:
        print(json.dumps(report, indent=2))
        return 0
    print(f"lines in labkit/: {lines} in {len(mods)} modules")
    print("longest functions:")
    for name, n in funcs[:8]:
        print(f"  {n:4d}  {name}")
    print(f"package import cycles: {len(cycles)}")
    for a, b in cycles:
        print(f"  {a} <-> {b}")
    print(f"private names imported across modules: {len(private)}")
    for s in private[:40]:
        print(f"  {s}")
    bc_files = sorted({b.split(":")[0] for b in bc})
    print(
        f"places writing the Brown-Conrady model (radial polynomial, its derivatives or its "
        f"coefficient columns): {len(bc)} functions in {len(bc_files)} file(s)"
    )
    for s in bc:
        print(f"  {s}")
    print(f"places writing the pinhole projection u = fx x_d + s y_d + cx: {len(proj)}")
    for s in proj:
        print(f"  {s}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
