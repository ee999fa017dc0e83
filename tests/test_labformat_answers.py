"""The generic diagnosis of wrong answers, input-change detection and read-only scene data."""

from __future__ import annotations

import re

import numpy as np
import pytest

from labkit.geometry import R_from_rvec
from labkit.labformat.answers import (
    Outcome,
    changed_values,
    compare_outputs,
    diagnose,
    frozen,
    mutation_outcome,
)

K = np.array([[800.0, 0.0, 319.5], [0.0, 810.0, 239.5], [0.0, 0.0, 1.0]])
R = R_from_rvec([0.3, -0.2, 0.5])
Q = np.array([[10.0, 20.0], [30.5, 41.0], [-7.0, 3.0], [100.0, 250.0]])


def _cmp(got, expected, rtol=1e-9, atol=1e-9) -> Outcome:
    out = compare_outputs(got, expected, rtol=rtol, atol=atol)
    assert not out.passed
    return out


@pytest.mark.parametrize(
    ("got", "expected", "words"),
    [
        (K.T, K, "transpose"),
        (R.T, R, "transpose"),
        (-Q, Q, "sign flipped"),
        (np.rad2deg([0.1, 0.7, -0.3]), np.array([0.1, 0.7, -0.3]), "in degrees where radians"),
        (np.array([0.1, 0.7, -0.3]), np.rad2deg([0.1, 0.7, -0.3]), "in radians where degrees"),
        (3.7 * K, K, "up to a constant factor"),
        (-3.7 * K, K, "negative factor"),
        (np.linalg.inv(K), K, "inverse"),
        (Q[:, ::-1], Q, "columns are in another order"),
        (Q[[1, 0, 3, 2]], Q, "rows are the expected rows in another order"),
        (Q + 0.5, Q, "pixel-origin"),
        (Q - 1.0, Q, "pixel-origin"),
        (Q + 3.25, Q, "same constant"),
        (Q + [319.5, 239.5], Q, "same vector"),
        (np.array([4.0, 9.0, 0.25]), np.array([2.0, 3.0, 0.5]), "square of the expected"),
        (np.array([2.0, 3.0, 0.5]), np.array([4.0, 9.0, 0.25]), "square root"),
        (R * np.array([1.0, 1.0, -1.0]), R, "reflection (det = -1)"),
        (R + 0.05 * np.arange(9.0).reshape(3, 3), R, "not a rotation"),
        (Q * (1 + 1e-4), Q, "up to a constant factor"),
        (Q + np.array([[0, 0], [1e-3, 0], [0, 0], [0, -2e-3]]), Q, "close (largest error"),
        (np.c_[Q[:, 0], Q[:, 1] * [1, 2, 3, 4]], Q, "Only column 1 is wrong"),
        (2.0, 1.0, "2 times the expected"),
        (0.5, 2.0, "reciprocal"),
        (1.05, 1.0, "close"),
    ],
)
def test_each_typical_mistake_gets_a_sentence(got, expected, words):
    out = _cmp(np.asarray(got), np.asarray(expected))
    assert words.lower() in out.message.lower(), out.message
    assert out.kind == "values"
    assert out.diagnosis, "a diagnosis must have a value-free form for hidden cases"


def test_the_whole_array_is_summarised_not_only_its_first_element():
    got = K.copy()
    got[0, 2], got[1, 2] = 0.0, 0.0
    msg = _cmp(got, K, rtol=1e-12, atol=1e-12).message
    assert "element [0, 2]: expected 319.5, got 0" in msg  # today's information kept
    assert "2 of 9 elements differ, this one by the most" in msg
    got[1, 2] = -1000.0
    assert "largest by 1.2e+03 at [1, 2]" in _cmp(got, K).message
    assert "Only column 2 is wrong" in msg
    one = got.copy()
    one[1, 2] = K[1, 2]
    assert "only this element of 9 differs" in _cmp(one, K).message


def test_hidden_diagnoses_quote_no_expected_value():
    cases = [
        (Q + [319.5, 239.5], Q),
        (3.7 * K, K),
        (R + 0.05, R),
        (Q + np.array([[0, 0], [1e-3, 0], [0, 0], [0, -2e-3]]), Q),
        (np.array([1.05]), np.array([1.0])),
    ]
    for got, exp in cases:
        hidden = " ".join(diagnose(got, exp, hidden=True))
        assert hidden
        numbers = re.findall(r"\d+\.\d+|\d{3,}", hidden)
        assert not numbers, (hidden, numbers)


def test_a_right_answer_or_unrelated_numbers_get_no_diagnosis():
    assert diagnose(K, K) == ()
    rng = np.random.default_rng(1)
    assert diagnose(rng.normal(size=(5, 3)), rng.normal(size=(5, 3))) == ()
    assert diagnose(np.zeros(3), np.zeros(4)) == ()  # shapes differ: the shape message says it
    assert compare_outputs(K, K, rtol=0, atol=0) == Outcome(True)


def test_symmetric_matrices_are_not_called_transposed():
    S = np.array([[2.0, 1.0], [1.0, 3.0]])
    out = _cmp(S + 0.1, S)
    assert "transpose" not in out.message


def test_shape_messages_say_what_to_do():
    assert "transposed?" in _cmp(np.zeros((4, 8)), np.zeros((8, 4))).message
    assert "one column too many" in _cmp(np.zeros((5, 3)), np.zeros((5, 2))).message
    assert "return a number" in _cmp(np.zeros(1), np.float64(0.0)).message
    assert "one per input row" in _cmp(np.zeros((4, 2)), np.zeros((5, 2))).message
    out = _cmp(np.zeros((4, 2)), np.zeros((5, 2)))
    assert out.kind == "shape" and "(5, 2)" not in out.diagnosis


def test_outputs_in_another_order_are_recognised():
    t = np.array([0.1, 0.2, 3.0])
    out = _cmp((t, R), (R, t))
    assert "another order" in out.message


def test_inverted_flags_and_none():
    exp = np.array([True, False, False, True])
    assert "inverted" in _cmp(~exp, exp).message
    out = _cmp(None, np.zeros(3))
    assert "forget to `return`" in out.message and out.kind == "type"


def test_changed_values_counts_what_a_call_changed():
    a = np.arange(6.0).reshape(3, 2)
    b = a.copy()
    b[0] = -1
    assert changed_values(a, b) == (2, 6)
    assert changed_values(a, a.copy()) == (0, 6)
    nan = np.array([np.nan, 1.0])
    assert changed_values(nan, nan.copy()) == (0, 2)
    assert changed_values({"q": a}, {"q": b}) == (2, 6)
    assert changed_values((1.0, [a]), (1.0, [a.copy()])) == (0, 7)
    assert changed_values(a, a.astype(np.float32))[0] == 6


def test_mutation_outcome_names_the_argument_and_why_it_matters():
    out = mutation_outcome("fit_board_homography", "pixels", 2, 98, 98)
    assert not out.passed and out.kind == "mutated"
    assert "`pixels` (argument 2) in place" in out.message and "later cells" in out.message
    assert "in place" in out.diagnosis and "98" not in out.diagnosis


def test_frozen_makes_scene_arrays_read_only_without_touching_the_original():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Scene:
        corners: np.ndarray
        name: str

    src = np.zeros((3, 2))
    scene = frozen({"views": [Scene(src, "a")], "K": K})
    assert not scene["views"][0].corners.flags.writeable and not scene["K"].flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        scene["views"][0].corners[0, 0] = 1.0
    src[0, 0] = 5.0
    assert scene["views"][0].corners[0, 0] == 0.0 and src.flags.writeable


def test_residuals_of_either_sign_are_accepted_and_nothing_else():
    from labkit.labformat.answers import accept_either_sign

    e = np.array([[0.5, -0.2], [1.0, 0.3]])
    cmp = accept_either_sign(rtol=1e-9, atol=1e-9)
    assert cmp(e, e, None).passed and cmp(-e, e, None).passed
    assert "opposite sign" in cmp(-e, e, None).message
    assert not cmp(2 * e, e, None).passed and not cmp(e[:, ::-1], e, None).passed
    both = accept_either_sign(rtol=1e-9, atol=1e-9, part=0)
    assert both((-e, 0.7), (e, 0.7), None).passed
    assert not both((-e, 0.8), (e, 0.7), None).passed  # the RMS is not sign-dependent


def test_rounded_results_are_named_as_rounding_not_as_an_approximation():
    ph = np.array([[3.0, 5.0, 2.0], [1.0, 2.0, 3.0], [7.0, -1.0, -4.0]])
    e = ph[:, :-1] / ph[:, -1:]
    for got in (ph[:, :-1] // ph[:, -1:], np.round(e), np.trunc(e)):
        out = _cmp(got, e)
        assert "whole numbers" in out.message and "`//`" in out.message, out.message
        assert "approximation" not in out.message and "whole numbers" in out.diagnosis
    assert "whole numbers" not in _cmp(np.zeros_like(e), e).message  # a placeholder is not
    assert "pixel-origin" in _cmp(K + np.array([[0, 0, 0.5], [0, 0, 0.5], [0, 0, 0]]), K).message


def test_a_wrong_bottom_row_is_not_called_a_missing_division():
    for bottom in ([0.0, 0.0, 0.0], [0.0, 0.0, 2.0], [1.0, 0.0, 1.0]):
        got = K.copy()
        got[2] = bottom
        out = _cmp(got, K, rtol=1e-12, atol=1e-12)
        assert "bottom row is wrong: it must be (0, 0, 1)" in out.message, out.message
        assert "division is missing" not in out.message and "approximation" not in out.message
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 3.0]
    got = T.copy()
    got[3, 3] = 0.0
    assert "(0, 0, 0, 1)" in _cmp(got, T).message
    rows = np.array([[1.0, 2.0, 1.0], [3.0, 4.0, 1.0]])
    assert "times its own factor" in _cmp(rows * [[2.0], [3.0]], rows).message  # still named


def test_rows_swapped_in_pairs_may_be_a_sign_error_on_symmetric_points():
    cube = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    t = np.array([0.2, -0.1, 4.0])

    def pixels(p):
        return 800.0 * p[:, :2] / p[:, 2:] + [319.5, 239.5]

    out = _cmp(pixels(cube - t), pixels(cube + t))  # t subtracted: behind the camera
    assert "another order" in out.message and "negative depth" in out.message
    assert "negative depth" not in _cmp(Q[[1, 2, 3, 0]], Q).message  # a cycle is a reordering


def test_error_advice_fits_the_shapes_and_list_inputs():
    from labkit.labformat.answers import error_advice

    msg = "operands could not be broadcast together with shapes ({}) ({}) "
    assert "(N, 1)" in error_advice("ValueError", msg.format("8,3", "8,"))
    row = error_advice("ValueError", msg.format("8,3", "3,1"))
    assert "keeps its shape (d,)" in row and "(N, 1)" not in row
    other = error_advice("ValueError", msg.format("4,2", "3,2"))
    assert "`.shape`" in other and "(N, 1)" not in other
    for m in (
        "'list' object has no attribute 'shape'",
        "list indices must be integers or slices, not tuple",
    ):
        assert "np.asarray(x, dtype=float)" in error_advice("AttributeError", m)
    for m in (msg.format("8,3", "3,1"), "'list' object has no attribute 'shape'"):
        assert not re.search(r"\b[38]\b", error_advice("ValueError", m))  # quotes no shape


def test_one_fraction_rounded_is_not_called_a_rounding_habit():
    out = _cmp(np.array([1.0, 2.0]), np.array([1.0, 2.5]))
    assert "whole numbers" not in out.message
