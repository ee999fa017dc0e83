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
# # Lab 05 — Calibrating a galvanometric laser scanner
#
# A laser line scanner measures shape by triangulation: a sheet of laser light draws a
# bright stripe on the object, a camera sees the stripe, and each stripe pixel is the
# intersection of the pixel's ray with the known plane of light. In a **galvanometric**
# scanner nothing moves but a small mirror on the shaft of a galvanometer: turning the
# mirror sweeps the sheet across the scene, fast and without a mechanical stage. The price
# is a calibration problem: the camera, *and* the plane of light at every control voltage.
#
# This lab follows Shuming Yang, Linlin Yang, Guofeng Zhang, Tong Wang and Xiaokai Yang,
# *"Modeling and Calibration of the Galvanometric Laser Scanning Three-Dimensional
# Measurement System"*, Nanomanufacturing and Metrology (2018). Their recipe: calibrate the
# camera with Zhang's method, put the chessboard target on a motorised linear stage and
# step it along its normal; at each stage position capture the stripe at six voltages;
# fit one plane per voltage; find the shaft, the galvo frame and the scale factor $a$
# (volts per degree) from the planes. They then measure a standard ball and gauge blocks.
# Everything runs here on a simulated bench with known truth — and, in section 10, on a
# simulated galvo over a real serial line, exactly as on hardware.
#
# **Learning objectives.** After this lab you can
#
# - extract laser stripe centres to a fraction of a pixel;
# - turn pixels into 3-D points on a known plane, and fit planes by total least squares;
# - recover a rotation axis, a frame and a scale factor (with its 1σ) from a family of planes;
# - triangulate stripe pixels, and judge a calibration by measuring known objects.
#
# **Prerequisites.** Zhang's method and camera poses (Lab 02), undistortion of pixels
# (Lab 03), and a little linear algebra (SVD, least squares). About two hours.
#
# You will write nine functions, each checked with `labkit.check("name")` (hints:
# `labkit.hint("name")`):
#
# 1. `stripe_barycentre` — sub-pixel stripe centres, row by row;
# 2. `pixels_to_plane` — back-project pixels onto the target plane;
# 3. `fit_laser_plane` — total-least-squares plane;
# 4. `shaft_axis` — the galvo shaft's direction;
# 5. `galvo_origin_point` — the galvo frame's origin;
# 6. `galvo_rotation` — the galvo frame, made orthonormal;
# 7. `scale_factor` — the scale factor $a$ with its 1σ, from signed angles;
# 8. `triangulate_stripe` — 3-D points from stripe pixels;
# 9. `fit_ball` — the geometric sphere fit.
#
# Where the paper is loose (an equation without a constraint, an angle without a sign,
# units that disagree), this notebook says so and uses the sound reading; look for
# **Reading**. You do not need the paper: every number used is quoted here.
#
# *Run All* always reaches the end: until you have written an exercise, the analysis cells
# use the library's own version of it (they say so in one line). At the end, `labkit.check()`
# shows your progress, and the last section says how to hand in.

# %%
# %matplotlib inline
import tempfile
import time

import matplotlib.pyplot as plt
import numpy as np

import labkit
from labkit.calib.galvo import calibrate_galvo_scanner, stage_sign
from labkit.exercises.lab05.scene import (
    BALL_DIAMETER,
    GAUGE_THICKNESS,
    metrology_trials,
    noisy_pixels,
    paper_scan,
    yours_or_library,
)
from labkit.synthetic.galvo import PAPER_POSITIONS, PAPER_VOLTS, make_galvo_bench

plt.rcParams.update({"font.size": 10, "axes.titlesize": 11, "legend.fontsize": 9})
t_start = time.perf_counter()

# %% [markdown]
# ## 1. The bench and the camera
#
# The simulated bench (`labkit.synthetic.galvo`) has the paper's parts: a 640×480 camera
# with radial lens distortion; a 9×6 chessboard (25 mm squares) standing on a linear stage
# 450 mm away, tilted by 10°; and, 150 mm to the right of the camera, a galvanometer whose
# mirror reflects a line laser into a vertical sheet of light. Its D/A converter outputs
# 4.4 % more voltage than asked, which — as we will find — is what the paper's 0.958 V/°
# (against the specified 1 V/°) looks like.
#
# The camera is calibrated first, by Zhang's method on twenty views of the chessboard
# (Lab 02). The **last** view is taken with the board standing on the stage: its pose is
# the *world frame* $W$ of everything that follows — origin at the board's first corner,
# $X_W, Y_W$ along the squares, $Z_W$ the board normal (pointing away from the camera).

# %%
from labkit.calib.zhang import calibrate_zhang
from labkit.synthetic import make_chessboard
from labkit.targets import detect_board

bench = make_galvo_bench("paper")
board_images, board_poses = bench.board_views(np.random.default_rng(5), 20, supersample=2)
corners = [detect_board(im, bench.pattern_size, diagnose=False).corners for im in board_images]
board = make_chessboard(bench.pattern_size, bench.square_size)
zc = calibrate_zhang(board, corners, bench.image_size, distortion="radial2")
camera, T_cam_world = zc.camera, zc.poses[-1]
print(zc)
print("true camera:", bench.camera)

fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
for ax, k, title in (
    (axes[0], 0, "view 1 of 20"),
    (axes[1], 19, "view 20: the board on the stage"),
):
    ax.imshow(board_images[k], cmap="gray")
    ax.plot(corners[k][:, 0], corners[k][:, 1], "r+", ms=4, label="detected corners")
    ax.set_title(title)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
axes[1].legend(loc="lower right")
plt.tight_layout()
plt.show()

# %% [markdown]
# The calibration is good to better than a tenth of a pixel (RMS), and the stage view's pose
# `T_cam_world` is known to a fraction of a millimetre. From here on, the camera is
# "known"; its small errors stay in every result below, as in the paper.
#
# **Self-check.** Why must the last board view be taken with the
# board on the stage, and not anywhere else?
#
# <details><summary>Answer</summary>
#
# Because the stage positions are measured *relative to that pose*: a stripe at stage
# reading $s$ lies on the plane $Z_W = s - s_0$ only in the frame of the board as it
# stood on the stage at $s_0$. Any other view's frame would not be where the stage moves.
# </details>

# %% [markdown]
# ## 2. Stripe centres
#
# At each stage position and voltage the camera sees a stripe: the light sheet cut by the
# board. It is a few pixels wide; its centre line must be found to a fraction of a pixel,
# because one pixel of error is about a millimetre in depth at this range. The paper uses
# the **grey-level barycentre**: in each image row $v$, the intensity-weighted mean column.
# Two details make it accurate. The ambient light of the board (bright and dark squares)
# must be taken off, or a bright square next to the stripe pulls the centre towards it:
# subtract a background level $b$ and clip at zero. And only a **window** of $2h + 1$
# columns around the row's brightest pixel $j$ should count, so a reflection elsewhere in
# the row is ignored:
#
# $$u_v = \frac{\sum_{k=j-h}^{j+h} k\,w_k}{\sum_k w_k},\qquad w_k = \max(I_{vk} - b, 0).$$
#
# **Exercise 1.** Write `stripe_barycentre(image, background, half_window)`: for a grey
# image `(H, W)`, return an `(N, 2)` float array of centres `(u, v)`, one per row whose
# brightest pixel is above `background` (rows without a stripe are skipped), in row order.
# `j` is the first column of the row's maximum (`np.argmax`); the window is clipped at the
# image border. Pixel $(0, 0)$ is the centre of the top-left pixel, so a centre on column
# 10 is `u = 10.0`.

# %%
img = bench.render_stripe(1.0, 10.0, noise_std=2.0, rng=np.random.default_rng(1))
fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
axes[0].imshow(img, cmap="gray")
axes[0].set_title("stripe at U = 1 V, stage at 10 mm")
axes[1].plot(np.arange(300, 400), img[240, 300:400], ".-")
axes[1].set_title("row 240 across the stripe")
axes[0].set_xlabel("u (px)")
axes[0].set_ylabel("v (px)")
axes[1].set_xlabel("u (px)")
axes[1].set_ylabel("grey level")
plt.tight_layout()
plt.show()


# %%
def stripe_barycentre(image, background, half_window):
    """(N, 2) sub-pixel stripe centres (u, v), one per row that has a stripe."""
    ### BEGIN SOLUTION
    image = np.asarray(image, dtype=float)
    h = int(half_window)
    out = []
    for v, row in enumerate(image):
        j = int(np.argmax(row))
        if row[j] <= background:
            continue
        lo, hi = max(j - h, 0), min(j + h + 1, row.size)
        w = np.maximum(row[lo:hi] - background, 0.0)
        out.append((float(np.sum(np.arange(lo, hi) * w) / np.sum(w)), float(v)))
    return np.array(out, dtype=float).reshape(-1, 2)
    ### END SOLUTION


# %%
labkit.check("stripe_barycentre")

# %% [markdown]
# Your function on the rendered stripe, against the true centre line (known here because
# the bench is simulated): the error is a few hundredths of a pixel. The background level
# 100 sits above the brightest square (64 grey levels) and below the stripe's peak.

# %%
centre_fn = yours_or_library(stripe_barycentre)
found = centre_fn(img, 100.0, 5)
truth = bench.stripe_pixels(1.0, 10.0, n=2000)
order = np.argsort(truth[:, 1])
err = found[:, 0] - np.interp(found[:, 1], truth[order, 1], truth[order, 0])
print(f"{len(found)} rows with a stripe; error {err.mean():+.4f} ± {err.std():.4f} px")
fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(found[:, 1], err, ".", ms=3)
ax.set_xlabel("image row v (px)")
ax.set_ylabel("centre error (px)")
ax.set_title("barycentre minus the true stripe centre")
plt.show()

# %% [markdown]
# **Self-check.** What happens to the centre if you forget the
# background on a stripe that runs along the edge between a dark and a bright square?
#
# <details><summary>Answer</summary>
#
# The bright square's pixels inside the window get weights too, on one side only: the
# barycentre moves towards the bright side, by a large fraction of a pixel. With a
# threshold above the brightest square, only the laser light is weighted.
# </details>

# %% [markdown]
# ## 3. Stripe points on the stage's plane
#
# A stripe pixel is a ray, not a point. But the stage tells us *where* the board was:
# moved along its normal by $s - s_0$ from the world-frame pose, the board lies on the
# plane $Z_W = s - s_0$ (the paper's Eq. 12). Each stripe pixel is then a 3-D point: the
# intersection of its ray with that plane.
#
# **Reading.** The paper writes $Z_W = Z_i - Z_0$, which assumes that moving the stage
# forward moves the board towards $+Z_W$. Whether it does depends on how the board faces
# the camera; the extrinsics tell: the camera lies on the side of the board where $Z_W$
# is negative here, so a stage that moves the board *away* from the camera moves it to
# positive $Z_W$ (`labkit.calib.galvo.stage_sign`).

# %%
print("Z_W per mm of stage travel away from the camera:", stage_sign(T_cam_world))

# %% [markdown]
# **Exercise 2.** Write `pixels_to_plane(pixels, K, dist, T_cam_world, z_w)`: for `(N, 2)`
# pixels, the intrinsic matrix `K`, OpenCV distortion `dist` (`k1, k2, p1, p2, k3`), the
# 4×4 pose `T_cam_world` ($p_\mathrm{cam} = R\,p_W + t$) and a height `z_w`, return the
# `(N, 3)` world points where the pixels' rays meet $Z_W = z_w$. Undo the distortion with
# `PinholeCamera.from_K(K, dist).unproject(pixels)` (unit rays in the camera frame, to
# machine precision; `cv2.undistortPoints` stops after 5 iterations unless you give it
# termination criteria). The camera centre in the world is $C = -R^\top t$, a ray's world
# direction is $R^\top v$, and the ray $C + \lambda w$ meets the plane at
# $\lambda = (z_w - C_z)/w_z$.

# %%
from labkit.models import PinholeCamera  # PinholeCamera.from_K(K, dist).unproject(q)


# %%
def pixels_to_plane(pixels, K, dist, T_cam_world, z_w):
    """(N, 3) world points where the pixels' rays meet the plane Z_W = z_w."""
    ### BEGIN SOLUTION
    T = np.asarray(T_cam_world, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    rays = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels)
    w = rays @ R
    C = -R.T @ t
    lam = (z_w - C[2]) / w[:, 2]
    return C + lam[:, None] * w
    ### END SOLUTION


# %%
labkit.check("pixels_to_plane")

# %% [markdown]
# **Self-check.** With the bench's lens ($k_1 = -0.12$), `cv2.undistortPoints` with its
# default 5 iterations lands within $10^{-9}$ mm of the converged answer; on the strongly
# distorted lens of the check's second case ($k_1 \approx -0.28$) it is about 3 µm off, over
# the check's $10^{-6}$ mm tolerance. Why insist on convergence when 3 µm is far below what
# the scanner can measure?
#
# <details><summary>Answer</summary>
#
# Because the error of a fixed number of iterations depends on the lens and on the pixel,
# not on the data: it grows quickly with the distortion and towards the corners, and a
# wide-angle lens can leave tenths of a pixel — at 450 mm one pixel is about 0.66 mm on the
# board. An iteration run to convergence has no such error on any lens.
# </details>

# %% [markdown]
# ## 4. Laser planes
#
# The paper's protocol: the board at six stage positions 5 mm apart (0 to 25 mm, so five
# moves); at each position the galvo is stepped through six voltages. 36 images, six stripes
# per voltage, one voltage per laser plane. We render them (with image noise), find their
# centres and back-project them.

# %%
U, S = paper_scan()
rng = np.random.default_rng(2018)
scan_images = [bench.render_stripe(u, s, noise_std=2.0, rng=rng) for u, s in zip(U, S, strict=True)]
to_plane = yours_or_library(pixels_to_plane)
stripe_px = [centre_fn(im, 100.0, 5) for im in scan_images]
stripe_pts = [
    to_plane(q, camera.K, camera.dist_coeffs, T_cam_world.as_matrix(), s)
    for q, s in zip(stripe_px, S, strict=True)
]
print(f"{len(stripe_px)} images, {sum(len(q) for q in stripe_px)} stripe points")

# %% [markdown]
# All stripes taken at one voltage lie on one laser plane $n\cdot p = d$ (the paper's Eq. 13,
# $Ax + By + Cz + D = 0$ with $d = -D$ for a unit normal). Fit it by **total** least
# squares: minimise the *orthogonal* distances, not the vertical ones. The laser planes are
# nearly perpendicular to the board, so regressing $z = ax + by + c$ would be hopeless: the
# plane is almost "vertical" in those coordinates.
#
# **Exercise 3.** Write `fit_laser_plane(points)`: for `(N, 3)` points return `(n, d)`,
# the unit normal `(3,)` and the offset (a float) of the plane $n\cdot p = d$ through them
# in the total-least-squares sense. Both signs of a plane are accepted.


# %%
def fit_laser_plane(points):
    """(n, d): unit normal and offset of the total-least-squares plane n . p = d."""
    ### BEGIN SOLUTION
    P = np.asarray(points, dtype=float)
    c = P.mean(axis=0)
    _, _, Vt = np.linalg.svd(P - c)
    n = Vt[-1]
    return n, float(n @ c)
    ### END SOLUTION


# %%
labkit.check("fit_laser_plane")

# %% [markdown]
# The stripes and their planes in the world frame (the paper's Fig. 5):

# %%
plane_fn = yours_or_library(fit_laser_plane)
planes = {}
for u in PAPER_VOLTS:
    pts = np.vstack([p for p, uu in zip(stripe_pts, U, strict=True) if uu == u])
    n, d = plane_fn(pts)
    planes[u] = (np.asarray(n) * np.sign(n[0]), float(d) * np.sign(n[0]), pts)

fig = plt.figure(figsize=(7, 5))
ax = fig.add_subplot(projection="3d")
for k, (u, (n, d, pts)) in enumerate(planes.items()):
    ax.plot(pts[::40, 0], pts[::40, 1], pts[::40, 2], ".", ms=2, color=f"C{k}", label=f"{u:+.0f} V")
    y0, y1, z0, z1 = pts[:, 1].min(), pts[:, 1].max(), pts[:, 2].min(), pts[:, 2].max()
    Y, Z = np.array([y0, y1, y1, y0, y0]), np.array([z0, z0, z1, z1, z0])
    ax.plot((d - n[1] * Y - n[2] * Z) / n[0], Y, Z, "-", lw=1, color=f"C{k}")  # plane outline
ax.set_xlabel("X_W (mm)")
ax.set_ylabel("Y_W (mm)")
ax.set_zlabel("Z_W (mm)")
ax.set_title("stripes at 6 stage positions and the fitted laser planes")
fig.legend(loc="center right", title="voltage")
fig.subplots_adjust(right=0.8)
plt.show()

# %% [markdown]
# **Self-check.** Why can a plane not be fitted to the stripes of a
# single stage position?
#
# <details><summary>Answer</summary>
#
# At one position all stripe points lie on the board: the stripe is a straight line (the
# laser plane cut by the board plane), and infinitely many planes contain a line. A second
# position adds a second, parallel line at another height — now the plane is fixed.
# </details>

# %% [markdown]
# ## 5. The galvo frame
#
# All laser planes are the same sheet of light, turned about the galvo shaft, so they all
# contain the shaft. The galvo frame $G$ (the paper's Fig. 2): $Y_G$ up along the shaft;
# $X_G$ the normal of the plane at the initial voltage $U_0$ (our first voltage, −5 V);
# $Z_G = X_G \times Y_G$; origin $O_G$ where the shaft crosses the plane $Y_W = 0$. In the
# world, $R_2 = [X_G\ Y_G\ Z_G]$ (columns) and $T_2 = O_G$ (Eq. 3).
#
# **The shaft** (Eqs. 14–16) is perpendicular to every plane normal $n_i$, so it minimises
# $\sum_i (n_y\cdot n_i)^2$. **Reading**: the paper minimises this without a constraint,
# whose minimum is $n_y = 0$; it needs $|n_y| = 1$, and then the answer is the right
# singular vector of the stacked normals with the smallest singular value. Its sign is
# free: choose it "up".
#
# **Exercise 4.** Write `shaft_axis(normals, up)`: for `(m, 3)` plane normals (any length
# and sign) and a rough "up" vector, return the unit shaft direction with
# $n_y\cdot\mathrm{up} > 0$.


# %%
def shaft_axis(normals, up):
    """Return the unit vector most perpendicular to all plane normals, along `up`."""
    ### BEGIN SOLUTION
    N = np.asarray(normals, dtype=float)
    N = N / np.linalg.norm(N, axis=1, keepdims=True)
    n_y = np.linalg.svd(N)[2][-1]
    return n_y if n_y @ np.asarray(up, dtype=float) > 0 else -n_y
    ### END SOLUTION


# %%
labkit.check("shaft_axis")

# %% [markdown]
# **The origin** (Eqs. 17–18). The paper fits a point on the shaft and slides it along the
# shaft to $Y_W = 0$. Equivalently, and in one step: $O_G = (x, 0, z)$ is the point of the
# plane $Y_W = 0$ closest, in least squares, to all laser planes — each plane gives one
# equation $n_x x + n_z z = d$.
#
# **Exercise 5.** Write `galvo_origin_point(normals, offsets)`: for `(m, 3)` unit normals
# and `(m,)` offsets $d_i$ (planes $n_i\cdot p = d_i$) return $O_G$ as a `(3,)` array
# `(x, 0, z)`.


# %%
def galvo_origin_point(normals, offsets):
    """(3,) point (x, 0, z) of the plane Y_W = 0 closest to all planes n_i . p = d_i."""
    ### BEGIN SOLUTION
    N, d = np.asarray(normals, dtype=float), np.asarray(offsets, dtype=float)
    (x, z), *_ = np.linalg.lstsq(N[:, [0, 2]], d, rcond=None)
    return np.array([x, 0.0, z])
    ### END SOLUTION


# %%
labkit.check("galvo_origin_point")

# %% [markdown]
# **The frame** (Eq. 19). **Reading**: the paper sets $X_G = n_1$ and
# $Z_G = X_G \times Y_G$. That is a rotation only if $n_1 \perp n_y$ — true without noise,
# false with it (the fitted shaft is not exactly perpendicular to any one plane). Remove
# $n_1$'s component along $n_y$ (Gram–Schmidt keeps $n_y$, which all planes determine)
# and normalise.
#
# **Exercise 6.** Write `galvo_rotation(n_first, n_shaft)` returning the 3×3 rotation
# $R_2$ whose columns are $X_G, Y_G, Z_G$.


# %%
def galvo_rotation(n_first, n_shaft):
    """(3, 3) rotation [X_G Y_G Z_G] (columns): Y_G the shaft, X_G from n_first, right-handed."""
    ### BEGIN SOLUTION
    y = np.asarray(n_shaft, dtype=float)
    y = y / np.linalg.norm(y)
    x = np.asarray(n_first, dtype=float)
    x = x - (x @ y) * y
    x = x / np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])
    ### END SOLUTION


# %%
labkit.check("galvo_rotation")

# %% [markdown]
# Your three functions on the planes of section 4. "Up" is the camera's up ($-y$ of the
# camera) in the world frame; the truth is known because the bench is simulated.

# %%
shaft_fn = yours_or_library(shaft_axis)
origin_fn = yours_or_library(galvo_origin_point)
rotation_fn = yours_or_library(galvo_rotation)
normals = np.array([planes[u][0] for u in PAPER_VOLTS])
offsets = np.array([planes[u][1] for u in PAPER_VOLTS])
up = T_cam_world.R.T @ np.array([0.0, -1.0, 0.0])
n_y = shaft_fn(normals, up)
O_G = origin_fn(normals, offsets)
R2 = rotation_fn(normals[0], n_y)
T_true = bench.T_world_galvo
print("shaft n_y:", n_y.round(5), " truth:", T_true.R[:, 1].round(5))
print("origin O_G (mm):", O_G.round(3), " truth:", T_true.t.round(3))
print("R2 orthonormal:", np.allclose(R2.T @ R2, np.eye(3)), " det:", round(np.linalg.det(R2), 12))

# %% [markdown]
# **Self-check.** With only two voltages, what is the shaft, and why
# does the paper want more?
#
# <details><summary>Answer</summary>
#
# Two planes meet in a line: $n_y \propto n_1 \times n_2$, exact but carrying the full
# noise of two planes whose normals are only a few degrees apart (a small cross product is
# badly determined). More planes, and more spread in angle, average the noise.
# </details>

# %% [markdown]
# ## 6. The scale factor
#
# The galvo's manual says the plane turns by one degree per volt: the scale factor is
# $a = 1$ V/°, with $\theta = (U - U_0)/a$ (Eqs. 9–10). Is it? Measure the angle of each
# fitted plane from $X_G$, and fit a line of $\theta$ against $U$.
#
# **Reading.** The paper's Eq. 20, $\theta_i = \arccos(n_1\cdot n_i)$, has two flaws: it has
# no sign (planes on both sides of $n_1$ get positive angles), and near $\theta = 0$ it
# loses half the digits ($\arccos(1 - \epsilon) \approx \sqrt{2\epsilon}$: rounding errors of
# $10^{-16}$ become angles of $10^{-8}$ rad). In the galvo frame a plane normal is
# $(\cos\theta, 0, \sin\theta)$, so $\theta = \operatorname{atan2}(n\cdot Z_G,\ n\cdot X_G)$:
# signed about the shaft, exact at every angle. **Reading**, units: the text gives $a$ in
# V/° (0.958 V/°, "smaller than the ideal 1 V/°"), but Eq. 9 writes
# $\Delta\theta = a\,\Delta U$, which needs °/V. We follow the text:
# $\theta = (U - U_0)/a$.
#
# **Exercise 7.** Write `scale_factor(volts, normals, R_world_galvo)`: the signed angles
# (degrees) of the `(m, 3)` normals in the frame `R_world_galvo`, then the least-squares
# line $\theta = c + U/a$ with a free intercept. Return `(a, sigma_a)`: $a$ in V/° and its
# 1σ, from $\sigma_s^2 = \sum e_i^2 / (m - 2) / \sum (U_i - \bar U)^2$ for the slope
# $s = 1/a$ and $\sigma_a = \sigma_s / s^2$.


# %%
def scale_factor(volts, normals, R_world_galvo):
    """Return (a, sigma_a) in V/deg: signed plane angles about the shaft, then a line."""
    ### BEGIN SOLUTION
    U = np.asarray(volts, dtype=float)
    loc = np.asarray(normals, dtype=float) @ np.asarray(R_world_galvo, dtype=float)
    th = np.degrees(np.arctan2(loc[:, 2], loc[:, 0]))
    X = U - U.mean()
    s = float(X @ (th - th.mean()) / (X @ X))
    resid = th - th.mean() - s * X
    sig_s = float(np.sqrt(resid @ resid / (U.size - 2) / (X @ X)))
    return 1.0 / s, sig_s / s**2
    ### END SOLUTION


# %%
labkit.check("scale_factor")

# %% [markdown]
# The paper's Fig. 6: plane angle against voltage, with the ideal and the fitted $a$.

# %%
scale_fn = yours_or_library(scale_factor)
a_hat, sigma_a = scale_fn(np.array(PAPER_VOLTS), normals, R2)
angles = np.degrees(np.arctan2((normals @ R2)[:, 2], (normals @ R2)[:, 0]))
Ug = np.linspace(-5.5, 5.5, 2)
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(PAPER_VOLTS, angles, "o", label="fitted planes")
ax.plot(Ug, (Ug - PAPER_VOLTS[0]) / bench.ideal_volts_per_deg, "k--", label="ideal a = 1 V/°")
ax.plot(Ug, (Ug - PAPER_VOLTS[0]) / a_hat, "C1-", label=f"fitted a = {a_hat:.4f} V/°")
ax.set_xlabel("control voltage U (V)")
ax.set_ylabel("rotation angle θ (°)")
ax.set_title("laser-plane angle against control voltage")
ax.legend()
ax.grid(alpha=0.3)
plt.show()
print(
    f"a = {a_hat:.5f} ± {sigma_a:.5f} V/°; truth {bench.volts_per_deg:.5f}; "
    f"specification {bench.ideal_volts_per_deg:.3f} "
    f"({100 * (1 - a_hat / bench.ideal_volts_per_deg):.1f} % below it)"
)

# %% [markdown]
# Like the paper, we find $a$ below the specification (by about 4 %, printed above), because the
# simulated D/A converter delivers 1/0.958 times the commanded voltage — the explanation
# the paper gives for its own 0.958 V/°. Another physical reason to keep in mind: a
# mirror turns the reflected sheet by **twice** its own angle, so a galvo specified in
# volts per *mechanical* degree has half that scale factor per degree of the plane (the
# simulated galvo is specified at 2 V per mechanical degree, that is 1 V per degree of
# the plane).
#
# **Self-check.** With the scan order 0, −2, 2, −4, 4 V and $n_1$ the
# plane at 0 V, what slope does the arccos give?
#
# <details><summary>Answer</summary>
#
# Nearly zero: the angles come out as 0, 2, 2, 4, 4 … against voltages that go both ways,
# so the fitted line is flat and $a$ is absurdly large. Signed angles give the true slope.
# </details>

# %% [markdown]
# ## 7. The whole calibration, and what can spoil it
#
# `labkit.calib.galvo.calibrate_galvo_scanner` does sections 3–6 and then one step more:
# it fits the single model of all planes — $n(U) = R_2(\cos\theta, 0, \sin\theta)$ through
# $O_G$, $\theta = (U - U_0)/a$ — to all stripe points at once, on labkit's shared
# least-squares engine, which also gives the covariance of $R_2$, $O_G$ and $a$. First, on
# exact stripe pixels: every quantity comes back to about $10^{-12}$.

# %%
exact_px = noisy_pixels(bench, U, S)
exact = calibrate_galvo_scanner(bench.camera, exact_px, U, S, bench.T_cam_world)
print(exact)
print(
    f"noise-free: a off by {abs(exact.volts_per_deg / bench.volts_per_deg - 1):.1e} (relative), "
    f"shaft by {np.linalg.norm(exact.shaft - T_true.R[:, 1]):.1e}, "
    f"origin by {np.linalg.norm(exact.origin - T_true.t):.1e} mm"
)
cal = calibrate_galvo_scanner(camera, stripe_px, U, S, T_cam_world)
print(cal)
print(cal.summary())

# %% [markdown]
# From the rendered images, with the Zhang camera, $a$ is within a few thousandths of a
# percent of the truth (the paper's protocol, 6 × 6 stripes). Now two things the paper
# warns about, or assumes away:
#
# - **The ideal $a$.** Triangulating with the specification's 1 V/° instead of the
#   measured $a$ turns every plane but $U_0$'s by the wrong angle.
# - **A misaligned stage.** The method assumes the stage moves the target along its
#   normal. Here it moves along the camera's optical axis while the target is tilted by
#   10° (the bench `"misaligned_stage"`): each 5 mm step moves the target only
#   $5\cos 10° = 4.92$ mm along its normal, but the calibration is told 5 mm. The bias is
#   deterministic — it comes from the stage geometry we assumed, not from noise — and it
#   vanishes when the calibration is given the stage's true direction.

# %%
mis = make_galvo_bench("misaligned_stage")
mis_px = noisy_pixels(mis, U, S)
rows = [("paper's bench, exact stripes", exact, bench)]
rows.append(
    (
        "misaligned stage, assumed normal",
        calibrate_galvo_scanner(mis.camera, mis_px, U, S, mis.T_cam_world),
        mis,
    )
)
rows.append(
    (
        "misaligned stage, true direction",
        calibrate_galvo_scanner(
            mis.camera, mis_px, U, S, mis.T_cam_world, stage_axis_world=mis.stage_axis_world
        ),
        mis,
    )
)
print(f"{'':36s} {'a error':>10s} {'origin error':>13s} {'shaft error':>12s}")
for label, c, b in rows:
    print(
        f"{label:36s} {100 * (c.volts_per_deg / b.volts_per_deg - 1):+9.4f}% "
        f"{np.linalg.norm(c.origin - b.T_world_galvo.t):10.4f} mm "
        f"{np.degrees(np.arccos(min(1, c.shaft @ b.T_world_galvo.R[:, 1]))):10.4f}°"
    )

# %% [markdown]
# **Self-check.** The misaligned stage also shifts the board
# sideways at every step. Why does that not matter, and what does?
#
# <details><summary>Answer</summary>
#
# A sideways shift keeps the board in the same plane, and only the plane $Z_W = z$ enters
# the back-projection. What matters is the component of the step along the normal: it is
# $\cos 10°$ of what the calibration assumes, so all planes are squeezed in depth, which
# tilts them and shrinks their angles.
# </details>

# %% [markdown]
# ## 8. Triangulation
#
# With the camera and the laser planes calibrated, a stripe pixel seen at voltage $U$ is
# measured: the intersection of its ray with the plane at $U$ (the paper's Eqs. 6–11).
#
# **Exercise 8.** Write `triangulate_stripe(pixels, volts, K, dist, T_cam_world,
# T_world_galvo, a, u0)`: for `(N, 2)` pixels and their `(N,)` voltages, the camera
# (`K`, `dist`, the 4×4 `T_cam_world`), the 4×4 `T_world_galvo` ($R_2$, $O_G$), the scale
# factor `a` (V/°) and `u0`, return the `(N, 3)` points **in the galvo frame**.
# $\theta = (U - U_0)/a$ in degrees; the plane's normal is $R_2(\cos\theta, 0, \sin\theta)$
# and it passes through $O_G$; the world rays are those of exercise 2.


# %%
def triangulate_stripe(pixels, volts, K, dist, T_cam_world, T_world_galvo, a, u0):
    """(N, 3) galvo-frame points: each pixel's ray meets the laser plane at its voltage."""
    ### BEGIN SOLUTION
    Tc, Tg = np.asarray(T_cam_world, dtype=float), np.asarray(T_world_galvo, dtype=float)
    R, t, R2_, O = Tc[:3, :3], Tc[:3, 3], Tg[:3, :3], Tg[:3, 3]
    th = np.radians((np.asarray(volts, dtype=float) - u0) / a)
    n = np.column_stack([np.cos(th), np.zeros_like(th), np.sin(th)]) @ R2_.T
    w = PinholeCamera.from_K(K, dist_coeffs=dist).unproject(pixels) @ R
    C = -R.T @ t
    lam = np.sum(n * (O - C), axis=1) / np.sum(n * w, axis=1)
    return (C + lam[:, None] * w - O) @ R2_
    ### END SOLUTION


# %%
labkit.check("triangulate_stripe")

# %% [markdown]
# **Self-check.** Which pixels cannot be triangulated at all?
#
# <details><summary>Answer</summary>
#
# Those whose ray is parallel to the laser plane (the camera would look along the sheet) or
# meets it behind the camera. The camera must see the sheet from the side: the larger the
# angle between the rays and the sheet (the triangulation angle, set by the distance
# between camera and galvo), the smaller the depth error per pixel.
# </details>

# %% [markdown]
# ## 9. Accuracy: a standard ball and gauge blocks
#
# The paper checks its calibration by scanning a ceramic ball and two gauge blocks. The
# simulated ones are ray-cast: every pixel finds the nearest surface, and the sheet lights
# it only where nothing stands between it and the light's source (the laser's mirror
# image) — the ball casts a **shadow** on the plate behind it, and a block shadows its
# neighbour. Below: the ball ($\varnothing$ 25.4 mm, 40 mm in front of a plate) lit at
# three voltages, then the front gauge block on the back one.

# %%
from labkit.exercises.lab05.scene import ball_centres, gauge_centres, volts_crossing
from labkit.geometry import RigidTransform
from labkit.stripes import stripe_centres
from labkit.synthetic.galvo import Box, Sphere, make_gauge_blocks, render_objects

ball = Sphere(ball_centres(bench, [430.0])[0], BALL_DIAMETER / 2)
plate = Box(RigidTransform(np.eye(3), ball.centre + [0.0, 0.0, 45.0]), [90.0, 70.0, 10.0])
v_ball = volts_crossing(bench, ball.centre, BALL_DIAMETER / 2, step=0.1)
gauge = make_gauge_blocks(gauge_centres(bench, [100.0])[0], thickness=GAUGE_THICKNESS)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
k3 = [len(v_ball) // 4, len(v_ball) // 2, 3 * len(v_ball) // 4]
lit = sum(render_objects(bench, [ball, plate], v, supersample=2).astype(float) for v in v_ball[k3])
axes[0].imshow(np.clip(lit, 0, 255), cmap="gray")
axes[0].set_title("ball before a plate, 3 voltages: note the shadows")
v_gauge = volts_crossing(bench, gauge[0].T_world_box.t, 0.1)[0]
g_img = render_objects(bench, list(gauge), v_gauge, supersample=2)
axes[1].imshow(g_img, cmap="gray")
axes[1].set_title("gauge blocks: face 1 (front), face 2 (back)")
for ax in axes:
    ax.set_xlim(200, 460)
    ax.set_ylim(360, 120)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
plt.tight_layout()
plt.show()

# %% [markdown]
# We scan the ball alone (the plate's stripe would share rows with the ball's) at 0.1 V
# steps, find the stripe centres with the library's barycentre, and triangulate them with
# your function and the calibration of section 7.

# %%
tri_fn = yours_or_library(triangulate_stripe)
q_ball, u_ball = [], []
for v in v_ball:
    c = stripe_centres(render_objects(bench, [ball], v), background=20.0, half_window=4)
    q_ball.append(c)
    u_ball.append(np.full(len(c), v))
q_ball, u_ball = np.vstack(q_ball), np.concatenate(u_ball)
T_wg = cal.T_world_galvo.as_matrix()
P_g = tri_fn(
    q_ball,
    u_ball,
    camera.K,
    camera.dist_coeffs,
    T_cam_world.as_matrix(),
    T_wg,
    cal.volts_per_deg,
    cal.u0,
)
P_ball = cal.T_world_galvo.apply(P_g)  # galvo -> world
print(f"{len(P_ball)} points on the ball")

# %% [markdown]
# **Exercise 9.** Write `fit_ball(points)`: the sphere through `(N, 3)` points that
# minimises the **geometric** distances $\sum_i (|p_i - c| - r)^2$. Start from the
# algebraic fit — $|p|^2 = 2c\cdot p + k$ is linear in $(c, k)$, and $r^2 = k + |c|^2$ —
# then refine by Gauss–Newton (or `scipy.optimize.least_squares`). Return
# `(centre (3,), radius)`. On a noisy cap (all a scanner sees of a ball) the algebraic fit
# alone is biased.


# %%
def fit_ball(points):
    """(centre (3,), radius) minimising sum (|p_i - c| - r)^2, from the algebraic start."""
    ### BEGIN SOLUTION
    P = np.asarray(points, dtype=float)
    m = P.mean(axis=0)
    X = P - m
    A = np.column_stack([2 * X, np.ones(len(X))])
    sol, *_ = np.linalg.lstsq(A, np.sum(X**2, axis=1), rcond=None)
    c, r = sol[:3], np.sqrt(sol[3] + sol[:3] @ sol[:3])
    for _ in range(50):
        diff = X - c
        dist = np.linalg.norm(diff, axis=1)
        e = dist - r
        J = np.column_stack([-diff / dist[:, None], -np.ones(len(X))])
        step = np.linalg.lstsq(J, -e, rcond=None)[0]
        c, r = c + step[:3], r + step[3]
        if np.abs(step).max() < 1e-13 * max(1.0, abs(r)):
            break
    return c + m, float(r)
    ### END SOLUTION


# %%
labkit.check("fit_ball")

# %%
ball_fn = yours_or_library(fit_ball)
centre, radius = ball_fn(P_ball)
resid = np.linalg.norm(P_ball - centre, axis=1) - radius  # observed - fitted distance
print(
    f"diameter {2 * radius:.4f} mm (true {BALL_DIAMETER}), centre error "
    f"{np.linalg.norm(centre - ball.centre):.3f} mm, "
    f"RMS distance from the sphere {np.sqrt(np.mean(resid**2)):.3f} mm"
)

# %% [markdown]
# (The residuals here, as everywhere in labkit, are observed − predicted: a point's
# distance from the centre minus the radius.) From rendered images the diameter comes out
# a few tenths of a millimetre off and the points lie about a tenth of a millimetre (RMS)
# from the fitted sphere — much more than the 0.03 px of the flat stripes of section 2
# would suggest. On a curved surface the stripe's profile along a row is not
# symmetric (the sheet, 1 mm thick, meets the ball obliquely and the ball curves away
# inside it), and the row-wise barycentre turns that into systematic errors, smooth over
# the ball — which a fit to a cap (we see less than half the ball) turns into a shift of
# the centre towards the camera together with a larger radius. This is
# the size of the paper's own diameter errors, and the reason scanners extract stripe
# centres across the stripe, not along rows, on curved objects.
#
# **The paper's Figs. 8 and 11, over many calibrations.** To see trends rather than one
# draw of the noise, we repeat the whole thing: eight calibrations from the paper's scan
# with 0.1 px of stripe-centre noise, each then measuring the ball at five distances and
# the gauge blocks at six places across the field (0.05 px of noise on the measured
# stripes). At each place every laser plane that crosses both faces gives one thickness
# (the mean distance of face 1's points from the plane fitted to face 2, Eq. 21), so the
# right-hand plot has one point per laser plane, about forty in all. The bench here also
# has its mirror 2 mm off the shaft — as a real galvo's mirror is, by its thickness and
# mount — so the planes do not quite share one line, as the calibration model assumes.

# %%
real = make_galvo_bench("mirror_offset")
gauge_xs = (100.0, 130.0, 160.0, 190.0, 220.0, 250.0)
trials = metrology_trials(real, 8, np.random.default_rng(8), gauge_xs=gauge_xs)
spec_a = metrology_trials(
    real, 3, np.random.default_rng(8), gauge_xs=gauge_xs, use_volts_per_deg=real.ideal_volts_per_deg
)
fig, axes = plt.subplots(1, 2, figsize=(10, 4))
for t, style, label in ((trials, "o-", "calibrated a"), (spec_a, "s--", "specification a")):
    rms = np.sqrt(np.mean(t.diameter_error**2, axis=0))
    axes[0].semilogy(t.ball_distance, rms, style, label=label)
    order = np.argsort(t.gauge_angle)
    rms_g = np.sqrt(np.mean(t.thickness_error**2, axis=0))[order]
    axes[1].semilogy(t.gauge_angle[order], rms_g, style, ms=4, label=label)
axes[0].set_xlabel("distance of the ball from the camera (mm)")
axes[0].set_ylabel("RMS diameter error (mm)")
axes[0].set_title("ball: error against distance (Fig. 8)")
axes[1].set_xlabel("laser-plane angle θ from U₀ (°)")
axes[1].set_ylabel("RMS thickness error (mm)")
axes[1].set_title("gauge block: error against angle (Fig. 11)")
axes[1].axvspan(0, real.angle_deg(PAPER_VOLTS[-1])[0], color="0.9", label="calibrated angles")
for ax in axes:
    ax.grid(alpha=0.3, which="both")
    ax.legend()
plt.tight_layout()
plt.show()
print(
    f"a over the trials: {trials.a.mean():.5f} ± {trials.a.std():.5f} V/° "
    f"(truth {real.volts_per_deg:.5f}; the offset mirror biases the one-shaft model)"
)

# %% [markdown]
# Both of the paper's trends appear. **The farther the ball, the larger the diameter
# error** — a triangulation's depth error grows with the square of the distance for the
# same pixel error. **The larger the plane's angle, the larger the gauge error** — here
# because the calibration model (one shaft line) does not quite fit a mirror that sits off
# its shaft, and the misfit grows away from the calibrated angles (shaded); a scale factor
# error would also grow with the angle, since $\delta\theta = \theta\,\delta a / a$. With the
# specification's $a$ both errors are tens of times larger, and the thickness error grows
# steadily with the angle: the paper's correction of $a$ is not a detail.
#
# **Self-check.** Why does the gauge thickness barely depend on where
# the calibration puts the origin $O_G$?
#
# <details><summary>Answer</summary>
#
# The thickness is a difference of two depths measured with the same laser plane: a
# shifted plane moves both faces' points almost alike. It is sensitive to the plane's
# *angle* instead (the faces are at different depths, so a turned plane moves them
# differently) — hence the dependence on $\theta$ and $a$.
# </details>

# %% [markdown]
# ## 10. The same lab on hardware: `labkit capture scan`
#
# Nothing above needs the simulation except the images. The capture side of labkit drives
# a galvo over a serial line (`labkit.capture.GalvoController`, the protocol of
# `docs/galvo-protocol.md`, the reference Arduino firmware in `firmware/`) and records
# every frame with the voltage the D/A converter really applied. Here the galvo is
# `SimulatedGalvo`, which speaks the same protocol on a real pseudo-terminal. To keep the
# notebook quick the cell below scans three of the six stage positions (0, 10 and 20 mm);
# the command line does the paper's whole scan:
#
# ```
# labkit capture scan --port sim --source virtual --bench paper \
#     --voltages -5:5:6 --positions 0:25:6 --settle 0 --out galvo_scan/
# ```
#
# On a real bench, replace `--port sim --source virtual --bench paper` by your galvo's
# port (`--port /dev/ttyACM0`), your camera (`--source 0`) and `--manual-stage` (the
# command then asks you to move the stage at each position); calibrate the camera first
# with `labkit capture camera`, taking the last view with the board on the stage.

# %%
from labkit.capture import GalvoController
from labkit.capture.laser import VirtualScanner
from labkit.capture.scan import read_scan, scan


def scan_simulated_galvo(out):
    """Scan through SimulatedGalvo (a pseudo-terminal), 3 stage positions; None without one."""
    try:
        bench_hw = VirtualScanner(bench="paper", noise_std=2.0, rng=3)
    except OSError as exc:  # e.g. a sandbox without /dev/ptmx
        print(f"no pseudo-terminal here ({exc.strerror}): the hardware path is skipped")
        return None
    with bench_hw as vs, GalvoController(vs.port, timeout_s=2.0) as galvo:
        print(galvo.identify())
        scan(
            galvo,
            vs.camera,
            PAPER_VOLTS,
            positions=PAPER_POSITIONS[::2],
            stage=vs.stage,
            settle_s=0.0,
            out=out,
            meta={"truth": vs.truth()},
        )
    return read_scan(out)


frames = scan_simulated_galvo(tempfile.mkdtemp(prefix="lab05_scan_"))
if frames is not None:
    print(f"{len(frames)} frames; applied voltages {np.unique(frames.volts).round(4)} V")
    hw_px = [centre_fn(im, 100.0, 5) for im in frames.images]
    hw = calibrate_galvo_scanner(camera, hw_px, frames.volts, frames.positions, T_cam_world)
    print(hw)
    print(
        f"a error {100 * (hw.volts_per_deg / bench.volts_per_deg - 1):+.3f} % "
        "(the voltages are the DAC's 12-bit steps, as on hardware)"
    )

# %% [markdown]
# ## 11. Explore
#
# The bench, recalibrated on every change: the voltage and stage position choose the
# stripe shown; the stage tilt, the stripe noise and the scale factor used for measuring
# change the calibration and the ball's measured diameter. Tilt the stage and watch $a$
# and the origin drift while every stripe still looks perfect.

# %%
from labkit.widgets.galvo_bench import galvo_bench_explorer

galvo_bench_explorer()

# %% [markdown]
# ## Report questions
#
# Answer in a few sentences each, with numbers from this notebook.
#
# 1. The paper calibrates the laser planes with a precision linear stage instead of, say,
#    a second calibration target. What does the stage provide, and what did a 10° stage
#    misalignment do to $a$ and $O_G$ here (section 7)?
# 2. The paper finds $a = 0.958$ V/° against the specification's 1 V/° and blames the D/A
#    card. Name one other physical cause of a scale factor that differs from the manual,
#    and an experiment that would tell the two apart.
# 3. Why does the paper's Eq. 16 need a constraint, and why must the frame of Eq. 19 be
#    orthogonalised? What goes wrong numerically with Eq. 20?
# 4. Why is the ball's diameter error larger when the ball is farther (the paper's Fig. 8)?
#    Would more laser planes in the calibration help, or more stage positions?
# 5. The paper reports the gauge error growing with the plane's rotation angle (Fig. 11).
#    Give two mechanisms that produce this, and say which one this notebook's simulation
#    shows.
# 6. How would you calibrate a two-mirror (x–y) galvo scanner with the same idea?

# %% [markdown]
# ## What you did
#
# From rendered images and a simulated galvo you calibrated a laser scanner the way Yang
# et al. do — stripe barycentres, back-projection onto the stage's planes, one plane per
# voltage, the shaft, the frame, the scale factor — with the paper's loose ends made sound
# (a unit shaft with a sign, an orthonormal frame, signed angles, consistent units), and
# you measured a ball and gauge blocks with it. The scale factor came out below the
# specification for the reason the paper gives, and the paper's two accuracy trends
# appeared with their causes.

# %% [markdown]
# ## Your progress and handing in
#
# `labkit.check()` lists every exercise of this lab with its points: passed, failed or
# still to do. Before you hand in, save the notebook and, in JupyterLab's terminal (which
# opens in the labs folder), run
#
# ```
# labkit check 05_galvo_scanner.ipynb
# ```
#
# It runs the whole notebook in a fresh kernel, as the grader does, and checks every
# exercise: code that only worked because of a cell you ran earlier shows up there.

# %%
labkit.check()

# %%
print(f"notebook ran in {time.perf_counter() - t_start:.1f} s")

# %% tags=["instructor-only"]
# Instructor self-test: the master's solutions match the references on fresh random cases.
from labkit.exercises import get_lab

_rng = np.random.default_rng(0)
for _ex in get_lab("05").exercises:
    for _case in list(_ex.public_cases()) + list(_ex.hidden_cases(_rng)):
        _got = globals()[_ex.name](*_case.args, **dict(_case.kwargs))
        _out = _ex.judge(_got, _ex.reference(*_case.args, **dict(_case.kwargs)), _case)
        assert _out.passed, (_ex.name, _out.message)
print("master solutions agree with the reference on public and hidden cases")
