"""``labkit grade SUBMISSIONS --lab NN --out DIR``: grade a folder of submissions securely."""

from __future__ import annotations

import argparse
import asyncio
import hashlib
import secrets
import sys
from pathlib import Path
from typing import Any

from labkit.grading.judge import (
    Options,
    SubmissionResult,
    content_hash,
    default_workers,
    find_submissions,
    grade_batch,
    make_plan,
)
from labkit.grading.sandbox import Limits, probe
from labkit.grading.shards import Shard, entry_names, parse_shard, select_shard

__all__ = ["add_arguments", "run", "grade_folder", "spec_fingerprint", "options_from_args"]

#: ``labkit grade merge ...`` and ``labkit grade export ...`` (see :mod:`labkit.cli`)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "merge": ("labkit.grading.shards", "merge the folders of `labkit grade --shard K/N` runs"),
    "export": ("labkit.grading.export", "write a grading folder's gradebook for Canvas or Moodle"),
}


def _shard_arg(text: str) -> Shard:
    try:
        return parse_shard(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix(f"--shard {text}: ")) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``labkit grade``."""
    parser.add_argument(
        "submissions",
        type=Path,
        help="folder with one <student>.ipynb per student, or one sub-folder per student "
        "(the student id is the file or folder name)",
    )
    parser.add_argument("--lab", required=True, metavar="NN", help="lab number, e.g. 00")
    parser.add_argument(
        "--out",
        required=True,
        type=Path,
        help="output folder (gradebook.csv, feedback/, gradescope/, grading.json); "
        "outside the submissions folder",
    )
    parser.add_argument(
        "--force", action="store_true", help="regrade submissions already graded unchanged"
    )
    parser.add_argument(
        "--insecure",
        action="store_true",
        help="grade WITHOUT the sandbox if it cannot be set up (trusted submissions only)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="kernels in parallel, >= 1 (default: one per core)",
    )
    parser.add_argument(
        "--timeout", type=float, default=300.0, help="seconds per submission (default 300)"
    )
    parser.add_argument(
        "--cell-timeout", type=float, default=30.0, help="seconds per cell (default 30)"
    )
    parser.add_argument(
        "--exercise-timeout",
        type=float,
        default=30.0,
        help="seconds for all cases of one exercise (default 30)",
    )
    parser.add_argument(
        "--memory", type=float, default=2.0, help="GiB of memory per kernel (default 2)"
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the hidden cases (default: the one recorded in OUT, else a fresh one)",
    )
    parser.add_argument(
        "--shard",
        type=_shard_arg,
        default=None,
        metavar="K/N",
        help="grade only slice K of N (1 <= K <= N; needs --seed), into its own --out; "
        "combine the slices with `labkit grade merge DIR... --out OUT`",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.epilog = (
        "Also: `labkit grade merge DIR... --out OUT` (combine --shard folders) and "
        "`labkit grade export OUT --format canvas|moodle --out FILE` (gradebook for an LMS)."
    )


def spec_fingerprint(lab: Any) -> str:
    """Return a key that changes with the lab's specification or the grader (regrade all).

    It covers labkit's version, every exercise's name, points and reference, and the
    source of the whole labkit package (the lab's spec with its banned names, tolerances
    and case generators, the references, and the grader itself): a resumed grading keeps
    a result only if nothing that could have changed it has changed.
    """
    from labkit import __version__

    h = hashlib.sha256()
    h.update(__version__.encode())
    for e in lab.exercises:
        h.update(f"|{e.name}:{e.points}:{e.reference_name}".encode())
    h.update(_source_digest().encode())
    return h.hexdigest()[:16]


def _source_digest() -> str:
    import labkit

    h = hashlib.sha256()
    root = Path(labkit.__file__).parent
    for f in sorted(root.rglob("*.py")):
        try:
            h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
        except OSError:
            continue
    return h.hexdigest()


class SubmissionFolderError(ValueError):
    """The submissions folder cannot be graded as it is (the message says why and how to fix)."""


def _check_unique_ids(items: list[tuple[str, Path | None]]) -> None:
    """Refuse two submissions with one student id (or one feedback file name)."""
    from labkit.grading.feedback import safe_name

    seen: dict[str, str] = {}
    for student, path in items:
        key = safe_name(student).lower()
        where = str(path) if path is not None else f"{student}/"
        if key in seen:
            raise SubmissionFolderError(
                f"two submissions would share the student id {safe_name(student)!r} (and its "
                f"feedback file): {seen[key]} and {where}; rename or remove one and grade again"
            )
        seen[key] = where


def grade_folder(
    submissions: Path,
    lab_number: str,
    out: Path,
    *,
    secure: bool = True,
    force: bool = False,
    workers: int | None = None,
    seed: int | None = None,
    opts: Options | None = None,
    progress: bool = False,
    shard: Shard | None = None,
) -> list[SubmissionResult]:
    """Grade every submission in ``submissions`` into ``out`` (``labkit grade`` as a function).

    With ``shard``, only that slice of the submissions (:mod:`labkit.grading.shards`).

    Results are written as each submission finishes (its feedback, and the gradebook and
    manifest so far), so a crash loses nothing already graded. Unchanged submissions
    already graded with the same seed and specification are kept unless ``force``.
    """
    from labkit.exercises import get_lab
    from labkit.grading.feedback import load_manifest

    lab = get_lab(lab_number)
    out = Path(out)
    manifest = load_manifest(out)
    fp = spec_fingerprint(lab)
    same_spec = manifest.get("lab") == lab.number and manifest.get("fingerprint") == fp
    if seed is None:
        seed = (
            int(manifest["seed"]) if same_spec and "seed" in manifest else secrets.randbelow(2**31)
        )
    opts = opts or Options(secure=secure)
    items = find_submissions(Path(submissions))
    _check_unique_ids(items)
    entries = entry_names(Path(submissions), items)
    items = select_shard(items, shard)
    previous = manifest.get("submissions", {}) if same_spec and manifest.get("seed") == seed else {}
    reused, todo = _split_reused(items, previous, force, Path(submissions))
    writer = _IncrementalWriter(out, lab, seed, items, reused, fp, opts.secure)
    writer.extra["entries"] = {s: entries[s] for s, _ in items}  # the merge's sort key
    if shard is not None:
        writer.extra["shard"] = str(shard)
    results = _grade_todo(todo, lab, seed, opts, workers, progress, writer, Path(submissions))
    ordered = writer.finish(results)
    from labkit.grading import similarity

    try:  # a report for the instructor to review: it never changes a score, nor stops a batch
        similarity.write_for_batch(out, lab, items)
    except Exception as exc:  # noqa: BLE001 - the grades are written already; say what failed
        print(f"labkit grade: no similarity report ({type(exc).__name__}: {exc})", file=sys.stderr)
    return ordered


def _split_reused(
    items: list[tuple[str, Path | None]],
    previous: dict[str, Any],
    force: bool,
    root: Path,
) -> tuple[dict[str, SubmissionResult], list[tuple[str, Path | None]]]:
    """Results to keep (same content as last time) and submissions to grade."""
    from labkit.grading.submissions import SubmissionFileError, read_notebook

    reused: dict[str, SubmissionResult] = {}
    todo = []
    for student, path in items:
        old = previous.get(student)
        if not force and old and path is not None:
            try:
                sha = content_hash(read_notebook(path, root=root))
            except (SubmissionFileError, OSError):
                sha = None
            if sha is not None and old.get("sha256") == sha:
                reused[student] = SubmissionResult.from_dict(old)
                continue
        todo.append((student, path))
    return reused, todo


class _IncrementalWriter:
    """Writes each result as it comes, and the gradebook/manifest so far, in item order."""

    def __init__(
        self,
        out: Path,
        lab: Any,
        seed: int,
        items: list[tuple[str, Path | None]],
        reused: dict[str, SubmissionResult],
        fingerprint: str,
        secure: bool,
    ) -> None:
        self.out, self.lab, self.seed, self.items = out, lab, seed, items
        self.done: dict[str, SubmissionResult] = dict(reused)
        self.n_reused = len(reused)
        self.extra: dict[str, Any] = {
            "fingerprint": fingerprint,
            "sandbox": "on" if secure else "OFF (--insecure)",
        }

    def _summary(self, regraded: int, complete: bool) -> None:
        from labkit.grading.feedback import write_summary

        ordered = [self.done[s] for s, _ in self.items if s in self.done]
        write_summary(
            self.out,
            ordered,
            lab=self.lab.number,
            seed=self.seed,
            extra={
                **self.extra,
                "regraded": regraded,
                "reused": self.n_reused,
                "complete": complete,
            },
        )

    def add(self, r: SubmissionResult) -> None:
        """One submission finished: write its files and the summary so far."""
        from labkit.grading.feedback import write_result

        self.done[r.student] = r
        write_result(self.out, r, self.lab.title)
        self._summary(len(self.done) - self.n_reused, complete=False)

    def finish(self, results: list[SubmissionResult]) -> list[SubmissionResult]:
        """Everything graded: write every file once more, in order; return all results."""
        from labkit.grading.feedback import write_result

        for r in results:
            self.done[r.student] = r
        ordered = [self.done[s] for s, _ in self.items]
        for r in ordered:
            write_result(self.out, r, self.lab.title)
        self._summary(len(results), complete=True)
        return ordered


def _grade_todo(
    todo: list[tuple[str, Path | None]],
    lab: Any,
    seed: int,
    opts: Options,
    workers: int | None,
    progress: bool,
    writer: _IncrementalWriter,
    root: Path,
) -> list[SubmissionResult]:
    """Grade ``todo`` in one batch, writing each result as it finishes."""
    if not todo:
        return []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), unit="nb", desc=f"grading lab {lab.number}", file=sys.stderr)

    def done(r: SubmissionResult) -> None:
        writer.add(r)
        if bar is not None:
            bar.update(1)

    try:
        return asyncio.run(
            grade_batch(
                todo,
                make_plan(lab, seed),
                opts,
                workers=workers or default_workers(),
                on_done=done,
                root=root,
            )
        )
    finally:
        if bar is not None:
            bar.close()


def run(args: argparse.Namespace) -> int:
    """Run ``labkit grade``: check the request, decide on the sandbox, grade, summarise."""
    problem = _check_request(args)
    if problem:
        print(f"labkit grade: {problem}", file=sys.stderr)
        return 2
    from labkit.exercises import get_lab

    lab = get_lab(args.lab)
    items = find_submissions(args.submissions)
    problem = _check_submissions(items, lab.number, args.submissions)
    if problem:
        print(f"labkit grade: {problem}", file=sys.stderr)
        return 2
    secure = _sandbox_decision(args.insecure)
    if secure is None:
        return 3
    _stop_on_sigterm()
    try:
        results = grade_folder(
            args.submissions,
            args.lab,
            args.out,
            secure=secure,
            force=args.force,
            workers=args.workers,
            seed=args.seed,
            opts=options_from_args(args, secure=secure),
            progress=not args.no_progress,
            shard=getattr(args, "shard", None),
        )
    except KeyboardInterrupt:
        print(
            f"labkit grade: interrupted; what was graded is kept in {args.out}: run the same "
            "command again to grade only the rest",
            file=sys.stderr,
        )
        return 130
    _print_summary(results, lab.number, args.submissions, args.out)
    return 0


def _stop_on_sigterm() -> None:
    """Make SIGTERM (a batch engine's preemption or time limit) stop like Ctrl-C.

    The kernels are then shut down and what was graded stays in ``--out``; a SIGKILL gives
    no such chance.
    """
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, signal.default_int_handler)


def _check_request(args: argparse.Namespace) -> str | None:
    """Return what is wrong with the lab, the options or the two folders (or None)."""
    from labkit.exercises import get_lab

    try:
        get_lab(args.lab)
    except KeyError as exc:
        return str(exc.args[0])
    bad_option = _check_options(args)
    if bad_option:
        return bad_option
    if not args.submissions.exists():
        return f"{args.submissions} does not exist"
    if not args.submissions.is_dir():
        return (
            f"{args.submissions} is a file; pass the folder that holds the "
            "submissions (one <student>.ipynb per student, or one sub-folder per student)"
        )
    return _check_folders(args.submissions, args.out)


def _check_folders(submissions: Path, out: Path) -> str | None:
    """Return why ``out`` and ``submissions`` cannot be used (nested, or seen by the sandbox)."""
    sub, out = submissions.resolve(), out.resolve()
    if out == sub or sub in out.parents:
        return "--out must not be inside the submissions folder"
    from labkit.grading.sandbox import allowed_paths

    visible = [
        p for p in allowed_paths() for d in (sub, out) if d == Path(p) or Path(p) in d.parents
    ]
    if visible:
        return (
            f"{visible[0]} is visible inside the sandbox (Python, labkit or its data "
            "live there); keep submissions and --out elsewhere"
        )
    return None


def _check_submissions(
    items: list[tuple[str, Path | None]], lab_number: str, folder: Path
) -> str | None:
    """Refuse duplicate ids or a batch of another lab; warn and note what is unusual."""
    try:
        _check_unique_ids(items)
    except SubmissionFolderError as exc:
        return str(exc)
    labs_seen = _labs_of(items)
    wrong = [(s, n) for s, n in labs_seen.items() if n != lab_number]
    if wrong and len(wrong) == len(labs_seen):
        others = sorted({w[1] for w in wrong})
        return (
            f"the submissions are lab {', '.join(others)} notebooks (from their "
            f"metadata or file names), not lab {lab_number}; did you mean --lab {others[0]}?"
        )
    for student, other in wrong:
        print(
            f"warning: {student} handed in a lab {other} notebook; grading it as lab {lab_number}",
            file=sys.stderr,
        )
    _note_several_notebooks(items, folder)
    return None


def _note_several_notebooks(items: list[tuple[str, Path | None]], folder: Path) -> None:
    """Say which notebook is graded when a student's folder holds several."""
    for student, path in items:
        if path is not None and path.parent != folder:
            n_nbs = sum(
                1
                for q in (folder / student).rglob("*.ipynb")
                if ".ipynb_checkpoints" not in q.parts
            )
            if n_nbs > 1:
                print(
                    f"note: {student}/ holds {n_nbs} notebooks; grading "
                    f"{path.relative_to(folder / student)}",
                    file=sys.stderr,
                )


def _sandbox_decision(insecure: bool) -> bool | None:
    """Return True (sandboxed), False (``--insecure``) or None (refused, explained)."""
    status = probe()
    if status.ok:
        return True
    print(
        f"labkit grade: the grading sandbox cannot be set up here: {status.reason}.\n{status.fix}",
        file=sys.stderr,
    )
    if not insecure:
        print(
            "Refusing to grade without the sandbox (pass --insecure to do it anyway).",
            file=sys.stderr,
        )
        return None
    print("WARNING: grading WITHOUT the sandbox (--insecure).", file=sys.stderr)
    return False


def options_from_args(args: argparse.Namespace, *, secure: bool) -> Options:
    """Return the judge's :class:`Options` for ``labkit grade``'s command line."""
    return Options(
        secure=secure,
        cell_timeout=args.cell_timeout,
        exercise_timeout=args.exercise_timeout,
        submission_timeout=args.timeout,
        limits=Limits(memory_bytes=int(args.memory * 1024**3)),
    )


def _print_summary(
    results: list[SubmissionResult], lab_number: str, submissions: Path, out: Path
) -> None:
    """Print the last lines of ``labkit grade``: counts, seed, mean, non-ok statuses."""
    from labkit.grading.feedback import load_manifest

    if not results:
        print(
            f"no submissions in {submissions}: expected one <student>.ipynb per student, "
            "or one sub-folder per student holding a notebook"
        )
        return
    manifest = load_manifest(out)
    mean = sum(r.total for r in results) / len(results)
    regraded, reused = manifest.get("regraded", len(results)), manifest.get("reused", 0)
    print(
        f"lab {lab_number}: {len(results)} submission(s) in {out} "
        f"(graded {regraded}, unchanged and kept {reused}"
        + ("; --force regrades them" if reused else "")
        + f"), hidden-case seed {manifest.get('seed', '?')}: mean {mean:.2f} / "
        f"{results[0].max_total:g}"
    )
    n_bad = sum(r.status != "ok" for r in results)
    if n_bad:
        statuses = sorted({r.status for r in results if r.status != "ok"})
        print(
            f"{n_bad} submission(s) with a non-ok status ({', '.join(statuses)}); see the "
            f"status column of {out / 'gradebook.csv'} and their feedback/*.md"
        )


def _check_options(args: argparse.Namespace) -> str | None:
    """Return what is wrong with the numeric options, or None."""
    if args.workers is not None and args.workers < 1:
        return f"--workers must be 1 or more, got {args.workers}"
    for flag, value in (
        ("--timeout", args.timeout),
        ("--cell-timeout", args.cell_timeout),
        ("--exercise-timeout", args.exercise_timeout),
        ("--memory", args.memory),
    ):
        if not value > 0:
            return f"{flag} must be positive, got {value:g}"
    if args.memory < 0.25:
        return f"--memory is in GiB; {args.memory:g} GiB is too little for a Python kernel"
    if getattr(args, "shard", None) is not None and args.seed is None:
        return (
            f"--shard {args.shard} needs --seed: every shard of a batch must use the same "
            "hidden-case seed (pick any whole number, e.g. --seed 2026, and give it to all)"
        )
    return None


def _labs_of(items: list[tuple[str, Path | None]]) -> dict[str, str]:
    """Student -> lab number their notebook says (metadata or ``NN_`` file name), if it says.

    Reads each notebook safely (no links, no special files, at most 20 MB) and looks for
    ``"labkit": {"lab": "NN"}`` with a bounded pattern, without parsing the JSON (deep or
    huge JSON is the worker's business); only two ASCII digits count. Nothing about one
    notebook can stop the batch: whatever fails says nothing.
    """
    import re

    from labkit.grading.submissions import read_notebook

    pattern = re.compile(
        rb'"labkit"\s{0,64}:\s{0,64}\{[^{}]{0,4096}?"lab"\s{0,64}:\s{0,64}"([0-9]{2})"'
    )
    out = {}
    for student, path in items:
        if path is None:
            continue
        number = None
        try:
            m = pattern.search(read_notebook(path))
            number = m.group(1).decode("ascii") if m else None
            if number is None:
                f = re.match(r"^([0-9]{2})_", path.name)
                number = f.group(1) if f else None
        except Exception:  # noqa: BLE001 - an unreadable notebook gets its status when graded
            number = None
        if number is not None:
            out[student] = number
    return out
