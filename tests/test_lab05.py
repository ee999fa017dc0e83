"""Lab 05 (galvo scanner): specification, mistake catalogue, scene and the seed's findings."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from labkit.exercises.lab05 import LAB, MISTAKES
from labkit.exercises.lab05.mistakes import Mistake, diagnosing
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
from labkit.labformat import Case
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
    assert set(MISTAKES) == set(names)
    for ex in LAB.exercises:
        assert ex.hidden_cases is not None and len(ex.hints) >= 3 and ex.why and ex.banned
        assert all(c.label for c in ex.public_cases())
        assert len(MISTAKES[ex.name]) >= 3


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


MISTAKE_IDS = [(ex.name, m) for ex in LAB.exercises for m in MISTAKES[ex.name]]


@pytest.mark.parametrize(("name", "mistake"), MISTAKE_IDS, ids=lambda v: getattr(v, "name", v))
def test_every_catalogued_mistake_loses_points_and_is_named(name, mistake):
    ex = LAB.exercise(name)
    failed, named = 0, 0
    for case in _cases(ex):
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            got = mistake.fn(*case.args, **case.kwargs)
        out = ex.judge(got, ex.reference(*case.args, **case.kwargs), case)
        if not out.passed:
            failed += 1
            named += f"[{mistake.name}]" in out.message
    assert failed, f"{name}: the mistake {mistake.name!r} passes every case"
    assert named, f"{name}: no failing case names the mistake {mistake.name!r}"


def test_most_mistakes_show_up_in_the_public_cases():
    shown = 0
    for ex in LAB.exercises:
        for m in MISTAKES[ex.name]:
            for case in ex.public_cases():
                with warnings.catch_warnings(), np.errstate(all="ignore"):
                    warnings.simplefilter("ignore")
                    got = m.fn(*case.args)
                if not ex.judge(got, ex.reference(*case.args), case).passed:
                    shown += 1
                    break
    assert shown >= 0.8 * len(MISTAKE_IDS)


def test_plane_answers_are_accepted_with_either_sign():
    ex = LAB.exercise("fit_laser_plane")
    case = ex.public_cases()[0]
    n, d = ex.reference(*case.args)
    assert ex.judge((-n, -d), (n, d), case).passed
    out = ex.judge((2 * n, 2 * d), (n, d), case)
    assert not out.passed and "normalise" in out.message
    assert not ex.judge((n, -d), (n, d), case).passed
    assert "tuple" in ex.judge(n, (n, d), case).message


def test_diagnosing_passes_right_answers_through_and_skips_broken_mistakes():
    def broken(x):
        raise RuntimeError("cannot run")

    judge = diagnosing(
        None,
        [Mistake("broken", "never", broken), Mistake("neg", "the negative", lambda x: -x)],
        rtol=0,
        atol=1e-12,
    )
    assert judge(2.0, 2.0, Case(args=(2.0,))).passed
    msg = judge(-2.0, 2.0, Case(args=(2.0,))).message
    assert msg.endswith("this looks like the negative [neg]")
    assert "looks like" not in judge(5.0, 2.0, Case(args=(2.0,))).message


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


def test_a_mistake_written_differently_is_still_named():
    """The student's arccos without the norms and with np.polyfit: not bit-equal, still named."""
    ex = LAB.exercise("scale_factor")
    case = ex.public_cases()[2]
    volts, normals, _ = case.args
    th = np.degrees(np.arccos(np.clip(normals @ normals[0], -1, 1)))
    s, c = np.polyfit(volts, th, 1)
    r = th - np.polyval([s, c], volts)
    sig = np.sqrt(r @ r / (len(th) - 2) / np.sum((volts - np.mean(volts)) ** 2))
    out = ex.judge((1 / s, sig / s**2), ex.reference(*case.args), case)
    assert not out.passed and out.message.endswith("[arccos]")
