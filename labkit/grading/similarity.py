"""Similarity report: exercise code that is unusually alike, for an instructor to review.

For every function exercise the judge reads each submission's code **statically** (the
notebook is parsed, never executed here): the last definition of the exercise function
plus the notebook helpers it calls. The reference is the library's own source
(:func:`inspect.getsource` of the exercise's reference, in the judge process). Each piece
of code gets two kinds of fingerprint:

- **token fingerprints** (MOSS-style *winnowing*, Schleimer, Wilkerson & Aiken 2003): the
  code is tokenised with :mod:`tokenize`, comments and docstrings dropped, every
  identifier replaced by ``V`` (attribute names such as ``.svd`` kept), numbers by ``N``
  and strings by ``S``; each run of :data:`K` tokens is hashed and, in every window of
  :data:`W` consecutive hashes, the smallest is kept. Renamed variables, added comments
  and changed spacing leave them unchanged;
- **statement fingerprints** from :mod:`ast`: one hash per statement, of its tree with the
  variable names erased (for a compound statement, its header). Reordering statements
  leaves the set unchanged.

A pair's score is the larger of the two overlaps, each measured as the share of the
*smaller* piece of code that also appears in the other (``1.0``: all of it). Pairs of
submissions, and each submission against the reference, are listed when the score is at
least :data:`THRESHOLD` and both pieces hold enough code to mean something
(:data:`MIN_TOKENS`). Fingerprints that most of a large cohort shares (the natural way to
write a given formula) are not counted between students.

The report never changes a score: it is written after the gradebook, into
``similarity.html`` (the matching lines side by side) and ``similarity.csv``, and
``similarity-sources.json`` keeps the extracted code so ``labkit grade merge`` can
rebuild the report of a whole sharded batch.
"""

from __future__ import annotations

import ast
import builtins
import csv
import hashlib
import html
import inspect
import io
import json
import keyword
import os
import stat
import textwrap
import tokenize
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "K",
    "W",
    "THRESHOLD",
    "MIN_TOKENS",
    "Fingerprints",
    "Match",
    "fingerprint",
    "compare",
    "extract_exercise_code",
    "reference_source",
    "find_matches",
    "write_report",
    "merge_reports",
]

#: tokens per hashed k-gram (the shortest run of equal tokens that can count)
K = 12
#: winnowing window: any run of ``K + W - 1`` equal tokens is guaranteed to be detected
W = 4
#: a pair is listed from this score (share of the smaller code found in the other)
THRESHOLD = 0.7
#: pieces of code shorter than this (normalised tokens) are not compared
MIN_TOKENS = 40
#: between students, a fingerprint held by more than this share of a cohort of at least
#: :data:`COMMON_MIN_COHORT` submissions is the common way of writing it, not evidence
COMMON_SHARE = 0.5
COMMON_MIN_COHORT = 10
#: statements smaller than this many AST nodes carry too little to count
MIN_STATEMENT_NODES = 6

SOURCES = "similarity-sources.json"
HTML_NAME = "similarity.html"
CSV_NAME = "similarity.csv"
REFERENCE = "(reference)"

_BUILTINS = frozenset(dir(builtins))
_SKIP = {
    tokenize.COMMENT,
    tokenize.NL,
    tokenize.NEWLINE,
    tokenize.INDENT,
    tokenize.DEDENT,
    tokenize.ENCODING,
    tokenize.ENDMARKER,
}


# ------------------------------------------------------------------------- fingerprints


@dataclass
class Fingerprints:
    """The fingerprints of one piece of code, with the source lines each came from."""

    source: str
    n_tokens: int = 0
    #: winnowed k-gram hash -> set of (first, last) source lines of its occurrences
    tokens: dict[int, set[tuple[int, int]]] = field(default_factory=dict)
    #: statement hash -> list of (lines, weight) of its occurrences
    statements: dict[int, list[tuple[tuple[int, int], int]]] = field(default_factory=dict)

    @property
    def statement_weight(self) -> int:
        """Total weight (AST nodes) of the statements that count."""
        return sum(w for occ in self.statements.values() for _, w in occ)


def _h(text: str) -> int:
    return int.from_bytes(hashlib.blake2b(text.encode(), digest_size=8).digest(), "big")


def _docstring_lines(tree: ast.AST) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Module)):
            body = node.body
            if (
                body
                and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)
            ):
                end = body[0].end_lineno or body[0].lineno
                lines.update(range(body[0].lineno, end + 1))
    return lines


def _normalised_tokens(source: str, skip_lines: set[int]) -> list[tuple[str, int]]:
    """(symbol, line) for each meaningful token."""
    out: list[tuple[str, int]] = []
    prev = ""
    try:
        toks = list(tokenize.generate_tokens(io.StringIO(source).readline))
    except (tokenize.TokenError, IndentationError, SyntaxError):
        return out
    for tok in toks:
        if tok.type in _SKIP:
            continue
        line = tok.start[0]
        if tok.type == tokenize.STRING and line in skip_lines:
            continue
        if tok.type == tokenize.NAME:
            if keyword.iskeyword(tok.string) or prev == "." or tok.string in _BUILTINS:
                sym = tok.string
            else:
                sym = "V"
        elif tok.type == tokenize.NUMBER:
            sym = "N"
        elif tok.type in (tokenize.STRING, getattr(tokenize, "FSTRING_START", -1)):
            sym = "S"
        else:
            sym = tok.string
        out.append((sym, line))
        prev = tok.string
    return out


class _Erase(ast.NodeTransformer):
    """Variable names -> ``V``; constants -> their type; nested statement bodies dropped."""

    def visit_Name(self, node: ast.Name) -> ast.AST:
        keep = node.id in _BUILTINS
        return ast.copy_location(ast.Name(id=node.id if keep else "V", ctx=ast.Load()), node)

    def visit_arg(self, node: ast.arg) -> ast.AST:
        return ast.copy_location(ast.arg(arg="V"), node)

    def visit_Constant(self, node: ast.Constant) -> ast.AST:
        return ast.copy_location(ast.Constant(value=type(node.value).__name__), node)


_COMPOUND = (
    ast.For,
    ast.AsyncFor,
    ast.While,
    ast.If,
    ast.With,
    ast.AsyncWith,
    ast.Try,
    ast.FunctionDef,
    ast.AsyncFunctionDef,
    ast.ClassDef,
)


def _statement_units(tree: ast.AST) -> Iterable[tuple[str, tuple[int, int], int]]:
    """(canonical text, lines, weight) of every statement, compound ones by their header."""
    for node in ast.walk(tree):
        if not isinstance(node, ast.stmt):
            continue
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            continue  # docstrings and bare constants
        if isinstance(node, _COMPOUND):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                head: ast.AST = node.args
            elif isinstance(node, ast.ClassDef):
                continue
            elif isinstance(node, (ast.With, ast.AsyncWith)):
                head = ast.Tuple(elts=[i.context_expr for i in node.items], ctx=ast.Load())
            elif isinstance(node, ast.Try):
                continue
            elif isinstance(node, (ast.For, ast.AsyncFor)):
                head = ast.Tuple(elts=[node.target, node.iter], ctx=ast.Load())
            else:
                head = node.test
            unit: ast.AST = head
            label = type(node).__name__
            lines = (node.lineno, node.lineno)
        else:
            unit, label = node, ""
            lines = (node.lineno, node.end_lineno or node.lineno)
        erased = _Erase().visit(_copy(unit))
        weight = sum(1 for _ in ast.walk(erased))
        if weight < MIN_STATEMENT_NODES:
            continue
        yield label + ast.dump(erased, annotate_fields=False), lines, weight


def _copy(node: ast.AST) -> ast.AST:
    import copy

    return copy.deepcopy(node)


def fingerprint(source: str) -> Fingerprints:
    r"""Return the token (winnowed) and statement fingerprints of a piece of Python code.

    Examples
    --------
    >>> a = fingerprint("def f(x):\n    y = x * 2 + 1\n    return y ** 2 - y\n")
    >>> b = fingerprint("def g(v):  # renamed\n    t = v * 2 + 1\n    return t ** 2 - t\n")
    >>> a.tokens.keys() == b.tokens.keys()
    True
    """
    fp = Fingerprints(source=source)
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError):
        tree = None
    toks = _normalised_tokens(source, _docstring_lines(tree) if tree is not None else set())
    fp.n_tokens = len(toks)
    hashes = [
        (_h(" ".join(s for s, _ in toks[i : i + K])), toks[i][1], toks[i + K - 1][1])
        for i in range(len(toks) - K + 1)
    ]
    if hashes:
        last = -1
        for start in range(max(1, len(hashes) - W + 1)):
            window = hashes[start : start + W]
            # rightmost minimum (Schleimer et al.), so a run of equal minima is kept once
            j = min(range(len(window)), key=lambda i: (window[i][0], -i)) + start
            if j != last:
                h, lo, hi = hashes[j]
                fp.tokens.setdefault(h, set()).add((lo, hi))
                last = j
    if tree is not None:
        for text, lines, weight in _statement_units(tree):
            fp.statements.setdefault(_h(text), []).append((lines, weight))
    return fp


@dataclass
class Match:
    """One listed pair (``b`` may be :data:`REFERENCE`)."""

    exercise: str
    a: str
    b: str
    score: float
    token_score: float
    statement_score: float
    lines_a: list[int]
    lines_b: list[int]


def _expand(spans: Iterable[tuple[int, int]]) -> set[int]:
    return {ln for lo, hi in spans for ln in range(lo, hi + 1)}


def compare(
    a: Fingerprints, b: Fingerprints, ignore: frozenset[int] = frozenset()
) -> tuple[float, float, set[int], set[int]]:
    r"""Return (token score, statement score, matching lines of a, of b).

    ``ignore``: hashes common to the cohort, not counted.

    Examples
    --------
    >>> src = "def f(a, b):\n    s = a + b\n    d = a - b\n    return s * d + s / (d + 1)\n"
    >>> moved = "def f(a, b):\n    d = a - b\n    s = a + b\n    return s * d + s / (d + 1)\n"
    >>> compare(fingerprint(src), fingerprint(moved))[1]
    1.0
    """
    ta = {h for h in a.tokens if h not in ignore}
    tb = {h for h in b.tokens if h not in ignore}
    shared_t = ta & tb
    tok = len(shared_t) / min(len(ta), len(tb)) if ta and tb else 0.0
    lines_a = _expand(s for h in shared_t for s in a.tokens[h])
    lines_b = _expand(s for h in shared_t for s in b.tokens[h])
    wa = sum(w for h, occ in a.statements.items() if h not in ignore for _, w in occ)
    wb = sum(w for h, occ in b.statements.items() if h not in ignore for _, w in occ)
    shared_w = 0
    for h, occ_a in a.statements.items():
        if h in ignore or h not in b.statements:
            continue
        occ_b = b.statements[h]
        n = min(len(occ_a), len(occ_b))
        shared_w += sum(w for _, w in occ_a[:n])
        lines_a |= _expand(span for span, _ in occ_a[:n])
        lines_b |= _expand(span for span, _ in occ_b[:n])
    stm = shared_w / min(wa, wb) if wa and wb else 0.0
    return round(min(tok, 1.0), 4), round(min(stm, 1.0), 4), lines_a, lines_b


# ------------------------------------------------------------------------- extraction


def _is_stub(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    body = [
        s
        for s in node.body
        if not (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant))
        and not isinstance(s, ast.Pass)
    ]
    return all(isinstance(s, ast.Raise) for s in body)


def extract_exercise_code(cell_sources: Sequence[str], names: Sequence[str]) -> dict[str, str]:
    r"""Return exercise name -> its code (last definition + the notebook helpers it calls).

    Static only: the cells are parsed (IPython syntax turned into Python first), never run.
    An exercise still holding its stub (only ``raise``) is left out.

    Examples
    --------
    >>> cells = ["import numpy as np", "def h(x):\n    return x + 1",
    ...          "def f(x):\n    return h(x) * 2"]
    >>> print(extract_exercise_code(cells, ["f"])["f"])
    def f(x):
        return h(x) * 2
    <BLANKLINE>
    def h(x):
        return x + 1
    """
    from labkit.grading.static_scan import closure_names, defined_names, python_cells

    cells = python_cells(list(cell_sources))
    funcs: dict[str, tuple[str, ast.AST]] = {}
    for cell in cells:
        if cell.python is None:
            continue
        try:
            tree = ast.parse(cell.python)
        except (SyntaxError, ValueError, RecursionError):
            continue
        for node in tree.body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                seg = ast.get_source_segment(cell.python, node) or ast.unparse(node)
                funcs[node.name] = (textwrap.dedent(seg), node)
    defs = defined_names(cells)
    out: dict[str, str] = {}
    for name in names:
        if name not in funcs or _is_stub(funcs[name][1]):  # type: ignore[arg-type]
            continue
        helpers = sorted(n for n in closure_names(defs, name) if n in funcs and n != name)
        out[name] = "\n\n".join(funcs[n][0].rstrip() for n in [name, *helpers]) + "\n"
    return out


def notebook_cell_sources(path: Path, max_bytes: int = 20 * 1024**2) -> list[str]:
    """Code cell sources of a notebook file ([] when it cannot be read as one)."""
    try:
        # never follow a link nor open a FIFO or device: the grader refuses those files, and
        # a FIFO opened for reading would block the batch forever
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                return []
            data = fh.read(max_bytes + 1)
        if len(data) > max_bytes:
            return []
        raw = json.loads(data.decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return []
    cells = raw.get("cells") if isinstance(raw, dict) else None
    out = []
    for cell in cells if isinstance(cells, list) else []:
        if not isinstance(cell, dict) or cell.get("cell_type") != "code":
            continue
        src = cell.get("source", "")
        if isinstance(src, list):
            src = "".join(s for s in src if isinstance(s, str))
        if isinstance(src, str):
            out.append(src)
    return out


def reference_source(exercise: Any) -> str | None:
    """Return the library source of an exercise's reference (None when not readable)."""
    try:
        return textwrap.dedent(inspect.getsource(exercise.reference))
    except (OSError, TypeError):
        return None


# ------------------------------------------------------------------------- the report


def find_matches(
    exercise: str,
    codes: dict[str, str],
    reference: str | None,
    *,
    threshold: float = THRESHOLD,
) -> list[Match]:
    """Return the pairs (and submissions vs the reference) scoring ``threshold`` or more."""
    fps = {}
    for s, c in sorted(codes.items()):
        try:
            f = fingerprint(c)
        except (RecursionError, MemoryError, ValueError, SyntaxError):
            continue  # code too deep or odd to fingerprint is not compared (never a crash)
        if f.n_tokens >= MIN_TOKENS:
            fps[s] = f
    ignore: frozenset[int] = frozenset()
    if len(fps) >= COMMON_MIN_COHORT:
        held: Counter[int] = Counter()
        for f in fps.values():
            held.update(set(f.tokens) | set(f.statements))
        ignore = frozenset(h for h, n in held.items() if n > COMMON_SHARE * len(fps))
    out = []
    students = list(fps)
    for i, a in enumerate(students):
        for b in students[i + 1 :]:
            ts, ss, la, lb = compare(fps[a], fps[b], ignore)
            if max(ts, ss) >= threshold:
                out.append(Match(exercise, a, b, max(ts, ss), ts, ss, sorted(la), sorted(lb)))
    if reference is not None:
        ref = fingerprint(reference)
        if ref.n_tokens >= MIN_TOKENS:
            for a in students:
                ts, ss, la, lb = compare(fps[a], ref)
                if max(ts, ss) >= threshold:
                    out.append(
                        Match(exercise, a, REFERENCE, max(ts, ss), ts, ss, sorted(la), sorted(lb))
                    )
    out.sort(key=lambda m: (-m.score, m.a, m.b))
    return out


def _csv(matches: Sequence[Match]) -> str:
    from labkit.grading.export import spreadsheet_safe

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        ["exercise", "student_a", "student_b", "score", "token_score", "statement_score",
         "lines_a", "lines_b"]
    )  # fmt: skip
    for m in matches:
        w.writerow(
            [
                m.exercise,
                spreadsheet_safe(m.a),
                spreadsheet_safe(m.b),
                f"{m.score:.2f}",
                f"{m.token_score:.2f}",
                f"{m.statement_score:.2f}",
                _ranges(m.lines_a),
                _ranges(m.lines_b),
            ]
        )
    return buf.getvalue()


def _ranges(lines: Sequence[int]) -> str:
    out, start, prev = [], None, None
    for ln in sorted(lines):
        if start is None:
            start = prev = ln
        elif ln == prev + 1:  # type: ignore[operator]
            prev = ln
        else:
            out.append(f"{start}-{prev}" if start != prev else f"{start}")
            start = prev = ln
    if start is not None:
        out.append(f"{start}-{prev}" if start != prev else f"{start}")
    return " ".join(out)


def _code_html(code: str, marked: set[int]) -> str:
    e = html.escape
    rows = []
    for i, line in enumerate(code.splitlines(), start=1):
        cls = " class='m'" if i in marked else ""
        rows.append(f"<tr{cls}><td class='n'>{i}</td><td><code>{e(line) or ' '}</code></td></tr>")
    return "<table class='code'>" + "".join(rows) + "</table>"


def _html(
    lab: str,
    title: str,
    matches: Sequence[Match],
    codes: dict[str, dict[str, str]],
    references: dict[str, str | None],
    counts: dict[str, int],
) -> str:
    e = html.escape
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>"
        f"<title>Lab {e(lab)} similarity report</title><style>"
        "body{font-family:sans-serif;margin:2em}table.code{border-collapse:collapse;"
        "font-size:12px}table.code td{padding:0 .5em;vertical-align:top;white-space:pre}"
        "td.n{color:#888;text-align:right}tr.m{background:#fff3b0}.pair{display:flex;gap:1em}"
        ".pair>div{flex:1;overflow:auto;border:1px solid #ccc}details{margin:1em 0}"
        "summary{cursor:pointer}</style></head><body>",
        f"<h1>Lab {e(lab)} similarity report</h1><p><i>{e(title)}</i></p>",
        "<p>Pairs of submissions, and submissions against the reference solution, whose code "
        "for an exercise is unusually alike (variables renamed, comments and spacing ignored, "
        "statements in any order). Highlighted lines are the ones that match. This is a lead "
        "for review, not a verdict: short exercises and formulas written as the lab states "
        "them can look alike honestly. It never changes a score.</p>",
        f"<p>Listed from score {THRESHOLD:.2f} (share of the smaller code also found in the "
        f"other); code under {MIN_TOKENS} tokens is not compared.</p>",
    ]
    for ex in sorted(counts):
        ms = [m for m in matches if m.exercise == ex]
        parts.append(
            f"<h2>{e(ex)}</h2><p>{counts[ex]} submission(s) with code for this exercise; "
            f"{len(ms)} pair(s) listed.</p>"
        )
        for m in ms:
            code_a = codes.get(m.a, {}).get(ex, "")
            code_b = (
                references.get(ex) or "" if m.b == REFERENCE else codes.get(m.b, {}).get(ex, "")
            )
            parts.append(
                f"<details><summary><b>{e(m.a)}</b> — <b>{e(m.b)}</b>: score {m.score:.2f} "
                f"(tokens {m.token_score:.2f}, statements {m.statement_score:.2f})</summary>"
                f"<div class='pair'><div><p>{e(m.a)}</p>{_code_html(code_a, set(m.lines_a))}"
                f"</div><div><p>{e(m.b)}</p>{_code_html(code_b, set(m.lines_b))}</div></div>"
                "</details>"
            )
    parts.append("</body></html>\n")
    return "".join(parts)


def _exercise_names(lab: Any) -> list[str]:
    return [ex.name for ex in lab.exercises if getattr(ex, "kind", "function") == "function"]


#: notebooks beyond these sizes are not compared (an honest lab has ~100 cells, ~50 kB of code)
MAX_CELLS = 5_000
MAX_CODE_CHARS = 1_000_000


def collect_sources(
    items: Sequence[tuple[str, Path | None]], lab: Any
) -> dict[str, dict[str, str]]:
    """Student -> exercise -> code, read statically from each notebook."""
    names = _exercise_names(lab)
    out: dict[str, dict[str, str]] = {}
    for student, path in items:
        if path is None:
            continue
        cells = notebook_cell_sources(path)
        if len(cells) > MAX_CELLS or sum(map(len, cells)) > MAX_CODE_CHARS:
            continue  # far beyond any honest lab notebook: not compared (tokenising it is slow)
        try:
            code = extract_exercise_code(cells, names)
        except (RecursionError, MemoryError, ValueError):
            code = {}  # code the scan cannot take in is not compared (never a crash)
        if code:
            out[student] = code
    return out


def write_report(out: Path, lab: Any, sources: dict[str, dict[str, str]]) -> list[Match]:
    """Write ``similarity.html``, ``similarity.csv`` and the sources into ``out``."""
    from labkit.grading.feedback import atomic_write

    out = Path(out)
    references = {ex.name: reference_source(ex) for ex in lab.exercises}
    matches: list[Match] = []
    counts: dict[str, int] = {}
    for name in _exercise_names(lab):
        codes = {s: c[name] for s, c in sources.items() if name in c}
        counts[name] = len(codes)
        matches += find_matches(name, codes, references.get(name))
    atomic_write(out / SOURCES, json.dumps(sources, indent=1, sort_keys=True) + "\n")
    atomic_write(out / CSV_NAME, _csv(matches))
    atomic_write(
        out / HTML_NAME, _html(lab.number, lab.title, matches, sources, references, counts)
    )
    return matches


def write_for_batch(out: Path, lab: Any, items: Sequence[tuple[str, Path | None]]) -> list[Match]:
    """Read the submissions' code and write the report (the ``labkit grade`` hook)."""
    return write_report(out, lab, collect_sources(items, lab))


def merge_reports(folders: Sequence[Path], out: Path, lab: Any) -> list[Match]:
    """Rebuild the report of a sharded batch from each shard's extracted sources."""
    sources: dict[str, dict[str, str]] = {}
    for f in folders:
        p = Path(f) / SOURCES
        try:
            part = json.loads(p.read_text())
        except (OSError, ValueError):
            part = {}
        if isinstance(part, dict):
            sources.update(
                {str(s): {str(k): str(v) for k, v in c.items()} for s, c in part.items()}
            )
    return write_report(out, lab, dict(sorted(sources.items())))
