"""labkit.check / hint / show_solution as students see them."""

from __future__ import annotations

import numpy as np
import pytest

import labkit
from labkit.grading import notebook


def to_homogeneous_points(p):  # a correct student solution, found by name in this module
    p = np.asarray(p, dtype=float)
    return np.hstack([p, np.ones((p.shape[0], 1))])


def test_check_finds_the_function_by_name_and_never_says_all_tests_passed():
    rep = labkit.check("to_homogeneous_points")
    assert rep.passed
    text = str(rep)
    assert "Hidden cases will also be graded" in text and "all tests passed" not in text.lower()
    assert "labkit-check" in rep._repr_html_()


def test_wrong_answer_shows_expected_shape_and_first_failing_element():
    rep = labkit.check("from_homogeneous_points", lambda ph: np.asarray(ph, float)[:, :-1])
    assert not rep.passed
    msg = " ".join(c.message for c in rep.cases)
    assert "element [0, 0]" in msg and "tolerance" in msg
    assert "Hint:" in rep._repr_html_() and "hint:" in str(rep)
    rep2 = labkit.check("from_homogeneous_points", lambda ph: np.zeros((2, 5)))
    assert "expected shape (2, 2), got shape (2, 5)" in str(rep2)


def test_stub_is_reported_kindly():
    def stub(*a):
        raise NotImplementedError("later")

    rep = labkit.check("intrinsic_matrix", stub)
    assert rep.status == "not implemented" and "not implemented yet" in str(rep)
    assert "[TODO]" in str(rep)


def test_missing_function_and_errors():
    rep = labkit.check("project_pinhole")
    assert rep.status == "missing" and "no function called `project_pinhole`" in str(rep)
    rep = labkit.check("project_pinhole", lambda *a: 1 / 0)
    assert "raised ZeroDivisionError" in str(rep)


def test_hints_are_progressive_then_point_to_the_solution():
    notebook.reset_hints()
    texts = [str(labkit.hint("project_pinhole")) for _ in range(4)]
    assert "Hint 1 of 3" in texts[0] and "Why it matters" in texts[0]
    assert "Hint 2 of 3" in texts[1] and "Hint 3 of 3" in texts[2]
    assert "last hint" in texts[3] and "show_solution" in texts[3]
    assert texts[0] != texts[1] != texts[2]


def test_show_solution_and_graded_mode(monkeypatch):
    sol = labkit.show_solution("intrinsic_matrix")
    assert "PinholeCamera" in sol.body and "<pre" in sol._repr_html_()
    monkeypatch.setenv("LABKIT_GRADED", "1")
    assert "Not available in graded mode" in labkit.show_solution("intrinsic_matrix").body
    assert labkit.check("to_homogeneous_points").status == "graded mode"
    assert "last hint" not in str(labkit.hint("intrinsic_matrix"))


def test_unknown_exercise():
    with pytest.raises(KeyError, match="no exercise called"):
        labkit.check("no_such_exercise")


def test_lab00_references_agree_with_master_solutions(rng):
    from labkit.exercises import get_lab

    lab = get_lab("00")
    for ex in lab.exercises:
        cases = list(ex.public_cases()) + list(ex.hidden_cases(rng))
        for case in cases:
            expected = ex.reference(*case.args)
            assert ex.judge(expected, expected, case).passed
    K = lab.exercise("intrinsic_matrix").reference(800, 810, 320, 240)
    q = lab.exercise("project_pinhole").reference(K, np.eye(3), [0, 0, 2.0], [[0.2, -0.1, 0.0]])
    np.testing.assert_allclose(q, [[320 + 800 * 0.1, 240 - 810 * 0.05]], rtol=0, atol=1e-12)


def test_pinhole_widget_has_main_class_and_redraws():
    pytest.importorskip("ipywidgets")
    from labkit.widgets import MAIN_WIDGET_CLASS
    from labkit.widgets.pinhole import _png, draw_pinhole_view, pinhole_explorer

    box = pinhole_explorer()
    assert MAIN_WIDGET_CLASS in box._dom_classes
    sliders, out = box.sliders, box.children[-1]
    assert [s.description for s in sliders] == ["focal length (px)", "camera x (m)", "camera z (m)"]
    assert type(out).__name__ == "Output"
    sliders[0].value = 900.0
    sliders[2].value = -2.0
    box.reset.click()  # back to the start, redrawn once
    assert [s.value for s in sliders] == [500.0, 0.0, -3.0]
    assert "Try this" in box.children[0].value
    a, b = _png(draw_pinhole_view(500.0)), _png(draw_pinhole_view(900.0))
    assert a[:8] == b"\x89PNG\r\n\x1a\n" and a != b


def test_a_failing_check_shows_hint_1_so_hint_goes_on_with_hint_2():
    notebook.reset_hints()
    rep = labkit.check("to_homogeneous_points", lambda p: np.asarray(p, dtype=float))
    assert not rep.passed and "hint:" in str(rep)
    card = str(labkit.hint("to_homogeneous_points"))
    assert "Hint 2 of" in card and "Why it matters" in card
    notebook.reset_hints()
    assert "Hint 1 of" in str(labkit.hint("to_homogeneous_points"))


# ------------------------------------------------------------- inputs, errors, time limit


def test_a_function_that_changes_its_input_fails_and_the_caller_keeps_its_data():
    from labkit.exercises import find_exercise

    _, ex = find_exercise("from_homogeneous_points")
    case = ex.public_cases()[0]
    before = case.args[0].copy()

    def in_place(ph):
        ph /= ph[:, -1:]
        return ph[:, :-1]

    rep = labkit.check("from_homogeneous_points", in_place)
    assert not rep.passed
    assert "changed its argument `ph` (argument 1) in place" in rep.failures
    assert "later cells" in rep.failures
    np.testing.assert_array_equal(case.args[0], before)


def test_an_exception_names_the_students_line_and_advises(tmp_path):
    src = "import numpy as np\n\ndef f(ph):\n    w = ph[:, -1]\n    return ph[:, :-1] / w\n"
    ns: dict = {}
    exec(compile(src, str(tmp_path / "cell7.py"), "exec"), ns)
    rep = labkit.check("from_homogeneous_points", ns["f"])
    text = rep.failures
    assert "raised ValueError: operands could not be broadcast" in text
    assert "cell7.py, line 5, in `f`" in text and "(N, 1)" in text


def test_the_check_has_a_time_limit_with_a_clear_message():
    def endless(ph):
        while True:
            pass

    rep = labkit.check("from_homogeneous_points", endless, timeout=0.3)
    assert rep.status == "timeout" and not rep.passed
    assert "stopped after 0.3 s" in str(rep) and "endless loop" in str(rep)
    assert "timeout=" in str(rep)


def test_one_public_case_is_not_called_all_1():
    from labkit.grading.notebook import CaseLine, CheckReport

    rep = CheckReport("x", "X", 1.0, [CaseLine("only", True, "")], has_hidden=True)
    assert str(rep).splitlines()[1].strip().startswith("the public case passes")


# ------------------------------------------------------------- ready and the lab table


def test_ready_says_in_one_line_what_is_missing_and_never_raises(capsys):
    g = globals()
    g.pop("intrinsic_matrix", None)
    assert labkit.ready("intrinsic_matrix") is False
    out = capsys.readouterr().out.strip()
    assert out.count("\n") == 0 and "`intrinsic_matrix` (not defined yet" in out

    def intrinsic_matrix(fx, fy, cx, cy):
        raise NotImplementedError("later")

    g["intrinsic_matrix"] = intrinsic_matrix
    try:
        assert labkit.ready("intrinsic_matrix", "to_homogeneous_points") is False
        out = capsys.readouterr().out
        assert "still raises NotImplementedError" in out and "to_homogeneous_points" not in out

        def intrinsic_matrix(fx, fy, cx, cy):  # noqa: F811 - the student fixes it
            return np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])

        g["intrinsic_matrix"] = intrinsic_matrix
        assert labkit.ready("intrinsic_matrix", "to_homogeneous_points") is True
        assert capsys.readouterr().out == ""
    finally:
        g.pop("intrinsic_matrix", None)


def test_ready_is_true_in_graded_mode_when_the_names_exist(monkeypatch):
    monkeypatch.setenv("LABKIT_GRADED", "1")
    assert labkit.ready("to_homogeneous_points") is True
    assert labkit.ready("project_pinhole") is False


def test_check_without_argument_shows_the_whole_lab_with_the_total():
    rep = labkit.check()  # this module defines lab 00's to_homogeneous_points
    text = str(rep)
    assert rep.number == "00" and "to_homogeneous_points" in text
    rows = {r.name: r for r in rep.rows}
    assert rows["to_homogeneous_points"].status == "passed"
    assert rows["project_pinhole"].status == "not defined"
    assert rep.total == 1.0 and rep.max_total == 5.0
    assert "1 / 5" in text and "<table" in rep._repr_html_()
    assert labkit.check("00").number == "00"
