"""Lab 03's exercise specification: references pass, typical mistakes fail, cases are plain data."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.exercises import get_lab
from labkit.exercises.lab03.scene import make_error_case

LAB = get_lab("03")


def _plain(x) -> bool:
    if isinstance(x, (int, float, str, bool, np.integer, np.floating)):
        return True
    if isinstance(x, np.ndarray):
        return x.dtype.kind in "biuf"
    if isinstance(x, (list, tuple)):
        return all(_plain(v) for v in x)
    if isinstance(x, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in x.items())
    return False


def test_lab03_has_at_least_six_exercises_with_hidden_cases():
    assert LAB.notebook == "03_distortion_error.ipynb"
    assert len(LAB.exercises) >= 6
    for ex in LAB.exercises:
        assert ex.hidden_cases is not None and ex.hints and ex.why


@pytest.mark.parametrize("ex", LAB.exercises, ids=lambda e: e.name)
def test_reference_passes_its_cases_and_cases_are_plain_data(ex):
    rng = np.random.default_rng(5)
    for case in list(ex.public_cases()) + list(ex.hidden_cases(rng)):
        assert _plain(list(case.args)) and _plain(dict(case.kwargs))
        out = ex.reference(*case.args, **case.kwargs)
        assert ex.judge(out, out, case).passed


def test_hidden_cases_depend_on_the_seed_only():
    for ex in LAB.exercises:
        a = ex.hidden_cases(np.random.default_rng(9))
        b = ex.hidden_cases(np.random.default_rng(9))
        for ca, cb in zip(a, b, strict=True):
            for x, y in zip(ca.args, cb.args, strict=True):
                xs = x if isinstance(x, list) else [x]
                ys = y if isinstance(y, list) else [y]
                for u, w in zip(xs, ys, strict=True):
                    np.testing.assert_array_equal(u, w)


def _judge(name, fn, cases):
    ex = LAB.exercise(name)
    return [
        ex.judge(fn(*c.args, **c.kwargs), ex.reference(*c.args, **c.kwargs), c).passed
        for c in cases
    ]


def test_typical_mistakes_fail():
    ex = LAB.exercise("per_view_rms")
    per_coordinate = lambda res: np.array([np.sqrt(np.mean(np.asarray(e) ** 2)) for e in res])  # noqa: E731
    assert not all(_judge("per_view_rms", per_coordinate, ex.public_cases()))

    def five_iterations(x_d, dist):  # cv2.undistortPoints' default
        k1, k2, p1, p2, k3 = dist
        x_d = np.asarray(x_d, float)
        x = x_d.copy()
        for _ in range(5):
            r2 = (x**2).sum(1)
            rad = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
            dx = 2 * p1 * x[:, 0] * x[:, 1] + p2 * (r2 + 2 * x[:, 0] ** 2)
            dy = p1 * (r2 + 2 * x[:, 1] ** 2) + 2 * p2 * x[:, 0] * x[:, 1]
            x = np.column_stack([(x_d[:, 0] - dx) / rad, (x_d[:, 1] - dy) / rad])
        return x

    assert not all(
        _judge(
            "undistort_normalized",
            five_iterations,
            LAB.exercise("undistort_normalized").public_cases(),
        )
    )

    mean_std = lambda v, threshold=3.5: (np.asarray(v) - np.mean(v)) / np.std(v) > threshold  # noqa: E731
    assert not all(
        _judge("flag_outlier_views", mean_std, LAB.exercise("flag_outlier_views").public_cases())
    )


def test_error_case_generator_is_in_view():
    K, dist, rvec, tvec, board, q = make_error_case(np.random.default_rng(1), noise_px=0.0)
    assert np.all((q > 0) & (q < [640, 480]))
