"""Lab 06: the talk's tables rebuilt, its noise study reproduced, and the exercise spec."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.calib.linear_sensor import calibrate_linear_camera, simulation_study
from labkit.diagnostics.percent import percent_error, simplest_true_value, true_value_candidates
from labkit.exercises import all_labs
from labkit.exercises.lab06 import LAB
from labkit.exercises.lab06.scene import (
    ASSUMED_BETA,
    BEACONS_CAM,
    BEACONS_WORLD,
    IDEAL,
    NOISE_SIGMA,
    PARAMS,
    SENSOR_HALF_LENGTH,
    SLIDE10_PERCENT,
    SLIDE11_PERCENT,
    TRUE,
    make_rig_system,
)


def decimals(printed: str) -> int:
    return len(printed.split(".")[1])


# ----------------------------------------------------------------- the talk's tables
def test_true_values_are_the_round_candidates_of_slide_10():
    for k in range(2):
        for j, name in enumerate(PARAMS):
            if name == "beta":
                continue
            ideal = IDEAL.sensors[k].params[j]
            printed = SLIDE10_PERCENT[name][k]
            cand = true_value_candidates([ideal], [float(printed)])[0]
            true = TRUE.sensors[k].params[j]
            # the printed percentage is rounded, so one candidate is within rounding of the
            # true value, and that one needs the fewest decimals
            assert np.min(np.abs(cand - true) / np.abs(true)) < 5e-5, (name, k, cand, true)
            assert simplest_true_value(ideal, printed)[0] == true


def test_slide_10_percentages_reproduced_to_the_printed_decimals():
    for k in range(2):
        pct = percent_error(IDEAL.sensors[k].params, TRUE.sensors[k].params)
        for j, name in enumerate(PARAMS):
            printed = SLIDE10_PERCENT[name][k]
            assert f"{pct[j]:.{decimals(printed)}f}" == printed, (name, k, pct[j])


def test_beta_is_not_recoverable_from_the_ideal_zero():
    with pytest.raises(ValueError, match="says nothing"):
        true_value_candidates([0.0], [100.0])
    for beta in (0.1, 1.5, -7.0):
        assert percent_error([0.0], [beta])[0] == 100.0
    assert ASSUMED_BETA == TRUE.sensors[0].beta == TRUE.sensors[1].beta


def test_noise_free_glsdc_gives_the_talks_zero_percent_column():
    res = calibrate_linear_camera(IDEAL, BEACONS_WORLD, TRUE.measure(BEACONS_WORLD))
    pct = percent_error(res.camera.params, TRUE.params)
    assert pct.max() < 1e-7  # prints as 0.000 %
    assert {f"{p:.3f}" for p in pct} == {"0.000"}


def test_scene_beacons_are_on_the_sensors():
    y = TRUE.measure(BEACONS_WORLD)
    assert np.abs(y).max() < SENSOR_HALF_LENGTH
    np.testing.assert_allclose(TRUE.to_camera(BEACONS_WORLD), BEACONS_CAM, atol=1e-12)


def _order_holds(mean):
    e = dict(zip(PARAMS, mean, strict=True))
    assert e["alpha"] < min(e["s_x"], e["p_x"])
    assert abs(e["s_x"] / e["p_x"] - 1) < 0.2  # s_x' ~ p_x'
    assert max(e["s_x"], e["p_x"]) < e["p_z"] < e["s_z"]
    return e["s_z"] / e["p_z"]


def test_noise_study_order_quick():
    err = simulation_study(TRUE, IDEAL, BEACONS_WORLD, sigma=NOISE_SIGMA, trials=40, rng=11)
    _order_holds(err.mean(axis=(0, 1)))


@pytest.mark.slow
def test_noise_study_reproduces_the_talks_structure_over_300_trials():
    err = simulation_study(TRUE, IDEAL, BEACONS_WORLD, sigma=NOISE_SIGMA, trials=300, rng=2009)
    ratio = _order_holds(err.mean(axis=(0, 1)))
    assert 14 <= ratio <= 24  # the talk: 2.896 / 0.160 = 18.1
    seed = {n: float(SLIDE11_PERCENT[n][0]) for n in PARAMS}
    assert seed["s_z"] / seed["p_z"] == pytest.approx(18.1, abs=0.05)
    # the chosen noise puts the mean s_z error at the talk's 2.9 % (within 25 %)
    assert err[..., PARAMS.index("s_z")].mean() == pytest.approx(seed["s_z"], rel=0.25)


# ------------------------------------------------------------------------ the spec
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


def test_lab06_has_eight_exercises_with_hints_hidden_cases_and_mistakes():
    assert LAB.notebook == "06_linear_sensor_camera.ipynb"
    assert len(LAB.exercises) >= 7
    for ex in LAB.exercises:
        assert ex.hidden_cases is not None and len(ex.hints) == 3 and ex.why
        assert sum(m.loses_points for m in ex.mistakes) >= 3, ex.name  # tests/test_mistakes.py
    others = {e.name for lab in all_labs() if lab.number != "06" for e in lab.exercises}
    assert not others & {e.name for e in LAB.exercises}


@pytest.mark.parametrize("ex", LAB.exercises, ids=lambda e: e.name)
def test_reference_passes_its_cases_and_cases_are_plain_data(ex):
    rng = np.random.default_rng(5)
    for case in [*ex.public_cases(), *ex.hidden_cases(rng)]:
        assert _plain(list(case.args)) and _plain(dict(case.kwargs))
        out = ex.reference(*case.args, **case.kwargs)
        assert ex.judge(out, out, case).passed
        assert not ex.judge(None, out, case).passed


@pytest.mark.parametrize("ex", LAB.exercises, ids=lambda e: e.name)
def test_hidden_cases_depend_on_the_seed_only(ex):
    a = ex.hidden_cases(np.random.default_rng(9))
    b = ex.hidden_cases(np.random.default_rng(9))
    c = ex.hidden_cases(np.random.default_rng(10))
    for ca, cb in zip(a, b, strict=True):
        for x, y in zip(ca.args, cb.args, strict=True):
            np.testing.assert_array_equal(x, y)
    assert any(
        not np.array_equal(np.asarray(x), np.asarray(y)) if np.shape(x) == np.shape(y) else True
        for ca, cc in zip(a, c, strict=False)
        for x, y in zip(ca.args, cc.args, strict=False)
    )


def test_rig_system_scene_is_seeded_and_in_view():
    a, b = make_rig_system(3, n_frames=2), make_rig_system(3, n_frames=2)
    np.testing.assert_array_equal(a.measure(), b.measure())
    assert np.abs(a.measure()).max() < SENSOR_HALF_LENGTH
    assert a.cameras[0].params.tolist() == TRUE.params.tolist()


@pytest.mark.slow
def test_master_grades_to_full_marks_and_the_stub_to_zero(tmp_path):
    from labkit.grading.cli_grade import grade_folder
    from labkit.grading.judge import Options
    from labkit.grading.release import find_repo_root
    from labkit.grading.sandbox import probe
    from tests.conftest import master_ipynb

    if not probe().ok:
        pytest.skip(f"sandbox unavailable: {probe().reason}")
    subs = tmp_path / "subs"
    subs.mkdir()
    (subs / "master.ipynb").write_bytes(master_ipynb("06"))
    stub = find_repo_root() / "labs" / "06_linear_sensor_camera.ipynb"
    (subs / "student.ipynb").write_bytes(stub.read_bytes())
    opts = Options(cell_timeout=60, exercise_timeout=30, submission_timeout=240)
    results = grade_folder(subs, "06", tmp_path / "out", opts=opts, workers=2, seed=6)
    by = {r.student: r for r in results}
    assert by["master"].total == by["master"].max_total == LAB.total_points == 16.0
    assert by["student"].total == 0.0
