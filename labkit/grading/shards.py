"""Grading at scale: deterministic shards, merging their folders, resuming after a crash.

``labkit grade SUBS --lab NN --out DIR --shard K/N --seed S`` grades only the submissions
whose student id falls in shard ``K`` of ``N`` (``1 <= K <= N``). The slice depends only
on the student id (a SHA-256 of it, modulo ``N``), never on the order or number of the
other files, so every machine of a batch engine computes the same split from the same
folder, and a student handed in late lands in the shard it always would have.

``labkit grade merge DIR... --out OUT`` checks that the shard folders belong together
(same lab, seed and lab fingerprint, one of each ``K`` of the same ``N``, every shard
finished) and writes one gradebook, feedback set, Gradescope output and similarity report,
identical to a single run of ``labkit grade`` with the same ``--seed``.

``labkit grade`` writes each submission's result as soon as it is graded (its feedback,
and the gradebook and ``grading.json`` so far, marked ``"complete": false``). If a run
dies (a killed job, a preempted node), running the same command again keeps every result
whose notebook is unchanged and grades only the rest; ``merge`` refuses a shard that has
not completed.
"""

from __future__ import annotations

import argparse
import hashlib
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "Shard",
    "parse_shard",
    "shard_of",
    "select_shard",
    "MergeError",
    "merge_folders",
    "add_arguments",
    "run",
]


@dataclass(frozen=True)
class Shard:
    """Shard ``index`` (1-based) of ``count``."""

    index: int
    count: int

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"

    def holds(self, student: str) -> bool:
        """Return True when ``student`` belongs to this shard."""
        return shard_of(student, self.count) == self.index


def parse_shard(text: str) -> Shard:
    """Parse ``"K/N"`` (``1 <= K <= N``).

    Examples
    --------
    >>> parse_shard("2/5")
    Shard(index=2, count=5)
    >>> parse_shard("0/5")
    Traceback (most recent call last):
    ...
    ValueError: --shard 0/5: K counts from 1 to N (a 0-based task index i is shard i+1/N)
    """
    m = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", str(text))
    if not m:
        raise ValueError(f"--shard expects K/N with whole numbers, e.g. 2/8; got {text!r}")
    k, n = int(m.group(1)), int(m.group(2))
    if n < 1:
        raise ValueError(f"--shard {text}: N must be 1 or more")
    if k == 0:
        raise ValueError(
            f"--shard {text}: K counts from 1 to N (a 0-based task index i is shard i+1/N)"
        )
    if k > n:
        raise ValueError(f"--shard {text}: K must be between 1 and N={n}")
    return Shard(k, n)


def shard_of(student: str, count: int) -> int:
    """Return the shard (1-based) that ``student`` belongs to among ``count``.

    Examples
    --------
    >>> shard_of("alice", 1)
    1
    >>> shard_of("alice", 4) == shard_of("alice", 4)
    True
    """
    digest = hashlib.sha256(student.encode("utf-8", "surrogateescape")).digest()
    return int.from_bytes(digest[:8], "big") % count + 1


def select_shard(
    items: Sequence[tuple[str, Path | None]], shard: Shard | None
) -> list[tuple[str, Path | None]]:
    """Return the ``(student, path)`` items of ``shard`` (all when ``shard`` is None)."""
    if shard is None:
        return list(items)
    return [(s, p) for s, p in items if shard.holds(s)]


def entry_names(submissions: Path, items: Sequence[tuple[str, Path | None]]) -> dict[str, str]:
    """Student -> name of its file or folder in ``submissions`` (the single-run sort key)."""
    out = {}
    root = Path(submissions)
    for student, path in items:
        if path is not None and path.parent == root:
            out[student] = path.name
        else:
            out[student] = student  # a sub-folder holds the notebook: the folder's name
    return out


# ------------------------------------------------------------------------- merge


class MergeError(ValueError):
    """The folders cannot be merged as they are (the message says why and how to fix it)."""


def merge_folders(folders: Sequence[Path], out: Path) -> list[Any]:
    """Merge shard folders into ``out``; returns the results in single-run order."""
    from labkit.exercises import get_lab
    from labkit.grading.feedback import load_manifest, write_outputs
    from labkit.grading.judge import SubmissionResult

    folders = [Path(f) for f in folders]
    if not folders:
        raise MergeError("name at least one shard folder to merge")
    out = Path(out)
    manifests = []
    for f in folders:
        if f.resolve() == out.resolve():
            raise MergeError(f"--out {out} is one of the shard folders; merge into a new folder")
        m = load_manifest(f)
        if not m:
            raise MergeError(f"{f}: no grading.json; is this a `labkit grade --shard` folder?")
        if m.get("complete") is False:
            raise MergeError(
                f"{f}: this shard did not finish; run its `labkit grade ... --shard` command "
                "again: it keeps what was graded and grades only the rest"
            )
        manifests.append(m)
    first = manifests[0]
    for f, m in zip(folders, manifests, strict=True):
        for key in ("lab", "seed", "fingerprint"):
            if m.get(key) != first.get(key):
                raise MergeError(
                    f"{folders[0]} and {f} have a different {key} ({first.get(key)!r} vs "
                    f"{m.get(key)!r}): shards must grade the same lab with the same --seed "
                    "and the same labkit"
                )
    shards = [m.get("shard") for m in manifests]
    if all(s is None for s in shards) and len(folders) == 1:
        pass  # merging one unsharded run: a copy
    else:
        parsed: list[Shard] = []
        for f, s in zip(folders, shards, strict=True):
            if s is None:
                raise MergeError(f"{f} is a run without --shard; merge only the shards of one run")
            parsed.append(parse_shard(s))
        counts = {p.count for p in parsed}
        if len(counts) != 1:
            raise MergeError(f"the folders come from different splits: {sorted(map(str, parsed))}")
        (n,) = counts
        seen: dict[int, Path] = {}
        for f, p in zip(folders, parsed, strict=True):
            if p.index in seen:
                raise MergeError(f"{seen[p.index]} and {f} are both shard {p}")
            seen[p.index] = f
        missing = sorted(set(range(1, n + 1)) - set(seen))
        if missing:
            raise MergeError(
                f"shard(s) {', '.join(f'{k}/{n}' for k in missing)} missing: pass all {n} "
                "shard folders (grade the missing ones first)"
            )
    results: list[tuple[str, Any]] = []
    owner: dict[str, Path] = {}
    sandbox = set()
    for f, m in zip(folders, manifests, strict=True):
        sandbox.add(m.get("sandbox", "?"))
        entries = m.get("entries", {})
        for student, d in m.get("submissions", {}).items():
            if student in owner:
                raise MergeError(f"{student!r} was graded in both {owner[student]} and {f}")
            owner[student] = f
            results.append((str(entries.get(student, student)), SubmissionResult.from_dict(d)))
    results.sort(key=lambda t: t[0])
    ordered = [r for _, r in results]
    lab = get_lab(str(first["lab"]))
    write_outputs(
        out,
        ordered,
        lab=lab.number,
        lab_title=lab.title,
        seed=int(first["seed"]),
        extra={
            "fingerprint": first.get("fingerprint"),
            "sandbox": " / ".join(sorted(sandbox)),
            "regraded": sum(int(m.get("regraded", 0)) for m in manifests),
            "reused": sum(int(m.get("reused", 0)) for m in manifests),
            "entries": {r.student: e for e, r in results},
            "merged_from": [str(s) if s else "all" for s in shards],
            "complete": True,
        },
    )
    from labkit.grading import similarity

    similarity.merge_reports(folders, out, lab)
    return ordered


# ------------------------------------------------------------------------- CLI


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``labkit grade merge``."""
    parser.add_argument("folders", type=Path, nargs="+", help="the shard folders (--out of each)")
    parser.add_argument("--out", type=Path, required=True, help="folder for the merged outputs")


def run(args: argparse.Namespace) -> int:
    """Run ``labkit grade merge``."""
    try:
        results = merge_folders(args.folders, args.out)
    except MergeError as exc:
        print(f"labkit grade merge: {exc}", file=sys.stderr)
        return 2
    print(
        f"merged {len(args.folders)} folder(s): {len(results)} submission(s) in {args.out}"
        + (f", mean {sum(r.total for r in results) / len(results):.2f}" if results else "")
    )
    return 0
