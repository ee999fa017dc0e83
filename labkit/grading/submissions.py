"""Finding and opening submissions: names from any upload, no links, no special files.

- :func:`find_submissions` lists ``<student>.ipynb`` files and ``<student>/`` folders
  without following links; a link or a special file named like a notebook is listed
  (and refused with a status when it is opened), never silently skipped or read;
- :func:`student_id` turns a file name that is not UTF-8 (a zip made on Windows) into a
  printable id instead of crashing when results are written;
- :func:`read_notebook` opens a submission with ``O_NOFOLLOW`` at every path component
  and ``O_NONBLOCK``, checks it is a regular file, and reads at most a size limit, so a
  symlink to ``/dev/zero``, to the instructor's master or to another student's notebook,
  and a FIFO, all become that submission's status.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

__all__ = [
    "SubmissionFileError",
    "find_submissions",
    "student_id",
    "read_notebook",
    "notebooks_in",
    "MAX_NOTEBOOK_BYTES",
]

MAX_NOTEBOOK_BYTES = 20 * 1024**2


class SubmissionFileError(OSError):
    """A submission that cannot be read as a notebook: ``status`` and a message."""

    def __init__(self, status: str, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


def student_id(name: str) -> str:
    r"""Return a printable student id for a file or folder name (any bytes).

    Examples
    --------
    >>> student_id("alice")
    'alice'
    >>> student_id(os.fsdecode(b"Jos\xe9"))  # a Latin-1 name from a Windows zip
    'José'
    """
    raw = os.fsencode(name)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return "".join(ch if ch.isprintable() else "_" for ch in text) or "_"


def _pick(nbs: list[Path]) -> Path | None:
    """Several notebooks in a student's folder: prefer one named like a lab (NN_*.ipynb)."""
    labs = [n for n in nbs if re.match(r"^\d\d_", n.name)]
    return labs[0] if labs else (nbs[0] if nbs else None)


#: How deep a student's folder is searched for notebooks (an upload may nest far deeper).
MAX_DEPTH = 8


def notebooks_in(folder: Path, max_depth: int = MAX_DEPTH) -> list[Path]:
    """``*.ipynb`` entries under ``folder`` (not following links, no checkpoints).

    Walked iteratively, at most ``max_depth`` folders deep and 10 000 entries, so that no
    upload (a 1500-level tree, a million files) can stop the batch; what cannot be read is
    skipped.
    """
    out: list[Path] = []
    stack = [(Path(folder), 0)]
    seen = 0
    while stack and seen < 10_000:
        d, depth = stack.pop()
        try:
            with os.scandir(d) as it:
                entries = sorted(it, key=lambda e: e.name)
        except OSError:
            continue
        for e in entries:
            seen += 1
            try:
                is_link = e.is_symlink()
                is_dir = not is_link and e.is_dir(follow_symlinks=False)
            except OSError:
                continue
            if is_dir:
                if e.name != ".ipynb_checkpoints" and depth < max_depth:
                    stack.append((Path(e.path), depth + 1))
            elif e.name.endswith(".ipynb"):
                out.append(Path(e.path))  # a link or special file too: refused when opened
    return sorted(out)


def find_submissions(folder: Path) -> list[tuple[str, Path | None]]:
    """``(student, notebook)`` for ``<student>.ipynb`` entries and ``<student>/`` folders.

    A link (to a file or a folder) and a special file are listed like notebooks, so that
    grading gives them a status; hidden entries (``.name``) are ignored.
    """
    out: list[tuple[str, Path | None]] = []
    folder = Path(folder)
    for p in sorted(folder.iterdir()):
        if p.name.startswith("."):
            continue
        try:
            st = os.lstat(p)
        except OSError:
            continue
        if stat.S_ISDIR(st.st_mode):
            try:
                found = _pick(notebooks_in(p))
            except Exception:  # noqa: BLE001 - one student's odd folder is their status
                found = None
            out.append((student_id(p.name), found))
        elif stat.S_ISLNK(st.st_mode) and not p.name.endswith(".ipynb"):
            out.append((student_id(p.name), p))  # a link to a student's folder: refused
        elif p.name.endswith(".ipynb"):
            out.append((student_id(p.name[: -len(".ipynb")]), p))
    return out


def read_notebook(
    path: Path, max_bytes: int = MAX_NOTEBOOK_BYTES, root: Path | None = None
) -> bytes:
    """Read a submission's bytes safely (see the module docstring).

    With ``root`` (the submissions folder), every component below it is opened with
    ``O_NOFOLLOW``; otherwise only the last one.
    """
    path = Path(path)
    parts: list[str]
    if root is not None:
        try:
            parts = list(path.relative_to(root).parts)
        except ValueError:
            root, parts = None, [path.name]
    dir_fd = None
    try:
        if root is not None:
            dir_fd = os.open(root, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
            for comp in parts[:-1]:
                try:
                    nxt = os.open(
                        comp,
                        os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC,
                        dir_fd=dir_fd,
                    )
                except OSError as exc:
                    raise _refusal(exc, comp) from None
                os.close(dir_fd)
                dir_fd = nxt
            name = parts[-1]
        else:
            name = str(path)
        try:
            fd = os.open(
                name,
                os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC,
                dir_fd=dir_fd,
            )
        except OSError as exc:
            raise _refusal(exc, path.name) from None
    finally:
        if dir_fd is not None:
            os.close(dir_fd)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            what = "a folder" if stat.S_ISDIR(st.st_mode) else "a special file (FIFO, device...)"
            raise SubmissionFileError(
                "not a regular file",
                f"the submission is {what}, not a notebook file; hand in the .ipynb file itself",
            )
        if st.st_nlink > 1:  # a hard link to the master, or to another student's file
            raise SubmissionFileError(
                "hard link",
                "the submission is a hard link to a file that has other names, which the "
                "grader does not read; hand in a copy of the notebook file itself",
            )
        if st.st_size > max_bytes:
            raise _too_large(max_bytes)
        chunks, total = [], 0
        while total <= max_bytes:
            b = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not b:
                break
            chunks.append(b)
            total += len(b)
        if total > max_bytes:
            raise _too_large(max_bytes)
        return b"".join(chunks)
    finally:
        os.close(fd)


def _too_large(limit: int) -> SubmissionFileError:
    return SubmissionFileError(
        "too large",
        f"the notebook is larger than {limit // 1024**2} MB (clear the outputs and hand it "
        "in again)",
    )


def _refusal(exc: OSError, name: str) -> SubmissionFileError:
    import errno

    if exc.errno in (errno.ELOOP, errno.EMLINK) or (exc.errno == errno.ENOTDIR):
        return SubmissionFileError(
            "symbolic link",
            "the submission is a symbolic link, which the grader does not follow; hand in "
            "the notebook file itself",
        )
    return SubmissionFileError("unreadable", f"could not read the file ({exc.strerror})")
