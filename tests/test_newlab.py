"""``labkit new-lab``: the scaffold is refused when it should be, and works out of the box."""

from __future__ import annotations

import csv
import importlib.util
import os
import shutil
import site
import subprocess
import sys
from pathlib import Path

import pytest

import labkit.exercises as exercises
from labkit.cli import main
from labkit.newlab import NewLabError, lab_number, plan_lab, slug_from_title, write_lab

ROOT = Path(__file__).resolve().parents[1]
NN = "98"  # a number no real lab uses


def _clone(tmp_path: Path) -> Path:
    """The folders new-lab writes into, as in a clone of the course repository."""
    root = tmp_path / "course"
    for d in ("instructor/source", "labkit/exercises", "tests"):
        (root / d).mkdir(parents=True)
    return root


# ------------------------------------------------------------------------------ validation
@pytest.mark.parametrize("bad", ["5a", "100", "-1", "", "0x5", "1.0"])
def test_lab_number_must_be_two_digits(bad):
    with pytest.raises(NewLabError, match="two digits such as 05"):
        lab_number(bad)


def test_lab_number_is_zero_padded():
    assert [lab_number(n) for n in ("0", "7", "07", 42)] == ["00", "07", "07", "42"]


@pytest.mark.parametrize(
    ("title", "match"),
    [
        ("", "give the lab a title"),
        ("   ", "give the lab a title"),
        ("two\nlines", "one line"),
        ("x" * 81, "keep it to 80"),
        ('a "quoted" word', "double quote"),
        ("back\\slash", "backslash"),
    ],
)
def test_bad_titles_are_refused_with_a_reason(tmp_path, title, match):
    with pytest.raises(NewLabError, match=match):
        plan_lab(_clone(tmp_path), NN, title)


def test_slug_from_title():
    assert slug_from_title("Zhang's method: planar targets") == "zhang_s_method_planar_targets"
    assert slug_from_title("Caméra linéaire") == "camera_lineaire"
    long = slug_from_title("word " * 30)
    assert len(long) <= 40 and long.endswith("word")


def test_bad_names_are_refused(tmp_path):
    root = _clone(tmp_path)
    for name in ("Galvo", "2d_scanner", "galvo-scanner", "a__b"):
        with pytest.raises(NewLabError, match="pass --name"):
            plan_lab(root, NN, "Galvo", name=name)
    with pytest.raises(NewLabError, match="pass --name"):
        plan_lab(root, NN, "???")  # nothing to make a name from


def test_not_a_clone(tmp_path):
    with pytest.raises(NewLabError, match="not a clone of the course repository"):
        plan_lab(tmp_path, NN, "Galvo")


# ------------------------------------------------------------------------ never overwrite
def test_writes_the_five_files(tmp_path):
    root = _clone(tmp_path)
    written = write_lab(root, NN, "Galvanometric laser scanner")
    rel = [str(p.relative_to(root)) for p in written]
    assert rel == [
        f"instructor/source/{NN}_galvanometric_laser_scanner.py",
        f"labkit/exercises/lab{NN}/__init__.py",
        f"labkit/exercises/lab{NN}/spec.py",
        f"labkit/exercises/lab{NN}/scene.py",
        f"tests/test_lab{NN}.py",
    ]
    for p in written:
        compile(p.read_text(encoding="utf-8"), str(p), "exec")


@pytest.mark.parametrize(
    "existing",
    [
        f"instructor/source/{NN}_old_name.py",
        f"instructor/source/{NN}_old_name.ipynb",
        f"labkit/exercises/lab{NN}/__init__.py",
        f"labkit/exercises/lab{NN}.py",
        f"tests/test_lab{NN}.py",
    ],
)
def test_refuses_when_any_part_of_the_lab_exists_and_writes_nothing(tmp_path, existing):
    root = _clone(tmp_path)
    (root / existing).parent.mkdir(parents=True, exist_ok=True)
    (root / existing).write_text("# keep me\n")
    before = sorted(p for p in root.rglob("*"))
    with pytest.raises(NewLabError, match=f"lab {NN} already exists: .*{Path(existing).name}"):
        write_lab(root, NN, "Galvo")
    assert sorted(p for p in root.rglob("*")) == before
    assert (root / existing).read_text() == "# keep me\n"


def test_cli_writes_only_into_the_clone_around_the_current_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # not a clone, even though labkit is installed from one
    assert main(["new-lab", NN, "--title", "Galvo"]) == 2
    assert "run it inside the clone or pass --root" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
    root = _clone(tmp_path)
    monkeypatch.chdir(root / "instructor" / "source")
    assert main(["new-lab", NN, "--title", "Galvo"]) == 0
    assert (root / "tests" / f"test_lab{NN}.py").is_file()
    assert not (ROOT / "tests" / f"test_lab{NN}.py").exists()


def test_cli_reports_success_and_errors(tmp_path, capsys):
    root = _clone(tmp_path)
    assert main(["new-lab", NN, "--title", "Galvo scanner", "--root", str(root)]) == 0
    out = capsys.readouterr().out
    assert f"wrote lab {NN}" in out and f"labkit release --lab {NN}" in out
    assert main(["new-lab", NN, "--title", "Galvo scanner", "--root", str(root)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(["new-lab", "7x", "--title", "Galvo", "--root", str(root)]) == 2
    assert "two digits" in capsys.readouterr().err


def test_generated_files_pass_the_project_lint(tmp_path):
    """ruff check and ruff format --check, with this project's settings, as if in the clone."""
    if importlib.util.find_spec("ruff") is None:
        pytest.skip("ruff is not installed (pip install -e '.[dev]')")
    root = _clone(tmp_path)
    for path in write_lab(root, NN, "Surround view from wide-angle cameras"):
        rel = str(path.relative_to(root))  # per-file settings (masters, tests) match on it
        for cmd in (["check"], ["format", "--check"]):
            res = subprocess.run(
                [sys.executable, "-m", "ruff", *cmd, "--no-cache", "--stdin-filename", rel, "-"],
                input=path.read_text(encoding="utf-8"),
                capture_output=True,
                text=True,
                cwd=ROOT,
            )
            assert res.returncode == 0, f"ruff {cmd[0]} {rel}:\n{res.stdout}{res.stderr}"


def test_generated_master_survives_a_save_from_jupyterlab(tmp_path):
    import jupytext

    master = write_lab(_clone(tmp_path), NN, "Galvo scanner")[0]
    out = tmp_path / master.name
    jupytext.write(jupytext.read(master, fmt="py:percent"), out, fmt="py:percent")
    assert out.read_bytes() == master.read_bytes()


# ------------------------------------------------------------- works out of the box (fast)
@pytest.fixture
def scaffolded(tmp_path, monkeypatch):
    """A new lab written into a scratch clone and importable as labkit.exercises.labNN."""
    root = _clone(tmp_path)
    write_lab(root, NN, "Galvanometric laser scanner")
    monkeypatch.setattr(
        exercises, "__path__", [*exercises.__path__, str(root / "labkit" / "exercises")]
    )
    yield root
    for name in [m for m in sys.modules if m.startswith(f"labkit.exercises.lab{NN}")]:
        del sys.modules[name]


def test_scaffold_is_a_lab_that_releases(scaffolded):
    from labkit.exercises import get_lab
    from labkit.grading.release import read_master, release_bytes

    lab = get_lab(NN)
    assert (lab.number, lab.name, lab.title) == (
        NN,
        "galvanometric_laser_scanner",
        "Galvanometric laser scanner",
    )
    master = scaffolded / "instructor" / "source" / f"{NN}_{lab.name}.py"
    nb = read_master(master)
    assert [c.cell_type for c in nb.cells][:2] == ["markdown", "code"]
    released = release_bytes(master).decode()
    assert f"labkit.hint('lab{NN}_centroid')" in released
    assert "BEGIN SOLUTION" not in released and "Instructor self-test" not in released
    assert release_bytes(master) == release_bytes(master)  # deterministic


def test_scaffold_master_runs_and_agrees_with_its_spec(scaffolded, capsys):
    """Run the master's code cells (instructor self-test included) in this process."""
    from labkit.grading.release import read_master

    master = next((scaffolded / "instructor" / "source").glob(f"{NN}_*.py"))
    ns: dict[str, object] = {"__name__": "__main__"}
    for cell in read_master(master).cells:
        if cell.cell_type == "code":
            exec(compile(cell.source, str(master), "exec"), ns)  # noqa: S102 - our own master
    assert "master solutions agree with the reference" in capsys.readouterr().out


# --------------------------------------------------- works out of the box (CLI, real kernel)
def _env_for(tree: Path, tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """A Python whose ``labkit`` is the scratch tree's, with this environment's packages.

    ``python -m venv --without-pip`` plus a ``.pth`` file: the scratch tree first, then this
    environment's site-packages (their own ``.pth`` files, such as the editable install of
    this clone's labkit, are not processed). ``PATH`` holds only that venv, so the grading
    sandbox, which would mount only the venv's own site-packages, is not found: check and
    grade run their real kernels without it (``--insecure``), as on a machine without it.
    """
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    purelib = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    Path(purelib, "labkit_scratch_tree.pth").write_text(
        "\n".join([str(tree), *site.getsitepackages()]) + "\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env["PATH"] = str(venv / "bin")
    return py, env


@pytest.mark.slow
def test_new_lab_releases_checks_and_grades_full_marks(tmp_path):
    tree = tmp_path / "course"
    shutil.copytree(ROOT / "labkit", tree / "labkit", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(ROOT / "pyproject.toml", tree / "pyproject.toml")
    (tree / "instructor" / "source").mkdir(parents=True)
    (tree / "tests").mkdir()
    shutil.copy2(ROOT / "tests" / "conftest.py", tree / "tests" / "conftest.py")
    py, env = _env_for(tree, tmp_path)

    def labkit(*args: str, ok: bool = True) -> subprocess.CompletedProcess[str]:
        res = subprocess.run(
            [str(py), "-m", "labkit.cli", *args],
            cwd=tree,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert (res.returncode == 0) == ok, f"labkit {' '.join(args)}:\n{res.stdout}{res.stderr}"
        return res

    where = subprocess.run(
        [str(py), "-c", "import labkit; print(labkit.__file__)"],
        cwd=tmp_path,  # not the clone: the .pth file must be what finds the tree
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    assert Path(where.stdout.strip()) == tree / "labkit" / "__init__.py"
    labkit("new-lab", NN, "--title", "Linear sensor camera")
    assert (tree / "labkit" / "exercises" / f"lab{NN}" / "spec.py").is_file()
    master = next((tree / "instructor" / "source").glob(f"{NN}_*.py"))

    labkit("release", "--lab", NN)
    student = tree / "labs" / f"{master.stem}.ipynb"
    assert student.is_file()
    labkit("release", "--check", "--lab", NN)

    out = labkit("check", str(master.relative_to(tree))).stdout
    assert f"[PASS] lab{NN}_centroid" in out and "All public cases pass" in out
    labkit("check", str(student.relative_to(tree)), ok=False)  # the stub: TODO

    subs = tmp_path / "subs"
    subs.mkdir()
    code = (
        "import sys; from pathlib import Path; "
        "from labkit.grading.release import master_notebook_bytes as m; "
        "Path(sys.argv[2]).write_bytes(m(Path(sys.argv[1])))"
    )
    subprocess.run(
        [str(py), "-c", code, master, subs / "master.ipynb"], cwd=tree, env=env, check=True
    )
    shutil.copy2(student, subs / "student.ipynb")
    grades = tmp_path / "grades"
    labkit("grade", str(subs), "--lab", NN, "--out", str(grades), "--insecure", "--workers", "1")
    with open(grades / "gradebook.csv", newline="") as fh:
        rows = {r["student"]: r for r in csv.DictReader(fh)}
    assert rows["master"]["status"] == "ok"
    assert float(rows["master"]["total"]) == float(rows["master"]["max"]) == 1.0
    assert float(rows["student"]["total"]) == 0.0

    res = subprocess.run(
        [str(py), "-m", "pytest", "-q", "-p", "no:cacheprovider", f"tests/test_lab{NN}.py"],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stdout + res.stderr
