# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,-all
#     notebook_metadata_filter: kernelspec,-jupytext.text_representation.jupytext_version
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Lab 04 — Fisheye camera posture from stars
#
# Two all-sky cameras about 3 km apart watch the aurora over Alaska. To measure the aurora's
# height by triangulation we need to know, for each camera, **which way it points**: its
# *posture*, a rotation $R$. Stars make a perfect calibration target: their directions are known
# to a fraction of an arcsecond from a catalogue, the site and the clock.
#
# Y. Mori, A. Yamashita, M. Tanaka, R. Kataoka, Y. Miyoshi, T. Kaneko, M. Okutomi and H. Asama
# did exactly this in *Calibration of Fish-Eye Stereo Camera for Aurora Observation*. With
# *tentative* lens parameters taken from another camera body they reached mean angular errors
# of **0.84°** and **0.57°** (about 15 and 10 pixels), which, for aurora at 100 km, means depth
# errors of about **33 km** and **25 km**. The authors suspected the lens
# parameters and atmospheric refraction. In this lab you build the whole chain and show that
# fitting the lens together with the posture does far better — and why.
#
# You will write six functions (checked with `labkit.check("name")`; hints with
# `labkit.hint("name")`):
#
# 1. pixel → ray direction for the equisolid fisheye,
# 2. RA/Dec → local east-north-up direction with the sidereal time,
# 3. Wahba's problem by SVD, with the determinant fix,
# 4. the angle between directions,
# 5. the residual of the joint posture + lens refinement,
# 6. the depth error of a two-station triangulation.
#
# **Learning objectives.** After this lab you can
#
# - turn fisheye pixels into ray directions (equisolid model) and catalogue coordinates into
#   local directions (sidereal time, east-north-up);
# - solve Wahba's problem by SVD and explain why the determinant fix is needed;
# - refine a posture together with the lens, and read a residual field for what is not modelled;
# - turn an angular error into a depth error, and say when the first-order formula fails.
#
# **Prerequisites.** Lab 00 (projection, one point per row) and lab 02 (least squares,
# residuals); rotation matrices and the SVD (`np.linalg.svd`). About 90 minutes.
#
# A cell that needs an exercise you have not finished says so in one line and the rest of the
# notebook still runs. To hand in, open JupyterLab's terminal (it opens in the labs folder)
# and type `labkit check 04_fisheye_star_posture.ipynb`.

# %%
# %matplotlib inline
import datetime as dt
import time

import matplotlib.pyplot as plt
import numpy as np

import labkit
from labkit.geometry import R_from_euler, rotation_angle_deg
from labkit.models import Equisolid
from labkit.plots import sky as skyplots

# %% [markdown]
# ## 1. Fisheye lenses: where does a ray land?
#
# A fisheye maps a ray making angle $\theta$ with the optical axis to a point at distance
# $r(\theta)$ from the image centre $(c_x, c_y)$, in the direction $\varphi$ of the ray around
# the axis. The models differ only in $r(\theta)$:
#
# | model | $r(\theta)$ | property |
# |---|---|---|
# | equidistant | $f\theta$ | equal steps in angle give equal steps in radius |
# | **equisolid** | $2f\sin(\theta/2)$ | equal solid angles give equal image areas |
# | stereographic | $2f\tan(\theta/2)$ | preserves shapes locally (conformal) |
# | orthographic | $f\sin\theta$ | squeezes the horizon |
# | pinhole | $f\tan\theta$ | straight lines stay straight; $r\to\infty$ at 90° |
#
# A pinhole can never see the whole sky: the horizon ($\theta = 90°$) is at infinite radius.
# All-sky cameras often use **equisolid** lenses: every pixel covers the same solid angle of
# sky, so star densities, sky brightness and auroral areas are measured without a
# position-dependent correction, and the horizon lands at the finite radius $r = \sqrt2 f$.

# %%
fig, ax = plt.subplots(figsize=(6, 4))
skyplots.plot_fisheye_models(ax=ax)
ax.set_title("image radius of a ray at angle θ, same f")
plt.show()


# %% [markdown]
# **Exercise 1.** Write `equisolid_pixel_to_direction(q, f, cx, cy)`: for `(N, 2)` pixels `q`
# (columns $u$, $v$; pixel $(0, 0)$ is the centre of the top-left pixel), return the `(N, 3)`
# unit ray directions in the camera frame (x right, y down, z along the optical axis).
# `f`, `cx`, `cy` are in pixels. Invert the equisolid model: compute $d = q - (c_x, c_y)$,
# $r = |d|$, $\varphi = \operatorname{atan2}(d_v, d_u)$, $\theta = 2\arcsin\big(r / (2f)\big)$,
# and the direction $(\sin\theta\cos\varphi,\ \sin\theta\sin\varphi,\ \cos\theta)$.
# The cases keep every pixel inside the circle $r \le 2f$ where $\arcsin$ is defined (at
# $r = \sqrt2 f$, $\theta = 90°$: the horizon).


# %%
def equisolid_pixel_to_direction(q, f, cx, cy):
    """(N, 2) pixels -> (N, 3) unit ray directions, equisolid model r = 2 f sin(theta / 2)."""
    ### BEGIN SOLUTION
    q = np.asarray(q, dtype=float)
    du, dv = q[:, 0] - cx, q[:, 1] - cy
    r = np.hypot(du, dv)
    theta = 2.0 * np.arcsin(np.clip(r / (2.0 * f), 0.0, 1.0))
    phi = np.arctan2(dv, du)
    return np.column_stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
    )
    ### END SOLUTION


# %%
labkit.check("equisolid_pixel_to_direction")

# %% [markdown]
# Your function at work: the rays through one image row of a 600×600 all-sky camera
# ($f = 212$ px puts the horizon, $r = \sqrt2 f = 300$ px, on the edge of the image). Compared
# with the straight line of an equidistant lens with the same $f$ (dashed), the angle from the
# optical axis grows faster towards the edge: the equisolid lens squeezes the sky near the
# horizon into fewer pixels.

# %%
row = np.column_stack([np.arange(300.0, 600.0, 10.0), np.full(30, 299.5)])
if labkit.ready("equisolid_pixel_to_direction"):
    rays = equisolid_pixel_to_direction(row, 212.13, 299.5, 299.5)
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(
        row[:, 0] - 299.5,
        np.degrees(np.arccos(np.clip(rays[:, 2], -1, 1))),
        "o-",
        ms=3,
        label="equisolid (your function)",
    )
    ax.plot(
        row[:, 0] - 299.5,
        np.degrees((row[:, 0] - 299.5) / 212.13),
        "k--",
        lw=1,
        label="equidistant, θ = r / f",
    )
    ax.set_xlabel("distance from the centre r (px)")
    ax.set_ylabel("angle from the axis θ (deg)")
    ax.set_title("rays through one image row, f = 212 px")
    ax.legend()
    ax.grid(alpha=0.3)
    plt.show()


# %% [markdown]
# **Check yourself.**
#
# 1. An equisolid camera has $f = 212$ px. How far from the centre does the horizon
#    ($\theta = 90°$) land, and a star 60° from the zenith?
# 2. Why can a pinhole camera never show the whole sky?
#
# <details><summary>Answers</summary>
#
# 1. $r = 2f\sin(\theta/2)$: $2 \cdot 212 \cdot \sin 45° \approx 300$ px for the horizon,
#    $2 \cdot 212 \cdot \sin 30° = 212$ px at 60°.
# 2. Its radius $f\tan\theta$ grows without bound as $\theta \to 90°$: the horizon is at
#    infinite distance from the centre.
#
# </details>

# %% [markdown]
# ## 2. Where the stars are: catalogue, site, clock
#
# The Yale Bright Star Catalogue gives each star's right ascension $\alpha$ and declination
# $\delta$ (J2000: the sky's coordinate grid as it was at the start of 2000), the star's
# "longitude" and "latitude" on the sky, fixed to the stars. The Earth turns under that grid
# once per *sidereal* day (23 h 56 min). The **Greenwich mean sidereal time** GMST is the right
# ascension crossing the Greenwich meridian (the north–south line through the zenith) at that
# moment; at longitude $\lambda$ the local sidereal time is $\mathrm{LST} = \mathrm{GMST} +
# \lambda$, and the *hour angle* $H = \mathrm{LST} - \alpha$ says how far west of the local meridian
# the star has turned.
# Simply, with the Julian date JD (days counted continuously; JD 2451545.0 is 2000-01-01 12:00 UT,
# `labkit.sky.jd_from_datetime` converts a `datetime`),
#
# $$\mathrm{GMST} = 280.46061837° + 360.98564736629° \,(\mathrm{JD} - 2451545.0).$$
#
# Seen from a site at latitude $\phi$ (not the image angle $\varphi$ of section 1), the star's
# direction in the local **east-north-up** (ENU) frame is
#
# $$e = -\cos\delta\sin H,\quad n = \cos\phi\sin\delta - \sin\phi\cos\delta\cos H,\quad
# u = \sin\phi\sin\delta + \cos\phi\cos\delta\cos H.$$
#
# **Exercise 2.** Write `radec_to_enu(ra_deg, dec_deg, lat_deg, lon_deg, jd)` returning the
# `(N, 3)` ENU unit vectors, one row per star. `ra_deg`, `dec_deg` are `(N,)` arrays in
# **degrees**; `lat_deg`, `lon_deg` (degrees, longitude east-positive) and `jd` are numbers.
# GMST grows by about 361° a day, so it is a large number of degrees: that is fine, $\sin$
# and $\cos$ do not mind — but convert to radians before calling them.


# %%
def radec_to_enu(ra_deg, dec_deg, lat_deg, lon_deg, jd):
    """ENU unit vectors (N, 3) of stars from RA/Dec (deg), site (deg) and Julian date."""
    ### BEGIN SOLUTION
    ra, dec = np.radians(np.asarray(ra_deg, float)), np.radians(np.asarray(dec_deg, float))
    phi = np.radians(lat_deg)
    gmst = 280.46061837 + 360.98564736629 * (jd - 2451545.0)
    H = np.radians(gmst + lon_deg) - ra
    e = -np.cos(dec) * np.sin(H)
    n = np.cos(phi) * np.sin(dec) - np.sin(phi) * np.cos(dec) * np.cos(H)
    u = np.sin(phi) * np.sin(dec) + np.cos(phi) * np.cos(dec) * np.cos(H)
    return np.column_stack([e, n, u])
    ### END SOLUTION


# %%
labkit.check("radec_to_enu")

# %% [markdown]
# How good is the simple formula? `labkit.sky.star_directions` does the full job with astropy:
# precession and nutation of the Earth's axis since 2000, aberration of light (the Earth's
# orbital speed), the Earth's irregular rotation and, optionally, **atmospheric refraction**. It
# runs offline with the IERS tables shipped in the `astropy-iers-data` package and says so when
# the time is outside them. Times must be timezone-aware: a naive `datetime` is refused,
# because "10:00" in Alaska and in UTC are nine hours apart.

# %%
from labkit.calib.posture import angular_errors_deg
from labkit.sky import (
    POKER_FLAT,
    R_rect_enu_from_baseline,
    Site,
    baseline_enu,
    enu_from_radec_simple,
    jd_from_datetime,
    load_bright_stars,
    star_directions,
)

stars = load_bright_stars(max_magnitude=5.0)
night = dt.datetime(2012, 2, 1, 10, 0, tzinfo=dt.timezone.utc)  # 01:00 local time, Alaska
site_a = POKER_FLAT
north, east = (
    3000 * np.cos(np.radians(70)),
    3000 * np.sin(np.radians(70)),
)  # B: 3 km at bearing 70 deg
# one degree of latitude is about 111.32 km; a degree of longitude is cos(latitude) times shorter
site_b = Site(
    site_a.lat_deg + north / 111_320,
    site_a.lon_deg + east / (111_320 * np.cos(np.radians(site_a.lat_deg))),
    site_a.height_m,
    "B",
)
dirs_a = star_directions(stars, night, site_a)
dirs_b = star_directions(stars, night, site_b)
print(stars)
print(dirs_a)
print("baseline A->B in A's ENU frame (m):", baseline_enu(site_a, site_b).round(1))

simple = enu_from_radec_simple(
    stars.ra_deg, stars.dec_deg, site_a.lat_deg, site_a.lon_deg, jd_from_datetime(night)
)
no_refr = star_directions(stars, night, site_a, refraction=False)
up = no_refr.alt_deg > 0
fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
ax[0].hist(angular_errors_deg(simple[up], no_refr.enu[up]) * 60, bins=40)
ax[0].set_xlabel("simple formula vs astropy, no refraction (arcmin)")
ax[0].set_ylabel("stars above the horizon")
ax[0].set_title("precession (12 years) + nutation + aberration")
ax[1].plot(no_refr.alt_deg[up], angular_errors_deg(dirs_a.enu[up], no_refr.enu[up]) * 60, ".", ms=3)
ax[1].set_xlabel("altitude (deg)")
ax[1].set_ylabel("refraction (arcmin)")
ax[1].set_yscale("log")
ax[1].set_title("refraction lifts low stars")
plt.show()

# %% [markdown]
# Left: the simple formula (your `radec_to_enu`) is off by up to about 10′ — mostly the
# precession of the Earth's axis in the 12 years since J2000. One pixel of these cameras spans
# about 17′ ($1/f$ radian), so that would be a bias of over half a pixel, ten times the
# centroid noise: the rest of the lab uses the full computation.
#
# Right: refraction is about 1′ at 45° altitude and grows quickly toward the horizon. The flat top
# on the right is astropy's (ERFA's) refraction model giving up: it is a two-coefficient
# formula meant for altitudes above about 5°, held constant below about 4°. The real
# refraction at the horizon is about 34′ and changes with the weather, so the calibration
# below leaves out stars lower than 5°.

# %% [markdown]
# **Check yourself.** Two hours later (sidereal time), by how much has the hour angle of every
# star grown? Why does that not change its declination?
#
# <details><summary>Answer</summary>
#
# By about $2 \cdot 15.04° \approx 30.1°$ (360.99° per day): the Earth turns under the sky's
# grid. Declination is a coordinate *of that grid*, fixed to the stars (up to precession over
# years), so it does not change with the time of night.
#
# </details>

# %% [markdown]
# ## 3. A synthetic night with two cameras
#
# We render what two all-sky cameras 3 km apart see at the same moment. Each has a true posture
# (almost level, turned by some angle about its axis) and true equisolid intrinsics, and
# the image has a Gaussian blur (PSF), photon and read noise and a few hot pixels.
#
# A posture $R$ maps ENU directions into the camera frame: $v_\mathrm{cam} = R\,v_\mathrm{ENU}$
# (in the repository's naming, $R$ is `R_cam_enu`; with row-stacked directions,
# `v_cam = v_enu @ R.T`). The nominal posture of a camera looking at the zenith with north at
# the top of the image is $R_0 = \mathrm{diag}(-1, -1, 1)$: camera x points west, camera y
# south, camera z up (from below, east appears on the left, as on every all-sky image).
# The detector reports each star's centroid; "DN" (digital numbers) is the image's unit of
# brightness.

# %%
from labkit.sky.detect import detect_stars
from labkit.sky.render import render_sky

W = H = 600
R0 = np.diag([-1.0, -1.0, 1.0])  # level, north up
truth = {
    "A": dict(
        R=R_from_euler("zxy", [12.0, 0.8, -0.5], degrees=True) @ R0,
        cam=Equisolid(f=206.0, cx=302.4, cy=297.1),
        dirs=dirs_a,
    ),
    "B": dict(
        R=R_from_euler("zxy", [-7.0, -0.4, 1.1], degrees=True) @ R0,
        cam=Equisolid(f=209.5, cx=296.2, cy=303.8),
        dirs=dirs_b,
    ),
}
rng = np.random.default_rng(2012)
images, detections = {}, {}
for name, t in truth.items():
    sky = render_sky(
        t["cam"],
        t["dirs"],
        stars.vmag,
        t["R"],
        (W, H),
        rng=rng,
        hr=stars.hr,
        psf_sigma_px=0.9,
        n_hot_pixels=20,
    )
    images[name] = sky
    detections[name] = detect_stars(sky.image)
    print(name, sky, "->", detections[name])

fig, axes = plt.subplots(1, 2, figsize=(10, 5))
for ax, name in zip(axes, "AB", strict=True):
    skyplots.plot_star_overlay(
        images[name].image,
        detections[name].pixels[:150],
        ax=ax,
        title=f"camera {name}: 150 brightest detections",
    )


# %% [markdown]
# ## 4. Wahba's problem: the rotation from matched directions
#
# For each identified star we have two unit vectors: $b_k$, measured in the camera (pixel →
# ray), and $r_k$, from the catalogue in the ENU frame. The posture is the rotation with
# $b_k \approx R\,r_k$. Wahba's problem (1965) is to minimise
# $E = \sum_k w_k \lVert b_k - R r_k\rVert^2$ with weights $w_k \ge 0$ (the paper uses equal
# weights, $w_k = 1/N$). For unit vectors $\lVert b_k - R r_k\rVert^2 = 2 - 2\,b_k^\top R r_k$, so
# $E = 2\sum_k w_k - 2\operatorname{tr}(R B^\top)$ with the $3\times3$ matrix
# $B = \sum_k w_k b_k r_k^\top$: maximise $\operatorname{tr}(RB^\top)$. With the SVD
# $B = U S V^\top$ the answer is
#
# $$R = U \,\mathrm{diag}\big(1,\ 1,\ \det U \det V\big)\, V^\top .$$
#
# Without the middle factor, $UV^\top$ can be a *reflection* ($\det = -1$) — for example when all
# stars lie near one great circle, or when the data are very noisy.
#
# **Exercise 3.** Write `wahba_svd(v_cam, v_ref, weights)` returning the `(3, 3)` rotation $R$
# with `v_cam[k]` $\approx R$ `v_ref[k]`. `v_cam` ($b_k$) and `v_ref` ($r_k$) are `(N, 3)`
# arrays whose row $k$ is one matched pair of unit vectors; `weights` is `(N,)` (they need not
# sum to 1: scaling all weights does not change $R$). One public case is measured
# through a *mirrored* image — an axis flipped by mistake — where $UV^\top$ is exactly a
# reflection: the determinant fix still returns the best *rotation*.


# %%
def wahba_svd(v_cam, v_ref, weights):
    """Rotation R (det +1) minimising sum_k w_k |v_cam_k - R v_ref_k|^2."""
    ### BEGIN SOLUTION
    v_cam, v_ref, w = (np.asarray(a, dtype=float) for a in (v_cam, v_ref, weights))
    B = (w[:, None] * v_cam).T @ v_ref
    U, S, Vt = np.linalg.svd(B)
    D = np.diag([1.0, 1.0, np.linalg.det(U) * np.linalg.det(Vt)])
    return U @ D @ Vt
    ### END SOLUTION


# %%
labkit.check("wahba_svd")


# %% [markdown]
# **Exercise 4.** Write `angular_error_deg(v_a, v_b)`: for two `(N, 3)` arrays, the `(N,)` angles
# in degrees between corresponding rows (not necessarily unit length). `np.arccos` of a dot product
# loses precision for tiny angles and gives NaN just above 1; $\operatorname{atan2}(|a\times b|,\
# a\cdot b)$ is exact everywhere.


# %%
def angular_error_deg(v_a, v_b):
    """(N,) angles in degrees between the rows of v_a and v_b."""
    ### BEGIN SOLUTION
    a, b = np.asarray(v_a, dtype=float), np.asarray(v_b, dtype=float)
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1)))
    ### END SOLUTION


# %%
labkit.check("angular_error_deg")

# %% [markdown]
# **Check yourself.**
#
# 1. You solve Wahba's problem for stars that all lie close to one great circle and get
#    $\det(UV^\top) = -1$. What does $UV^\top$ do to the sky, and what does the determinant
#    fix change?
# 2. Why is $\operatorname{atan2}(|a \times b|, a\cdot b)$ better than
#    $\arccos(a\cdot b)$ for the tiny angles of a good calibration?
#
# <details><summary>Answers</summary>
#
# 1. It is a reflection: it mirrors the sky (east and west exchanged about some plane). The
#    fix flips the sign of the singular direction the data determine worst, giving the best
#    proper rotation.
# 2. Near 0 the cosine is flat ($\cos\delta \approx 1 - \delta^2/2$), so rounding in
#    $a\cdot b$ becomes a large error in the angle; the sine part keeps full relative precision.
#
# </details>

# %% [markdown]
# ### Identify, then solve
#
# To pair detections with catalogue stars we need a rough posture: the camera is roughly level,
# but we do not know which way it is turned, and we have *tentative* intrinsics (here: the
# horizon on the image circle and the centre of the image, a few pixels off).
# `identify_and_calibrate` first turns the predicted sky about the optical axis until the
# brightest stars land on detections (`roll_search_deg=180`), then pairs each bright
# catalogue star with the nearest detection (mutual, unambiguous, within a search radius),
# solves, and repeats with fainter stars and a tighter radius.
#
# Two settings:
#
# - **the paper's**: `fit=("rotation",)` — intrinsics stay at the tentative values;
# - **joint refinement**: rotation, $f$ and centre estimated together (Levenberg–Marquardt, a
#   damped Gauss–Newton least-squares solver, on the pixel residuals of exercise 5, starting
#   from Wahba's rotation).
#
# Each result prints the number of paired stars, the fitted $f$ and centre, and the RMS error in
# pixels and degrees; "posture error" is the angle of the rotation between the fitted and the
# true posture (known because the night is synthetic).

# %%
from labkit.diagnostics.depth import depth_error
from labkit.sky.identify import identify_and_calibrate

tentative = Equisolid(
    f=W / 2 / np.sqrt(2), cx=(W - 1) / 2, cy=(H - 1) / 2
)  # horizon on the image circle
print("tentative intrinsics:", tentative)
results = {}
for name, t in truth.items():
    for setting, fit in (("rotation only", ("rotation",)), ("joint", ("rotation", "f", "center"))):
        res, matches = identify_and_calibrate(
            t["dirs"],
            stars.vmag,
            detections[name],
            camera_initial=tentative,
            R_initial=R0,
            image_size=(W, H),
            fit=fit,
            roll_search_deg=180,
        )
        results[name, setting] = (res, matches)
        print(
            f"{name} {setting:14s} {res}  posture error {rotation_angle_deg(res.R, t['R']):.4f} deg"
        )

# %% [markdown]
# With tentative intrinsics no rotation can absorb a wrong focal length (a radial scale) or
# a shifted centre, and the errors stay systematic: below, neighbouring arrows (observed −
# predicted, drawn at each measured star, magnified; colour = length, + = the model's centre)
# agree in length and direction.
# The paper saw them grow with the distance from the centre ("the amount of deviation grows
# according to the distance from the centre"). Here the effect is partly hidden because the
# worst stars are not paired at all: the rotation-only fit of camera A keeps only the ~90 stars
# that land within the search radius, against ~500 in the joint fit. Fitting $f$ and the centre
# removes the pattern; what remains is centroid noise (note the 30× larger magnification).

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), layout="constrained")
for ax, setting, scale in zip(axes, ("rotation only", "joint"), (10, 300), strict=True):
    res, m = results["A", setting]
    skyplots.plot_residual_field(
        m.pixels,
        res.residuals,
        scale=scale,
        center=res.center,
        ax=ax,
        title=f"camera A, {setting}: {len(m.pixels)} stars, mean {res.mean_pixel_error:.2f} px",
    )
    ax.set_xlim(-0.5, W - 0.5)  # the same image extent in both panels
    ax.set_ylim(H - 0.5, -0.5)
    fig.colorbar(ax.collections[-1], ax=ax, shrink=0.7, label="residual (px)")

# %% [markdown]
# **Exercise 5.** The joint refinement minimises the pixel residuals. Write
# `star_residuals(params, pixels, directions)`: `params = (rx, ry, rz, f, cx, cy)` holds the
# rotation vector of the posture $R$ (axis × angle in radians; turn it into a matrix with
# `scipy.spatial.transform.Rotation.from_rotvec(...).as_matrix()`), the focal length and the
# centre (pixels); `pixels` is `(N, 2)` measured star pixels and `directions` the `(N, 3)`
# catalogue ENU unit vectors $m_k$ (the $r_k$ of Wahba's problem; renamed so as not to clash
# with the radius $r$). Rotate them into the camera, $p_k = R\,m_k$ (rows: `directions @ R.T`);
# then $\theta = \operatorname{atan2}(\sqrt{p_x^2+p_y^2}, p_z)$, $\varphi =
# \operatorname{atan2}(p_y, p_x)$, $r = 2f\sin(\theta/2)$, predicted pixel $(c_x + r\cos\varphi,\
# c_y + r\sin\varphi)$. Return `(predicted - pixels).ravel()`, shape `(2N,)`, ordered $(u_0, v_0,
# u_1, v_1, \dots)$.
#
# **Which sign?** This exercise has asked for predicted − measured since 2026. The library (and
# the residual arrows above, and labs 02 and 03) use the other sign, **observed − predicted**
# (`docs/conventions.md`), so that an arrow points from where the model puts a star to where the
# camera saw it. A least-squares fit minimises the sum of squares, which does not depend on the
# sign, so `labkit.check` and the grader accept **either** sign here; the order of the entries
# must be as stated.

# %%
from scipy.spatial.transform import Rotation  # Rotation.from_rotvec(r).as_matrix()


# %%
def star_residuals(params, pixels, directions):
    """(2N,) residuals (predicted - measured pixels) of the equisolid posture + intrinsics model."""
    ### BEGIN SOLUTION
    params = np.asarray(params, dtype=float)
    R = Rotation.from_rotvec(params[:3]).as_matrix()
    f, cx, cy = params[3:]
    p = np.asarray(directions, dtype=float) @ R.T
    theta = np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
    phi = np.arctan2(p[:, 1], p[:, 0])
    r = 2.0 * f * np.sin(theta / 2.0)
    pred = np.column_stack([cx + r * np.cos(phi), cy + r * np.sin(phi)])
    return (pred - np.asarray(pixels, dtype=float)).ravel()
    ### END SOLUTION


# %%
labkit.check("star_residuals")


# %% [markdown]
# ## 5. From angles to kilometres
#
# Put the aurora straight above camera A at range (height) $R$ — in this section $R$ is a
# distance, not the posture — and camera B a baseline $b$ away on the ground. B sees it at
# elevation $\beta = \arctan(R/b)$, and the two rays meet at the parallax angle
# $\arctan(b/R) \approx 1.7°$ for $R = 100$ km, $b = 3$ km. If B's ray is off by a small angle
# $\delta$, the intersection slides along A's ray. Since $R = b\tan\beta$,
#
# $$\delta R \approx \frac{dR}{d\beta}\,\delta = \frac{b}{\cos^2\beta}\,\delta = \frac{R^2 +
# b^2}{b}\,\delta \approx \frac{R^2}{b}\,\delta \qquad (\delta \text{ in radians}).$$
#
# **Exercise 6.** Write `stereo_depth_error(range_km, baseline_km, angular_error_deg)` returning
# the first-order $\delta R = \frac{R^2 + b^2}{b}\,\delta$ as a plain Python `float` (keep the
# $b^2$). Range and baseline are in km, so is the result; the angle comes in **degrees** and
# the formula needs **radians**.
#
# Careful with one name: inside this function the parameter `angular_error_deg` is a *number*
# (the angle in degrees). It hides your exercise-4 function of the same name, which this
# exercise does not need: use the parameter as a number, do not call it.


# %%
def stereo_depth_error(range_km, baseline_km, angular_error_deg):
    """Return the first-order range error (km, a float) (R^2 + b^2) / b * delta."""
    ### BEGIN SOLUTION
    d = np.radians(angular_error_deg)
    return float((range_km**2 + baseline_km**2) / baseline_km * d)
    ### END SOLUTION


# %%
labkit.check("stereo_depth_error")

# %% [markdown]
# Does this reproduce the paper's 33 km and 25 km? Not quite: the linear formula gives about 49
# and 33 km. The paper's numbers match the **exact** triangulation with B's ray tilted
# *towards* A, $R - b\tan(\beta - \delta)$: 32.9 and 24.9 km. An error of 0.84° is half the
# 1.7° parallax, so the first-order formula is no longer accurate, and the error is very
# asymmetric — tilted the other way, the rays meet at 195 km (or, beyond 1.7°, not at all).
# In the table, *linear* is your formula, *near* and *far* the exact errors with B's ray tilted
# towards and away from A (`labkit.calib.posture.depth_error(..., kind=...)`).
#
# The table also lists the error of the fitted posture against the truth (known here because
# the night is synthetic). After the joint fit, the mean angular error of the stars is mostly
# the scatter of the centroids, which averages out over hundreds of stars: the posture itself
# is several times better. With tentative intrinsics it is the other way round: the rotation
# *tilts* to move the sky's centre onto the wrong image centre (a 5 px centre error is a
# tilt of about 5/209 rad ≈ 1.4°), so the stars still fit to about half a degree while the
# posture is off by up to 2°. Small star residuals do not prove a correct posture.

# %%
rows = [("paper, camera A", 0.84, "~15", "?"), ("paper, camera B", 0.57, "~10", "?")]
for name in "AB":
    for setting in ("rotation only", "joint"):
        res, _ = results[name, setting]
        rows.append(
            (
                f"ours, camera {name}, {setting}",
                res.mean_angular_error_deg,
                f"{res.mean_pixel_error:.3f}",
                f"{rotation_angle_deg(res.R, truth[name]['R']):.4f}",
            )
        )
print(
    f"{'':32s} {'mean angle':>10s} {'mean px':>8s} {'posture':>8s}   "
    "depth error at 100 km, b = 3 km (km)"
)
print(f"{'':32s} {'(deg)':>10s} {'':>8s} {'(deg)':>8s}   {'linear':>8s} {'near':>7s} {'far':>7s}")
for label, ang, px, post in rows:
    print(
        f"{label:32s} {ang:10.4f} {px:>8s} {post:>8s}   {depth_error(100, 3, ang):8.2f} "
        f"{depth_error(100, 3, ang, kind='near'):7.2f} {depth_error(100, 3, ang, kind='far'):7.2f}"
    )

# %% [markdown]
# **Check yourself.** With $R = 100$ km and $b = 3$ km, how does the first-order depth
# error change if the baseline is doubled to 6 km, for the same angular error?
#
# <details><summary>Answer</summary>
#
# $(R^2 + b^2)/b$ goes from $10009/3 \approx 3336$ to $10036/6 \approx 1673$ km per radian: the
# error is roughly halved. A longer baseline makes the rays meet at a larger angle.
#
# </details>

# %% [markdown]
# ## 6. Four ways to solve Wahba's problem
#
# Spacecraft star trackers solve Wahba's problem many times per second, and several classic
# algorithms exist: **SVD** (Markley 1988), **Davenport's q-method** (the largest eigenvector of
# a 4×4 matrix), **QUEST** (Shuster 1981: the largest eigenvalue by Newton's method on the
# characteristic polynomial, then the quaternion in closed form) and **TRIAD** (only two
# vectors). A Monte Carlo run with 20 stars and 0.05° of noise:

# %%
from labkit.calib.posture import WAHBA_METHODS, solve_wahba

mc_rng = np.random.default_rng(1)
trials, n_stars, sigma = 100, 20, np.radians(0.05)
errors = {m: [] for m in WAHBA_METHODS}
times = {m: 0.0 for m in WAHBA_METHODS}
for _ in range(trials):
    R_true = R_from_euler("xyz", mc_rng.uniform(-180, 180, 3), degrees=True)
    v_ref = mc_rng.normal(size=(n_stars, 3))
    v_ref /= np.linalg.norm(v_ref, axis=1, keepdims=True)
    v_cam = v_ref @ R_true.T + sigma * mc_rng.normal(size=(n_stars, 3))
    for m in WAHBA_METHODS:
        t0 = time.perf_counter()
        R_est = solve_wahba(v_cam, v_ref, method=m)
        times[m] += time.perf_counter() - t0
        errors[m].append(rotation_angle_deg(R_est, R_true))
print(f"{'method':10s} {'RMS error (deg)':>16s} {'time per solve (us)':>20s}")
for m in WAHBA_METHODS:
    print(f"{m:10s} {np.sqrt(np.mean(np.square(errors[m]))):16.5f} {1e6 * times[m] / trials:20.1f}")

# %% [markdown]
# SVD, q-method and QUEST give the same optimal rotation (to rounding); TRIAD uses two stars
# only and is several times less accurate. Timings here are dominated by Python overhead and
# input checks; in C, QUEST's advantage (no eigen-decomposition) is what made it the standard
# on board.
#
# ## 7. Refraction near the horizon
#
# The atmosphere bends starlight so stars appear higher than they are: about 0.5° at the
# horizon, 5′ at 10°, 1′ at 45°. An all-sky camera sees the horizon, so ignoring refraction
# biases the fit — and the bias looks like a wrong focal length (it is radial).

# %%
from labkit.calib.posture import calibrate_star_posture
from labkit.sky import refraction_bennett_deg

alt = np.linspace(0.5, 60, 200)
fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
ax[0].semilogy(
    alt, 60 * refraction_bennett_deg(alt, pressure_hpa=dirs_a.pressure_hpa, temperature_c=0.0)
)
ax[0].set_xlabel("altitude (deg)")
ax[0].set_ylabel("refraction (arcmin)")
ax[0].set_title("Saemundsson's formula")

res, m = results["A", "joint"]
flat = star_directions(stars, night, site_a, refraction=False).enu
cat_idx = m.catalog_index
print(
    f"{'model of the sky':28s} {'min alt':>7s} {'stars':>5s} {'rms (px)':>8s} {'f error (px)':>12s}"
)
for min_alt in (5.0, 10.0, 20.0):
    keep = dirs_a.alt_deg[cat_idx] >= min_alt
    for label, v in (("with refraction", dirs_a.enu), ("without refraction", flat)):
        r = calibrate_star_posture(v[cat_idx][keep], m.pixels[keep], image_size=(W, H))
        print(
            f"{label:28s} {min_alt:7.0f} {keep.sum():5d} {r.rms:8.3f} "
            f"{r.f - truth['A']['cam'].f:12.3f}"
        )
alts = dirs_a.alt_deg[cat_idx]
r_flat = calibrate_star_posture(flat[cat_idx], m.pixels, image_size=(W, H))
ax[1].plot(alts, r_flat.pixel_errors, ".", ms=3, label="fit ignoring refraction")
ax[1].plot(alts, res.pixel_errors, ".", ms=3, label="fit with refraction")
ax[1].set_xlabel("star altitude (deg)")
ax[1].set_ylabel("pixel error (px)")
ax[1].set_title("camera A, joint fit: error per star")
ax[1].legend()
plt.show()

# %% [markdown]
# Ignoring refraction costs about a tenth of a pixel for the lowest stars (right) and biases
# $f$ by about 0.14 px: the sky looks slightly smaller than it is. Leaving out the stars below
# 10–20° shrinks the bias only a little (to about 0.09 px) and throws away stars; modelling the
# refraction removes it. (The left panel's formula, Saemundsson's, is what
# `refraction_bennett_deg` computes, despite its name.) Compared with the paper's 10–15 px,
# refraction was not their main problem: the tentative intrinsics were.
#
# **Check yourself.** Why does ignoring refraction look like a wrong focal length, and not like
# a wrong rotation?
#
# <details><summary>Answer</summary>
#
# Refraction lifts every star towards the zenith by an amount that depends only on its
# altitude: a radial effect, symmetric about the zenith, as a change of $f$ is (it scales
# radii); a rotation moves the sky as a whole.
#
# </details>
#
# ## 8. The rectified frame
#
# For stereo display the paper re-renders each image in a *rectified* frame: X from camera A to
# camera B, Y horizontal, Z up. With the fitted posture this is one `cv2.remap`: for every
# output pixel, take its ray in the rectified frame (an ideal equisolid camera looking at the
# zenith), rotate it into the real camera, and look up where the real lens put it.

# %%
import cv2

from labkit.models import project_directions

R_rect_enu = R_rect_enu_from_baseline(baseline_enu(site_a, site_b))
res, _ = results["A", "joint"]
# the ideal camera looks at the zenith with its axes on the rectified frame (x = X, y = Y, z = Z up)
ideal = Equisolid(f=W / 2 / np.sqrt(2), cx=(W - 1) / 2, cy=(H - 1) / 2)
yy, xx = np.mgrid[0:H, 0:W]
rays = ideal.unproject(np.column_stack([xx.ravel(), yy.ravel()]).astype(float), invalid="nan")
rays[~np.isfinite(rays).all(axis=1)] = [0.0, 0.0, -1.0]  # outside the ideal image circle
rays_enu = rays @ R_rect_enu  # rectified -> ENU (rows: v @ R)
src, vis = project_directions(res.camera, rays_enu, res.R, image_size=(W, H), max_theta_deg=90.0)
map_xy = np.where(vis[:, None], src, -1.0).reshape(H, W, 2).astype(np.float32)
rectified = cv2.remap(
    images["A"].image,
    map_xy[..., 0],
    map_xy[..., 1],
    cv2.INTER_LINEAR,
    borderMode=cv2.BORDER_CONSTANT,
    borderValue=0,
)
fig, axes = plt.subplots(1, 2, figsize=(10, 5))
skyplots.plot_star_overlay(images["A"].image, ax=axes[0], title="camera A as captured")
skyplots.plot_star_overlay(rectified, ax=axes[1], title="rectified: baseline A→B to the right")
plt.show()

# %% [markdown]
# ## 9. Explore: the sky chart
#
# The catalogue (red crosses) projected through an adjustable posture and lens over the
# detected stars (green circles). Start from the tentative intrinsics and the nominal posture;
# turn the camera about its axis first (the whole sky turns), then tilt it, then change $f$ and
# watch stars near the edge move radially — the signature of a wrong focal length. The chart's
# title gives the median distance from each predicted star to the nearest detection: about
# 16 px for the starting guess, well under a pixel when posture and lens are right. *reset*
# goes back to the starting guess.

# %%
from labkit.widgets.sky_chart import sky_chart

bright_names = {i: stars.label(i) for i in np.flatnonzero(stars.vmag < 1.5)}
sky_chart(
    detections["A"].pixels[:200],
    dirs_a,
    stars.vmag,
    R0,
    tentative,
    image_size=(W, H),
    image=images["A"].image,
    names=bright_names,
    max_magnitude=3.5,
)

# %% [markdown]
# ## What you did
#
# From a simulated all-sky image you detected stars to a tenth of a pixel, identified them
# against the catalogue, and solved the camera's posture by Wahba's problem. With the lens
# parameters held at tentative values (the paper's situation) the error is tenths of a degree
# and grows toward the horizon; fitting the focal length and centre together with the rotation
# brings the star errors down to about 0.02° (the centroid noise) and the posture error to a
# few thousandths of a degree: the depth error at 100 km drops from tens of kilometres to about
# a kilometre per star, and to a few hundred metres for the posture itself.
#
# **Your progress.** The cell below checks every exercise of this lab and adds up the points of
# the public checks. Then save the notebook, run `labkit check 04_fisheye_star_posture.ipynb` in
# JupyterLab's terminal (it opens in the labs folder), and hand it in as your course asks.

# %%
labkit.check()

# %% tags=["instructor-only"]
# Instructor self-test: the master's solutions match the library on fresh random cases.
from labkit.exercises import get_lab

_rng = np.random.default_rng(0)
for _ex in get_lab("04").exercises:
    for _case in list(_ex.public_cases()) + list(_ex.hidden_cases(_rng)):
        _got = globals()[_ex.name](*_case.args, **dict(_case.kwargs))
        _out = _ex.judge(_got, _ex.reference(*_case.args, **dict(_case.kwargs)), _case)
        assert _out.passed, (_ex.name, _out.message)
print("master solutions agree with the reference on public and hidden cases")
