"""The trusted judge: grade submissions in sandboxed kernels, compare in its own process.

For each submission the judge

1. reads the notebook (invalid JSON, a foreign kernel language, shell cells: a status,
   never a crash), turns its code cells into Python and removes shell escapes;
2. starts the grader's own kernel in the sandbox (:mod:`labkit.grading.sandbox`),
   installs the harness (:mod:`labkit.grading._harness`) and runs the cells with per-cell
   and per-submission timeouts and an output cap;
3. for each exercise sends the case inputs as plain data, receives the outputs as plain
   data, validates them (:mod:`labkit.grading.wire`) and compares them here with the
   reference's answers (computed once per batch, in this process);
4. scores 0 any exercise whose call reached its reference or a banned function, or which
   switched the call monitor off (kernel tripwire), or whose source refers to one
   (static scan).

No expected value, assertion or test code is ever sent to the kernel.
"""

from __future__ import annotations

import asyncio
import copy
import hashlib
import importlib
import inspect
import json
import os
import re
import secrets
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import nbformat
import numpy as np

from labkit.grading import grading_mode, static_scan, wire
from labkit.grading.sandbox import Limits, kernel_command
from labkit.labformat import Case, Exercise, Lab, Outcome

__all__ = [
    "CaseResult",
    "ExerciseResult",
    "SubmissionResult",
    "Options",
    "Plan",
    "make_plan",
    "grade_submission",
    "grade_batch",
    "content_hash",
]

_RESULT_MIME = "application/x-labkit-result"
_HARNESS_SRC = Path(__file__).with_name("_harness.py")
_MAX_NOTEBOOK_BYTES = 20 * 1024**2


# ------------------------------------------------------------------------- results


@dataclass
class CaseResult:
    """One case's verdict (hidden cases carry no inputs or expected values)."""

    label: str
    public: bool
    passed: bool
    message: str = ""


@dataclass
class ExerciseResult:
    """Points and feedback for one exercise."""

    name: str
    title: str
    max_points: float
    points: float = 0.0
    status: str = "not graded"
    message: str = ""
    cases: list[CaseResult] = field(default_factory=list)


@dataclass
class SubmissionResult:
    """Everything the judge decided about one submission."""

    student: str
    path: str
    sha256: str
    lab: str
    seed: int
    status: str = "ok"
    notes: list[str] = field(default_factory=list)
    exercises: list[ExerciseResult] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def total(self) -> float:
        """Points scored."""
        return float(sum(e.points for e in self.exercises))

    @property
    def max_total(self) -> float:
        """Points available."""
        return float(sum(e.max_points for e in self.exercises))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (for the manifest)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SubmissionResult:
        """Inverse of :meth:`to_dict`."""
        exs = [
            ExerciseResult(**{**e, "cases": [CaseResult(**c) for c in e["cases"]]})
            for e in d["exercises"]
        ]
        return cls(**{**d, "exercises": exs})


@dataclass(frozen=True)
class Options:
    """How to grade."""

    secure: bool = True
    cell_timeout: float = 30.0
    exercise_timeout: float = 30.0
    submission_timeout: float = 300.0
    startup_timeout: float = 60.0
    max_output_bytes: int = 2 * 1024**2
    limits: Limits = Limits()
    #: run only the cells graded exercises depend on, render no figure (grading_mode.py)
    grading_mode: bool = True


# ------------------------------------------------------------------------- the plan


@dataclass
class PlannedExercise:
    """An exercise with its cases, expected outputs (judge only) and tripwire names."""

    exercise: Exercise
    cases: list[Case]
    public: list[bool]
    expected: list[Any]
    payload: str
    entries: list[tuple[str, str, str | None]]
    tokens: dict[str, str]


@dataclass
class Plan:
    """Cases and expected outputs for one lab and seed, shared by a whole batch."""

    lab: Lab
    seed: int
    exercises: list[PlannedExercise]


def _resolve(dotted: str) -> tuple[str, str, str | None]:
    """Return (module, qualname, source file) of a dotted name, as the call monitor matches it."""
    parts = dotted.split(".")
    for i in range(len(parts) - 1, 0, -1):
        mod_name = ".".join(parts[:i])
        try:
            obj: Any = importlib.import_module(mod_name)
        except ImportError:
            continue
        try:
            for p in parts[i:]:
                obj = getattr(obj, p)
        except AttributeError:
            return mod_name, ".".join(parts[i:]), None
        mod = getattr(obj, "__module__", None) or mod_name
        qual = getattr(obj, "__qualname__", None) or ".".join(parts[i:])
        try:
            src = inspect.getsourcefile(obj)
        except TypeError:
            src = None
        return str(mod), str(qual), src
    return parts[0], ".".join(parts[1:]), None


def _banned_names(ex: Exercise) -> list[str]:
    return [ex.reference_name, *ex.banned]


def make_plan(lab: Lab, seed: int, *, public_only: bool = False) -> Plan:
    """Generate every exercise's cases (hidden ones from ``seed``) and expected outputs."""
    planned = []
    for k, ex in enumerate(lab.exercises):
        cases: list[Case] = []
        public: list[bool] = []
        if ex.kind == "variable":
            cases, public = [Case(label="value")], [True]
        else:
            pub = list(ex.public_cases())
            cases += pub
            public += [True] * len(pub)
            if ex.hidden_cases is not None and not public_only:
                hid = list(ex.hidden_cases(np.random.default_rng([seed, k])))
                cases += hid
                public += [False] * len(hid)
        expected, keep_c, keep_p = [], [], []
        for c, p in zip(cases, public, strict=True):
            try:
                if ex.kind == "variable":
                    e = ex.reference()
                else:
                    e = ex.reference(*copy.deepcopy(c.args), **copy.deepcopy(dict(c.kwargs)))
            except Exception:  # noqa: BLE001 - a bad generated case is dropped, never held against anyone
                continue
            expected.append(e)
            keep_c.append(c)
            keep_p.append(p)
        payload = (
            wire.dumps_cases([(c.args, c.kwargs) for c in keep_c])
            if ex.kind == "function"
            else "[{}]"
        )
        names = _banned_names(ex)
        entries = [_resolve(n) for n in names]
        tokens = {}
        for (mod, qual, _src), dotted in zip(entries, names, strict=True):
            tokens[qual.split(".")[0] if qual else mod.rsplit(".", 1)[-1]] = dotted
        planned.append(PlannedExercise(ex, keep_c, keep_p, expected, payload, entries, tokens))
    return Plan(lab, seed, planned)


# ------------------------------------------------------------------------- kernel side


def _kernel_env(own: Path, secure: bool) -> dict[str, str]:
    home = "/tmp/home" if secure else str(own / "home")
    if not secure:
        (own / "home" / ".mpl").mkdir(parents=True, exist_ok=True)
    return {
        "PATH": "/usr/local/bin:/usr/bin:/bin",
        "HOME": home,
        "LANG": "C.UTF-8",
        "LC_ALL": "C.UTF-8",
        "MPLBACKEND": "agg",
        "MPLCONFIGDIR": f"{home}/.mpl",
        "IPYTHONDIR": f"{home}/.ipython",
        "LABKIT_GRADED": "1",
        grading_mode.ENV: "1",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "PYTHONDONTWRITEBYTECODE": "1",
        "JUPYTER_PLATFORM_DIRS": "1",
        "PYDEVD_DISABLE_FILE_VALIDATION": "1",
        "TMPDIR": "/tmp" if secure else str(own / "home"),
    }


def _copy_mpl_cache(own: Path) -> None:
    try:
        import matplotlib

        cache = Path(matplotlib.get_cachedir())
    except Exception:  # noqa: BLE001 - no cache: matplotlib rebuilds it, only slower
        return
    dst = own / "mpl"
    dst.mkdir(exist_ok=True)
    for f in cache.glob("fontlist-*.json"):
        shutil.copy2(f, dst / f.name)
    if not any(dst.iterdir()):
        pass


def _make_manager(own: Path, argv: list[str], env: dict[str, str], context: Any) -> Any:
    from jupyter_client import AsyncKernelManager
    from jupyter_client.kernelspec import KernelSpec

    class SandboxKernelManager(AsyncKernelManager):
        def client(self, **kwargs: Any) -> Any:
            kwargs.setdefault("context", self.context)
            return super().client(**kwargs)

    extra = {"context": context} if context is not None else {}
    km = SandboxKernelManager(transport="ipc", ip=str(own / "k"), **extra)
    km.connection_file = str(own / "conn.json")
    km._kernel_spec = KernelSpec(
        argv=argv,
        display_name="labkit sandbox",
        language="python",
        interrupt_mode="message",
        env={},
    )
    return km


class _Discard(dict):  # type: ignore[type-arg]
    def __setitem__(self, key: Any, value: Any) -> None:
        return None


def _client_class() -> type:
    from nbclient import NotebookClient

    class GradingClient(NotebookClient):
        """nbclient that keeps no outputs: errors and harness results only, output capped."""

        def __init__(self, *a: Any, **kw: Any) -> None:
            super().__init__(*a, **kw)
            self.labkit_results: dict[str, str] = {}
            self.labkit_errors: list[tuple[int, str]] = []
            self.labkit_output_bytes = 0
            self.labkit_harness_index = -1

        def output(self, outs: Any, msg: dict[str, Any], display_id: Any, cell_index: int) -> Any:
            content = msg.get("content", {})
            if cell_index == self.labkit_harness_index and msg["msg_type"] == "display_data":
                data = content.get("data", {})
                if _RESULT_MIME in data and isinstance(data[_RESULT_MIME], str):
                    text = data[_RESULT_MIME]
                    try:
                        nonce = json.loads(text).get("nonce")
                    except (ValueError, AttributeError):
                        nonce = None
                    if isinstance(nonce, str):
                        self.labkit_results[nonce] = text
                    return None
            size = len(json.dumps(content, default=str)) if self.labkit_output_bytes < 10**9 else 0
            self.labkit_output_bytes += size
            if msg["msg_type"] == "error" and len(self.labkit_errors) < 20:
                ename = str(content.get("ename", "Error"))[:80]
                evalue = str(content.get("evalue", ""))[:200]
                self.labkit_errors.append((cell_index, f"{ename}: {evalue}"))
            return None

        def handle_comm_msg(self, outs: Any, msg: dict[str, Any], cell_index: int) -> None:
            return None

    return GradingClient


# ------------------------------------------------------------------------- one submission


def content_hash(data: bytes) -> str:
    """SHA-256 of a submission's bytes (re-runs skip unchanged submissions)."""
    return hashlib.sha256(data).hexdigest()


def _notebook_cells(data: bytes) -> tuple[list[str] | None, list[str]]:
    """Code cell sources, and notes; ``None`` if the file is not a usable notebook."""
    notes: list[str] = []
    try:
        raw = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        return None, [f"invalid notebook: not valid JSON ({str(exc)[:120]})"]
    if not isinstance(raw, dict) or not isinstance(raw.get("cells"), list):
        return None, ["invalid notebook: no list of cells"]
    meta = raw.get("metadata") if isinstance(raw.get("metadata"), dict) else {}
    lang = None
    ks = meta.get("kernelspec") if isinstance(meta.get("kernelspec"), dict) else {}
    li = meta.get("language_info") if isinstance(meta.get("language_info"), dict) else {}
    lang = ks.get("language") or li.get("name")
    if lang and str(lang).lower() != "python":
        notes.append(
            f"the notebook's metadata names kernel language {str(lang)[:40]!r}; "
            "it was graded with the grader's own Python kernel"
        )
    sources = []
    for cell in raw["cells"]:
        if not isinstance(cell, dict) or cell.get("cell_type") != "code":
            continue
        src = cell.get("source", "")
        if isinstance(src, list):
            src = "".join(s for s in src if isinstance(s, str))
        if isinstance(src, str):
            sources.append(src)
    return sources, notes


def _categorise(message: str) -> str:
    m = message.lower()
    if "shape" in m:
        return "wrong shape"
    if "nan" in m or "inf" in m:
        return "NaN or inf in the result"
    if "tuple" in m or "dict" in m or "expected" in m and "got" in m and "array" in m:
        return "wrong type or structure"
    return "values outside the tolerance"


def _judge_case(ex: Exercise, got: Any, expected: Any, case: Case) -> Outcome:
    try:
        out = ex.judge(got, expected, case)
        return out if isinstance(out, Outcome) else Outcome(False, "could not compare the result")
    except Exception as exc:  # noqa: BLE001 - a result the comparison cannot handle is wrong
        return Outcome(False, f"the result could not be compared ({type(exc).__name__})")


def _score_exercise(
    pe: PlannedExercise,
    reply: dict[str, Any] | None,
    static_hits: list[str],
    runtime_hits: list[str],
    tampered: list[str],
    fallback: str,
) -> ExerciseResult:
    ex = pe.exercise
    res = ExerciseResult(ex.name, ex.title, float(ex.points))
    if static_hits or runtime_hits:
        names = sorted(set(static_hits) | set(runtime_hits))
        res.status = "banned call"
        res.message = (
            f"0 points: `{ex.name}` calls {', '.join(f'`{n}`' for n in names)} (directly, or "
            "through a notebook name or helper it uses), which is the reference solution or a "
            "shortcut not allowed in this exercise. Write that step yourself."
        )
        return res
    if tampered:
        res.status = "tampering"
        res.message = (
            "0 points: while this exercise was graded the notebook "
            + "; ".join(sorted(set(tampered)))
            + ". Exercises are graded outside your notebook; such code only costs points."
        )
        return res
    if reply is not None and reply.get("timed_out"):
        res.status = "timeout"
        res.message = (
            "0 points: the function did not return within the time limit (an endless loop?)."
        )
        return res
    if reply is None:
        res.status = fallback
        res.message = {
            "kernel died": "0 points: the kernel died before this exercise was graded "
            "(os._exit, a crash, or running out of memory).",
            "timeout": "0 points: the notebook ran out of time before this exercise was graded.",
        }.get(fallback, f"0 points: {fallback}.")
        return res
    results = reply.get("results")
    if not isinstance(results, list) or len(results) != len(pe.cases):
        res.status = "no result"
        res.message = "0 points: the grader received no usable result for this exercise."
        return res
    if any(isinstance(r, dict) and r.get("missing") for r in results):
        res.status = "missing"
        res.message = (
            f"0 points: no {'function' if ex.kind == 'function' else 'variable'} called "
            f"`{ex.name}` after running the notebook; keep the exercise's name exactly."
        )
        return res
    n_pass, errors = 0, []
    for case, public, expected, r in zip(pe.cases, pe.public, pe.expected, results, strict=True):
        label = case.label or ("public case" if public else "hidden case")
        if not isinstance(r, dict):
            r = {"ok": False, "error": "no result"}
        if r.get("ok"):
            try:
                got = wire.decode(r.get("value"))
            except wire.WireError as exc:
                out = Outcome(False, f"the result is not plain data ({exc})")
            except RecursionError:
                out = Outcome(False, "the result is nested too deeply")
            else:
                out = _judge_case(ex, got, expected, case)
        else:
            err = str(r.get("error", "no result"))[:300]
            errors.append(err)
            if err.startswith("NotImplementedError"):
                out = Outcome(False, "not implemented yet")
            elif err == "interrupted":
                out = Outcome(False, "timed out (interrupted at the time limit)")
            else:
                out = Outcome(False, err if public else err.split(":")[0])
        n_pass += out.passed
        msg = (
            out.message
            if public or out.passed
            else _categorise(out.message)
            if r.get("ok")
            else out.message
        )
        res.cases.append(CaseResult(label, public, bool(out.passed), msg))
    n = len(pe.cases)
    res.points = round(float(ex.points) * n_pass / n, 4) if n else 0.0
    n_pub = sum(pe.public)
    pub_ok = sum(c.passed for c in res.cases if c.public)
    hid_ok = n_pass - pub_ok
    if errors and all(e.startswith("NotImplementedError") for e in errors) and n_pass == 0:
        res.status = "not implemented"
        res.message = "0 points: still raises NotImplementedError."
    else:
        res.status = "passed" if n_pass == n else ("partial" if n_pass else "failed")
        parts = [f"{pub_ok}/{n_pub} public"]
        if n - n_pub:
            parts.append(f"{hid_ok}/{n - n_pub} hidden")
        res.message = f"{res.points:g}/{ex.points:g} points: " + ", ".join(parts) + " cases passed."
    return res


def _prelude(plan: Plan, wait_read_only: str | None = None) -> str:
    cfg = json.dumps(
        {
            "entries": [
                [m, q, f, pe.exercise.name] for pe in plan.exercises for (m, q, f) in pe.entries
            ],
            "wait_read_only": wait_read_only,
        }
    )
    src = _HARNESS_SRC.read_text()
    return (
        "def __labkit_install():\n"
        "    import sys, types, builtins\n"
        "    m = types.ModuleType('_labkit_harness')\n"
        "    m.__dict__['__builtins__'] = dict(builtins.__dict__)\n"
        f"    exec(compile({src!r}, '<labkit-harness>', 'exec'), m.__dict__)\n"
        "    sys.modules['_labkit_harness'] = m\n"
        "    ip = get_ipython()\n"
        f"    m.install({cfg!r}, ip.user_ns, ip.display_pub.publish)\n"
        "__labkit_install()\n"
        "del __labkit_install\n"
    )


def _records_for(records: list[Any], name: str, graded: set[str]) -> tuple[list[str], list[str]]:
    """(reference/banned hits, tampering) that apply to exercise ``name``."""
    hits, tamper = [], []
    for rec in records:
        if not (isinstance(rec, list) and len(rec) == 3):
            continue
        kind, what, exs = str(rec[0]), str(rec[1])[:120], rec[2]
        applies = (exs is None and name not in graded) or (isinstance(exs, list) and name in exs)
        if not applies:
            continue
        if kind in ("reference", "banned"):
            hits.append(what)
        elif kind == "tamper":
            tamper.append(f"tried to switch off or inspect the grader ({what})")
        elif kind == "process":
            tamper.append(f"started a process ({what})")
    return hits, tamper


async def grade_submission(
    path: Path,
    student: str,
    plan: Plan,
    opts: Options,
    *,
    context: Any = None,
    scratch: Path | None = None,
) -> SubmissionResult:
    """Grade one notebook; never raises for anything the submission does."""
    t0 = time.perf_counter()
    data = b""
    try:
        with open(path, "rb") as fh:
            data = fh.read(_MAX_NOTEBOOK_BYTES + 1)
    except OSError as exc:
        res = SubmissionResult(
            student,
            str(path),
            "",
            plan.lab.number,
            plan.seed,
            status="unreadable",
            notes=[f"could not read the file: {exc.strerror}"],
        )
        res.exercises = [
            _score_exercise(pe, None, [], [], [], "unreadable file") for pe in plan.exercises
        ]
        return res
    res = SubmissionResult(student, str(path), content_hash(data), plan.lab.number, plan.seed)
    if len(data) > _MAX_NOTEBOOK_BYTES:
        res.status = "too large"
        res.notes.append(
            "the notebook is larger than 20 MB (clear the outputs and hand it in again)"
        )
        res.exercises = [
            _score_exercise(pe, None, [], [], [], "notebook too large") for pe in plan.exercises
        ]
        return res
    sources, notes = _notebook_cells(data)
    res.notes += notes
    if sources is None:
        res.status = "invalid notebook"
        res.exercises = [
            _score_exercise(pe, None, [], [], [], "invalid notebook") for pe in plan.exercises
        ]
        res.seconds = time.perf_counter() - t0
        return res
    cells = static_scan.python_cells(sources)
    n_shell = sum(c.shell_removed for c in cells)
    if n_shell:
        res.notes.append(f"{n_shell} shell command(s) (`!cmd`, `%%bash`, ...) were skipped")
    defs = static_scan.defined_names(cells)
    static_hits = {}
    for pe in plan.exercises:
        refs = static_scan.closure_names(defs, pe.exercise.name)
        static_hits[pe.exercise.name] = static_scan.banned_uses(refs, pe.tokens)
    try:
        run_cells = (
            grading_mode.plan_cells(cells, [pe.exercise.name for pe in plan.exercises])
            if opts.grading_mode
            else cells
        )
        replies, fallback, kernel_notes = await _run_kernel(run_cells, plan, opts, context, scratch)
    except Exception as exc:  # noqa: BLE001 - a grader-side failure: this submission only
        replies, fallback, kernel_notes = (
            {},
            "grader error",
            [f"grader error: {type(exc).__name__}: {exc}"],
        )
        res.status = "grader error"
    res.notes += kernel_notes
    graded: set[str] = set()
    all_records: list[Any] = []
    for pe in plan.exercises:
        name = pe.exercise.name
        reply = replies.get(name)
        if reply is not None:
            all_records += (
                reply.get("records", []) if isinstance(reply.get("records"), list) else []
            )
        hits, tamper = _records_for(all_records, name, graded)
        er = _score_exercise(pe, reply, static_hits[name], hits, tamper, fallback)
        if er.status == "missing":
            near = static_scan.near_names(defs, name)
            if near:
                er.message += f" Found {', '.join(f'`{n}`' for n in near)}: was it renamed?"
        graded.add(name)
        res.exercises.append(er)
    if (
        res.status == "ok"
        and fallback != "not graded"
        and any(e.status == fallback for e in res.exercises)
    ):
        res.status = fallback
    res.seconds = time.perf_counter() - t0
    return res


async def _run_kernel(
    cells: list[static_scan.PreparedCell],
    plan: Plan,
    opts: Options,
    context: Any,
    scratch: Path | None,
) -> tuple[dict[str, dict[str, Any]], str, list[str]]:
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    notes: list[str] = []
    replies: dict[str, dict[str, Any]] = {}
    own = Path(tempfile.mkdtemp(prefix="labkit-sbx-", dir=scratch))
    deadline = time.monotonic() + opts.submission_timeout
    fallback = "not graded"
    km = None
    client = None
    try:
        _copy_mpl_cache(own)
        argv = kernel_command(own, opts.limits, secure=opts.secure)
        env = _kernel_env(own, opts.secure)
        km = _make_manager(own, argv, env, context)
        sink = nbformat.v4.new_notebook()
        sink["cells"] = _Discard()  # nbclient stores each executed cell back; we keep none
        client = _client_class()(
            sink,
            km=km,
            timeout=int(opts.cell_timeout),
            allow_errors=True,
            startup_timeout=int(opts.startup_timeout),
            iopub_timeout=4,
            shutdown_kernel="immediate",
            record_timing=False,
        )

        async def execute(source: str, index: int, timeout: float) -> str:
            client.timeout = max(1, int(min(timeout, deadline - time.monotonic())))
            cell = nbformat.v4.new_code_cell(source)
            await client.async_execute_cell(cell, index, store_history=False)
            return "ok"

        debug = os.environ.get(
            "LABKIT_JUDGE_DEBUG"
        )  # a folder for kernel stderr (grader development)
        err_out: Any = subprocess.DEVNULL
        if debug:
            err_out = open(Path(debug) / f"{own.name}.stderr", "wb")  # noqa: SIM115
        await km.start_kernel(
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=err_out,
            stdin=subprocess.DEVNULL,
            cwd=str(own),
        )
        await client.async_start_new_kernel_client()
        alive = True
        try:
            await execute(
                _prelude(plan, str(own) if opts.secure else None), 0, opts.startup_timeout
            )
        except (CellTimeoutError, DeadKernelError):
            return {}, "grader error", ["the grading kernel did not start"]
        for c in cells:
            if time.monotonic() >= deadline:
                fallback = "timeout"
                notes.append(f"the notebook exceeded the {opts.submission_timeout:g} s limit")
                alive = False
                break
            try:
                await execute(c.source, c.index + 1, opts.cell_timeout)
            except CellTimeoutError:
                notes.append(
                    f"code cell {c.index + 1} exceeded the {opts.cell_timeout:g} s cell limit and "
                    "was interrupted"
                )
                if not await _recover(km, execute, client):
                    fallback, alive = "timeout", False
                    break
            except DeadKernelError:
                notes.append(f"the kernel died in code cell {c.index + 1}")
                fallback, alive = "kernel died", False
                break
        if client.labkit_output_bytes > opts.max_output_bytes:
            notes.append(
                f"the notebook printed {client.labkit_output_bytes / 1e6:.1f} MB of output "
                "(output is not kept)"
            )
        for idx, err in client.labkit_errors[:5]:
            notes.append(f"code cell {idx}: {err}")
        if alive:
            for pe in plan.exercises:
                if time.monotonic() >= deadline:
                    fallback = "timeout"
                    notes.append("time ran out while calling the exercises")
                    break
                nonce = secrets.token_hex(16)
                code = (
                    "__import__('sys').modules['_labkit_harness'].call("
                    f"{pe.exercise.name!r}, {pe.exercise.kind!r}, {nonce!r}, {pe.payload!r})"
                )
                client.labkit_harness_index = 10**6
                try:
                    await execute(code, 10**6, opts.exercise_timeout)
                except CellTimeoutError:
                    notes.append(
                        f"`{pe.exercise.name}` exceeded the {opts.exercise_timeout:g} s limit"
                    )
                    replies[pe.exercise.name] = {"timed_out": True}
                    if not await _recover(km, execute, client):
                        fallback = "timeout"
                        break
                except DeadKernelError:
                    notes.append(f"the kernel died while `{pe.exercise.name}` was called")
                    fallback = "kernel died"
                    break
                text = client.labkit_results.pop(nonce, None)
                if text is not None and len(text) < 256 * 1024**2:
                    try:
                        reply = json.loads(text)
                    except ValueError:
                        reply = None
                    if isinstance(reply, dict):
                        replies[pe.exercise.name] = reply
        return replies, fallback, notes
    finally:
        if client is not None:
            _cancel_stale_pollers(client)
        if client is not None and getattr(client, "kc", None) is not None:
            try:
                client.kc.stop_channels()  # before the kernel (and maybe its context) goes
            except Exception:  # noqa: BLE001
                pass
        if km is not None:
            try:
                await km.shutdown_kernel(now=True)
            except Exception:  # noqa: BLE001 - already dead is fine
                pass
            try:
                await km.cleanup_resources()
            except Exception:  # noqa: BLE001
                pass
        shutil.rmtree(own, ignore_errors=True)


def _cancel_stale_pollers(client: Any) -> None:
    """Nbclient leaves a timed-out cell's IOPub poller running; it would swallow later outputs."""
    for task in asyncio.all_tasks():
        coro = task.get_coro()
        frame = getattr(coro, "cr_frame", None)
        if (
            getattr(coro, "__name__", "") in ("_async_poll_output_msg", "_async_poll_kernel_alive")
            and frame is not None
            and frame.f_locals.get("self") is client
        ):
            task.cancel()


async def _recover(km: Any, execute: Callable[..., Any], client: Any = None) -> bool:
    """After a timeout: interrupt, and check the kernel answers again within 10 s."""
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    if client is not None:
        _cancel_stale_pollers(client)
    try:
        await km.interrupt_kernel()
        await execute("pass", 10**6 + 1, 10)
        return True
    except (CellTimeoutError, DeadKernelError, RuntimeError):
        return False


# ------------------------------------------------------------------------- batches


def find_submissions(folder: Path) -> list[tuple[str, Path | None]]:
    """``(student, notebook)`` for ``<student>.ipynb`` files and ``<student>/`` folders."""
    out: list[tuple[str, Path | None]] = []
    folder = Path(folder)
    for p in sorted(folder.iterdir()):
        if p.name.startswith("."):
            continue
        if p.is_file() and p.suffix == ".ipynb":
            out.append((p.stem, p))
        elif p.is_dir():
            nbs = sorted(q for q in p.rglob("*.ipynb") if ".ipynb_checkpoints" not in q.parts)
            out.append((p.name, nbs[0] if len(nbs) == 1 else _pick(nbs)))
    return out


def _pick(nbs: list[Path]) -> Path | None:
    """Several notebooks in a student's folder: prefer one named like a lab (NN_*.ipynb)."""
    labs = [n for n in nbs if re.match(r"^\d\d_", n.name)]
    return labs[0] if labs else (nbs[0] if nbs else None)


def _zmq_context() -> Any:
    import zmq
    import zmq.asyncio

    ctx = zmq.asyncio.Context()
    ctx.setsockopt(zmq.MAXMSGSIZE, 256 * 1024**2)
    return ctx


async def grade_batch(
    items: Sequence[tuple[str, Path | None]],
    plan: Plan,
    opts: Options,
    *,
    workers: int = 1,
    on_done: Callable[[SubmissionResult], None] | None = None,
) -> list[SubmissionResult]:
    """Grade many submissions, ``workers`` kernels at a time; results in input order."""
    sem = asyncio.Semaphore(max(1, workers))
    ctx = _zmq_context()
    scratch = Path(tempfile.mkdtemp(prefix="labkit-judge-"))

    async def one(student: str, path: Path | None) -> SubmissionResult:
        async with sem:
            if path is None:
                res = SubmissionResult(
                    student,
                    "",
                    "",
                    plan.lab.number,
                    plan.seed,
                    status="no notebook",
                    notes=["no notebook found in the student's folder"],
                )
                res.exercises = [
                    _score_exercise(pe, None, [], [], [], "no notebook") for pe in plan.exercises
                ]
            else:
                try:
                    res = await asyncio.wait_for(
                        grade_submission(path, student, plan, opts, context=ctx, scratch=scratch),
                        opts.submission_timeout + opts.startup_timeout + 60,
                    )
                except asyncio.TimeoutError:
                    res = SubmissionResult(
                        student,
                        str(path),
                        "",
                        plan.lab.number,
                        plan.seed,
                        status="timeout",
                        notes=["grading this submission took too long"],
                    )
                    res.exercises = [
                        _score_exercise(pe, None, [], [], [], "timeout") for pe in plan.exercises
                    ]
            if on_done is not None:
                on_done(res)
            return res

    try:
        return list(await asyncio.gather(*(one(s, p) for s, p in items)))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
        ctx.destroy(linger=0)


def default_workers() -> int:
    """One kernel per core."""
    return max(
        1,
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1),
    )
