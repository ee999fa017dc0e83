import numpy as np
import pytest

from labkit.labformat import Case, Exercise, Lab, Outcome, compare_outputs


def _ref(x):
    return 2 * np.asarray(x, dtype=float)


def _exercise(**kw):
    base = dict(
        name="double",
        title="Double it",
        points=1.0,
        reference=_ref,
        public_cases=lambda: [Case(args=(np.arange(3.0),))],
    )
    base.update(kw)
    return Exercise(**base)


def test_compare_outputs_reports_first_failing_element():
    out = compare_outputs(
        np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([[1.0, 2.0], [3.0, 5.0]]), rtol=0.0, atol=1e-6
    )
    assert not out.passed
    assert "element [1, 1]" in out.message and "expected 5" in out.message


def test_compare_outputs_shapes_structures_and_nan():
    assert (
        "expected shape (3,)" in compare_outputs(np.zeros(2), np.zeros(3), rtol=0, atol=0).message
    )
    assert "tuple of 2" in compare_outputs(1.0, (1.0, 2.0), rtol=0, atol=0).message
    assert "NaN" in compare_outputs(np.array([np.nan]), np.array([1.0]), rtol=0, atol=1).message
    assert compare_outputs((np.eye(2), 3.0), (np.eye(2), 3.0 + 1e-12), rtol=1e-9, atol=0).passed
    assert compare_outputs({"a": 1.0}, {"a": 1.0}, rtol=0, atol=0).passed
    assert not compare_outputs({"a": 1.0}, {"b": 1.0}, rtol=0, atol=0).passed
    assert not compare_outputs("x", 1.0, rtol=0, atol=1).passed


def test_exercise_judge_uses_custom_compare():
    ex = _exercise(compare=lambda got, exp, case: Outcome(True, "custom"))
    assert ex.judge(0, 1, Case()).message == "custom"
    assert _exercise().judge(np.array([0.0, 2.0]), _ref([0.0, 1.0]), Case()).passed


def test_exercise_and_lab_validate():
    with pytest.raises(ValueError, match="identifier"):
        _exercise(name="not valid")
    with pytest.raises(ValueError, match="kind"):
        _exercise(kind="cell")
    ex = _exercise()
    with pytest.raises(ValueError, match="duplicate"):
        Lab("99", "test", "Test", (ex, ex))
    lab = Lab("99", "test_lab", "Test", (ex,))
    assert lab.notebook == "99_test_lab.ipynb"
    assert lab.total_points == 1.0
    assert lab.exercise("double") is ex
    with pytest.raises(KeyError, match="its exercises: double"):
        lab.exercise("triple")
    assert ex.reference_name.endswith("test_labformat._ref")


def test_compare_outputs_names_a_missing_return():
    out = compare_outputs(None, np.zeros(3), rtol=0, atol=0)
    assert not out.passed and "forget to `return`" in out.message


def test_compare_outputs_spots_a_transposed_answer():
    out = compare_outputs(np.zeros((4, 8)), np.zeros((8, 4)), rtol=0, atol=0)
    assert not out.passed and "transposed?" in out.message
    assert "transposed" not in compare_outputs(np.zeros(3), np.zeros(4), rtol=0, atol=0).message
