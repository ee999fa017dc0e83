"""The lab packages: discovery, layout, and names that must resolve (labkit.exercises)."""

import ast
import importlib
from pathlib import Path

import pytest

import labkit.exercises as exercises
from labkit.exercises import all_labs, find_exercise, get_lab, lab_modules
from labkit.labformat import Lab, resolve_dotted

PKG = Path(exercises.__file__).parent
LABS = sorted(lab_modules())
EXERCISES = [(lab.number, ex) for lab in all_labs() for ex in lab.exercises]


def _ids(items):
    return [f"{n}.{ex.name}" for n, ex in items]


def test_every_lab_folder_is_discovered_and_nothing_else():
    folders = sorted(p.name[3:] for p in PKG.glob("lab[0-9][0-9]") if (p / "__init__.py").is_file())
    assert LABS == folders
    assert {"00", "01", "02", "03", "04"} <= set(LABS)
    assert [lab.number for lab in all_labs()] == LABS


@pytest.mark.parametrize("number", LABS)
def test_lab_package_layout(number):
    pkg = importlib.import_module(f"labkit.exercises.lab{number}")
    spec = importlib.import_module(f"labkit.exercises.lab{number}.spec")
    scene = importlib.import_module(f"labkit.exercises.lab{number}.scene")
    assert isinstance(pkg.LAB, Lab) and pkg.LAB is spec.LAB is get_lab(number)
    assert pkg.LAB.number == number
    for mod in (pkg, spec, scene):
        assert mod.__doc__, f"{mod.__name__} needs a module docstring"
        for name in mod.__all__:
            assert hasattr(mod, name), f"{mod.__name__}.__all__ names a missing {name!r}"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


@pytest.mark.parametrize(
    "path", sorted(PKG.rglob("*.py")), ids=lambda p: str(p.relative_to(PKG.parent))
)
def test_exercises_never_import_grading(path):
    bad = {m for m in _imports(path) if m == "labkit.grading" or m.startswith("labkit.grading.")}
    assert not bad, f"{path.name} imports {sorted(bad)}: use labkit.labformat instead"


def test_labformat_imports_neither_exercises_nor_grading():
    mods = _imports(PKG.parent / "labformat.py")
    assert not {m for m in mods if m.startswith(("labkit.grading", "labkit.exercises"))}


@pytest.mark.parametrize("number", LABS)
def test_scene_does_not_depend_on_the_spec(number):
    """Widgets import the scene; the scene must not drag in the specification."""
    mods = _imports(PKG / f"lab{number}" / "scene.py")
    assert not {m for m in mods if m.endswith(".spec") or m == "labkit.labformat"}


@pytest.mark.parametrize(("number", "ex"), EXERCISES, ids=_ids(EXERCISES))
def test_reference_resolves_to_itself(number, ex):
    """The judge bans the reference by its dotted name: that name must lead back to it."""
    assert resolve_dotted(ex.reference_name) is ex.reference


#: Banned names that exist in one OpenCV major version only (labkit supports 4.x and 5.x):
#: name -> the major version that has it. OpenCV 5 folded undistortPointsIter into
#: undistortPoints (which takes the termination criteria).
OPENCV_ONLY_IN = {"cv2.undistortPointsIter": 4}

BANNED = [(n, ex, name) for n, ex in EXERCISES for name in ex.banned]


@pytest.mark.parametrize(
    ("number", "ex", "dotted"), BANNED, ids=[f"{n}.{ex.name}:{d}" for n, ex, d in BANNED]
)
def test_banned_names_resolve_to_callables(number, ex, dotted):
    if dotted in OPENCV_ONLY_IN:
        pytest.skip(f"{dotted} exists in OpenCV {OPENCV_ONLY_IN[dotted]} only: see below")
    assert callable(resolve_dotted(dotted)), f"{dotted} (banned in {ex.name}) is not callable"


@pytest.mark.opencv
@pytest.mark.parametrize("dotted", sorted(OPENCV_ONLY_IN))
def test_version_specific_banned_names(dotted):
    """Each name exists exactly in the OpenCV version listed, so the list cannot go stale."""
    import cv2

    major = int(cv2.__version__.split(".")[0])
    assert any(dotted in ex.banned for _, ex in EXERCISES), f"{dotted} is no longer banned"
    if major == OPENCV_ONLY_IN[dotted]:
        assert callable(resolve_dotted(dotted))
    else:
        with pytest.raises(LookupError, match="has no attribute"):
            resolve_dotted(dotted)


def test_resolve_dotted_explains_what_is_missing():
    with pytest.raises(LookupError, match="has no attribute 'calibrateCamerra'"):
        resolve_dotted("cv2.calibrateCamerra")
    with pytest.raises(LookupError, match="no importable module 'no_such_pkg'"):
        resolve_dotted("no_such_pkg.f")
    with pytest.raises(ValueError, match="dotted name"):
        resolve_dotted("cv2..x")
    assert resolve_dotted("labkit.models.pinhole.PinholeCamera.project").__name__ == "project"


def test_names_2026_notebooks_import_are_still_there():
    """Student notebooks released in 2026 import these from the lab packages."""
    from labkit.exercises.lab00 import project_pinhole_reference  # noqa: F401
    from labkit.exercises.lab01 import BOARD, SCENE_CAMERAS, make_scene  # noqa: F401
    from labkit.exercises.lab03 import make_error_case  # noqa: F401


def test_get_lab_accepts_numbers_and_explains_unknown_ones():
    assert get_lab(1) is get_lab("01") is get_lab("1")
    with pytest.raises(KeyError, match="available labs: 00, 01"):
        get_lab("98")
    with pytest.raises(KeyError, match="digits"):
        get_lab("one")


def test_find_exercise_by_name_and_by_lab():
    assert find_exercise("solve_dlt")[0].number == "01"
    assert find_exercise("01.solve_dlt")[1].name == "solve_dlt"
    with pytest.raises(KeyError, match="no exercise called"):
        find_exercise("solve_dtl")


def test_exercise_names_unique_across_labs():
    names = [ex.name for _, ex in EXERCISES]
    assert len(names) == len(set(names))


@pytest.fixture
def extra_labs(tmp_path, monkeypatch):
    """A second folder on labkit.exercises' path, as an installed lab package would be."""
    monkeypatch.setattr(exercises, "__path__", [*exercises.__path__, str(tmp_path)])
    yield tmp_path
    import sys

    for name in [m for m in sys.modules if m.startswith("labkit.exercises.lab9")]:
        del sys.modules[name]


def _write_lab(root: Path, folder: str, body: str) -> None:
    (root / folder).mkdir()
    (root / folder / "__init__.py").write_text(body)


def test_a_new_lab_package_is_found_without_a_registry(extra_labs):
    _write_lab(
        extra_labs,
        "lab97",
        "import numpy as np\n"
        "from labkit.labformat import Case, Exercise, Lab\n"
        "LAB = Lab('97', 'extra', 'Extra', (Exercise('lab97_sum', 'Sum', 1.0, np.sum,"
        " lambda: [Case(args=([1.0, 2.0],))]),))\n",
    )
    (extra_labs / "lab96.py").write_text("LAB = None\n")  # a module, not a package: ignored
    _write_lab(extra_labs, "labx9", "")  # not two digits: ignored
    assert "97" in lab_modules() and "96" not in lab_modules()
    assert get_lab(97).title == "Extra"
    assert find_exercise("lab97_sum")[0].number == "97"


def test_a_lab_package_without_a_proper_lab_is_refused(extra_labs):
    _write_lab(extra_labs, "lab98", "LAB = 'not a lab'\n")
    with pytest.raises(TypeError, match=r"must define LAB = Lab\(\.\.\.\)"):
        get_lab("98")
    _write_lab(
        extra_labs,
        "lab99",
        "from labkit.labformat import Lab\nLAB = Lab('09', 'x', 'X', ())\n",
    )
    with pytest.raises(TypeError, match="set number='99'"):
        get_lab("99")
