"""Every lab in a real JupyterLab in headless Chromium: Run All without errors, then the main
widget's first control redraws its figure. Plus the harness's own self-tests on a fixture.

Run: ``pytest -m e2e tests/e2e`` (setup: ``bash .ci/e2e-setup.sh VENV``).
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any

import pytest

pytestmark = pytest.mark.e2e

SELFTEST = "widget_selftest.ipynb"


def _run_lab(
    harness: Any, page: Any, server: Any, nb: Path, shot_dir: Path, runs: list[Any], **kwargs: Any
) -> Any:
    t0 = time.perf_counter()
    copy = harness.copy_clean_notebook(nb, server.root)
    run = harness.run_notebook(page, server, copy, shot_dir=shot_dir)
    harness.exercise_main_widget(page, run, copy, shot_dir, **kwargs)
    run.timings["wall_s"] = round(time.perf_counter() - t0, 2)
    runs.append(run)
    return run


# --------------------------------------------------------------------------- the labs
@pytest.mark.timeout(600)  # the session's server and browser start inside the first test
def test_lab_in_browser(
    master_notebook: Path,
    e2e_harness: Any,
    lab_page: Any,
    lab_server: Any,
    shot_dir: Path,
    e2e_runs: list[Any],
) -> None:
    run = _run_lab(e2e_harness, lab_page, lab_server, master_notebook, shot_dir, e2e_runs)
    assert run.update_latency_s is not None
    assert [p.name for p in run.screenshots] == [
        f"{master_notebook.stem}-before.png",
        f"{master_notebook.stem}-after.png",
    ]
    assert all(p.stat().st_size > 0 for p in run.screenshots)


#: Student notebooks whose Run All still stops at an unfinished exercise (issue 19): remove
#: a lab when its cells that need an exercise are guarded with ``labkit.ready``.
_STUDENT_NOT_YET_RUN_ALL: set[str] = set()
_STUDENTS = sorted((Path(__file__).resolve().parents[2] / "labs").glob("[0-9][0-9]_*.ipynb"))


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    "student_notebook",
    [
        pytest.param(
            p,
            id=p.stem,
            marks=[
                pytest.mark.xfail(
                    strict=True,
                    reason=f"lab {p.name[:2]}: cells that need an exercise are not guarded "
                    "with labkit.ready yet (issue 19)",
                )
            ]
            if p.name[:2] in _STUDENT_NOT_YET_RUN_ALL
            else [],
        )
        for p in _STUDENTS
    ],
)
def test_untouched_student_lab_runs_to_the_end_in_browser(
    student_notebook: Path,
    e2e_harness: Any,
    lab_page: Any,
    lab_server: Any,
    shot_dir: Path,
    e2e_runs: list[Any],
) -> None:
    """Run All on the student notebook, nothing solved: no error, the main widget redraws."""
    folder = lab_server.root / "student"
    folder.mkdir(exist_ok=True)
    t0 = time.perf_counter()
    copy = e2e_harness.copy_clean_notebook(student_notebook, folder)
    run = e2e_harness.run_notebook(lab_page, lab_server, copy, shot_dir=shot_dir)
    if e2e_harness.has_main_widget(copy):
        e2e_harness.exercise_main_widget(lab_page, run, copy, shot_dir)
        assert run.update_latency_s is not None
    run.timings["wall_s"] = round(time.perf_counter() - t0, 2)
    e2e_runs.append(run)


def test_lab00_is_covered(e2e_harness: Any, source_dir: Path) -> None:
    """Lab 00 (orientation) exists and is among the notebooks the browser test covers."""
    lab00 = [p for p in e2e_harness.master_notebooks(source_dir) if p.name.startswith("00_")]
    assert lab00, f"no lab 00 master (00_*.py) in {source_dir}"
    assert lab00[0] in e2e_harness.lab_notebooks(source_dir), (
        f"{lab00[0].name} shows no labkit main widget (no {e2e_harness.MAIN_WIDGET_CLASS!r}, "
        "MAIN_WIDGET_CLASS or labkit.widgets in its code)"
    )


# --------------------------------------------------------------------------- harness self-tests
def test_harness_class_matches_labkit(e2e_harness: Any) -> None:
    from labkit.widgets import MAIN_WIDGET_CLASS

    assert e2e_harness.MAIN_WIDGET_CLASS == MAIN_WIDGET_CLASS


def test_discovery_and_clean_copy(e2e_harness: Any, fixtures_dir: Path, tmp_path: Path) -> None:
    nb = json.loads((fixtures_dir / SELFTEST).read_text())
    nb["cells"][1]["outputs"] = [{"output_type": "stream", "name": "stdout", "text": "old\n"}]
    nb["cells"][1]["execution_count"] = 7
    nb["metadata"]["widgets"] = {"state": {}}
    (tmp_path / "01_with_widget.ipynb").write_text(json.dumps(nb))
    plain = json.loads(json.dumps(nb))
    for cell in plain["cells"]:
        cell["source"] = "x = 1" if cell["cell_type"] == "code" else cell["source"]
    (tmp_path / "02_no_widget.ipynb").write_text(json.dumps(plain))
    (tmp_path / "notes.ipynb").write_text(json.dumps(nb))  # not NN_name: not a master notebook

    masters = e2e_harness.master_notebooks(tmp_path)
    assert [p.name for p in masters] == ["01_with_widget.ipynb", "02_no_widget.ipynb"]
    assert [p.name for p in e2e_harness.lab_notebooks(tmp_path)] == ["01_with_widget.ipynb"]

    out = tmp_path / "served"
    out.mkdir()
    copy = e2e_harness.copy_clean_notebook(tmp_path / "01_with_widget.ipynb", out)
    cleaned = json.loads(copy.read_text())
    code = [c for c in cleaned["cells"] if c["cell_type"] == "code"]
    assert all(c["outputs"] == [] and c["execution_count"] is None for c in code)
    assert "widgets" not in cleaned["metadata"]
    assert [c["source"] for c in cleaned["cells"]] == [c["source"] for c in nb["cells"]]
    assert json.loads((tmp_path / "01_with_widget.ipynb").read_text())["cells"][1]["outputs"]


def test_required_env(e2e_harness: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("LABKIT_E2E_REQUIRED", raising=False)
    assert not e2e_harness.is_required()
    monkeypatch.setenv("LABKIT_E2E_REQUIRED", "1")
    assert e2e_harness.is_required()


def _variant(fixtures_dir: Path, tmp_path: Path, name: str, edit: Any) -> Path:
    nb = json.loads((fixtures_dir / SELFTEST).read_text())
    edit(nb["cells"])
    path = tmp_path / name
    path.write_text(json.dumps(nb))
    return path


def test_selftest_slider(
    e2e_harness: Any,
    lab_page: Any,
    lab_server: Any,
    fixtures_dir: Path,
    shot_dir: Path,
    e2e_runs: list[Any],
) -> None:
    run = _run_lab(e2e_harness, lab_page, lab_server, fixtures_dir / SELFTEST, shot_dir, e2e_runs)
    assert re.search(r"slope.*: 1(\.0)? -> 4(\.0)? \(keyboard\)", run.control), run.control
    assert any("harmless warning" in s for s in run.stderr), run.stderr  # stderr seen, not fatal


def test_selftest_slider_without_continuous_update(
    e2e_harness: Any,
    lab_page: Any,
    lab_server: Any,
    fixtures_dir: Path,
    shot_dir: Path,
    e2e_runs: list[Any],
    tmp_path: Path,
) -> None:
    def edit(cells: list[dict]) -> None:
        src = "".join(cells[3]["source"])
        cells[3]["source"] = src.replace(
            'description="slope")', 'description="slope", continuous_update=False)'
        )

    nb = _variant(fixtures_dir, tmp_path, "selftest_no_continuous.ipynb", edit)
    run = _run_lab(e2e_harness, lab_page, lab_server, nb, shot_dir, e2e_runs)
    assert re.search(r"slope.*: 1(\.0)? -> 4(\.0)? \(keyboard\)", run.control), run.control


def test_selftest_image_widget(
    e2e_harness: Any,
    lab_page: Any,
    lab_server: Any,
    fixtures_dir: Path,
    shot_dir: Path,
    e2e_runs: list[Any],
    tmp_path: Path,
) -> None:
    """The figure as an ipywidgets.Image (a blob: URL) whose PNG bytes each update replaces."""

    def edit(cells: list[dict]) -> None:
        src = "".join(cells[3]["source"])
        src = src.replace(
            "out = widgets.Output()",
            "import io\nimage = widgets.Image(format='png')\n"
            "out = widgets.Output()\nout.append_display_data(image)",
        )
        src = src.replace("        out.clear_output(wait=True)\n", "")
        src = src.replace(
            "        plt.show()",
            "        buf = io.BytesIO()\n        fig.savefig(buf, format='png')\n"
            "        plt.close(fig)\n        image.value = buf.getvalue()",
        )
        cells[3]["source"] = src

    nb = _variant(fixtures_dir, tmp_path, "selftest_image.ipynb", edit)
    run = _run_lab(e2e_harness, lab_page, lab_server, nb, shot_dir, e2e_runs)
    assert re.search(r"slope.*: 1(\.0)? -> 4(\.0)? \(keyboard\)", run.control), run.control

    # The same picture re-sent (a new blob: URL, the same bytes) is no change of the figure.
    def resend_only(cells: list[dict]) -> None:
        edit(cells)
        cells[3]["source"] = cells[3]["source"].replace(
            'slope.observe(redraw, names="value")',
            'slope.observe(lambda change: image.send_state("value"), names="value")',
        )

    nb = _variant(fixtures_dir, tmp_path, "selftest_image_resent.ipynb", resend_only)
    copy = e2e_harness.copy_clean_notebook(nb, lab_server.root)
    run = e2e_harness.run_notebook(lab_page, lab_server, copy)
    with pytest.raises(AssertionError, match="figure did not change within 3 s"):
        e2e_harness.exercise_main_widget(
            lab_page, run, copy, tmp_path / "shots", update_timeout_s=3
        )


def test_selftest_checkbox(
    e2e_harness: Any,
    lab_page: Any,
    lab_server: Any,
    fixtures_dir: Path,
    shot_dir: Path,
    e2e_runs: list[Any],
    tmp_path: Path,
) -> None:
    def edit(cells: list[dict]) -> None:
        src = "".join(cells[3]["source"])
        src = src.replace(
            'widgets.IntSlider(value=1, min=-5, max=5, description="slope")',
            'widgets.Checkbox(value=False, description="steep")',
        )
        src = src.replace("slope.value * x", "(4 if slope.value else 1) * x")
        cells[3]["source"] = src

    nb = _variant(fixtures_dir, tmp_path, "selftest_checkbox.ipynb", edit)
    run = _run_lab(e2e_harness, lab_page, lab_server, nb, shot_dir, e2e_runs)
    assert run.control == "checkbox clicked"


def test_selftest_reports_failing_cell(
    e2e_harness: Any, lab_page: Any, lab_server: Any, fixtures_dir: Path, tmp_path: Path
) -> None:
    def edit(cells: list[dict]) -> None:
        cells[4]["source"] = 'raise ValueError("broken on purpose")'

    nb = _variant(fixtures_dir, tmp_path, "selftest_error.ipynb", edit)
    copy = e2e_harness.copy_clean_notebook(nb, lab_server.root)
    with pytest.raises(
        AssertionError,
        match=r"(?s)1 cell\(s\) show an error.*cell 5 "
        r".*raise ValueError\(\"broken on purpose\"\).*error shown:.*ValueError",
    ):
        e2e_harness.run_notebook(lab_page, lab_server, copy)


def test_selftest_detects_dead_widget(
    e2e_harness: Any,
    lab_page: Any,
    lab_server: Any,
    fixtures_dir: Path,
    tmp_path: Path,
    shot_dir: Path,
) -> None:
    def edit(cells: list[dict]) -> None:
        src = "".join(cells[3]["source"])
        cells[3]["source"] = src.replace('slope.observe(redraw, names="value")', "pass")

    nb = _variant(fixtures_dir, tmp_path, "selftest_dead.ipynb", edit)
    copy = e2e_harness.copy_clean_notebook(nb, lab_server.root)
    run = e2e_harness.run_notebook(lab_page, lab_server, copy)
    with pytest.raises(AssertionError, match="figure did not change within 3 s after slider"):
        e2e_harness.exercise_main_widget(
            lab_page, run, copy, tmp_path / "shots", update_timeout_s=3
        )


def test_selftest_reports_error_in_widget_callback(
    e2e_harness: Any, lab_page: Any, lab_server: Any, fixtures_dir: Path, tmp_path: Path
) -> None:
    def edit(cells: list[dict]) -> None:
        src = "".join(cells[3]["source"])
        cells[3]["source"] = src.replace(
            "        ax.plot(x, slope.value * x)",
            "        if slope.value > 2:\n            raise RuntimeError('redraw failed')\n"
            "        ax.plot(x, slope.value * x)",
        )

    nb = _variant(fixtures_dir, tmp_path, "selftest_callback.ipynb", edit)
    copy = e2e_harness.copy_clean_notebook(nb, lab_server.root)
    run = e2e_harness.run_notebook(lab_page, lab_server, copy)
    with pytest.raises(AssertionError, match=r"(?s)show an error.*RuntimeError: redraw failed"):
        e2e_harness.exercise_main_widget(
            lab_page, run, copy, tmp_path / "shots", update_timeout_s=10
        )


def test_missing_playwright_is_explained(e2e_harness: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "playwright.sync_api", None)  # import now raises
    problem = e2e_harness.requirements_problem()
    assert problem is not None and "playwright is not importable" in problem
    assert ".ci/e2e-setup.sh" in problem


def test_missing_chromium_is_explained(
    e2e_harness: Any, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    pytest.importorskip("playwright.sync_api", exc_type=ImportError)  # else: the test above
    monkeypatch.setattr(e2e_harness, "CHROMIUM", str(tmp_path / "no-chromium"))
    problem = e2e_harness.requirements_problem()
    assert problem is not None and "no Chromium at" in problem


def test_selftest_reports_error_in_callback_outside_output(
    e2e_harness: Any, lab_page: Any, lab_server: Any, fixtures_dir: Path, tmp_path: Path
) -> None:
    def edit(cells: list[dict]) -> None:
        src = "".join(cells[3]["source"])
        cells[3]["source"] = src.replace(
            'slope.observe(redraw, names="value")',
            'slope.observe(redraw, names="value")\n\n\ndef also(change):\n'
            '    raise KeyError("outside any Output")\n\n\nslope.observe(also, names="value")',
        )

    nb = _variant(fixtures_dir, tmp_path, "selftest_logged.ipynb", edit)
    copy = e2e_harness.copy_clean_notebook(nb, lab_server.root)
    run = e2e_harness.run_notebook(lab_page, lab_server, copy)
    with pytest.raises(
        AssertionError,
        match=r"(?s)error\(s\) in widget callbacks.*"
        r"KeyError: 'outside any Output'",
    ):
        e2e_harness.exercise_main_widget(lab_page, run, copy, tmp_path / "shots")
