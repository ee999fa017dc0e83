"""labkit.calib.ring: ring alignment with zero drift, on the synthetic surround rig."""

import numpy as np
import pytest

from labkit.calib.affine import fit_affine, ransac_affine
from labkit.calib.glsdc import numerical_jacobian
from labkit.calib.ring import (
    affines_from_ring_params,
    align_ring,
    chain_affines,
    ring_drift,
    ring_jacobian,
    ring_param_names,
    ring_params,
    ring_residuals,
)
from labkit.errors import DegenerateConfigurationError
from labkit.imaging.cylinder import cylinder_from_pixels
from labkit.synthetic.surround import (
    board_corners,
    make_ring_rig,
    make_surround_scene,
    overlap_matches,
)

#: noise-free synthetic correspondences go through unproject (Newton for Kannala-Brandt)
#: and atan2: 1e-9 px is about 1e-12 relative at these coordinates.
EXACT_PX = 1e-9


def _cyl_matches(rig, f, **kw):
    scene = make_surround_scene(rig, board_distance=3.0)
    R = rig.level_rotations(pitch_error_deg=kw.pop("pitch_error_deg", 0.0))
    px = overlap_matches(rig, board_corners(scene), **kw)
    out = []
    for k, (p, q) in enumerate(px):
        nxt = (k + 1) % rig.n
        out.append(
            (
                cylinder_from_pixels(rig.cameras[k], p, f, R_cam_level=R[k]),
                cylinder_from_pixels(rig.cameras[nxt], q, f, R_cam_level=R[nxt]),
            )
        )
    return out


@pytest.mark.parametrize("model", ["equidistant", "kannala_brandt"])
@pytest.mark.parametrize("n", [3, 4, 6])
def test_pure_yaw_rig_gives_pure_shifts_and_zero_drift(n, model):
    rig = make_ring_rig(n, radius=0.0, model=model, pitch_deg=20.0)
    f = 150.0
    matches = _cyl_matches(rig, f)
    step = f * np.radians(360.0 / n)
    for p, q in matches:
        assert p.shape[0] >= 20
        G = fit_affine(q, p).A  # camera k+1 -> camera k
        np.testing.assert_allclose(G, [[1, 0, step], [0, 1, 0]], rtol=0, atol=EXACT_PX)
    ring = align_ring(matches)
    assert abs(ring.drift[1]) <= EXACT_PX
    assert ring.rms <= EXACT_PX and ring.converged
    np.testing.assert_allclose(ring.period, 2 * np.pi * f, rtol=0, atol=EXACT_PX)
    for k, A in enumerate(ring.affines):
        np.testing.assert_allclose(A, [[1, 0, k * step], [0, 1, 0]], rtol=0, atol=EXACT_PX)


def test_chained_drift_and_the_zero_drift_adjustment():
    rig = make_ring_rig(6, radius=0.0)
    f = 150.0
    # every camera's pitch believed off by 3 degrees: each pairwise map picks up a small
    # rotation and shear, which chaining accumulates around the ring
    matches = _cyl_matches(rig, f, pitch_error_deg=3.0)
    fits = [fit_affine(q, p) for p, q in matches]
    assert max(fit.rms for fit in fits) < 0.01  # each overlap alone looks fine...
    _, closing = chain_affines([fit.A for fit in fits])
    W_chain, drift_chain = ring_drift(closing)
    assert abs(drift_chain) > 100.0  # ...but camera 0 comes back 150 px lower
    ring = align_ring(matches)
    assert ring.drift == (pytest.approx(ring.period), 0.0)
    # the adjustment spreads the loop's misfit evenly over the overlaps
    assert ring.per_pair_rms.max() < 1.0
    assert ring.per_pair_rms.max() / ring.per_pair_rms.min() < 1.05
    np.testing.assert_allclose(
        np.vstack(ring.residuals), ring_residuals(ring.params, matches), atol=1e-12
    )


def test_noisy_ring_residual_level_matches_the_noise(rng):
    rig = make_ring_rig(4, radius=0.0)
    matches = _cyl_matches(rig, 150.0, noise_px=0.5, rng=rng)
    ring = align_ring(matches)
    assert 0.2 < ring.rms < 1.5
    assert set(ring.std) == set(ring_param_names(4))
    assert ring.std["W"] > 0


def test_jacobian_matches_finite_differences(rng):
    matches = [(rng.normal(size=(5, 2)) * 50, rng.normal(size=(5, 2)) * 50) for _ in range(3)]
    x = rng.normal(size=6 * 2 + 1)
    J = ring_jacobian(x, matches)
    Jn = numerical_jacobian(lambda v: ring_residuals(v, matches).ravel(), x)
    np.testing.assert_allclose(J, Jn, atol=1e-6)


def test_pack_unpack_and_validation():
    A = [np.eye(2, 3), np.array([[1.0, 0, 5], [0, 1, 2]]), np.array([[1.0, 0.1, 9], [0, 1, 0]])]
    x = ring_params(A, 42.0)
    back, W = affines_from_ring_params(x, 3)
    assert W == 42.0 and all(np.array_equal(a, b) for a, b in zip(A, back, strict=True))
    with pytest.raises(ValueError, match="identity"):
        ring_params([A[1], A[2]], 1.0)
    with pytest.raises(ValueError, match="expected 13 ring parameters"):
        affines_from_ring_params(np.zeros(12), 3)
    with pytest.raises(ValueError, match="at least 2 cameras"):
        ring_residuals(np.zeros(1), [(np.zeros((3, 2)), np.zeros((3, 2)))])
    with pytest.raises(ValueError, match="same scene point"):
        ring_residuals(np.zeros(7), [(np.zeros((3, 2)), np.zeros((4, 2)))] * 2)
    with pytest.raises(DegenerateConfigurationError, match="correspondences"):
        align_ring([(np.zeros((1, 2)), np.zeros((1, 2)))] * 3)


def test_ransac_then_ring_on_matches_with_outliers(rng):
    rig = make_ring_rig(4, radius=0.0)
    f = 150.0
    matches = _cyl_matches(rig, f, noise_px=0.1, outliers=6, rng=rng)
    inl = []
    for p, q in matches:
        fit = ransac_affine(q, p, threshold=2.0, rng=rng)
        assert fit.n_inliers >= p.shape[0] - 6
        inl.append((p[fit.inliers], q[fit.inliers]))
    ring = align_ring(inl)
    assert ring.rms < 0.5
    np.testing.assert_allclose(ring.period, 2 * np.pi * f, rtol=5e-3)


@pytest.mark.parametrize("model", ["similarity", "translation"])
def test_constrained_ring_models(model, rng):
    rig = make_ring_rig(4, radius=0.0)
    f = 150.0
    matches = _cyl_matches(rig, f)
    ring = align_ring(matches, model=model)
    assert ring.model == model and ring.rms < EXACT_PX
    for k, A in enumerate(ring.affines):
        np.testing.assert_allclose(A, [[1, 0, k * f * np.pi / 2], [0, 1, 0]], atol=EXACT_PX)
    x = rng.normal(size=len(ring.params))
    J = ring_jacobian(x, matches, model=model)
    Jn = numerical_jacobian(lambda v: ring_residuals(v, matches, model=model).ravel(), x)
    np.testing.assert_allclose(J, Jn, atol=1e-5)
