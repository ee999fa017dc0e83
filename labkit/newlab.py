"""``labkit new-lab NN --title "..."``: scaffold a lab that releases, checks and grades.

One command writes the four files a lab is made of, in a clone of the course repository:

- ``instructor/source/NN_name.py``: the master, a jupytext percent notebook with one example
  exercise (solution markers, a ``labkit.check`` cell, an ``instructor-only`` self-test);
- ``labkit/exercises/labNN/__init__.py``, ``spec.py`` and ``scene.py``: the lab package
  (the :class:`~labkit.labformat.Lab` with a reference, public and hidden cases, hints and
  a banned call; the scene the notebook and the cases share);
- ``tests/test_labNN.py``: tests of the scene and the specification.

Out of the box ``labkit release --lab NN`` releases it, ``labkit check`` passes on the master
and grading the master gives full marks; the author then replaces the example. Nothing is
ever overwritten: if any of the files (or another master of lab ``NN``) exists, nothing is
written.
"""

from __future__ import annotations

import argparse
import re
import sys
import unicodedata
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "NewLabError",
    "LabScaffold",
    "lab_number",
    "slug_from_title",
    "clone_around",
    "plan_lab",
    "write_lab",
    "add_arguments",
    "run",
]

_MAX_TITLE = 80
_MAX_SLUG = 40
_SLUG_RE = re.compile(r"^[a-z][a-z0-9]*(?:_[a-z0-9]+)*$")


class NewLabError(ValueError):
    """A lab that cannot be scaffolded (bad number or title, files already there)."""


def lab_number(number: str | int) -> str:
    """Return a lab number as two digits, ``"00"`` to ``"99"``.

    Parameters
    ----------
    number : str or int
        ``"05"``, ``"5"`` or ``5``.

    Raises
    ------
    NewLabError
        If ``number`` is not an integer from 0 to 99.

    Examples
    --------
    >>> lab_number("5"), lab_number(12)
    ('05', '12')
    >>> lab_number("5a")
    Traceback (most recent call last):
    ...
    labkit.newlab.NewLabError: lab number must be two digits such as 05, got '5a'
    """
    text = str(number).strip()
    if not re.fullmatch(r"\d{1,2}", text):
        raise NewLabError(f"lab number must be two digits such as 05, got {number!r}")
    return f"{int(text):02d}"


def _check_title(title: str) -> str:
    if not isinstance(title, str):
        raise NewLabError(f"the title must be text, got {type(title).__name__}")
    text = title.strip()
    if not text:
        raise NewLabError('give the lab a title, e.g. --title "Galvanometric laser scanner"')
    if any(unicodedata.category(c).startswith("C") for c in text):
        raise NewLabError("the title must be one line of text (no newlines or control characters)")
    if "\\" in text or '"' in text:
        raise NewLabError(
            "the title cannot contain a backslash or a double quote (it is written into "
            "Python docstrings); use single quotes"
        )
    if len(text) > _MAX_TITLE:
        raise NewLabError(
            f"the title has {len(text)} characters; keep it to {_MAX_TITLE} (it heads the "
            "notebook and the gradebook)"
        )
    return text


def slug_from_title(title: str) -> str:
    """Return the notebook name made from a title: lower case ASCII words joined by ``_``.

    Accents are dropped, other characters separate words, and the name is cut at a word
    boundary to at most 40 characters.

    Examples
    --------
    >>> slug_from_title("Galvanometric laser scanner: planes & scale")
    'galvanometric_laser_scanner_planes_scale'
    >>> slug_from_title("Caméra à deux capteurs linéaires")
    'camera_a_deux_capteurs_lineaires'
    """
    ascii_text = unicodedata.normalize("NFKD", title).encode("ascii", "ignore").decode()
    words = re.findall(r"[a-z0-9]+", ascii_text.lower())
    slug = ""
    for w in words:
        candidate = f"{slug}_{w}" if slug else w
        if len(candidate) > _MAX_SLUG:
            break
        slug = candidate
    return slug


def _check_slug(slug: str) -> str:
    if not _SLUG_RE.match(slug):
        raise NewLabError(
            f"the notebook name must be lower case words joined by '_', starting with a letter "
            f"(e.g. galvo_scanner), got {slug!r}; pass --name"
        )
    if len(slug) > _MAX_SLUG:
        raise NewLabError(f"the notebook name {slug!r} is longer than {_MAX_SLUG} characters")
    return slug


@dataclass(frozen=True)
class LabScaffold:
    """The files of a new lab, not yet written: ``files`` maps a path in the clone to text."""

    root: Path
    number: str
    name: str
    title: str
    exercise: str
    files: dict[str, str]

    @property
    def master(self) -> str:
        """Path of the master in the clone, ``instructor/source/NN_name.py``."""
        return f"instructor/source/{self.number}_{self.name}.py"


def _find_clone(root: Path) -> Path:
    root = Path(root)
    missing = [d for d in ("instructor/source", "labkit/exercises") if not (root / d).is_dir()]
    if missing:
        raise NewLabError(
            f"{root} is not a clone of the course repository (no {' or '.join(missing)}); "
            "run labkit new-lab inside the clone or pass --root DIR"
        )
    return root


def clone_around(start: Path) -> Path | None:
    """Return the clone holding ``start``, or None.

    The clone is the nearest folder upwards with ``instructor/source`` and
    ``labkit/exercises``. Unlike ``labkit release``, this never falls back to the clone labkit
    was installed from: a new lab is written only where the author is working.

    Examples
    --------
    >>> import tempfile
    >>> root = Path(tempfile.mkdtemp())
    >>> for d in ("instructor/source", "labkit/exercises"):
    ...     (root / d).mkdir(parents=True)
    >>> clone_around(root / "instructor" / "source") == root, clone_around(root.parent)
    (True, None)
    """
    here = Path(start).resolve()
    for d in (here, *here.parents):
        if (d / "instructor" / "source").is_dir() and (d / "labkit" / "exercises").is_dir():
            return d
    return None


def plan_lab(root: Path, number: str | int, title: str, *, name: str | None = None) -> LabScaffold:
    """Validate a new lab and return its files (nothing is written).

    Parameters
    ----------
    root : path
        The clone: the folder holding ``instructor/source`` and ``labkit/exercises``.
    number : str or int
        The lab number (``"05"``).
    title : str
        One line, at most 80 characters.
    name : str, optional
        The notebook name after ``NN_`` (default: made from the title).

    Returns
    -------
    LabScaffold

    Raises
    ------
    NewLabError
        On a bad number, title or name, or when the lab (any of its files, or another
        master with this number) already exists; the message lists what is in the way.

    Examples
    --------
    >>> import tempfile
    >>> root = Path(tempfile.mkdtemp())
    >>> for d in ("instructor/source", "labkit/exercises", "tests"):
    ...     (root / d).mkdir(parents=True)
    >>> lab = plan_lab(root, 7, "Surround view from wide-angle cameras")
    >>> lab.master, lab.exercise
    ('instructor/source/07_surround_view_from_wide_angle_cameras.py', 'lab07_centroid')
    >>> sorted(lab.files)[:2]
    ['instructor/source/07_surround_view_from_wide_angle_cameras.py', 'labkit/exercises/lab07/__init__.py']
    """  # noqa: E501
    root = _find_clone(root)
    nn = lab_number(number)
    text = _check_title(title)
    slug = _check_slug(name if name is not None else slug_from_title(text))
    exercise = f"lab{nn}_centroid"
    files = {
        f"instructor/source/{nn}_{slug}.py": _master(nn, slug, text, exercise),
        f"labkit/exercises/lab{nn}/__init__.py": _package_init(nn, text),
        f"labkit/exercises/lab{nn}/spec.py": _spec(nn, slug, text, exercise),
        f"labkit/exercises/lab{nn}/scene.py": _scene(nn, text),
        f"tests/test_lab{nn}.py": _tests(nn, exercise),
    }
    in_the_way = [p for p in files if (root / p).exists()]
    in_the_way += sorted(
        str(p.relative_to(root))
        for p in (root / "instructor" / "source").glob(f"{nn}_*")
        if p.suffix in (".py", ".ipynb") and str(p.relative_to(root)) not in files
    )
    for old in (f"labkit/exercises/lab{nn}", f"labkit/exercises/lab{nn}.py"):
        if (root / old).exists() and not any(p.startswith(old + "/") for p in in_the_way):
            in_the_way.append(old)
    if in_the_way:
        raise NewLabError(
            f"lab {nn} already exists: {', '.join(sorted(set(in_the_way)))}; nothing was "
            "written (pick another number, or remove these files first)"
        )
    return LabScaffold(root, nn, slug, text, exercise, files)


def write_lab(root: Path, number: str | int, title: str, *, name: str | None = None) -> list[Path]:
    """Write a new lab's master, package and tests; return the paths written.

    Each file is created exclusively (an existing file is never replaced, even one that
    appears while this runs); if writing fails half way, the files already written are
    removed again.

    Parameters
    ----------
    root, number, title, name
        As for :func:`plan_lab`.

    Returns
    -------
    list of Path
        The master, the three package files and the test file.

    Raises
    ------
    NewLabError
        As :func:`plan_lab`.

    Examples
    --------
    >>> import tempfile
    >>> root = Path(tempfile.mkdtemp())
    >>> for d in ("instructor/source", "labkit/exercises", "tests"):
    ...     (root / d).mkdir(parents=True)
    >>> [p.name for p in write_lab(root, "07", "Surround view")]
    ['07_surround_view.py', '__init__.py', 'spec.py', 'scene.py', 'test_lab07.py']
    >>> write_lab(root, "07", "Again")
    Traceback (most recent call last):
    ...
    labkit.newlab.NewLabError: lab 07 already exists: ...; nothing was written (...)
    """
    plan = plan_lab(root, number, title, name=name)
    written: list[Path] = []
    made_dirs: list[Path] = []
    try:
        for rel, text in plan.files.items():
            path = plan.root / rel
            for d in reversed(path.parents):
                if not d.exists():
                    d.mkdir()
                    made_dirs.append(d)
            with open(path, "x", encoding="utf-8", newline="\n") as fh:
                written.append(path)
                fh.write(text)
    except OSError as exc:
        for p in reversed(written):
            p.unlink(missing_ok=True)
        for d in reversed(made_dirs):
            try:
                d.rmdir()
            except OSError:
                pass
        raise NewLabError(f"could not write lab {plan.number}: {exc}; nothing was kept") from exc
    return written


# ------------------------------------------------------------------------------ templates
_HEADER = """\
# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,-all
#     notebook_metadata_filter: kernelspec,-jupytext.text_representation.jupytext_version
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---
"""


def _master(nn: str, slug: str, title: str, exercise: str) -> str:
    return (
        _HEADER
        + f"""
# %% [markdown]
# # Lab {nn} — {title}
#
# _Written by `labkit new-lab`: replace this introduction with what the lab teaches and the
# background a student needs._
#
# Run the cells from top to bottom. Each exercise is a function whose body raises
# `NotImplementedError`: write your code in its place, run the cell, then run the
# `labkit.check("name")` cell below it, which tries your function on public cases. Stuck?
# `labkit.hint("name")` shows the next hint. When you hand in, hidden cases are graded too.

# %%
import numpy as np

import labkit
from labkit.exercises.lab{nn}.scene import make_points

# %% [markdown]
# ## 1. The centroid
#
# **Exercise 1.** Write `{exercise}(points)`: it takes row-stacked points, an array of shape
# `(N, d)`, and returns their centroid, the `(d,)` array of the mean of each coordinate.
# Write the sum and the division yourself (`np.average` scores no points here).


# %%
def {exercise}(points):
    \"\"\"(N, d) points -> (d,) centroid (the mean of each coordinate).\"\"\"
    ### BEGIN SOLUTION
    points = np.asarray(points, dtype=float)
    return points.sum(axis=0) / points.shape[0]
    ### END SOLUTION


# %%
labkit.check("{exercise}")

# %% [markdown]
# ## 2. See it
#
# The scene of this lab is `labkit.exercises.lab{nn}.scene`: the same points feed this
# notebook, the cases and any widget.

# %%
points = make_points(np.random.default_rng(0), 12)
print("centroid of the scene's points:", np.round({exercise}(points), 3))

# %% tags=["instructor-only"]
# Instructor self-test: the master's solutions match the references on fresh random cases.
from labkit.exercises import get_lab

_rng = np.random.default_rng(0)
for _ex in get_lab("{nn}").exercises:
    for _case in list(_ex.public_cases()) + list(_ex.hidden_cases(_rng)):
        _got = globals()[_ex.name](*_case.args, **dict(_case.kwargs))
        _out = _ex.judge(_got, _ex.reference(*_case.args, **dict(_case.kwargs)), _case)
        assert _out.passed, (_ex.name, _out.message)
print("master solutions agree with the reference on public and hidden cases")
"""
    )


def _package_init(nn: str, title: str) -> str:
    return f'''"""Lab {nn}: {title}.

- :mod:`~labkit.exercises.lab{nn}.spec` ``LAB``: references, cases, hints, banned calls
- :mod:`~labkit.exercises.lab{nn}.scene` the scene shared by the notebook, the cases and the
  widgets
"""

from __future__ import annotations

from labkit.exercises.lab{nn}.scene import make_points
from labkit.exercises.lab{nn}.spec import LAB, centroid_reference

__all__ = ["LAB", "centroid_reference", "make_points"]
'''


def _spec(nn: str, slug: str, title: str, exercise: str) -> str:
    return f'''"""Lab {nn}'s specification: references, cases, hints, banned calls.

Lab {nn}: {title}.

Written by ``labkit new-lab`` with one example exercise; copy it for each exercise of the
lab. Exercises are matched by name with the functions of the master, names are unique
across all labs, and :mod:`labkit.labformat` documents every field of an exercise. Master:
``instructor/source/{nn}_{slug}.py``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from labkit.exercises.lab{nn}.scene import make_points
from labkit.labformat import Case, Exercise, Lab

__all__ = ["LAB", "centroid_reference"]


def centroid_reference(points: ArrayLike) -> NDArray[np.float64]:
    """Return the centroid ``(d,)`` of ``(N, d)`` points (reference of ``{exercise}``).

    In a real lab the reference is the library's own function (``labkit.calib``,
    ``labkit.diagnostics``, ...), or a thin wrapper that picks the piece an exercise asks for.

    Examples
    --------
    >>> centroid_reference([[0.0, 0.0], [2.0, 4.0]])
    array([1., 2.])
    """
    return np.asarray(points, dtype=np.float64).mean(axis=0)


# ------------------------------------------------------------------------------- cases
def _centroid_public() -> Sequence[Case]:
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    return (
        Case(args=(square,), label="the 4 corners of a square (N=4, d=2)"),
        Case(
            args=(make_points(np.random.default_rng({int(nn)}), 12),),
            label="12 points of the scene (N=12, d=3)",
        ),
    )


def _centroid_hidden(rng: np.random.Generator) -> Sequence[Case]:
    return [Case(args=(make_points(rng, n),)) for n in (1, int(rng.integers(2, 10)), 200)]


# --------------------------------------------------------------------------------- LAB
LAB = Lab(
    number="{nn}",
    name="{slug}",
    title="{title}",
    exercises=(
        Exercise(
            name="{exercise}",
            title="The centroid of a point set",
            points=1.0,
            reference=centroid_reference,
            public_cases=_centroid_public,
            hidden_cases=_centroid_hidden,
            rtol=1e-12,
            atol=1e-12,
            # Shortcuts that score 0 when reached (the reference is always banned too).
            banned=("numpy.average",),
            hints=(
                "The centroid of N points is their sum divided by N, one coordinate at a time.",
                "points.sum(axis=0) adds the rows; points.shape[0] is N.",
                "points = np.asarray(points, dtype=float); "
                "return points.sum(axis=0) / points.shape[0]",
            ),
            why="Centring the points first is the first step of every normalisation.",
        ),
    ),
)
'''


def _scene(nn: str, title: str) -> str:
    return f'''"""Lab {nn}'s scene: the data shared by the notebook, the cases and the widgets.

Written by ``labkit new-lab``: replace :func:`make_points` by the lab's cameras, targets
and observations. Generators take a ``numpy.random.Generator`` so every case is seeded.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["make_points"]


def make_points(rng: np.random.Generator, n: int, *, spread: float = 100.0) -> NDArray[np.float64]:
    """Return ``n`` random points ``(n, 3)`` of the scene, in millimetres.

    Parameters
    ----------
    rng : numpy.random.Generator
        The source of randomness (seed it for reproducible cases).
    n : int
        Number of points, at least 1.
    spread : float, optional
        Standard deviation of each coordinate (mm).

    Returns
    -------
    (n, 3) ndarray of float64

    Raises
    ------
    ValueError
        If ``n < 1`` or ``spread <= 0``.

    Examples
    --------
    >>> make_points(np.random.default_rng(0), 4).shape
    (4, 3)
    """
    if int(n) != n or n < 1:
        raise ValueError(f"expected a number of points n >= 1, got {{n!r}}")
    if not spread > 0:
        raise ValueError(f"expected spread > 0 (mm), got {{spread!r}}")
    centre = rng.uniform(-500.0, 500.0, size=3)
    return centre + rng.normal(scale=spread, size=(int(n), 3))
'''


def _tests(nn: str, exercise: str) -> str:
    return f'''"""Lab {nn}: its scene and specification (labkit.exercises.lab{nn})."""

import numpy as np
import pytest

from labkit.exercises.lab{nn} import LAB
from labkit.exercises.lab{nn}.scene import make_points
from labkit.exercises.lab{nn}.spec import centroid_reference


def test_make_points_is_seeded_and_validates(rng):
    a = make_points(np.random.default_rng(1), 7)
    assert a.shape == (7, 3) and a.dtype == np.float64
    np.testing.assert_array_equal(a, make_points(np.random.default_rng(1), 7))
    with pytest.raises(ValueError, match="n >= 1"):
        make_points(rng, 0)
    with pytest.raises(ValueError, match="spread > 0"):
        make_points(rng, 3, spread=0.0)


def test_centroid_reference_is_translation_equivariant(rng):
    p = make_points(rng, 30)
    shift = rng.normal(size=3)
    np.testing.assert_allclose(centroid_reference(p + shift), centroid_reference(p) + shift)
    np.testing.assert_allclose(centroid_reference(p - centroid_reference(p)), 0.0, atol=1e-9)


@pytest.mark.parametrize("ex", LAB.exercises, ids=lambda ex: ex.name)
def test_reference_passes_and_a_wrong_answer_fails(ex, rng):
    cases = [*ex.public_cases(), *ex.hidden_cases(rng)]
    assert cases
    for case in cases:
        expected = ex.reference(*case.args, **dict(case.kwargs))
        assert ex.judge(expected, expected, case).passed
        wrong = np.asarray(expected, dtype=float) + 1.0
        assert not ex.judge(wrong, expected, case).passed


def test_hidden_cases_change_with_the_seed():
    ex = LAB.exercise("{exercise}")
    a = ex.hidden_cases(np.random.default_rng(1))
    b = ex.hidden_cases(np.random.default_rng(2))
    assert not np.array_equal(a[1].args[0][:1], b[1].args[0][:1])
'''


# ------------------------------------------------------------------------------------ CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``labkit new-lab``."""
    parser.add_argument("number", metavar="NN", help="lab number, two digits (e.g. 05)")
    parser.add_argument(
        "--title", required=True, help='one-line title, e.g. "Galvanometric laser scanner"'
    )
    parser.add_argument(
        "--name",
        default=None,
        help="notebook name after NN_ (lower case words joined by _; default: from the title)",
    )
    parser.add_argument(
        "--root",
        type=Path,
        default=None,
        help="the clone to write into (default: the clone around the current folder)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``labkit new-lab``."""
    root = args.root if args.root is not None else clone_around(Path.cwd())
    if root is None:
        print(
            "labkit new-lab: no clone of the course repository here (no instructor/source "
            "folder above the current one); run it inside the clone or pass --root DIR",
            file=sys.stderr,
        )
        return 2
    try:
        written = write_lab(Path(root), args.number, args.title, name=args.name)
    except NewLabError as exc:
        print(f"labkit new-lab: {exc}", file=sys.stderr)
        return 2
    nn = lab_number(args.number)
    master = written[0]
    print(f"wrote lab {nn} in {root}:")
    for p in written:
        print(f"  {p.relative_to(root)}")
    print(
        "next: edit the master (in JupyterLab: right-click it, Open With > Notebook) and the\n"
        "spec, replacing the example exercise; then\n"
        f"  labkit check {master.relative_to(root)}\n"
        f"  labkit release --lab {nn}\n"
        f"  python -m pytest tests/test_lab{nn}.py"
    )
    return 0
