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
# # Lab 07 — Surround view from wide-angle cameras
#
# A driver in an armoured patrol, a truck or a small robot cannot see around the vehicle. A
# few wide-angle cameras on its body can — if their images are stitched into one picture of
# the whole perimeter. J. Javier Yebes, Pablo F. Alcantarilla, Luis M. Bergasa, Á. González
# and J. Almazán (University of Alcalá) describe such a system in *Surrounding View for
# Enhancing Safety on Vehicles*: every fisheye image is projected onto a **cylinder**,
# neighbouring cylinder images are **registered** by an affine map, the ring of maps is
# **closed** without drift, overlaps are **blended**, and the 360° strip is wrapped into a
# **circular view** around the vehicle — all of it folded into lookup tables computed once, so
# that each frame costs a few table look-ups. Their robot ran at 5 frames per second.
#
# You will build that chain, first on a virtual camera ring where every map has a known
# answer, then on four real fisheye frames of a car, and find out where it breaks.
#
# **Learning objectives.** After this lab you can
#
# - say why "undistorting" a fisheye to a pinhole image cannot give a panorama;
# - unroll a fisheye image onto a cylinder (the paper's Eqs. 1–4, with `atan2`), level a
#   pitched camera first, and build the remap tables;
# - register two cylinder images by an affine map, by least squares and robustly (RANSAC);
# - close a ring of cameras without vertical drift by adjusting all maps at once;
# - feather the overlaps (Eq. 6), wrap the strip into a circular view (Eqs. 7–8), and compose
#   the whole chain into one lookup table per camera — and time it;
# - explain the seams that remain: parallax and pitch.
#
# **Prerequisites.** Lab 04 (fisheye models: $r = f\theta$), lab 01 (least squares), lab 02
# (homographies and a plane's pose). NumPy: broadcasting, `np.meshgrid`, boolean masks.
#
# You will write eight functions (check each with `labkit.check("name")`, ask for hints with
# `labkit.hint("name")`): `cylinder_to_fisheye`, `equidistant_cylinder_map`,
# `fit_affine_lstsq`, `ransac_affine_samples`, `ring_residuals`, `feather_blend`, `polar_map`,
# `compose_maps`. Write them with NumPy: OpenCV's `cv2.fisheye`, `cv2.estimateAffine2D`,
# `cv2.warpPolar`, `cv2.remap` and labkit's own versions are shortcuts that earn no points. A
# cell that needs an exercise you have not finished says so in one line and is skipped.
#
# Conventions: pixel (0, 0) is the centre of the top-left pixel; camera x right, y down,
# z forward; points are rows of `(N, 2)` / `(N, 3)` arrays; angles in radians unless a name
# says `_deg`.

# %%
# %matplotlib inline
import time

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import NullFormatter

import labkit
from labkit.calib import affine
from labkit.calib import ring as rings
from labkit.exercises.lab07 import scene
from labkit.imaging import blend, cylinder, lut, surround
from labkit.plots.style import LABKIT_RC, label_image_axes, legend_not_needed
from labkit.synthetic import surround as virtual

plt.rcParams.update(LABKIT_RC)  # every text at 10 pt or more

# %% [markdown]
# ## 1. Why undistorting to a pinhole fails at wide angles
#
# The four real cameras of this lab (a small car, data set `surround_view_4fisheye`, by Zhao
# Liang, MIT licence) see about 190° each. Their lens model is OpenCV's fisheye model
# (Kannala–Brandt): a ray at angle $\theta$ from the optical axis lands at radius
# $r \approx f\theta$ (with a small polynomial correction). A pinhole camera puts the same ray
# at $r = f\tan\theta$, which grows without bound as $\theta \to 90°$: a pinhole image can
# never show what the fisheye shows, and the wider you make it, the more of its width goes to
# the outermost few degrees.

# %%
cams = scene.load_surround_frames()
front = cams[0]
fig, axes = plt.subplots(1, 3, figsize=(10, 2.9), layout="constrained")
axes[0].imshow(front.image)
label_image_axes(axes[0], "as captured (about 190°)")
for ax, fov in zip(axes[1:], (100, 160), strict=True):
    f_pin = 250.0 / np.tan(np.radians(fov / 2))  # a 500 px wide virtual pinhole view
    m = cylinder.pinhole_map(
        front.camera, (500, 330), f_pin, R_cam_level=front.R_cam_level, image_size=front.image_size
    )
    ax.imshow(lut.remap(front.image, m))
    label_image_axes(ax, f"pinhole, {fov}° wide", ylabel=None)
fig.suptitle("the front camera, undistorted to a pinhole view")
plt.show()

theta_deg = np.linspace(0.0, 100.0, 401)
th = np.radians(theta_deg)
ok = theta_deg < 84
fig, ax = plt.subplots(figsize=(6.5, 3.6))
ax.plot(theta_deg[ok], front.camera.fx * np.tan(th[ok]), label="pinhole, r = f tan(θ)")
ax.plot(theta_deg, front.camera.fx * th, "--", label="equidistant fisheye, r = f θ")
ax.plot(
    theta_deg,
    front.camera.fx * front.camera.r_from_theta(th),
    label="front camera (Kannala–Brandt)",
)
ax.set_ylim(0, 1500)
ax.set_xlabel("angle from the optical axis θ (deg)")
ax.set_ylabel("image radius r (px)")
ax.set_title("where a ray lands: pinhole against fisheye")
ax.legend()
plt.show()
share = (np.tan(np.radians(80)) - np.tan(np.radians(70))) / np.tan(np.radians(80))
print(f"a 160 deg pinhole view spends {100 * share:.0f} % of each half-width on its outer 10 deg")

# %% [markdown]
# The 160° view is mostly stretched floor and sky at the edges, and 180° is impossible. The
# paper's way out keeps the horizontal angle linear and drops the pinhole only horizontally:
# a **cylinder**.
#
# <details><summary>Self-check: at what angle does a pinhole image of focal length f = 300 px
# reach 1500 px from its centre, and the fisheye?</summary>
#
# Pinhole: $\tan\theta = 5$, $\theta = 78.7°$. Fisheye: $\theta = 1500/300 = 5$ rad, far
# beyond 180°: a 190° fisheye needs only $r = 300 \cdot 1.66 = 497$ px.
# </details>
#
# ## 2. The cylinder
#
# Stand a cylinder of radius $f$ (pixels) around the camera, its axis vertical, and unroll it.
# A cylinder pixel $(x_q, y_q)$ (relative to the unrolled image's centre) is the ray at
# azimuth $\alpha = x_q/f$ and height $y_q$: $d = (\sin\alpha,\ y_q/f,\ \cos\alpha)$. Turning
# the camera about the vertical only shifts this image by $f\,\Delta\psi$, so stitching
# becomes a matter of shifts — exactly for cameras that turn about one axis, approximately
# otherwise. For the equidistant fisheye $r = f\theta$ (the same $f$), Yebes et al. write
# the fisheye pixel of a cylinder pixel as
#
# $$x_f = f\lambda\sin(x_q/f)\ (1),\qquad y_f = \lambda\,y_q\ (2),\qquad
# \lambda = \frac{\theta}{\rho},\quad \theta = \tan^{-1}\frac{\rho}{\cos(x_q/f)}\ (3),\qquad
# \rho = \sqrt{(y_q/f)^2 + \sin^2(x_q/f)}\ (4)$$
#
# where $\rho$ is the ray's distance from the optical axis and $\theta$ its angle to it.
# **Eq. 3 is loose**: $\tan^{-1}$ of a quotient cannot tell $\cos(x_q/f) < 0$ (a ray more
# than 90° from the axis, which a 190° lens does see) from a ray in front, so it returns
# $\theta - \pi$ there. Use $\theta = \operatorname{atan2}(\rho, \cos(x_q/f))$.
#
# **Exercise 1.** Write `cylinder_to_fisheye(q_cyl, f, cx, cy)`: `(N, 2)` cylinder
# coordinates (pixels, relative to the cylinder image's centre) to `(N, 2)` fisheye pixels
# $(c_x + x_f, c_y + y_f)$. On the optical axis $\rho = 0$ and $\lambda = \theta/\rho$ has
# the limit 1: divide only where $\rho > 0$ (dividing by 0 makes NumPy warn).


# %%
def cylinder_to_fisheye(q_cyl, f, cx, cy):
    """(N, 2) cylinder coordinates -> (N, 2) equidistant fisheye pixels (Eqs. 1-4, atan2)."""
    ### BEGIN SOLUTION
    q = np.asarray(q_cyl, dtype=float)
    a = q[:, 0] / f
    rho = np.sqrt((q[:, 1] / f) ** 2 + np.sin(a) ** 2)
    theta = np.arctan2(rho, np.cos(a))
    lam = np.where(rho > 0, theta / np.where(rho > 0, rho, 1.0), 1.0)
    return np.column_stack([cx + f * lam * np.sin(a), cy + lam * q[:, 1]])
    ### END SOLUTION


# %%
labkit.check("cylinder_to_fisheye")

# %% [markdown]
# The printed Eq. 3 against `atan2`, along the horizon of a 190° equidistant camera
# ($f = 150$ px): beyond ±90° the printed form folds back to the other side of the image.
# (It agrees with `Equidistant.project` and with `cv2.fisheye.projectPoints` with zero
# distortion to $10^{-9}$ px up to 90°; labkit's own test suite checks both.)

# %%
az = np.linspace(-170.0, 170.0, 341)
horizon = np.column_stack([150.0 * np.radians(az), np.zeros_like(az)])
fig, ax = plt.subplots(figsize=(6.5, 3.6))
ax.plot(az, cylinder.fisheye_from_cylinder(horizon, 150.0)[:, 0], label="atan2 (right)")
ax.plot(
    az,
    cylinder.fisheye_from_cylinder_as_printed(horizon, 150.0)[:, 0],
    "--",
    label="Eq. 3 as printed",
)
ax.axvspan(-170, -90, color="0.9")
ax.axvspan(90, 170, color="0.9")
ax.set_xlabel("azimuth of the ray (deg)")
ax.set_ylabel("fisheye image x (px from the centre)")
ax.set_title("beyond 90 deg (grey) the printed Eq. 3 folds back")
ax.legend()
plt.show()
if labkit.ready("cylinder_to_fisheye"):
    mine = cylinder_to_fisheye(horizon, 150.0, 0.0, 0.0)
    gap = np.abs(mine - cylinder.fisheye_from_cylinder(horizon, 150.0)).max()
    print(f"your function along the whole horizon: largest difference {gap:.1e} px")

# %% [markdown]
# A **pitched camera** needs one more step. The real cameras look down at the floor (10–50°);
# their own "vertical" is tilted, so their unrolled images would bend the horizon into a
# wave. The level frame has its y axis along gravity and its z axis horizontal under the
# optical axis; the **levelling rotation** $R_{cam\,level}$ turns a level-frame ray into the
# camera: $v_{cam} = R_{cam\,level}\,d$. Then any lens model projects $v_{cam}$ — this is
# how `labkit.imaging.cylinder.cylinder_map` handles every labkit camera model (for a pinhole
# camera it gives `cv2.PyRotationWarper("cylindrical", f).buildMaps` to $10^{-4}$ px).
#
# **Exercise 2.** Write `equidistant_cylinder_map(width, height, f, cx, cy, R_cam_level)`:
# the remap tables `(map_x, map_y)`, each `(height, width)`, of a `width × height` cylinder
# image of radius $f$ for an equidistant camera ($r = f\theta$) with principal point
# $(c_x, c_y)$: pixel (row $i$, column $j$) has $x_q = j - (\text{width} - 1)/2$,
# $y_q = i - (\text{height} - 1)/2$; rotate its ray into the camera, $v = R_{cam\,level}\,d$,
# then project it equidistantly: $\theta = \operatorname{atan2}(\sqrt{v_x^2 + v_y^2}, v_z)$
# (the angle from the optical axis), $\varphi = \operatorname{atan2}(v_y, v_x)$,
# $(\text{map}_x, \text{map}_y) = (c_x + f\theta\cos\varphi,\ c_y + f\theta\sin\varphi)$.


# %%
def equidistant_cylinder_map(width, height, f, cx, cy, R_cam_level):
    """Remap tables (map_x, map_y), each (height, width): cylinder image -> fisheye pixels."""
    ### BEGIN SOLUTION
    R = np.asarray(R_cam_level, dtype=float)
    jj, ii = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    a = (jj - (width - 1) / 2) / f
    d = np.stack([np.sin(a), (ii - (height - 1) / 2) / f, np.cos(a)], axis=-1)
    v = d @ R.T
    theta = np.arctan2(np.hypot(v[..., 0], v[..., 1]), v[..., 2])
    phi = np.arctan2(v[..., 1], v[..., 0])
    return cx + f * theta * np.cos(phi), cy + f * theta * np.sin(phi)
    ### END SOLUTION


# %%
labkit.check("equidistant_cylinder_map")

# %% [markdown]
# The virtual ring of this lab: four equidistant 190° cameras, 480×320, on a common centre,
# looking at a tiled floor, brick walls 6 m away and a checkerboard in the middle of each
# overlap, 3 m away. Your tables unroll camera 0 (with `cv2.remap`, which only looks up).

# %%
import cv2

rig = scene.make_lab_rig()
lab_scene = scene.make_lab_scene(rig)
images = virtual.render_surround(rig, lab_scene, supersample=2)
f = 150.0
if labkit.ready("equidistant_cylinder_map"):
    cam0 = rig.cameras[0]
    mx, my = equidistant_cylinder_map(941, 330, f, cam0.cx, cam0.cy, np.eye(3))
    unrolled = cv2.remap(images[0], mx.astype(np.float32), my.astype(np.float32), cv2.INTER_LINEAR)
    fig, axes = plt.subplots(1, 2, figsize=(10, 2.8), width_ratios=[1.5, 3])
    axes[0].imshow(images[0])
    label_image_axes(axes[0], "virtual camera 0 (fisheye)")
    axes[1].imshow(unrolled)
    label_image_axes(axes[1], "your cylinder image: ±180 deg, walls upright")
    plt.show()

# %% [markdown]
# **Levelling the real cameras.** The data set comes with a ground homography for each
# camera (the upstream project's bird's-eye calibration): it maps the undistorted image onto
# the floor. Lab 02's plane-pose decomposition of a homography gives the floor's orientation
# in the camera, hence gravity ($-$ the floor's normal, pointing down), hence
# $R_{cam\,level}$ (`cylinder.levelling_rotation_from_down`). The same decomposition gives
# each camera's height above the floor, in the bird's-eye view's pixels (the homography's
# unit, not metres):

# %%
height_head = "height (bird's-eye px)"
print(f"{'camera':>7} {'pitch (deg)':>11} {'roll (deg)':>10} {height_head:>22}")
for c in cams:
    print(f"{c.name:>7} {c.pitch_deg:11.1f} {c.roll_deg:10.1f} {c.height:22.0f}")
fig, axes = plt.subplots(1, 2, figsize=(10, 2.7), layout="constrained")
right = cams[1]
for ax, R, what in ((axes[0], np.eye(3), "not levelled"), (axes[1], right.R_cam_level, "levelled")):
    m = cylinder.cylinder_map(
        right.camera,
        (900, 330),
        150.0,
        R_cam_level=R,
        centre=(449.5, 120),
        image_size=right.image_size,
    )
    ax.imshow(lut.remap(right.image, m))
    label_image_axes(ax, what)
fig.suptitle(f"the right camera (pitched {right.pitch_deg:.0f}°) on the cylinder")
plt.show()

# %% [markdown]
# Levelled, the lamp posts and tree trunks stand upright and the horizon is straight.
#
# <details><summary>Self-check: a camera turns by 90° about the vertical. How does its
# cylinder image (radius f = 150 px) change? And if it is pitched by 30° instead?</summary>
#
# A turn is a horizontal shift by $f\cdot\pi/2 = 235.6$ px. A pitch is no shift at all: the
# unrolled image bends (the horizon becomes a sinusoid), unless the levelling rotation
# removes the pitch first.
# </details>
#
# ## 3. Robust registration
#
# Neighbouring cylinder images must be placed relative to each other. The paper picks 12
# corresponding points on a planar object in the overlap (3 are enough) and fits a
# 6-parameter **affine** map $x_2 = A x_1$ (Eq. 5). It calls it a "planar perspective motion
# model", which is the name of a *homography* (8 parameters) — but it fits, and writes, an
# affine. Between cylinder images of cameras that only turn, neither is needed: the map is a
# pure shift. Here the correspondences are the boards' inner corners, seen by both cameras.

# %%
matches = scene.cylinder_matches(rig, lab_scene, f)
p0, q0 = matches[0]  # camera 0's and camera 1's cylinder coordinates of the same corners
print(
    f"{len(p0)} corners in the overlap of cameras 0 and 1; "
    f"one pair: {p0[0].round(2)} <-> {q0[0].round(2)}"
)

# %% [markdown]
# **Exercise 3.** Write `fit_affine_lstsq(src, dst)`: the `(2, 3)` matrix $A$ with
# $dst \approx A\,[src; 1]$ in the least-squares sense, for `(N, 2)` correspondences, $N \ge 3$.


# %%
def fit_affine_lstsq(src, dst):
    """(N, 2), (N, 2) -> (2, 3) affine A minimising sum ||dst - A [src, 1]||^2."""
    ### BEGIN SOLUTION
    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    X = np.column_stack([s, np.ones(len(s))])
    sol, *_ = np.linalg.lstsq(X, d, rcond=None)
    return sol.T
    ### END SOLUTION


# %%
labkit.check("fit_affine_lstsq")

# %% [markdown]
# Fitted from camera 1 to camera 0, the map of a pure turn is the shift
# $f\cdot 90° = 235.62$ px, to rounding:

# %%
if labkit.ready("fit_affine_lstsq"):
    print(np.round(fit_affine_lstsq(q0, p0), 9) + 0.0)

# %% [markdown]
# Real matches include wrong ones. **RANSAC** (Fischler and Bolles) fits the map exactly to
# minimal samples of 3 correspondences, counts how many others agree within a threshold (the
# *consensus set*), keeps the sample with the largest set, and refits by least squares on it.
# To grade it deterministically, you are given the candidate samples.
#
# **Exercise 4.** Write `ransac_affine_samples(src, dst, samples, threshold)`: for each row
# of the `(K, 3)` integer array `samples` (skip those whose three source points are
# collinear), fit $A$ exactly; its inliers are the correspondences with
# $\|dst - A\,src\| \le$ `threshold`. Keep the sample with the most inliers (on a tie, the
# first), refit $A$ by least squares on its inliers and return `(A, inliers)` (a bool mask).


# %%
def ransac_affine_samples(src, dst, samples, threshold):
    """RANSAC over the given minimal samples -> (refitted (2, 3) A, (N,) bool inliers)."""
    ### BEGIN SOLUTION
    s, d = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    best, best_mask = -1, None
    for idx in np.asarray(samples):
        X = np.column_stack([s[idx], np.ones(3)])
        if abs(np.linalg.det(X)) < 1e-9 * max(1.0, np.abs(X).max() ** 2):
            continue
        A = np.linalg.solve(X, d[idx]).T
        mask = np.linalg.norm(d - (s @ A[:, :2].T + A[:, 2]), axis=1) <= threshold
        if mask.sum() > best:
            best, best_mask = int(mask.sum()), mask
    return fit_affine_lstsq(s[best_mask], d[best_mask]), best_mask
    ### END SOLUTION


# %%
labkit.check("ransac_affine_samples")

# %% [markdown]
# Eight wrong matches per overlap and 0.3 px of noise: your RANSAC against the library's
# (`affine.ransac_affine`) and OpenCV's `cv2.estimateAffine2D` (which refines on its
# consensus set by Levenberg–Marquardt; labkit's test suite checks they agree to $10^{-5}$).

# %%
noisy = scene.cylinder_matches(rig, lab_scene, f, noise_px=0.3, outliers=8, rng=7)
pn, qn = noisy[0]
samples = affine.minimal_samples(len(pn), 200, np.random.default_rng(0))
lib = affine.ransac_affine(qn, pn, threshold=2.0, samples=samples)
A_cv, mask_cv = cv2.estimateAffine2D(qn, pn, ransacReprojThreshold=2.0)
cv_set = mask_cv.ravel() > 0
on_cv_set = affine.fit_affine(qn[cv_set], pn[cv_set]).A
print(f"library: {lib.n_inliers} of {len(pn)} inliers, rms {lib.rms:.3f} px")
print(
    f"OpenCV : {int(cv_set.sum())} inliers (its own random samples; "
    f"{int(np.sum(cv_set != lib.inliers))} differ from the library's); least squares on "
    f"OpenCV's set gives its refined map to {np.abs(A_cv - on_cv_set).max():.1e}"
)
if labkit.ready("ransac_affine_samples"):
    A_mine, inl = ransac_affine_samples(qn, pn, samples, 2.0)
    print(
        f"yours  : {int(inl.sum())} inliers, |A - A_library| <= {np.abs(A_mine - lib.A).max():.1e}"
    )

# %% [markdown]
# <details><summary>Self-check: why does RANSAC fit only 3 correspondences at a time, when
# 12 give a better least-squares fit?</summary>
#
# The chance that a sample holds no wrong match falls like $w^k$ with the sample size $k$
# (w: the inlier ratio): with 3 points and 70 % inliers it is 34 %, with 12 it is 1.4 %. The
# least-squares refit on the consensus set uses all the good points anyway.
# </details>
#
# ## 4. Closing the ring
#
# Chain the pairwise maps around the ring: camera 0 defines the strip, $A_0 = I$, and
# $A_{k+1} = A_k \circ G_k$ with $G_k$ fitted from camera $k+1$ to camera $k$. After a full
# turn camera 0 comes back: it should land exactly one period $W$ further, at the same
# height. Small errors of each $G_k$ add up instead — the paper observes a vertical **drift**.
# A 2° error in every camera's levelling (a pitch the calibration got wrong) makes each pair
# look fine and the loop fail:

# %%
tilted = scene.cylinder_matches(rig, lab_scene, f, pitch_error_deg=2.0, noise_px=0.2, rng=3)
pairwise = [affine.fit_affine(q, p) for p, q in tilted]
chained, closing = rings.chain_affines([g.A for g in pairwise])
W_chain, drift = rings.ring_drift(closing, at=tilted[-1][1].mean(axis=0))
print("pairwise rms (px):", np.round([g.rms for g in pairwise], 3))
print(
    f"after a full turn: period {W_chain:.1f} px (2 pi f = {2 * np.pi * f:.1f}), "
    f"drift {drift:+.1f} px"
)

# %% [markdown]
# The paper's cure, which it calls a "global bundle adjustment", re-fits all maps together by
# Levenberg–Marquardt with the constraint that the drift is zero. No camera and no 3-D point
# is estimated: it is a **ring alignment** (loop closure) of the affine maps. Build the
# constraint into the unknowns: $A_1, \dots, A_{n-1}$ (six numbers each, row by row) and the
# period $W$, with camera 0 coming back as $A_n = [[1, 0, W], [0, 1, 0]]$ — one turn to the
# right, no vertical offset. For each overlap $k$ with correspondences $p$ (camera $k$) and
# $q$ (camera $k+1$), the residual is where camera $k+1$ puts the point minus where camera
# $k$ does: $e = A_{k+1}(q) - A_k(p)$.
#
# **Exercise 5.** Write `ring_residuals(params, matches)`: `params` holds $A_1 \dots
# A_{n-1}$ then $W$ ($6(n-1)+1$ numbers), `matches` the $n$ pairs `(p, q)`; return the
# residuals of all pairs, in order, stacked into one `(sum N_k, 2)` array.


# %%
def ring_residuals(params, matches):
    """Zero-drift ring residuals A_{k+1}(q) - A_k(p) of every overlap, (sum N_k, 2)."""
    ### BEGIN SOLUTION
    x = np.asarray(params, dtype=float)
    n = len(matches)
    A = [np.eye(2, 3)] + [x[6 * k : 6 * k + 6].reshape(2, 3) for k in range(n - 1)]
    A.append(np.array([[1.0, 0.0, x[-1]], [0.0, 1.0, 0.0]]))
    out = []
    for k, (p, q) in enumerate(matches):
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        out.append((q @ A[k + 1][:, :2].T + A[k + 1][:, 2]) - (p @ A[k][:, :2].T + A[k][:, 2]))
    return np.vstack(out)
    ### END SOLUTION


# %%
labkit.check("ring_residuals")

# %% [markdown]
# The residuals are linear in the unknowns; labkit's shared estimator engine
# (`labkit.calib.bundle.solve_bundle`, Levenberg–Marquardt, the same that calibrates Zhang's
# method in lab 02) minimises their squares in `rings.align_ring`. The chain put the whole
# misfit of the loop on its last seam; the adjustment spreads it over all of them and the
# drift is gone. On the exact pure-turn matches it returns shifts of $k\,f\cdot 90°$ and a
# drift below $10^{-9}$ px.

# %%
adjusted = rings.align_ring(tilted)
x_chain = rings.ring_params(chained, W_chain)
e_chain = rings.ring_residuals(x_chain, tilted)
ends = np.cumsum([len(p) for p, _ in tilted])[:-1]  # where each pair's residuals end
rms_chain = [np.sqrt((e**2).sum(axis=1).mean()) for e in np.split(e_chain, ends)]
fig, ax = plt.subplots(figsize=(6.5, 3.4))
k = np.arange(rig.n)
bars_chain = ax.bar(k - 0.2, rms_chain, 0.4, label=f"chained (drift {drift:+.1f} px)")
bars_ring = ax.bar(k + 0.2, adjusted.per_pair_rms, 0.4, label="ring alignment (drift 0)")
for bars in (bars_chain, bars_ring):  # the values on the bars: the small ones are unreadable
    ax.bar_label(bars, [f"{v:.2f}" if v < 10 else f"{v:.1f}" for v in bars.datavalues], padding=2)
ax.set_ylim(0, 1.15 * max(max(rms_chain), max(adjusted.per_pair_rms)))
ax.set_xticks(k, [f"{i}-{(i + 1) % rig.n}" for i in k])
ax.set_xlabel("overlap (cameras)")
ax.set_ylabel("seam error on the boards, RMS (px)")
ax.set_title("2 deg pitch error: chaining versus ring alignment")
ax.legend()
plt.show()
exact = rings.align_ring(matches)
print(
    "pure turn:",
    [round(float(A[0, 2]), 6) for A in exact.affines],
    f"drift {exact.drift[1]:.1e} px",
)
if labkit.ready("ring_residuals"):
    gap = np.abs(ring_residuals(adjusted.params, tilted) - np.vstack(adjusted.residuals)).max()
    print(f"your residuals at the adjusted maps match the library's to {gap:.1e} px")

# %% [markdown]
# <details><summary>Self-check: why is $W$ an unknown rather than $2\pi f$?</summary>
#
# $2\pi f$ is one turn only for cameras that turn about one common centre. Cameras spread
# over a vehicle see a point at the calibration distance from different places, so
# neighbouring images are shifted by more than $f\,\Delta\psi$ (parallax), and the turn
# "measured" through the overlaps is longer. Only its vertical part must close.
# </details>
#
# ## 5. Blending
#
# Each camera sets its own exposure. With gains 1.0, 0.75, 1.15 and 0.9 the strip built from
# the adjusted maps shows steps at the seams (top); **feathering** mixes the two images
# across each overlap with weights that ramp linearly (bottom).

# %%
gains = [1.0, 0.75, 1.15, 0.9]
images_gain = virtual.render_surround(rig, lab_scene, supersample=1, gains=gains)
geom = surround.strip_geometry(f, exact.period, elevation_deg=(35.0, -45.0))
strip_view = surround.build_strip_view(
    rig.cameras,
    rig.level_rotations(),
    exact.affines,
    geom,
    image_sizes=[rig.image_size] * rig.n,
    max_theta_deg=rig.max_theta_deg,
)
hard_w = blend.feather_weights(
    np.stack([m.valid for m in strip_view.luts]), wrap=True, feather=False
)
hard_view = surround.SurroundView(strip_view.luts, hard_w)
fig, axes = plt.subplots(2, 1, figsize=(10, 4.2))
for ax, view, what in ((axes[0], hard_view, "hard seams"), (axes[1], strip_view, "feathered")):
    ax.imshow(view.render(images_gain), extent=(-180, 180, geom.height, 0), aspect="auto")
    label_image_axes(
        ax, f"360 deg strip, four gains, {what}", xlabel="azimuth (deg)", ylabel="row (px)"
    )
plt.tight_layout()
plt.show()

# %% [markdown]
# Eq. 6 blends two images $I_1, I_2$ on each row's overlap of length $l$:
# $I_w = \frac{d_i}{l} I_1 + \left(1 - \frac{d_i}{l}\right) I_2$, with $d_i$ the distance from
# the overlap's start. It is seamless **only with the right order**: at the start ($d_i = 0$)
# the output is $I_2$, so $I_2$ must be the image that continues to the *left* of the overlap.
# Read with pixel centres, a run of $n$ pixels $[s, e]$ is $l = n$ long and
# $d_i = x_i - s + \tfrac12$, which makes the weights symmetric.
#
# **Exercise 6.** Write `feather_blend(left, right, left_valid, right_valid)`: two images of
# the same frame (`(H, W)` or `(H, W, 3)`, float), with boolean masks of where each has
# content; `left` continues to the left of the overlap. Return the blend: in each row's
# overlap run $[s, e]$, $w\,\text{right} + (1-w)\,\text{left}$ with
# $w = (x - s + \tfrac12)/n$; elsewhere the image that has content; 0 where neither.


# %%
def feather_blend(left, right, left_valid, right_valid):
    """Row-wise feathering (Eq. 6) of two images of one frame."""
    ### BEGIN SOLUTION
    L, R = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    lv, rv = np.asarray(left_valid, bool), np.asarray(right_valid, bool)
    w = np.where(rv & ~lv, 1.0, 0.0)
    both = lv & rv
    for r in range(both.shape[0]):
        cols = np.flatnonzero(both[r])
        if cols.size:
            s, e = cols[0], cols[-1]
            w[r, s : e + 1] = (np.arange(s, e + 1) - s + 0.5) / (e - s + 1)
    if L.ndim == 3:
        w, lv, rv = w[..., None], lv[..., None], rv[..., None]
    return w * np.where(rv, R, 0.0) + (1 - w) * np.where(lv, L, 0.0)
    ### END SOLUTION


# %%
labkit.check("feather_blend")

# %% [markdown]
# Cameras 0 and 1 of the strip above, around their seam: your blend, and Eq. 6 with the
# images the other way round. The step a blend leaves (largest stitching gradient, median
# over rows; `blend.seam_step`) tells them apart.

# %%
layers = strip_view.layers(images_gain)
valid = [m.valid for m in strip_view.luts]
# the overlap of cameras 0 (0 deg) and 1 (90 deg) runs from azimuth -5 to 95 deg
cols = slice(
    int(geom.column_of_X(np.radians(-20.0) * f)), int(geom.column_of_X(np.radians(110.0) * f))
)
L0, L1 = layers[0][:, cols], layers[1][:, cols]
v0, v1 = valid[0][:, cols], valid[1][:, cols]
if labkit.ready("feather_blend"):
    mine = feather_blend(L0, L1, v0, v1)
    swapped = blend.feather_blend(L1, L0, v1, v0)
    fig, axes = plt.subplots(1, 2, figsize=(10, 2.8), layout="constrained")
    for ax, img, what in ((axes[0], mine, "your blend"), (axes[1], swapped, "images swapped")):
        ax.imshow(np.clip(img, 0, 255).astype(np.uint8))
        label_image_axes(ax, what)
    fig.suptitle("the seam of cameras 0 and 1, azimuth -20° to 110°")
    plt.show()
    ramp = feather_blend(np.zeros(v0.shape), np.ones(v0.shape), v0, v1)  # the right weight
    both = v0 & v1
    print(
        f"seam step, hard seam       : {blend.seam_step(L0, L1, hard_w[1][:, cols], both):5.1f}"
        " grey levels / px"
    )
    print(
        f"seam step, your feathering : {blend.seam_step(L0, L1, ramp, both):5.1f} grey levels / px"
    )

# %% [markdown]
# Feathering hides exposure steps. It cannot hide misregistration: a feature that the two
# cameras put in different places appears twice, faintly ("ghosting").
#
# <details><summary>Self-check: what does Eq. 6 give, with the images in the wrong order, at
# the two ends of an overlap between a grey-100 and a grey-160 image?</summary>
#
# At the start the output is the right image (160) right after the left one (100); at the
# end it is the left image (100) just before the right one (160): two 60-grey steps instead
# of a ramp.
# </details>
#
# ## 6. The circular view
#
# A strip 360° wide is too wide for a vehicle's screen. The paper wraps it around the vehicle:
# an output pixel at $(x, y)$ from the view's centre has $r = \sqrt{x^2 + y^2}$ (Eq. 7) and
# $\theta = \operatorname{atan}(y/x)$ (Eq. 8) — **loose again**: $\operatorname{atan}(y/x)$
# is the same for $(x, y)$ and $(-x, -y)$; use `atan2`. The angle picks the strip's column,
# the radius its row: the strip's top row (sky) on the outer circle $r_{out}$, its bottom
# row (the ground next to the vehicle) on the inner circle $r_{in}$. The strip's last column
# repeats its first, so one turn is $W - 1$ column steps.
#
# **Exercise 7.** Write `polar_map(strip_width, strip_height, size, r_inner, r_outer)`: the
# tables `(map_x, map_y)` (each `(size, size)`) of the circular view: pixel (row $i$, column
# $j$) is at $x = j - (S-1)/2$, $y = i - (S-1)/2$; with $\theta$ in $[0, 2\pi)$,
# `column` $= \theta/(2\pi)\,(W-1)$ and `row` $= (r_{out} - r)/(r_{out} - r_{in})\,(H-1)$;
# $-1$ in both tables outside the ring $r_{in} \le r \le r_{out}$.


# %%
def polar_map(strip_width, strip_height, size, r_inner, r_outer):
    """Circular-view remap tables (map_x, map_y), each (size, size); -1 outside the ring."""
    ### BEGIN SOLUTION
    y, x = np.mgrid[0:size, 0:size].astype(float) - (size - 1) / 2
    r = np.hypot(x, y)
    theta = np.mod(np.arctan2(y, x), 2 * np.pi)
    u = theta / (2 * np.pi) * (strip_width - 1)
    v = (r_outer - r) / (r_outer - r_inner) * (strip_height - 1)
    inside = (r >= r_inner) & (r <= r_outer)
    return np.where(inside, u, -1.0), np.where(inside, v, -1.0)
    ### END SOLUTION


# %%
labkit.check("polar_map")

# %% [markdown]
# Your tables wrap the feathered strip (an angle of 0 points right, so camera 0, at the
# strip's middle column, looks left); the library's circular view turns it to look up. With
# bilinear interpolation your table is `cv2.warpPolar(..., WARP_INVERSE_MAP)` of the
# transposed strip (labkit's test suite checks this, to OpenCV's 1/32-pixel rounding).

# %%
feathered = strip_view.render(images_gain)
if labkit.ready("polar_map"):
    mx, my = polar_map(geom.width, geom.height, 420, 50.0, 209.5)
    mine = lut.remap(feathered, lut.Lut(np.where(mx < 0, np.nan, mx), np.where(my < 0, np.nan, my)))
    circ_view = surround.build_circular_view(
        rig.cameras,
        rig.level_rotations(),
        exact.affines,
        geom,
        size=(420, 420),
        r_inner=50.0,
        image_sizes=[rig.image_size] * rig.n,
        max_theta_deg=rig.max_theta_deg,
        strip_weights=strip_view.weights,
    )
    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    axes[0].imshow(mine)
    label_image_axes(axes[0], "your polar map of the strip", ticks=False)
    axes[1].imshow(circ_view.render(images_gain))
    label_image_axes(axes[1], "library: camera 0 up, straight from the fisheyes", ticks=False)
    plt.show()

# %% [markdown]
# ## 7. Lookup tables and their speed
#
# Every step so far is a table "this output pixel comes from that input pixel": fisheye →
# cylinder, cylinder → strip (the affine), strip → circular view. Offline they fold into one
# table per camera, so that online a frame costs one remap per camera and a weighted sum. To
# compose two tables, look the inner table up at the outer table's (fractional) positions,
# interpolating it bilinearly. (What that buys is timed on the real frames, in section 9.)
#
# **Exercise 8.** Write `compose_maps(outer_x, outer_y, inner_x, inner_y)`: the outer tables
# give positions in the inner tables' raster (`(h, w)`); return `(map_x, map_y)` of the
# outer's shape with the inner tables interpolated bilinearly there, and $-1$ in both where
# the position lies outside $0 \le x \le w-1$, $0 \le y \le h-1$ (outer entries of $-1$
# included).


# %%
def compose_maps(outer_x, outer_y, inner_x, inner_y):
    """Bilinear composition of two lookup tables: inner(outer(p)); -1 where outside."""
    ### BEGIN SOLUTION
    ox, oy = np.asarray(outer_x, dtype=float), np.asarray(outer_y, dtype=float)
    ix, iy = np.asarray(inner_x, dtype=float), np.asarray(inner_y, dtype=float)
    h, w = ix.shape
    ok = (ox >= 0) & (ox <= w - 1) & (oy >= 0) & (oy <= h - 1)
    x, y = np.where(ok, ox, 0.0), np.where(ok, oy, 0.0)
    x0 = np.minimum(np.floor(x).astype(int), w - 1)
    y0 = np.minimum(np.floor(y).astype(int), h - 1)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    a, b = x - x0, y - y0

    def sample(m):
        return (
            (1 - a) * (1 - b) * m[y0, x0]
            + a * (1 - b) * m[y0, x1]
            + (1 - a) * b * m[y1, x0]
            + a * b * m[y1, x1]
        )

    return np.where(ok, sample(ix), -1.0), np.where(ok, sample(iy), -1.0)
    ### END SOLUTION


# %%
labkit.check("compose_maps")

# %% [markdown]
# Composing the circular view's table with camera 1's strip table gives camera 1's table
# straight from its fisheye image. The library composes the chain analytically instead (ray
# by ray, no intermediate raster); the two agree to about a thousandth of a pixel.

# %%
if labkit.ready("compose_maps", "polar_map"):
    px_, py_ = polar_map(geom.width, geom.height, 420, 50.0, 209.5)
    inner = strip_view.luts[1]
    ok = inner.valid
    cx_, cy_ = compose_maps(
        px_, py_, np.where(ok, inner.map_x, 0.0), np.where(ok, inner.map_y, 0.0)
    )
    seen, _ = compose_maps(px_, py_, ok.astype(float), ok.astype(float))  # 1 where all valid
    analytic = surround.build_circular_view(
        rig.cameras,
        rig.level_rotations(),
        exact.affines,
        geom,
        size=(420, 420),
        r_inner=50.0,
        theta0_deg=0.0,
        image_sizes=[rig.image_size] * rig.n,
        max_theta_deg=rig.max_theta_deg,
        strip_weights=strip_view.weights,
    ).luts[1]
    both = (seen > 1 - 1e-9) & analytic.valid
    print(
        "camera 1: composed vs analytic, 99th percentile "
        f"{np.percentile(np.abs(cx_ - analytic.map_x)[both], 99):.3f} px"
    )

# %% [markdown]
# ## 8. When the affine model breaks
#
# **Parallax.** Cameras that do not share a centre see a point at distance $D$ from
# different places. A registration on boards at distance $D_{cal}$ aligns that distance only:
# points nearer or farther are misplaced by about $f\,b\,|1/D - 1/D_{cal}|$ (b: the cameras'
# separation). The virtual ring again, boards at 3 m, cameras on rings of three radii; the
# seam error measured on the walls as they move:

# %%
from labkit.widgets.surround_view import seam_errors

walls = [1.5, 2.0, 3.0, 4.5, 6.0, 10.0, 20.0]
fig, ax = plt.subplots(figsize=(6.5, 3.6))
for radius in (0.2, 0.4, 0.8):
    err = [seam_errors(radius=radius, wall_distance=D, f_strip=f).walls_px for D in walls]
    ax.plot(walls, err, "o-", label=f"cameras {radius} m from the centre")
ax.axvline(3.0, color="0.5", ls=":")
ax.set_xscale("log")
ax.set_xticks(walls, [f"{w:g}" for w in walls])
ax.xaxis.set_minor_formatter(NullFormatter())
ax.set_xlabel("distance of the walls (m); boards at 3 m (dotted)")
ax.set_ylabel("seam error on the walls, RMS (px)")
ax.set_title("an affine map aligns one distance only")
ax.legend()
plt.show()

# %% [markdown]
# **Pitch.** The paper requires all principal axes in one horizontal plane. A levelling off
# by a degree or two keeps each overlap looking fine and makes the chain drift; the ring
# alignment removes the drift, but not the misfit, which it spreads over the seams:

# %%
pitches = [0.0, 0.5, 1.0, 2.0, 3.0, 4.0]
drifts, adj, ch = [], [], []
for pe in pitches:
    c_ = seam_errors(radius=0.0, pitch_error_deg=pe, global_adjustment=False, f_strip=f)
    a_ = seam_errors(radius=0.0, pitch_error_deg=pe, global_adjustment=True, f_strip=f)
    drifts.append(abs(c_.drift_px))
    ch.append(c_.boards_px)
    adj.append(a_.boards_px)
fig, ax = plt.subplots(figsize=(6.5, 3.6))
ax.plot(pitches, drifts, "o-", label="chained: vertical drift after a turn")
ax.plot(pitches, ch, "s--", label="chained: seam error on the boards (RMS)")
ax.plot(pitches, adj, "^-", label="ring alignment: seam error on the boards (RMS)")
ax.set_xlabel("levelling error of every camera (deg)")
ax.set_ylabel("strip pixels (f = 150 px)")
ax.set_title("a wrong pitch: drift, and what the adjustment leaves")
ax.legend()
plt.show()

# %% [markdown]
# **Overlap arithmetic.** Far away, neighbours $360°/n$ apart with a field of view $\phi$
# overlap by $\phi - 360°/n$. The paper asks for "about 45°" of overlap and mounts four
# cameras with 123° lenses on its robot — which gives only **33°** (45° needs 135°, the field
# of view it quotes for the patrol). Near a vehicle the cameras' separation shrinks the
# overlaps further, and close enough leaves blind wedges:

# %%
car = virtual.make_car_rig(fov_deg=123.0)
print(
    f"4 x 123 deg: {surround.overlap_deg(123.0, [0, 90, 180, 270])[0]:.0f} deg far away; "
    f"4 x 135 deg: {surround.overlap_deg(135.0, [0, 90, 180, 270])[0]:.0f} deg"
)
for D in (20.0, 5.0, 3.0, 2.0):
    ov, blind = surround.overlap_at_distance(car.positions, car.yaws_deg, 123.0, distance=D)
    print(
        f"car with 123 deg lenses, {D:4.1f} m from its centre: "
        f"overlaps {np.round(ov).astype(int)} deg, blind {blind:.0f} deg"
    )

# %% [markdown]
# <details><summary>Self-check: would a homography instead of an affine map remove the
# parallax seams?</summary>
#
# No. A homography maps one *plane* exactly (between pinhole images), and between cylinder
# images not even that. No single 2-D map can be right for two distances at once: points at
# different depths move differently between the two viewpoints.
# </details>
#
# ## 9. The real frames
#
# Four cameras on a small car (front bumper, right mirror, tailgate, left mirror), looking
# down at calibration cloths laid on the floor around it.

# %%
fig, axes = plt.subplots(2, 2, figsize=(10, 6.8))
for ax, c in zip(axes.ravel(), cams, strict=True):
    ax.imshow(c.image)
    label_image_axes(ax, f"{c.name} camera (pitched {c.pitch_deg:.0f} deg)")
plt.tight_layout()
plt.show()

# %% [markdown]
# **Correspondences on the floor.** The floor looks the same from two cameras once each
# image is rectified to the floor plane (a bird's-eye view through its ground homography).
# SIFT features matched between neighbouring bird's-eye views (Lowe's ratio test, a loose
# check by a similarity) give putative correspondences, mapped back to fisheye pixels and
# shipped with the data set (`scene.load_floor_matches()`; `scene.ground_matches()`
# recomputes them). The front and right cameras' shared points:

# %%
f_real = 180.0  # cylinder radius of the real strips (pixels per radian)
models = [c.camera for c in cams]
R_real = [c.R_cam_level for c in cams]
real_sizes = [c.image_size for c in cams]
frames = [c.image for c in cams]
floor_px = scene.load_floor_matches()
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
for ax, c, pts in ((axes[0], cams[0], floor_px[0][0]), (axes[1], cams[1], floor_px[0][1])):
    ax.imshow(c.image)
    ax.scatter(pts[:, 0], pts[:, 1], c=np.arange(len(pts)), cmap="turbo", s=25, edgecolors="w")
    legend_not_needed(ax, "the colour numbers the correspondences")
    label_image_axes(ax, f"{c.name}: {len(pts)} floor features shared with the other camera")
plt.show()
floor = scene.pixel_matches_to_cylinder(models, floor_px, f_real, R_real)

# %% [markdown]
# **The affine map, fitted on the floor.** RANSAC with the full affine model of Eq. 5 finds
# consistent subsets — and maps with a large shear ($a_{12}$): all the correspondences lie in
# a thin band of floor, at depths that grow with the row, so the affine's shear imitates the
# floor's parallax and extrapolates it to everything else. Closed around the ring, such maps
# tear the strip apart:

# %%
affine_fits = [affine.ransac_affine(q, p, threshold=3.0, rng=k) for k, (p, q) in enumerate(floor)]
for c, fit in zip(cams, affine_fits, strict=True):
    print(
        f"{c.name:>5} <- next: {fit.n_inliers:2d} inliers, a11 = {fit.A[0, 0]:.2f}, "
        f"a12 = {fit.A[0, 1]:.2f}, a22 = {fit.A[1, 1]:.2f}"
    )
ring_affine = rings.align_ring(
    [(p[fit.inliers], q[fit.inliers]) for (p, q), fit in zip(floor, affine_fits, strict=True)]
)
geom_aff = surround.strip_geometry(
    f_real, ring_affine.period, elevation_deg=(30.0, -65.0), height=246
)
strip_aff = surround.build_strip_view(
    models, R_real, ring_affine.affines, geom_aff, image_sizes=real_sizes
)
fig, ax = plt.subplots(figsize=(10, 2.5))
ax.imshow(strip_aff.render(frames), extent=(-180, 180, geom_aff.height, 0), aspect="auto")
label_image_axes(
    ax,
    "real strip with the full affine maps (ring-aligned)",
    xlabel="azimuth (deg)",
    ylabel="row (px)",
)
plt.show()

# %% [markdown]
# With all points at one depth band, the data cannot support six parameters per camera. A
# **translation** (shift in x and y: what a turn and a height difference do) is the model they
# can support; `affine.ransac_affine(..., model="translation")` and
# `rings.align_ring(..., model="translation")` use it. The seams on the floor cloths, before
# and after the ring adjustment:

# %%
names = [f"{cams[k].name}-{cams[(k + 1) % 4].name}" for k in range(4)]
fits = [
    affine.ransac_affine(q, p, threshold=9.0, rng=k, model="translation")
    for k, (p, q) in enumerate(floor)
]
inliers = [(p[fit.inliers], q[fit.inliers]) for (p, q), fit in zip(floor, fits, strict=True)]
chain_A, closing = rings.chain_affines(
    [affine.fit_affine(q, p, model="translation").A for p, q in inliers]
)
W_real, drift_real = rings.ring_drift(closing, at=inliers[-1][1].mean(axis=0))
ring_real = rings.align_ring(inliers, model="translation")
e_chain = rings.ring_residuals(
    rings.ring_params(chain_A, W_real, "translation"), inliers, model="translation"
)
split = np.cumsum([len(p) for p, _ in inliers])[:-1]
geo_chain = [np.sqrt((e**2).sum(axis=1).mean()) for e in np.split(e_chain, split)]
print(
    f"chained: period {W_real:.0f} px, drift {drift_real:+.1f} px; "
    f"ring alignment: period {ring_real.period:.0f} px, drift 0"
)
print(f"(2 pi f = {2 * np.pi * f_real:.0f} px: the parallax of the floor stretches the turn)")
print(f"{'seam':>12} {'inliers':>7} {'chained (px)':>12} {'ring (px)':>10}")
for k in range(4):
    print(
        f"{names[k]:>12} {len(inliers[k][0]):7d} {geo_chain[k]:12.1f} "
        f"{ring_real.per_pair_rms[k]:10.1f}"
    )

# %% [markdown]
# The strip and the photometric seam errors, in grey levels (0–255): the mean absolute
# difference of neighbours' images where both see the floor and the rest (misregistration
# and exposure together), and the step a hard seam leaves against the feathered ramp (grey
# levels per pixel, as in section 5).

# %%
views = {}
for label, A_set, W_set in (
    ("chained", chain_A, W_real),
    ("ring", list(ring_real.affines), ring_real.period),
):
    g_ = surround.strip_geometry(f_real, W_set, elevation_deg=(30.0, -65.0), height=300)
    views[label] = (
        g_,
        surround.build_strip_view(models, R_real, A_set, g_, image_sizes=real_sizes),
    )
geom_real = views["ring"][0]
print("grey levels; steps in grey levels per pixel")
print(f"{'seam':>12} {'|I_k - I_k+1| chained':>21} {'ring':>6} {'step hard':>10} {'feathered':>10}")
photo = {}
for label, (_geom, view) in views.items():
    lay = view.layers(frames)
    val = [m.valid for m in view.luts]
    photo[label] = [
        blend.photometric_seam_error(lay[k], lay[(k + 1) % 4], val[k], val[(k + 1) % 4])
        for k in range(4)
    ]
g_, ring_view = views["ring"]
lay = ring_view.layers(frames)
val = [m.valid for m in ring_view.luts]
hard_real = blend.feather_weights(np.stack(val), wrap=True, feather=False)
for k in range(4):
    nk = (k + 1) % 4
    both = val[k] & val[nk]
    step_hard = blend.seam_step(lay[k], lay[nk], hard_real[nk], both)
    step_soft = blend.seam_step(
        lay[k],
        lay[nk],
        ring_view.weights[nk] / np.maximum(ring_view.weights[k] + ring_view.weights[nk], 1e-9),
        both,
    )
    print(
        f"{names[k]:>12} {photo['chained'][k]:21.1f} {photo['ring'][k]:6.1f} "
        f"{step_hard:10.1f} {step_soft:10.1f}"
    )
fig, axes = plt.subplots(2, 1, figsize=(10, 4.8))
for ax, view, what in (
    (axes[0], surround.SurroundView(ring_view.luts, hard_real), "hard seams"),
    (axes[1], ring_view, "feathered"),
):
    ax.imshow(view.render(frames), extent=(-180, 180, g_.height, 0), aspect="auto")
    label_image_axes(
        ax,
        f"real strip, translation maps, ring-aligned, {what}",
        xlabel="azimuth (deg)",
        ylabel="row (px)",
    )
plt.tight_layout()
plt.show()

# %%
circular_real = surround.build_circular_view(
    models,
    R_real,
    list(ring_real.affines),
    geom_real,
    size=(800, 800),
    r_inner=80.0,
    image_sizes=real_sizes,
    strip_weights=ring_view.weights,
)
fig, ax = plt.subplots(figsize=(6.5, 6.5))
ax.imshow(circular_real.render(frames))
label_image_axes(ax, "the car's circular view (front up)", ticks=False)
plt.show()

# %% [markdown]
# **Speed.** The frames are 960×640. The online stage through the composed tables just built
# (`surround.SurroundView`: one fixed-point `cv2.remap` per camera over the box its weight
# covers, times the weights) against the same chain as separate OpenCV calls per frame
# (`surround.OpenCVChain`: remap to each cylinder image, `warpAffine` into the strip, the
# weights, `warpPolar`), both on one core, to the 800×800 circular view.

# %%
cv2.setNumThreads(1)
chain = surround.OpenCVChain(
    models,
    R_real,
    list(ring_real.affines),
    geom_real,
    size=(800, 800),
    r_inner=80.0,
    image_sizes=real_sizes,
    strip_weights=ring_view.weights,
    half_width_deg=110.0,
)


def per_frame(render, reps=5):
    """Seconds per frame of ``render(frames)``, after one warm-up call."""
    render(frames)
    t0 = time.perf_counter()
    for _ in range(reps):
        render(frames)
    return (time.perf_counter() - t0) / reps


t_lut, t_cv = per_frame(circular_real.render), per_frame(chain.render, 2)
print(f"composed tables : {1e3 * t_lut:6.1f} ms per frame = {1 / t_lut:5.1f} frames per second")
print(f"OpenCV chain    : {1e3 * t_cv:6.1f} ms per frame = {1 / t_cv:5.1f} frames per second")
print("(one core of a shared machine: the figures vary with its load)")

# %% [markdown]
# <details><summary>Self-check: why are the composed tables faster, when they do the same
# interpolation?</summary>
#
# They interpolate once per output pixel and camera, only where the camera's weight is not
# zero; the chain interpolates every intermediate image in full (each camera's cylinder
# image, its strip layer, the strip) and writes and reads them all.
# </details>
#
# **Where the seams are, and why.**
#
# - **Parallax.** The cameras are one to four metres apart and the cloths lie one to three
#   metres from them: the same floor point is seen tens of degrees apart. The registration
#   aligns the cloths' depth band at the four corners (seam errors of a few to about ten
#   pixels on them after the adjustment); the trees, cars and buildings at 10–50 m need other
#   shifts, so they are doubled or cut at every seam, and the turn measured through the
#   overlaps is much longer than $2\pi f$. Only depth-aware stitching (a ground plane plus a
#   wall, the "bowl" of today's parking cameras, built from each camera's pose) removes this.
# - **Vertical scale.** The same patch of floor is nearer to one camera than to the other,
#   so it appears taller in one image; a translation cannot scale, and the affine that can is
#   not supported by a thin band of correspondences.
# - **The lens models.** The left camera's Kannala–Brandt polynomial folds 87° from its axis,
#   the back camera's at 109° (printed below): beyond that the model says nothing, and the
#   image's outer rim stays black in the strip.
# - **Exposure.** The four cameras expose differently (the grey-level differences above);
#   feathering turns the hard steps into ramps, but the doubled objects remain.
# - **The calibration itself.** The upstream homographies are not consistent with each other
#   to better than a few percent; the levelling inherits their errors (a degree of pitch is
#   enough to bend the far horizon between neighbours, section 8).

# %%
for c in cams:
    fold = float(np.degrees(c.camera.max_theta))
    where = "no fold before 180°" if fold >= 179.9 else f"folds {fold:.0f}° from its axis"
    print(f"{c.name:>5} camera's lens model: {where}")

# %% [markdown]
# ## 10. Explore
#
# The virtual ring, stitched live: the lenses' field of view, the number of cameras, how far
# they stand from the centre, where the calibration boards are (the registration is exact
# there) and where the walls are (what you look at), a pitch error of the levelling, the
# cameras' gain mismatch, and feathering and the ring adjustment on or off. The title reads
# the overlap, the seam errors and the chained drift. Try: walls far from the boards, then a
# ring radius of 0; a 2° pitch error with and without the ring adjustment; 4 cameras at 123°.

# %%
from labkit.widgets.surround_view import surround_view_explorer

surround_view_explorer()

# %% [markdown]
# ## What you did
#
# You unrolled fisheye images onto a cylinder with the paper's Eqs. 1–4 (with `atan2`, right
# beyond 90°), levelled pitched cameras, registered neighbours by least squares and RANSAC,
# closed the ring without drift by adjusting all maps at once on labkit's estimator engine,
# feathered the overlaps (in the right order), wrapped the strip into a circular view, and
# composed the whole chain into one table per camera, two to three times faster than the chain
# of OpenCV calls and well above the paper's 5 frames per second. On a real car the method
# works at the depth it was registered for and nowhere else: the affine model cannot remove
# parallax, and the paper's assumption of cameras on one vertical axis is what keeps its
# robot's seams small.
#
# <details><summary>Self-check: which of the chain's steps need the scene, and which only the
# cameras?</summary>
#
# The cylinder and the circular view need only the cameras (their models and levelling); the
# registration needs correspondences, i.e. something in the scene at the distance that must
# line up; the blending weights need only where each camera has content.
# </details>
#
# This is the course's last lab: the start page lists them all.
#
# **Your progress.** The cell below checks every exercise of this lab and adds up the points
# of the public checks. Then save the notebook, run `labkit check 07_surround_view.ipynb` in
# JupyterLab's terminal, and hand it in as your course asks.

# %%
labkit.check()

# %% tags=["instructor-only"]
# Instructor self-test: the master's solutions match the library on fresh random cases.
from labkit.exercises import get_lab

_rng = np.random.default_rng(0)
for _ex in get_lab("07").exercises:
    for _case in list(_ex.public_cases()) + list(_ex.hidden_cases(_rng)):
        _got = globals()[_ex.name](*_case.args, **dict(_case.kwargs))
        _out = _ex.judge(_got, _ex.reference(*_case.args, **dict(_case.kwargs)), _case)
        assert _out.passed, (_ex.name, _out.message)
print("master solutions agree with the reference on public and hidden cases")
