"""Cases, expected values and verdicts (in a judge worker, never in the student's kernel).

- :func:`submission_seed` draws a submission's hidden-case seed from the batch seed, the
  student id and the notebook's content: a changed notebook gets new hidden cases, so
  values leaked from an earlier grading are worth nothing;
- :func:`plan_exercises` generates each exercise's public and hidden cases and the
  reference's answers to them;
- :func:`score_exercise` turns the kernel's replies (untrusted JSON text) into points and
  feedback. Student-controlled text appears only as short, sanitised code spans, and
  for hidden cases only as a category from a fixed list.
"""

from __future__ import annotations

import builtins
import copy
import hashlib
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from labkit.grading import wire
from labkit.grading.results import CaseResult, ExerciseResult
from labkit.grading.text import clean, code, identifier
from labkit.labformat import Case, Exercise, Lab, Outcome
from labkit.labformat.answers import error_advice, mutation_outcome

__all__ = [
    "PlannedExercise",
    "Reply",
    "submission_seed",
    "plan_exercises",
    "score_exercise",
    "BUILTIN_ERRORS",
]

#: Exception names a hidden case's feedback may show (Python's own; nothing else).
BUILTIN_ERRORS = frozenset(
    n
    for n in dir(builtins)
    if isinstance(getattr(builtins, n), type) and issubclass(getattr(builtins, n), BaseException)
)
_PROCESS_EVENTS = frozenset(
    {
        "os.fork",
        "os.forkpty",
        "os.system",
        "os.exec",
        "os.posix_spawn",
        "os.spawn",
        "subprocess.Popen",
        "pty.spawn",
    }
)
_TAMPER_TEXT = {
    "sys.setprofile": "switched the call monitor off (sys.setprofile)",
    "sys.settrace": "installed a tracer (sys.settrace)",
    "ctypes.dlopen": "loaded native code (ctypes)",
    "ctypes.dlsym": "loaded native code (ctypes)",
    "ctypes.addressof": "used raw memory (ctypes)",
    "ctypes.cdata": "used raw memory (ctypes)",
    "ctypes.string_at": "read raw memory (ctypes)",
    "ctypes.wstring_at": "read raw memory (ctypes)",
    "the call monitor had been switched off": "had switched the call monitor off",
    "the call monitor was switched off during the call": "switched the call monitor off",
}


def submission_seed(batch_seed: int, student: str, sha256: str) -> int:
    """Return the hidden-case seed of one submission (deterministic, content-dependent)."""
    digest = hashlib.sha256(f"{int(batch_seed)}|{student}|{sha256}".encode()).digest()
    return int.from_bytes(digest[:4], "big") >> 1


@dataclass
class PlannedExercise:
    """An exercise with its cases and expected outputs (judge side only)."""

    exercise: Exercise
    index: int
    public_cases: list[Case]
    public_expected: list[Any]
    hidden_cases: list[Case]
    hidden_expected: list[Any]

    def payload(self, hidden: bool) -> str:
        """Return the plain-data case inputs the kernel receives for one phase."""
        cases = self.hidden_cases if hidden else self.public_cases
        if self.exercise.kind != "function":
            return "[{}]" if not hidden else "[]"
        return wire.dumps_cases([(c.args, c.kwargs) for c in cases])

    @property
    def n_cases(self) -> int:
        """All cases."""
        return len(self.public_cases) + len(self.hidden_cases)


def _expected(ex: Exercise, cases: list[Case]) -> tuple[list[Case], list[Any]]:
    keep, exp = [], []
    for c in cases:
        try:
            e = (
                ex.reference()
                if ex.kind == "variable"
                else ex.reference(*copy.deepcopy(c.args), **copy.deepcopy(dict(c.kwargs)))
            )
        except Exception:  # noqa: BLE001 - a bad generated case is dropped, never held against anyone
            continue
        keep.append(c)
        exp.append(e)
    return keep, exp


def public_plan(lab: Lab) -> dict[str, tuple[list[Case], list[Any]]]:
    """Public cases and expected values of every exercise (independent of any seed)."""
    out = {}
    for ex in lab.exercises:
        cases = [Case(label="value")] if ex.kind == "variable" else list(ex.public_cases())
        out[ex.name] = _expected(ex, cases)
    return out


def plan_exercises(
    lab: Lab,
    seed: int,
    *,
    public_only: bool = False,
    public: dict[str, tuple[list[Case], list[Any]]] | None = None,
) -> list[PlannedExercise]:
    """Every exercise's cases (hidden ones from ``seed``) and expected outputs."""
    public = public or public_plan(lab)
    planned = []
    for k, ex in enumerate(lab.exercises):
        pub_c, pub_e = public[ex.name]
        hid_c: list[Case] = []
        hid_e: list[Any] = []
        if ex.kind == "function" and ex.hidden_cases is not None and not public_only:
            hid_c, hid_e = _expected(ex, list(ex.hidden_cases(np.random.default_rng([seed, k]))))
        planned.append(PlannedExercise(ex, k, list(pub_c), list(pub_e), hid_c, hid_e))
    return planned


@dataclass
class Reply:
    """How one graded call ended, as the judge saw it (``text`` is the kernel's answer)."""

    status: str  # ok | timeout | died | skipped
    text: str | None = None
    nonce: str = ""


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


#: The text of a graded call's reply that the judge did not read (larger than it accepts).
TOO_LARGE = "\0too large"


def _parse(reply: Reply | None, n: int) -> tuple[list[Any] | None, list[Any], str | None]:
    """(results, records, problem) from a reply; ``problem`` names what was unusable."""
    if reply is None or reply.text is None:
        return None, [], None
    if reply.text == TOO_LARGE or len(reply.text) > 300 * 1024**2:
        return None, [], "the kernel's answer was too large"
    try:
        data = json.loads(reply.text)
    except (ValueError, RecursionError, MemoryError):
        return None, [], "the kernel's answer was not valid JSON"
    if not isinstance(data, dict) or data.get("nonce") != reply.nonce:
        return None, [], "the kernel's answer did not belong to this call"
    results, records, monitor = data.get("results"), data.get("records"), data.get("monitor")
    if (
        not isinstance(records, list)
        or not isinstance(monitor, dict)
        or monitor.get("armed") is not True
    ):
        return None, [], "the grader's call monitor did not report (was it switched off?)"
    if monitor.get("hooks") is not True:
        records = [*records, ["tamper", "the call monitor was switched off during the call", None]]
    if not isinstance(results, list) or len(results) != n:
        return None, records, None
    return results, records, None


def _where(r: dict[str, Any], with_text: bool = True) -> str:
    """``in `f`, line 3 of its cell: `return a / b``` from the kernel's (sanitised) report.

    Without ``with_text`` (hidden cases) the source line is left out: the kernel chooses
    that text (``linecache`` can be rewritten), so it could carry the hidden inputs.
    """
    w = r.get("where")
    if not (isinstance(w, list) and len(w) == 3):
        return ""
    func, line, text = identifier(w[0]), w[1], w[2]
    if not isinstance(line, int) or isinstance(line, bool) or line <= 0:
        return ""
    src = f": {code(text, 120)}" if with_text and clean(text, 120) else ""
    return f" (in `{func}`, line {line} of its cell{src})"


def _mutated(r: dict[str, Any], name: str) -> Outcome | None:
    """Return the "changed its input in place" verdict from the kernel's report, if any."""
    moved = r.get("changed")
    if not isinstance(moved, list) or not moved:
        return None
    first = moved[0]
    if not (isinstance(first, list) and len(first) == 4):
        return None
    arg, pos, n_changed, n_values = first
    ints = all(isinstance(v, int) and not isinstance(v, bool) for v in (pos, n_changed, n_values))
    if not ints:
        return None
    arg = identifier(arg) if arg else ""
    return mutation_outcome(name, "" if arg == "?" else arg, pos, n_changed, n_values)


def _case_outcome(
    pe: PlannedExercise, r: Any, case: Case, expected: Any, public: bool
) -> tuple[Outcome, str | None]:
    """(outcome, error kind) of one case's result."""
    ex = pe.exercise
    if not isinstance(r, dict):
        return Outcome(False, "no result"), "none"
    if r.get("ok") is True:
        try:
            got = wire.decode(r.get("value"))
        except wire.WireError as exc:
            return Outcome(False, f"the result is not plain data ({clean(exc, 100)})"), None
        except (RecursionError, MemoryError):
            return Outcome(False, "the result is nested too deeply"), None
        out = _judge_case(ex, got, expected, case)
        mut = _mutated(r, ex.name)
        if mut is not None:  # the same verdict as labkit.check: the input changed in place
            extra = f" Besides, {out.message}" if not out.passed else ""
            return Outcome(False, mut.message + extra, mut.diagnosis, "mutated"), None
        return out, None
    if r.get("bad_value") is not None:
        detail = f": {code(r.get('bad_value'), 120)}" if public else ""
        return Outcome(False, f"returned a value that is not plain data{detail}"), "bad value"
    err = r.get("error")
    if err == "interrupted":
        return Outcome(False, "timed out (interrupted at the time limit)"), "interrupted"
    ename = str(r.get("ename", "Exception"))
    ename = ename if ename in BUILTIN_ERRORS else "Exception"
    if ename == "NotImplementedError":
        return Outcome(False, "not implemented yet"), "stub"
    where = _where(r, with_text=public)
    advice = error_advice(ename, str(err))  # our own fixed sentences, chosen by the message
    tail = where + (f": {advice}" if advice else "")
    raised = f"raised {ename}" if ename != "Exception" else "raised an exception"
    if public:
        return Outcome(False, f"{ename}: {code(err, 200)}{tail}", raised + tail), "error"
    return Outcome(False, raised + tail, raised + tail), "error"


def _records(records: list[Any], pe: PlannedExercise) -> tuple[list[str], list[str]]:
    """(banned names reached, tampering notes) from the monitor's records."""
    banned = set(pe.exercise.banned) | {pe.exercise.reference_name}
    hits, tamper = [], []
    for rec in records[:200]:
        if not (isinstance(rec, list) and len(rec) == 3):
            continue
        kind, what, current = rec
        if current not in (None, pe.exercise.name):
            continue
        what = str(what)
        if kind == "banned":
            match = next(
                (b for b in banned if what == b or what.endswith("." + b.rsplit(".", 1)[-1])), None
            )
            if match:
                hits.append(match)
        elif kind == "tamper":
            tamper.append(_TAMPER_TEXT.get(what, "tried to switch off or inspect the grader"))
        elif kind == "process":
            known = what if what in _PROCESS_EVENTS else "a process"
            tamper.append(f"started a process ({code(known, 40)})")
    return hits, tamper


_FALLBACK = {
    "kernel died": "0 points: the kernel died before this exercise was graded "
    "(os._exit, a crash, or running out of memory).",
    "timeout": "0 points: the notebook ran out of time before this exercise was graded.",
}


def score_exercise(
    pe: PlannedExercise,
    public: Reply | None,
    hidden: Reply | None,
    *,
    static_hits: list[str],
    refused: list[str],
    fallback: str,
    near: list[str] | None = None,
) -> ExerciseResult:
    """Points and feedback for one exercise from its replies (see the module docstring)."""
    ex = pe.exercise
    res = ExerciseResult(ex.name, ex.title, float(ex.points))
    n_pub, n_hid = len(pe.public_cases), len(pe.hidden_cases)
    pub_results, pub_records, pub_problem = _parse(public, n_pub)
    hid_results, hid_records, hid_problem = _parse(hidden, n_hid) if n_hid else (None, [], None)
    hits, tamper = _records(pub_records + hid_records, pe)
    if "\0unknown" in refused:
        tamper.append("asked the grader for a function it does not compute")
        refused = [n for n in refused if n != "\0unknown"]
    names = sorted(set(static_hits) | set(refused) | set(hits))
    if names:
        res.status = "banned call"
        res.message = (
            f"0 points: `{ex.name}` calls {', '.join(f'`{n}`' for n in names)} (directly, or "
            "through a notebook name or helper it uses), which is the reference solution or a "
            "shortcut not allowed in this exercise. Write that step yourself."
        )
        return res
    problem = pub_problem or hid_problem
    if problem and "monitor" in problem:
        tamper.append("switched the grader's call monitor off")
    if tamper:
        res.status = "tampering"
        res.message = (
            "0 points: while this exercise was graded the notebook "
            + "; ".join(sorted(set(tamper)))
            + ". Exercises are graded outside your notebook; such code only costs points."
        )
        return res
    if any(r is not None and r.status == "timeout" for r in (public, hidden)):
        res.status = "timeout"
        res.message = (
            "0 points: the function did not return within the time limit (an endless loop?)."
        )
        return res
    first = public if n_pub else hidden  # an exercise may have hidden cases only
    if n_pub == 0:
        pub_results = []
    if first is None or first.status in ("died", "skipped") or first.text is None:
        res.status = fallback if fallback != "not graded" else "no result"
        res.message = _FALLBACK.get(fallback, f"0 points: {fallback}.")
        if res.status == "no result":
            res.message = "0 points: the grader received no usable result for this exercise."
        return res
    if pub_results is None or (
        n_hid and hid_results is None and hidden is not None and hidden.text is not None
    ):
        res.status = "no result"
        res.message = "0 points: the grader received no usable result for this exercise" + (
            f" ({problem})." if problem else "."
        )
        return res
    all_results = list(pub_results) + list(hid_results or [None] * n_hid)
    if any(isinstance(r, dict) and r.get("missing") for r in all_results):
        res.status = "missing"
        res.message = (
            f"0 points: no {'function' if ex.kind == 'function' else 'variable'} called "
            f"`{ex.name}` after running the notebook; keep the exercise's name exactly."
        )
        if near:
            res.message += f" Found {', '.join(code(identifier(n)) for n in near)}: was it renamed?"
        return res
    bad = next((r for r in all_results if isinstance(r, dict) and r.get("not_callable")), None)
    if bad is not None:
        res.status = "failed"
        res.message = f"0 points: `{ex.name}` is a {code(bad['not_callable'], 40)}, not a function."
        return res
    cases = [(c, e, True) for c, e in zip(pe.public_cases, pe.public_expected, strict=True)]
    cases += [(c, e, False) for c, e in zip(pe.hidden_cases, pe.hidden_expected, strict=True)]
    n_pass, n_scored, unscored_failed, pub_ok, kinds = 0, 0, 0, 0, []
    kind: str | None
    n_pub = sum(c.scored for c in pe.public_cases)
    for (case, expected, is_public), r in zip(cases, all_results, strict=True):
        # a hidden case is named by its category only ("a board tilted 70°"), never its values
        label = case.label or "public case" if is_public else case.category or "hidden case"
        if r is None:  # the hidden phase never ran (time ran out, the kernel died)
            out, kind = Outcome(False, "not graded (the notebook stopped earlier)"), "none"
        else:
            out, kind = _case_outcome(pe, r, case, expected, is_public)
        if kind:
            kinds.append(kind)
        if case.scored:
            n_scored += 1
            n_pass += out.passed
            pub_ok += bool(is_public and out.passed)
        else:
            unscored_failed += not out.passed
        if is_public or out.passed:
            msg = out.message
        elif out.diagnosis:  # value-free: what the student probably did (labkit.labformat)
            msg = out.diagnosis
        elif kind is None:
            msg = _categorise(out.message)
        else:
            msg = out.message  # already a fixed category ("raised ValueError", ...)
        res.cases.append(CaseResult(label, is_public, bool(out.passed), msg))
    n = n_scored  # cases with scored=False are reported, never counted (fixed points)
    res.points = round(float(ex.points) * n_pass / n, 4) if n else 0.0
    hid_ok = n_pass - pub_ok
    if (n_pass < n or unscored_failed) and ex.hints:  # the same first hint as labkit.check shows
        res.hint = ex.hints[0]
    if kinds and all(k == "stub" for k in kinds) and n_pass == 0:
        res.status = "not implemented"
        res.message = "0 points: still raises NotImplementedError."
    else:
        res.status = "passed" if n_pass == n else ("partial" if n_pass else "failed")
        parts = [f"{pub_ok}/{n_pub} public"]
        if n_hid:
            parts.append(f"{hid_ok}/{n_hid} hidden")
        res.message = f"{res.points:g}/{ex.points:g} points: " + ", ".join(parts) + " cases passed."
        if unscored_failed:
            res.message += f" {unscored_failed} unscored check(s) failed (no points; see below)."
    return res


def unscored(pe: PlannedExercise, status: str, message: str) -> ExerciseResult:
    """Return the result of an exercise that could not be graded at all (no notebook, ...)."""
    ex = pe.exercise
    return ExerciseResult(ex.name, ex.title, float(ex.points), 0.0, status, message)


def unscored_for(ex: Exercise, status: str, message: str) -> ExerciseResult:
    """Like :func:`unscored` from the exercise alone (no plan needed)."""
    return ExerciseResult(ex.name, ex.title, float(ex.points), 0.0, status, message)


__all__ += ["public_plan", "unscored", "unscored_for", "TOO_LARGE"]
