"""Lab 07: its scenes, its specification and its mistake catalogue."""

import numpy as np
import pytest

from labkit.exercises.lab07 import LAB
from labkit.exercises.lab07.scene import (
    CAMERA_ORDER,
    cylinder_matches,
    load_floor_matches,
    load_surround_frames,
    make_lab_rig,
    make_lab_scene,
)


def _all_cases(ex, seed=0):
    return [*ex.public_cases(), *ex.hidden_cases(np.random.default_rng(seed))]


@pytest.mark.parametrize("ex", LAB.exercises, ids=lambda ex: ex.name)
def test_reference_passes_its_cases_and_a_perturbed_answer_fails(ex):
    for case in _all_cases(ex):
        expected = ex.reference(*case.args, **dict(case.kwargs))
        assert ex.judge(expected, expected, case).passed
    # a wrong answer fails on some case
    case = ex.public_cases()[-1]
    expected = ex.reference(*case.args)
    wrong = (
        tuple(np.asarray(e, dtype=float) + 0.5 for e in expected)
        if isinstance(expected, tuple)
        else np.asarray(expected, dtype=float) + 0.5
    )
    assert not ex.judge(wrong, expected, case).passed


def test_lab_has_eight_exercises_with_the_issue_s_points():
    names = [e.name for e in LAB.exercises]
    assert names == [
        "cylinder_to_fisheye",
        "equidistant_cylinder_map",
        "fit_affine_lstsq",
        "ransac_affine_samples",
        "ring_residuals",
        "feather_blend",
        "polar_map",
        "compose_maps",
    ]
    assert LAB.total_points == 18.0
    banned = {e.name: e.banned for e in LAB.exercises}
    assert any(b.startswith("cv2.fisheye.") for b in banned["cylinder_to_fisheye"])
    assert "cv2.estimateAffine2D" in banned["ransac_affine_samples"]
    assert "cv2.warpPolar" in banned["polar_map"]


def test_every_exercise_has_a_catalogue_of_at_least_four_mistakes():
    # each mistake losing points and being named is tests/test_mistakes.py's job
    assert all(len(ex.mistakes) >= 4 for ex in LAB.exercises)
    assert sum(len(ex.mistakes) for ex in LAB.exercises) == 39
    for ex in LAB.exercises:
        for m in ex.mistakes:
            assert m.implementation.__name__ == f"{ex.name}__{m.name}"


def test_hidden_cases_change_with_the_seed():
    for ex in LAB.exercises:
        a = ex.hidden_cases(np.random.default_rng(1))[0].args
        b = ex.hidden_cases(np.random.default_rng(2))[0].args
        assert not all(
            np.array_equal(np.asarray(x), np.asarray(y))
            for x, y in zip(a, b, strict=False)
            if not isinstance(x, list)
        )


def test_synthetic_scene_matches_and_the_real_frames():
    rig = make_lab_rig()
    m = cylinder_matches(rig, make_lab_scene(rig), 150.0)
    assert len(m) == 4 and all(p.shape == q.shape and len(p) == 35 for p, q in m)
    cams = load_surround_frames()
    assert [c.name for c in cams] == list(CAMERA_ORDER)
    for c in cams:
        assert c.image.shape == (640, 960, 3) and c.image.dtype == np.uint8
        np.testing.assert_allclose(c.R_cam_level.T @ c.R_cam_level, np.eye(3), atol=1e-12)
        assert 5 < c.pitch_deg < 60 and abs(c.roll_deg) < 10 and 50 < c.height < 150
    fm = load_floor_matches()
    assert [len(p) for p, _ in fm] == [len(q) for _, q in fm]
    assert min(len(p) for p, _ in fm) >= 15
    for p, _ in fm:
        assert np.all((p >= 0) & (p <= [959, 639]))
