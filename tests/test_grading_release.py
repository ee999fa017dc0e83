"""Release: solution stripping, determinism, drift of labs/ from instructor/source."""

from __future__ import annotations

import nbformat
import pytest

from labkit.grading.release import (
    ReleaseError,
    find_masters,
    find_repo_root,
    release_bytes,
    release_notebook,
    strip_solutions,
    write_bundle,
)

ROOT = find_repo_root()
MASTERS = find_masters(ROOT / "instructor" / "source") if ROOT else {}


def test_stub_keeps_indentation_and_names_the_hint():
    src = "def f(x):\n    y = 1\n    ### BEGIN SOLUTION\n    return 2 * x\n    ### END SOLUTION\n"
    out, n = strip_solutions(src)
    assert n == 1
    assert out.splitlines()[2:5] == [
        "    raise NotImplementedError(",
        "        \"not implemented yet: write your code here (stuck? run labkit.hint('f'))\"",
        "    )",
    ]  # wrapped: a released stub never runs off the cell (lines <= 100)
    short, _ = strip_solutions("def f(x):\n  ### BEGIN SOLUTION\n  return x\n  ### END SOLUTION\n")
    assert max(map(len, short.splitlines())) <= 100
    assert "2 * x" not in out and "y = 1" in out


def test_top_level_region_uses_the_assigned_name():
    out, _ = strip_solutions("### BEGIN SOLUTION\nanswer = 42\n### END SOLUTION")
    assert "labkit.hint('answer')" in out and "42" not in out


@pytest.mark.parametrize(
    "src, match",
    [
        ("### BEGIN SOLUTION\nx = 1\n", "never closed"),
        ("### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION\n", "nested"),
        ("x = 1\n### END SOLUTION\n", "without a matching"),
    ],
)
def test_bad_markers_raise(src, match):
    with pytest.raises(ReleaseError, match=match):
        strip_solutions(src, where="cell 3")


def test_release_strips_outputs_instructor_cells_and_metadata():
    nb = nbformat.v4.new_notebook(
        cells=[
            nbformat.v4.new_code_cell(
                "def f():\n    ### BEGIN SOLUTION\n    return 1\n    ### END SOLUTION",
                execution_count=3,
                outputs=[nbformat.v4.new_output("stream", text="hi")],
                metadata={"tags": ["keep"], "collapsed": True, "scrolled": True},
            ),
            nbformat.v4.new_code_cell("secret()", metadata={"tags": ["instructor-only"]}),
            nbformat.v4.new_markdown_cell(
                "answer: ### BEGIN SOLUTION\n### BEGIN SOLUTION\n42\n### END SOLUTION"
            ),
        ]
    )
    nb.metadata["widgets"] = {"state": "big"}
    before = nbformat.writes(nb)
    out = release_notebook(nb, lab_number="99")
    assert nbformat.writes(nb) == before  # input unchanged
    assert len(out.cells) == 2
    assert out.cells[0].outputs == [] and out.cells[0].execution_count is None
    assert out.cells[0].metadata == {"tags": ["keep"]}
    assert "42" not in out.cells[1].source and "_Write your answer here._" in out.cells[1].source
    assert set(out.metadata) == {"kernelspec", "language_info", "labkit"}
    assert out.cells[0].id.startswith("lab99-000-")


@pytest.mark.skipif(not MASTERS, reason="no masters in this checkout")
@pytest.mark.parametrize("number", sorted(MASTERS))
def test_release_is_deterministic_and_labs_folder_is_up_to_date(number):
    master = MASTERS[number]
    first = release_bytes(master)
    assert first == release_bytes(master)
    nb = nbformat.reads(first.decode(), as_version=4)
    nbformat.validate(nb)
    assert "### BEGIN SOLUTION" not in first.decode()
    released = ROOT / "labs" / f"{master.stem}.ipynb"
    assert released.is_file(), f"{released.name} missing: run `labkit release --lab {number}`"
    assert released.read_bytes() == first, (
        f"labs/{released.name} is out of date: run `labkit release --lab {number}`"
    )


@pytest.mark.skipif(not MASTERS, reason="no masters in this checkout")
def test_masters_are_percent_files_that_round_trip(tmp_path):
    """Masters are jupytext percent files; an .ipynb master releases to the same bytes."""
    import jupytext

    assert all(p.suffix == ".py" for p in MASTERS.values())
    for master in MASTERS.values():
        nb = jupytext.read(master, fmt="py:percent")
        twin = tmp_path / f"{master.stem}.ipynb"
        nbformat.write(nb, twin)
        assert release_bytes(twin) == release_bytes(master)


@pytest.mark.skipif(not MASTERS, reason="no masters in this checkout")
@pytest.mark.parametrize("number", sorted(MASTERS))
def test_saving_a_master_from_jupyterlab_changes_nothing(number, tmp_path):
    """jupytext writes a ruff-formatted master back byte for byte (no churn on save)."""
    import jupytext

    master = MASTERS[number]
    out = tmp_path / master.name
    jupytext.write(jupytext.read(master, fmt="py:percent"), out, fmt="py:percent")
    assert out.read_bytes() == master.read_bytes(), (
        f"{master.name}: a save from JupyterLab would rewrite it; run `ruff format` on it "
        "and check the [tool.jupytext] settings in pyproject.toml"
    )


def test_percent_master_releases_like_a_notebook(tmp_path):
    src = tmp_path / "97_demo.py"
    src.write_text(
        "# %% [markdown]\n# # Demo\n\n"
        "# %%\ndef f(x):\n    ### BEGIN SOLUTION\n    return 2 * x\n    ### END SOLUTION\n\n"
        '# %% tags=["instructor-only"]\nprint("secret")\n'
    )
    nb = nbformat.reads(release_bytes(src).decode(), as_version=4)
    assert [c.cell_type for c in nb.cells] == ["markdown", "code", "markdown"]
    assert "index.ipynb" in nb.cells[2].source  # the closing link (labkit.grading.startpage)
    assert "2 * x" not in nb.cells[1].source and "NotImplementedError" in nb.cells[1].source
    assert "jupytext" not in nb.metadata and nb.metadata["labkit"] == {"lab": "97"}


def test_missing_exercise_in_master_is_an_error(tmp_path):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("import labkit")])
    path = tmp_path / "00_orientation.ipynb"
    nbformat.write(nb, path)
    with pytest.raises(ReleaseError, match="to_homogeneous_points"):
        release_bytes(path)


@pytest.mark.skipif("00" not in MASTERS, reason="lab 00 master missing")
def test_bundle_has_student_notebooks_and_no_instructor_files(tmp_path):
    written = write_bundle(ROOT / "instructor" / "source", tmp_path / "bundle", ["00"])
    files = sorted(
        p.relative_to(tmp_path / "bundle").as_posix()
        for p in (tmp_path / "bundle").rglob("*")
        if p.is_file()
    )
    assert "labs/00_orientation.ipynb" in files and "README.md" in files
    assert not any("instructor" in f for f in files)
    assert len(written) >= 2
    assert (
        "### BEGIN SOLUTION"
        not in (tmp_path / "bundle" / "labs" / "00_orientation.ipynb").read_text()
    )


def test_cli_check_detects_drift(tmp_path, capsys):
    from labkit.cli import main

    src = tmp_path / "instructor" / "source"
    src.mkdir(parents=True)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1")])
    nbformat.write(nb, src / "98_demo.ipynb")
    (src / "README.md").write_text("not a master")
    assert main(["release", "--source", str(src), "--out", str(tmp_path / "labs")]) == 0
    assert main(["release", "--source", str(src), "--out", str(tmp_path / "labs"), "--check"]) == 0
    (tmp_path / "labs" / "98_demo.ipynb").write_text("{}")
    assert main(["release", "--source", str(src), "--out", str(tmp_path / "labs"), "--check"]) == 1
    assert "out of date" in capsys.readouterr().err
