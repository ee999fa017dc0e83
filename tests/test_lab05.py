"""Lab 05 (galvo scanner): specification, scene and the paper's findings."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.exercises.lab05 import LAB
from labkit.exercises.lab05.scene import (
    BALL_DIAMETER,
    ball_centres,
    make_stripe_image,
    metrology_trials,
    noisy_pixels,
    seed_scan,
    volts_crossing,
    yours_or_library,
)
from labkit.synthetic.galvo import make_galvo_bench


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


def _cases(ex, seeds=(1, 2)):
    out = list(ex.public_cases())
    for s in seeds:
        out += list(ex.hidden_cases(np.random.default_rng(s)))
    return out


def test_lab05_has_the_issue_s_exercises_each_complete():
    assert LAB.notebook == "05_galvo_scanner.ipynb"
    names = [e.name for e in LAB.exercises]
    assert len(names) >= 7
    for ex in LAB.exercises:
        assert ex.hidden_cases is not None and len(ex.hints) >= 3 and ex.why and ex.banned
        assert all(c.label for c in ex.public_cases())
        assert sum(m.loses_points for m in ex.mistakes) >= 3  # named: tests/test_mistakes.py


@pytest.mark.parametrize("ex", LAB.exercises, ids=lambda e: e.name)
def test_reference_passes_its_cases_which_are_plain_data(ex):
    for case in _cases(ex):
        assert _plain(list(case.args)) and _plain(dict(case.kwargs))
        out = ex.reference(*case.args, **case.kwargs)
        assert ex.judge(out, out, case).passed


@pytest.mark.parametrize("ex", LAB.exercises, ids=lambda e: e.name)
def test_hidden_cases_depend_on_the_seed_only(ex):
    a = ex.hidden_cases(np.random.default_rng(9))
    b = ex.hidden_cases(np.random.default_rng(9))
    c = ex.hidden_cases(np.random.default_rng(10))
    for ca, cb in zip(a, b, strict=True):
        for x, y in zip(ca.args, cb.args, strict=True):
            np.testing.assert_array_equal(x, y)
    assert any(
        not np.array_equal(np.asarray(x), np.asarray(y))
        for ca, cc in zip(a, c, strict=True)
        for x, y in zip(ca.args, cc.args, strict=True)
    )


def test_plane_answers_are_accepted_with_either_sign():
    ex = LAB.exercise("fit_laser_plane")
    case = ex.public_cases()[0]
    n, d = ex.reference(*case.args)
    assert ex.judge((-n, -d), (n, d), case).passed
    out = ex.judge((2 * n, 2 * d), (n, d), case)
    assert not out.passed and "normalise" in out.message
    assert not ex.judge((n, -d), (n, d), case).passed
    assert "tuple" in ex.judge(n, (n, d), case).message


# ------------------------------------------------------------------------- scene
def test_seed_scan_and_noisy_pixels(rng):
    U, s = seed_scan()
    assert U.shape == s.shape == (36,) and set(np.unique(s)) == {0, 5, 10, 15, 20, 25}
    bench = make_galvo_bench("seed")
    exact = noisy_pixels(bench, U[:2], s[:2])
    noisy = noisy_pixels(bench, U[:2], s[:2], noise_px=0.2, rng=rng, exact=exact)
    d = noisy[0] - exact[0]
    assert np.all(d[:, 1] == 0) and 0.1 < d[:, 0].std() < 0.3
    with pytest.raises(ValueError, match="rng"):
        noisy_pixels(bench, U[:1], s[:1], noise_px=0.1)


def test_volts_crossing_brackets_the_object():
    bench = make_galvo_bench("seed")
    c = ball_centres(bench, [450.0])[0]
    v = volts_crossing(bench, c, BALL_DIAMETER / 2, step=0.1)
    d = [bench.plane_world(u)[0] @ c - bench.plane_world(u)[1] for u in (v[0], v[-1])]
    assert d[0] * d[1] < 0 and max(abs(x) for x in d) <= BALL_DIAMETER / 2 + 1e-6


def test_make_stripe_image_has_its_true_centres(rng):
    img, u = make_stripe_image(rng, gaps=2, glints=1, two_tone=False)
    assert np.isnan(u).sum() == 2
    from labkit.stripes import stripe_centres

    px = stripe_centres(img.astype(float), background=img.min() + 0.5, half_window=6)
    ok = ~np.isnan(u)
    assert px.shape[0] >= ok.sum()


def test_yours_or_library_falls_back_once_and_quietly(capsys):
    calls = []

    def mine(x):
        raise NotImplementedError

    f = yours_or_library(mine, lambda x: calls.append(x) or x + 1)
    assert f(1) == 2 and f(2) == 3
    assert capsys.readouterr().out.count("not written yet") == 1

    def buggy(x):
        raise ZeroDivisionError

    with pytest.raises(ZeroDivisionError):
        yours_or_library(buggy, lambda x: x)(1)


def test_metrology_trials_are_seeded():
    bench = make_galvo_bench("seed")
    kw = dict(distances=(420.0,), gauge_xs=(100.0,))
    a = metrology_trials(bench, 2, np.random.default_rng(3), **kw)
    b = metrology_trials(bench, 2, np.random.default_rng(3), **kw)
    np.testing.assert_array_equal(a.diameter_error, b.diameter_error)
    np.testing.assert_array_equal(a.thickness_error, b.thickness_error)
    assert a.gauge_angle.size == a.thickness_error.shape[1] > 0


@pytest.mark.slow
def test_the_seed_s_findings_are_reproduced():
    """a below the ideal (D/A gain), ball error grows with distance, gauge error with angle."""
    bench = make_galvo_bench("mirror_offset")
    t = metrology_trials(
        bench, 25, np.random.default_rng(2018), gauge_xs=(100.0, 130.0, 160.0, 190.0, 220.0, 250.0)
    )
    assert np.all(t.a < bench.ideal_volts_per_deg)
    assert abs(t.a.mean() / bench.volts_per_deg - 1) < 0.005
    rms_ball = np.sqrt(np.mean(t.diameter_error**2, axis=0))
    assert rms_ball[-1] > 1.5 * rms_ball[0] and rms_ball[-1] == rms_ball.max()
    assert np.all(np.diff(t.ball_distance) > 0)
    rms_gauge = np.sqrt(np.mean(t.thickness_error**2, axis=0))
    slope = np.polyfit(t.gauge_angle, rms_gauge, 1)[0]
    far = rms_gauge[t.gauge_angle > 15].mean()
    near = rms_gauge[t.gauge_angle < 8].mean()
    assert slope > 0 and far > 1.5 * near
