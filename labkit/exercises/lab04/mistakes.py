"""Lab 04's mistake catalogue: the wrong implementations students really write.

One function per mistake, named ``<exercise>__<mistake>``, with the exercise's signature.
Each is self-contained (NumPy as ``np`` and imports in its own body only, no other exercise):
``tests/test_mistakes.py`` pastes its source into the master notebook, renamed to the
exercise, to check that the grader takes points off and that its feedback names the mistake.
The catalogue itself (what the message must name, the concepts each mistake lacks) is in
:mod:`.spec`.
"""

from __future__ import annotations

import numpy as np

# ------------------------------------------------------------ equisolid_pixel_to_direction


def equisolid_pixel_to_direction__in_place(q, f, cx, cy):
    """Subtract the centre from the caller's pixels (``q -= (cx, cy)``)."""
    q -= np.array([cx, cy])
    r = np.hypot(q[:, 0], q[:, 1])
    theta = 2.0 * np.arcsin(np.clip(r / (2.0 * f), 0.0, 1.0))
    phi = np.arctan2(q[:, 1], q[:, 0])
    return np.column_stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
    )


def equisolid_pixel_to_direction__equidistant(q, f, cx, cy):
    """Invert the equidistant model, theta = r / f, instead of the equisolid one."""
    q = np.asarray(q, dtype=float)
    du, dv = q[:, 0] - cx, q[:, 1] - cy
    theta = np.hypot(du, dv) / f
    phi = np.arctan2(dv, du)
    return np.column_stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
    )


def equisolid_pixel_to_direction__half_angle(q, f, cx, cy):
    """Forget the factor 2 outside the arcsin: theta = arcsin(r / (2 f))."""
    q = np.asarray(q, dtype=float)
    du, dv = q[:, 0] - cx, q[:, 1] - cy
    theta = np.arcsin(np.clip(np.hypot(du, dv) / (2.0 * f), 0.0, 1.0))
    phi = np.arctan2(dv, du)
    return np.column_stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
    )


def equisolid_pixel_to_direction__atan2_swapped(q, f, cx, cy):
    """``np.arctan2(du, dv)``: the arguments of atan2 in the wrong order (x first)."""
    q = np.asarray(q, dtype=float)
    du, dv = q[:, 0] - cx, q[:, 1] - cy
    theta = 2.0 * np.arcsin(np.clip(np.hypot(du, dv) / (2.0 * f), 0.0, 1.0))
    phi = np.arctan2(du, dv)
    return np.column_stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
    )


def equisolid_pixel_to_direction__y_up(q, f, cx, cy):
    """Take v as growing upwards (dv = cy - v), as on a plot."""
    q = np.asarray(q, dtype=float)
    du, dv = q[:, 0] - cx, cy - q[:, 1]
    theta = 2.0 * np.arcsin(np.clip(np.hypot(du, dv) / (2.0 * f), 0.0, 1.0))
    phi = np.arctan2(dv, du)
    return np.column_stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
    )


def equisolid_pixel_to_direction__transposed(q, f, cx, cy):
    """``np.vstack`` instead of ``np.column_stack``: a (3, N) result."""
    q = np.asarray(q, dtype=float)
    du, dv = q[:, 0] - cx, q[:, 1] - cy
    theta = 2.0 * np.arcsin(np.clip(np.hypot(du, dv) / (2.0 * f), 0.0, 1.0))
    phi = np.arctan2(dv, du)
    return np.vstack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])


# ----------------------------------------------------------------------------- radec_to_enu


def radec_to_enu__degrees(ra_deg, dec_deg, lat_deg, lon_deg, jd):
    """Call np.sin and np.cos on angles in degrees."""
    ra, dec = np.asarray(ra_deg, float), np.asarray(dec_deg, float)
    phi = float(lat_deg)
    gmst = 280.46061837 + 360.98564736629 * (jd - 2451545.0)
    H = gmst + lon_deg - ra
    e = -np.cos(dec) * np.sin(H)
    n = np.cos(phi) * np.sin(dec) - np.sin(phi) * np.cos(dec) * np.cos(H)
    u = np.sin(phi) * np.sin(dec) + np.cos(phi) * np.cos(dec) * np.cos(H)
    return np.column_stack([e, n, u])


def radec_to_enu__hour_angle_reversed(ra_deg, dec_deg, lat_deg, lon_deg, jd):
    """Hour angle RA - LST instead of LST - RA: east and west exchanged."""
    ra, dec = np.radians(np.asarray(ra_deg, float)), np.radians(np.asarray(dec_deg, float))
    phi = np.radians(lat_deg)
    gmst = 280.46061837 + 360.98564736629 * (jd - 2451545.0)
    H = ra - np.radians(gmst + lon_deg)
    e = -np.cos(dec) * np.sin(H)
    n = np.cos(phi) * np.sin(dec) - np.sin(phi) * np.cos(dec) * np.cos(H)
    u = np.sin(phi) * np.sin(dec) + np.cos(phi) * np.cos(dec) * np.cos(H)
    return np.column_stack([e, n, u])


def radec_to_enu__no_longitude(ra_deg, dec_deg, lat_deg, lon_deg, jd):
    """Use the Greenwich sidereal time as the local one (longitude forgotten)."""
    ra, dec = np.radians(np.asarray(ra_deg, float)), np.radians(np.asarray(dec_deg, float))
    phi = np.radians(lat_deg)
    gmst = 280.46061837 + 360.98564736629 * (jd - 2451545.0)
    H = np.radians(gmst) - ra
    e = -np.cos(dec) * np.sin(H)
    n = np.cos(phi) * np.sin(dec) - np.sin(phi) * np.cos(dec) * np.cos(H)
    u = np.sin(phi) * np.sin(dec) + np.cos(phi) * np.cos(dec) * np.cos(H)
    return np.column_stack([e, n, u])


def radec_to_enu__neu_order(ra_deg, dec_deg, lat_deg, lon_deg, jd):
    """Stack the columns as (north, east, up)."""
    ra, dec = np.radians(np.asarray(ra_deg, float)), np.radians(np.asarray(dec_deg, float))
    phi = np.radians(lat_deg)
    gmst = 280.46061837 + 360.98564736629 * (jd - 2451545.0)
    H = np.radians(gmst + lon_deg) - ra
    e = -np.cos(dec) * np.sin(H)
    n = np.cos(phi) * np.sin(dec) - np.sin(phi) * np.cos(dec) * np.cos(H)
    u = np.sin(phi) * np.sin(dec) + np.cos(phi) * np.cos(dec) * np.cos(H)
    return np.column_stack([n, e, u])


def radec_to_enu__gmst_wrapped(ra_deg, dec_deg, lat_deg, lon_deg, jd):
    """Reduce the sidereal time to [0, 360) first: the same directions (accepted)."""
    ra, dec = np.radians(np.asarray(ra_deg, float)), np.radians(np.asarray(dec_deg, float))
    phi = np.radians(lat_deg)
    lst = (280.46061837 + 360.98564736629 * (jd - 2451545.0) + lon_deg) % 360.0
    H = np.radians(lst) - ra
    e = -np.cos(dec) * np.sin(H)
    n = np.cos(phi) * np.sin(dec) - np.sin(phi) * np.cos(dec) * np.cos(H)
    u = np.sin(phi) * np.sin(dec) + np.cos(phi) * np.cos(dec) * np.cos(H)
    return np.column_stack([e, n, u])


# -------------------------------------------------------------------------------- wahba_svd


def wahba_svd__no_determinant_fix(v_cam, v_ref, weights):
    """Return U @ Vt: the best orthogonal matrix, a reflection when det(U) det(Vt) = -1."""
    v_cam, v_ref, w = (np.asarray(a, dtype=float) for a in (v_cam, v_ref, weights))
    U, _S, Vt = np.linalg.svd((w[:, None] * v_cam).T @ v_ref)
    return U @ Vt


def wahba_svd__B_transposed(v_cam, v_ref, weights):
    """Build B = sum w r b^T (the pairs the other way round): returns R.T."""
    v_cam, v_ref, w = (np.asarray(a, dtype=float) for a in (v_cam, v_ref, weights))
    U, _S, Vt = np.linalg.svd((w[:, None] * v_ref).T @ v_cam)
    return U @ np.diag([1.0, 1.0, np.linalg.det(U) * np.linalg.det(Vt)]) @ Vt


def wahba_svd__weights_ignored(v_cam, v_ref, weights):
    """Equal weights whatever ``weights`` says."""
    v_cam, v_ref = (np.asarray(a, dtype=float) for a in (v_cam, v_ref))
    U, _S, Vt = np.linalg.svd(v_cam.T @ v_ref)
    return U @ np.diag([1.0, 1.0, np.linalg.det(U) * np.linalg.det(Vt)]) @ Vt


def wahba_svd__sqrt_weights(v_cam, v_ref, weights):
    """Weight each pair by sqrt(w), as in a weighted least-squares row scaling."""
    v_cam, v_ref, w = (np.asarray(a, dtype=float) for a in (v_cam, v_ref, weights))
    U, _S, Vt = np.linalg.svd((np.sqrt(w)[:, None] * v_cam).T @ v_ref)
    return U @ np.diag([1.0, 1.0, np.linalg.det(U) * np.linalg.det(Vt)]) @ Vt


def wahba_svd__normalised_weights(v_cam, v_ref, weights):
    """Divide the weights by their sum first: the same rotation (accepted)."""
    v_cam, v_ref, w = (np.asarray(a, dtype=float) for a in (v_cam, v_ref, weights))
    w = w / w.sum()
    U, _S, Vt = np.linalg.svd((w[:, None] * v_cam).T @ v_ref)
    return U @ np.diag([1.0, 1.0, np.linalg.det(U) * np.linalg.det(Vt)]) @ Vt


# ------------------------------------------------------------------------ angular_error_deg


def angular_error_deg__not_normalised(v_a, v_b):
    """``arccos`` of the plain dot product: right only for unit vectors."""
    a, b = np.asarray(v_a, dtype=float), np.asarray(v_b, dtype=float)
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0)))


def angular_error_deg__radians(v_a, v_b):
    """Return the angles in radians."""
    a, b = np.asarray(v_a, dtype=float), np.asarray(v_b, dtype=float)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1))


def angular_error_deg__abs_dot(v_a, v_b):
    """``arctan2(|a x b|, |a . b|)``: angles folded into 0-90 degrees."""
    a, b = np.asarray(v_a, dtype=float), np.asarray(v_b, dtype=float)
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    return np.degrees(np.arctan2(cross, np.abs(np.sum(a * b, axis=1))))


def angular_error_deg__arccos_clipped(v_a, v_b):
    """Normalise, then ``arccos`` of the clipped dot product: accurate enough (accepted)."""
    a, b = np.asarray(v_a, dtype=float), np.asarray(v_b, dtype=float)
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0)))


# --------------------------------------------------------------------------- star_residuals


def star_residuals__observed_minus_predicted(params, pixels, directions):
    """Measured minus predicted: labkit's own convention (accepted)."""
    from scipy.spatial.transform import Rotation

    params = np.asarray(params, dtype=float)
    R = Rotation.from_rotvec(params[:3]).as_matrix()
    f, cx, cy = params[3:]
    p = np.asarray(directions, dtype=float) @ R.T
    theta = np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
    phi = np.arctan2(p[:, 1], p[:, 0])
    r = 2.0 * f * np.sin(theta / 2.0)
    pred = np.column_stack([cx + r * np.cos(phi), cy + r * np.sin(phi)])
    return (np.asarray(pixels, dtype=float) - pred).ravel()


def star_residuals__not_flattened(params, pixels, directions):
    """Return the (N, 2) array instead of the flat (2N,) vector."""
    from scipy.spatial.transform import Rotation

    params = np.asarray(params, dtype=float)
    R = Rotation.from_rotvec(params[:3]).as_matrix()
    f, cx, cy = params[3:]
    p = np.asarray(directions, dtype=float) @ R.T
    theta = np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
    phi = np.arctan2(p[:, 1], p[:, 0])
    r = 2.0 * f * np.sin(theta / 2.0)
    pred = np.column_stack([cx + r * np.cos(phi), cy + r * np.sin(phi)])
    return pred - np.asarray(pixels, dtype=float)


def star_residuals__column_major(params, pixels, directions):
    """Flatten column by column (all u, then all v) instead of (u0, v0, u1, v1, ...)."""
    from scipy.spatial.transform import Rotation

    params = np.asarray(params, dtype=float)
    R = Rotation.from_rotvec(params[:3]).as_matrix()
    f, cx, cy = params[3:]
    p = np.asarray(directions, dtype=float) @ R.T
    theta = np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
    phi = np.arctan2(p[:, 1], p[:, 0])
    r = 2.0 * f * np.sin(theta / 2.0)
    pred = np.column_stack([cx + r * np.cos(phi), cy + r * np.sin(phi)])
    return (pred - np.asarray(pixels, dtype=float)).ravel(order="F")


def star_residuals__R_transposed(params, pixels, directions):
    """``directions @ R``: the posture applied the other way round (R.T m)."""
    from scipy.spatial.transform import Rotation

    params = np.asarray(params, dtype=float)
    R = Rotation.from_rotvec(params[:3]).as_matrix()
    f, cx, cy = params[3:]
    p = np.asarray(directions, dtype=float) @ R
    theta = np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
    phi = np.arctan2(p[:, 1], p[:, 0])
    r = 2.0 * f * np.sin(theta / 2.0)
    pred = np.column_stack([cx + r * np.cos(phi), cy + r * np.sin(phi)])
    return (pred - np.asarray(pixels, dtype=float)).ravel()


def star_residuals__equidistant(params, pixels, directions):
    """Project with the equidistant model r = f theta instead of 2 f sin(theta / 2)."""
    from scipy.spatial.transform import Rotation

    params = np.asarray(params, dtype=float)
    R = Rotation.from_rotvec(params[:3]).as_matrix()
    f, cx, cy = params[3:]
    p = np.asarray(directions, dtype=float) @ R.T
    theta = np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
    phi = np.arctan2(p[:, 1], p[:, 0])
    r = f * theta
    pred = np.column_stack([cx + r * np.cos(phi), cy + r * np.sin(phi)])
    return (pred - np.asarray(pixels, dtype=float)).ravel()


# ----------------------------------------------------------------------- stereo_depth_error


def stereo_depth_error__degrees(range_km, baseline_km, angular_error_deg):
    """Use the angle in degrees in a formula made for radians."""
    return float((range_km**2 + baseline_km**2) / baseline_km * angular_error_deg)


def stereo_depth_error__no_b_squared(range_km, baseline_km, angular_error_deg):
    """Drop the b^2: R^2 / b * delta."""
    return float(range_km**2 / baseline_km * np.radians(angular_error_deg))


def stereo_depth_error__exact_near(range_km, baseline_km, angular_error_deg):
    """Compute the exact error (B's ray tilted towards A), not the first-order one."""
    beta = np.arctan(range_km / baseline_km)
    return float(range_km - baseline_km * np.tan(beta - np.radians(angular_error_deg)))


def stereo_depth_error__baseline_over_range(range_km, baseline_km, angular_error_deg):
    """Use b / R (the parallax) where the formula has (R^2 + b^2) / b."""
    return float(baseline_km / range_km * np.radians(angular_error_deg))
