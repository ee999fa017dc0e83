"""The trusted judge: grade submissions in sandboxed kernels, decide in its own processes.

For a batch, the judge builds the **grading build** of labkit (the lab's reference
implementations and banned labkit functions absent, :mod:`labkit.grading.build`) and
starts a fork server for the per-submission **workers** (:mod:`labkit.grading.worker`).
For each submission it then

1. has the submission's worker read the file (no links, no special files, a size limit),
   parse it, scan it statically and generate its cases: hidden ones from a seed drawn
   from the batch seed, the student id and the notebook's content;
2. starts the grader's own kernel in the sandbox (:mod:`labkit.grading.kernel`) with the
   grading build in place of labkit, installs the transport harness, and runs the
   notebook's code cells; every limit counts the submission's **own time**;
3. calls each exercise from outside the notebook (a kernel message, not a cell): all
   public cases first, then all hidden ones; while exercise E is called the reference
   oracle (:mod:`labkit.grading.oracle`) refuses E's reference and banned names;
4. ends the kernel and everything it started, and has the worker decode and compare the
   answers with the reference's and write the feedback.

No expected value, assertion or test code ever enters the student kernel, and nothing
the kernel says is trusted: a failure of one submission is that submission's status.
"""

from __future__ import annotations

import asyncio
import json
import os
import secrets
import shutil
import socket
import struct
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from labkit.grading import cgroups, scoring
from labkit.grading.kernel import (
    KernelStartError,
    Outcome,
    SandboxKernel,
    harness_prelude,
    new_msg_type,
)
from labkit.grading.oracle import BETWEEN
from labkit.grading.results import CaseResult, ExerciseResult, SubmissionResult
from labkit.grading.sandbox import Limits, labkit_copies
from labkit.grading.submissions import MAX_NOTEBOOK_BYTES, find_submissions
from labkit.grading.text import code
from labkit.grading.worker import SubmissionWorker, WorkerError, WorkerPool
from labkit.labformat import Lab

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
    "find_submissions",
    "default_workers",
]


@dataclass(frozen=True)
class Options:
    """How to grade. Every timeout counts the submission's own time (seconds)."""

    secure: bool = True
    cell_timeout: float = 30.0
    exercise_timeout: float = 30.0
    submission_timeout: float = 300.0
    startup_timeout: float = 120.0
    max_output_bytes: int = 2 * 1024**2
    limits: Limits = Limits()
    judge_memory_bytes: int = 3 * 1024**3
    #: run only the cells graded exercises depend on, render no figure (grading_mode.py)
    grading_mode: bool = True


@dataclass(frozen=True)
class Plan:
    """What a batch grades: a lab, the batch seed, public cases only or all."""

    lab: Lab
    seed: int
    public_only: bool = False


def make_plan(lab: Lab, seed: int, *, public_only: bool = False) -> Plan:
    """Return the plan of a batch (cases are generated per submission, in its worker)."""
    return Plan(lab, int(seed), public_only)


def content_hash(data: bytes) -> str:
    """SHA-256 of a submission's bytes (re-runs skip unchanged submissions)."""
    import hashlib

    return hashlib.sha256(data).hexdigest()


def default_workers() -> int:
    """One kernel per core."""
    return max(
        1,
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1),
    )


# ------------------------------------------------------------------------- the batch


@dataclass
class _Batch:
    """What every submission of a batch shares: scratch, build, fork server, context."""

    plan: Plan
    opts: Options
    scratch: Path
    context: Any
    pool: WorkerPool
    stubs: dict[str, list[str]]
    overlays: list[tuple[str, str]]
    build_root: str
    monitor_entries: list[tuple[str, str]] = field(default_factory=list)

    @classmethod
    def create(cls, plan: Plan, opts: Options) -> _Batch:
        from labkit.grading.build import make_build

        _sweep_stale_scratch()
        cgroups.sweep_stale()
        scratch = Path(tempfile.mkdtemp(prefix=f"labkit-judge-{os.getpid()}-"))
        os.chmod(scratch, 0o711)
        build = make_build(plan.lab, scratch / "build")
        stubs = {name: sorted(s.exercises) for name, s in build.stubs.items()}
        overlays = [(str(build.package), copy) for copy in labkit_copies()]
        pool = WorkerPool(scratch, {"lab": plan.lab.number, "stubs": stubs})
        pool.start()
        entries = []
        for ex in plan.lab.exercises:  # outside labkit: only the monitor (a deterrent)
            for dotted in [*ex.banned, *build.kept]:
                if dotted.split(".")[0] != "labkit" or dotted in build.kept:
                    mod, _, qual = _split_module(dotted)
                    entries.append((mod, qual))
        return cls(
            plan,
            opts,
            scratch,
            _zmq_context(),
            pool,
            stubs,
            overlays,
            str(build.root),
            sorted(set(entries)),
        )

    def close(self) -> None:
        self.pool.close()
        try:
            self.context.destroy(linger=0)
        except Exception:  # noqa: BLE001
            pass
        shutil.rmtree(self.scratch, ignore_errors=True)


def _sweep_stale_scratch() -> None:
    """Remove scratch folders of this user's graders that died (``labkit-judge-<pid>-*``)."""
    for d in Path(tempfile.gettempdir()).glob("labkit-judge-*-*"):
        try:
            pid = int(d.name.split("-")[2])
            if d.stat().st_uid != os.geteuid():
                continue
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(d, ignore_errors=True)
        except (ValueError, IndexError, OSError):
            continue


def _split_module(dotted: str) -> tuple[str, str, str]:
    """``"cv2.projectPoints"`` -> ("cv2", "", "projectPoints") by importing the longest module."""
    import importlib

    parts = dotted.split(".")
    for i in range(len(parts) - 1, 0, -1):
        name = ".".join(parts[:i])
        try:
            importlib.import_module(name)
        except ImportError:
            continue
        return name, "", ".".join(parts[i:])
    return parts[0], "", ".".join(parts[1:])


def _zmq_context() -> Any:
    import zmq
    import zmq.asyncio

    ctx = zmq.asyncio.Context()
    ctx.setsockopt(zmq.MAXMSGSIZE, 256 * 1024**2)
    return ctx


# ------------------------------------------------------------------------- one submission


def _failed(
    student: str, path: Path | None, plan: Plan, status: str, notes: list[str], message: str
) -> SubmissionResult:
    res = SubmissionResult(student, str(path or ""), "", plan.lab.number, plan.seed, status=status)
    res.notes = notes
    res.exercises = [scoring.unscored_for(ex, status, message) for ex in plan.lab.exercises]
    return res


_STATUS_MESSAGE = {
    "no notebook": "0 points: no notebook was found in what you handed in.",
    "invalid notebook": "0 points: the file is not a notebook the grader can read.",
    "symbolic link": "0 points: a symbolic link was handed in, not a notebook file.",
    "hard link": "0 points: a hard link (a file with other names) was handed in, not a copy.",
    "not a regular file": "0 points: a special file was handed in, not a notebook file.",
    "too large": "0 points: the notebook is too large to grade.",
    "unreadable": "0 points: the file could not be read.",
    "too complex": "0 points: the notebook is too large or complex for the grader.",
    "grader error": "0 points: the grader failed on this submission (not your fault; ask "
    "your instructor to look at it).",
}


@dataclass
class _Run:
    """The notebook phase's result: notes, how it ended, and the graded calls' replies."""

    notes: list[str] = field(default_factory=list)
    fallback: str = "not graded"
    replies: dict[str, dict[str, Any]] = field(default_factory=dict)
    own_seconds: float = 0.0
    cell_times: list[tuple[int, float, float]] = field(default_factory=list)


async def _run_notebook(
    kernel: SandboxKernel, cells: list[list[Any]], opts: Options, run: _Run
) -> bool:
    """Run the code cells; return whether the kernel is still usable for graded calls."""
    errors: list[str] = []
    for index, source in cells:
        left = opts.submission_timeout - run.own_seconds
        if left <= 0:
            run.fallback = "timeout"
            run.notes.append(f"the notebook exceeded the {opts.submission_timeout:g} s limit")
            return False
        t_wall = time.monotonic()
        out = await kernel.run_cell(source, min(opts.cell_timeout, left))
        run.own_seconds += out.own_seconds
        run.cell_times.append(
            (index + 1, round(out.own_seconds, 2), round(time.monotonic() - t_wall, 2))
        )
        if out.status == "died":
            run.notes.append(f"the kernel died in code cell {index + 1}")
            run.fallback = "kernel died"
            return False
        if out.status == "timeout":
            if out.backstop:  # its own time stayed under the limit, for far longer in wall time
                run.notes.append(  # no figure: wall time depends on the machine's load
                    f"code cell {index + 1} ran far longer in wall-clock time than its "
                    f"{opts.cell_timeout:g} s own-time limit and was stopped by the wall-clock "
                    "backstop"
                )
            elif opts.cell_timeout <= left:
                run.notes.append(
                    f"code cell {index + 1} exceeded the {opts.cell_timeout:g} s cell limit and "
                    "was interrupted"
                )
            else:
                run.notes.append(f"the notebook exceeded the {opts.submission_timeout:g} s limit")
            if not kernel.alive() or out.reply is None:
                run.fallback = "timeout"
                return False
        elif out.status == "error" and out.error is not None and len(errors) < 5:
            ename, evalue = out.error
            errors.append(f"code cell {index + 1}: {code(ename, 60)}: {code(evalue, 200)}")
    if kernel.output_bytes > opts.max_output_bytes:
        run.notes.append(
            f"the notebook printed more than {opts.max_output_bytes / 1024**2:g} MB of output "
            "(output is not kept)"
        )
    run.notes += errors
    return True


async def _set_phase(worker: SubmissionWorker, phase: str) -> None:
    """Tell the submission's oracle what is being graded (before the kernel hears of it)."""
    await worker.request({"op": "phase", "phase": phase}, wall=120)


async def _call_exercises(
    kernel: SandboxKernel,
    worker: SubmissionWorker,
    msg_type: str,
    payloads: dict[str, dict[str, Any]],
    plan: Plan,
    opts: Options,
    run: _Run,
) -> None:
    """Call every exercise from outside the notebook: all public cases, then all hidden."""
    for phase in ("public", "hidden"):
        for ex in plan.lab.exercises:
            p = payloads.get(ex.name, {})
            if p.get(phase) is None:
                continue
            if run.own_seconds >= opts.submission_timeout:
                run.fallback = "timeout"
                run.notes.append("time ran out while calling the exercises")
                return
            nonce = secrets.token_hex(16)
            content = {"name": ex.name, "kind": p["kind"], "payload": p[phase], "nonce": nonce}
            await _set_phase(worker, ex.name)
            try:
                out: Outcome = await kernel.call(msg_type, content, opts.exercise_timeout)
            finally:
                await _set_phase(worker, BETWEEN)
            run.own_seconds += out.own_seconds
            text = None
            if out.reply is not None and out.reply.get("too_large"):
                text = scoring.TOO_LARGE
            elif out.reply is not None:
                text = out.reply.get("content", {}).get("text")
                text = text if isinstance(text, str) else None
            run.replies.setdefault(ex.name, {})[phase] = {
                "status": out.status,
                "text": text,
                "nonce": nonce,
            }
            if out.status == "timeout":
                run.notes.append(f"`{ex.name}` exceeded the {opts.exercise_timeout:g} s limit")
            if out.status == "died":
                run.notes.append(f"the kernel died while `{ex.name}` was called")
                run.fallback = "kernel died"
                return
            if out.status == "timeout" and not kernel.alive():
                run.fallback = "timeout"
                return


async def _in_sandbox(
    batch: _Batch,
    cells: list[list[Any]],
    payloads: dict[str, dict[str, Any]],
    worker: SubmissionWorker,
    own: Path,
    credit: Path,
) -> _Run:
    """Start the kernel, run the notebook, call the exercises; always end the kernel."""
    opts, run = batch.opts, _Run()
    debug = os.environ.get("LABKIT_JUDGE_DEBUG")

    def waited() -> tuple[float, float]:  # the kernel's wait for the oracle, net; its CPU
        try:
            w, c = struct.unpack("<dd", credit.read_bytes()[:16])
            return float(w), float(c)
        except (OSError, struct.error):
            return 0.0, 0.0

    kernel = SandboxKernel(
        own=own,
        limits=opts.limits,
        secure=opts.secure,
        context=batch.context,
        startup_timeout=opts.startup_timeout,
        overlays=batch.overlays,
        build_root=batch.build_root,
        oracle_path=own / "oracle.sock",
        max_output_bytes=opts.max_output_bytes,
        stderr_path=(Path(debug) / f"{own.name}.stderr")
        if debug
        else batch.scratch / f"{own.name}.err",
        credit=waited,
    )
    try:
        await kernel.start()
        msg_type = new_msg_type()
        prelude = await kernel.run_cell(
            harness_prelude(msg_type, batch.monitor_entries), opts.startup_timeout
        )
        if prelude.status != "ok":
            run.fallback = "grader error"
            run.notes.append("the grading kernel did not start")
            return run
        if await _run_notebook(kernel, cells, opts, run):
            await _set_phase(worker, BETWEEN)
            await _call_exercises(kernel, worker, msg_type, payloads, batch.plan, opts, run)
    except KernelStartError as exc:
        run.fallback = "grader error"
        run.notes.append(f"grader error: {exc}")
    finally:
        survivors = await kernel.close()
        try:
            await _set_phase(worker, BETWEEN)
        except WorkerError:
            pass
        if survivors:
            run.notes.append(f"grader error: {len(survivors)} process(es) survived the sandbox")
        if not debug and kernel.stderr_path is not None:
            kernel.stderr_path.unlink(missing_ok=True)
        if debug:
            (Path(debug) / f"{own.name}.timing").write_text(
                json.dumps(
                    {"own": run.own_seconds, "oracle_wait": waited()[0], "cells": run.cell_times}
                )
            )
    return run


def _oracle_endpoint(scratch: Path) -> tuple[Path, socket.socket, Path]:
    """Make a submission's own folder, the oracle's listening socket in it, its credit file."""
    own = Path(tempfile.mkdtemp(prefix="sbx-", dir=scratch))
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(str(own / "oracle.sock"))
    listener.listen(16)
    # writable by anyone, reachable only by the sandbox (only it may enter ``own``)
    os.chmod(own / "oracle.sock", 0o666)
    credit = scratch / f"{own.name}.credit"
    credit.write_bytes(struct.pack("<dd", 0.0, 0.0))
    return own, listener, credit


async def grade_submission(
    path: Path | None,
    student: str,
    plan: Plan,
    opts: Options,
    *,
    batch: _Batch,
    root: Path | None = None,
) -> SubmissionResult:
    """Grade one notebook; never raises for anything the submission does."""
    t0 = time.perf_counter()
    if path is None:
        return _failed(
            student,
            None,
            plan,
            "no notebook",
            ["no notebook found in the student's folder"],
            _STATUS_MESSAGE["no notebook"],
        )
    own, listener, credit = _oracle_endpoint(batch.scratch)
    try:
        worker = await batch.pool.spawn(
            {
                "memory": opts.judge_memory_bytes,
                "cpu": int(opts.submission_timeout * 2 + 300),
                "oracle_cpu": opts.cell_timeout,
                "credit": str(credit),
            },
            listener,
        )
    finally:
        listener.close()
    try:
        try:
            prep, body = await worker.request(
                {
                    "op": "prepare",
                    "path": str(path),
                    "root": str(root) if root else None,
                    "student": student,
                    "batch_seed": plan.seed,
                    "max_bytes": MAX_NOTEBOOK_BYTES,
                    "public_only": plan.public_only,
                    "grading_mode": opts.grading_mode,
                }
            )
        except WorkerError as exc:
            return _failed(
                student,
                path,
                plan,
                "too complex",
                [
                    "the notebook is too large or complex for the grader (reading and scanning "
                    f"it exceeded the judge's {'time' if 'time' in str(exc) else 'memory'} "
                    "limit); remove generated code or data from it and hand it in again"
                ],
                _STATUS_MESSAGE["too complex"],
            )
        if not prep.get("ok"):
            return _failed(
                student,
                path,
                plan,
                "grader error",
                [f"grader error: {prep.get('error')}"],
                _STATUS_MESSAGE["grader error"],
            )
        status = str(prep.get("status"))
        if status != "ok":
            res = _failed(
                student,
                path,
                plan,
                status,
                list(prep.get("notes", [])),
                _STATUS_MESSAGE.get(status, f"0 points: {status}."),
            )
            res.sha256 = str(prep.get("sha256", ""))
            res.seconds = time.perf_counter() - t0
            return res
        data = json.loads(body)
        res = SubmissionResult(
            student,
            str(path),
            str(prep["sha256"]),
            plan.lab.number,
            int(prep["seed"]),
            sandboxed=opts.secure,
        )
        res.notes += list(prep.get("notes", []))
        run = await _in_sandbox(batch, data["cells"], data["payloads"], worker, own, credit)
        res.notes += run.notes
        try:
            _h, scored = await worker.request(
                {"op": "score"},
                json.dumps({"replies": run.replies, "fallback": run.fallback}).encode(),
            )
            res.exercises = [
                ExerciseResult(**{**e, "cases": [CaseResult(**c) for c in e["cases"]]})
                for e in json.loads(scored)
            ]
        except WorkerError as exc:
            res = _failed(
                student,
                path,
                plan,
                "too complex",
                [
                    *res.notes,
                    "the kernel's answers were too large or complex to compare "
                    f"({'time' if 'time' in str(exc) else 'memory'} limit of the judge)",
                ],
                _STATUS_MESSAGE["too complex"],
            )
            res.sha256 = str(prep["sha256"])
            return res
        if run.fallback in ("timeout", "kernel died", "grader error"):
            res.status = run.fallback
        res.seconds = time.perf_counter() - t0
        return res
    except Exception as exc:  # noqa: BLE001 - a grader-side failure: this submission only
        res = _failed(
            student,
            path,
            plan,
            "grader error",
            [f"grader error: {type(exc).__name__}: {exc}"],
            _STATUS_MESSAGE["grader error"],
        )
        res.seconds = time.perf_counter() - t0
        return res
    finally:
        await worker.close()
        shutil.rmtree(own, ignore_errors=True)
        credit.unlink(missing_ok=True)


async def grade_batch(
    items: Sequence[tuple[str, Path | None]],
    plan: Plan,
    opts: Options,
    *,
    workers: int = 1,
    on_done: Callable[[SubmissionResult], None] | None = None,
    root: Path | None = None,
) -> list[SubmissionResult]:
    """Grade many submissions, ``workers`` kernels at a time; results in input order.

    ``on_done`` is called as each submission finishes (to write its results at once).
    ``root`` is the submissions folder: no path component below it may be a link.
    """
    # In this (the main) thread: the fork server dies with the thread that started it.
    batch = _Batch.create(plan, opts)
    sem = asyncio.Semaphore(max(1, workers))

    async def one(student: str, path: Path | None) -> SubmissionResult:
        async with sem:
            res = await grade_submission(path, student, plan, opts, batch=batch, root=root)
            res.sandboxed = opts.secure
            if on_done is not None:
                on_done(res)
            return res

    try:
        return list(await asyncio.gather(*(one(s, p) for s, p in items)))
    finally:
        batch.close()
