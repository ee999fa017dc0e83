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
# # Lab 02 — Zhang's method: calibrating a camera from a flat board
#
# In lab 01 you calibrated a camera from a 3-D rig. Most people calibrate with something much
# simpler: a printed chessboard, waved in front of the camera. Zhang (2000) showed how: every view
# of a flat board is a **homography** $H$ (a 3×3 matrix mapping board coordinates to pixels), and a
# few homographies determine the intrinsics $K$ in closed form. A non-linear refinement then adds
# lens distortion and polishes everything. OpenCV's `calibrateCamera`, MATLAB's Camera Calibrator
# and Bouguet's toolbox all work this way.
#
# **Plan.** Part A uses a virtual camera whose truth we know. You write the six bricks of the method
# (graded): the homography, Zhang's constraint matrix $V$, $K$ from $B$, the board poses, the linear
# distortion start and the residual of the refinement. The library's versions of the same bricks
# then run the full calibration, and we check that it recovers the truth to machine precision.
# Part B calibrates a real stereo camera from OpenCV's sample images, compares with published
# results, and shows how to judge a calibration.
#
# Reference: Z. Zhang, *A flexible new technique for camera calibration*, IEEE TPAMI 22(11), 2000,
# https://doi.org/10.1109/34.888718.
#
# **Learning objectives.** After this lab you can
#
# - fit the homography of a view of a flat board by the normalised DLT;
# - derive $K$ in closed form from two constraints per view on $B = K^{-T} K^{-1}$;
# - recover each board's pose from $K$ and $H$, with the nearest rotation;
# - start the distortion linearly and write the residuals that Levenberg–Marquardt minimises;
# - judge a calibration by its per-view errors, residual patterns, pose variety and σ, and read
#   published ± values correctly.
#
# **Prerequisites.** Lab 01 (the DLT, Hartley normalisation, the SVD, reprojection error, least
# squares with standard deviations). About three hours.
#
# As in lab 01, every cell between the exercises uses the library's own implementation, so the
# notebook runs from top to bottom at any time; a cell that needs one of *your* functions says so
# in one line until that exercise passes its check.

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import labkit
from labkit.calib import zhang
from labkit.plots import label_image_axes, legend_not_needed
from labkit.plots.calibration import plot_extrinsics, plot_per_view_rms, plot_residuals, plot_std
from labkit.synthetic import make_board_poses, make_camera, make_chessboard, synthesize_views

np.set_printoptions(precision=5, suppress=True)
IMAGE_SIZE = (640, 480)

# %% [markdown]
# # Part A — a virtual camera with known truth
#
# A camera without lens distortion first, so that each view of the board is an exact homography.
# The board has 9×6 inner corners on 25 mm squares; its corners are points $(X, Y, 0)$ in the
# board's own frame. Twelve poses are drawn at random, tilted 10–45° about different axes.

# %%
rng = np.random.default_rng(2)
cam = make_camera(rng, image_size=IMAGE_SIZE)  # the truth: K, no distortion
board = make_chessboard((9, 6), square_size=25.0)  # (54, 3), z = 0, in mm
poses = make_board_poses(rng, 12, board_points=board, camera=cam)  # T_cam_board per view
views = synthesize_views(cam, board, poses)  # 12 arrays of (54, 2) pixels, no noise
print("true K =\n", cam.K)

fig, ax = plt.subplots(figsize=(6, 4.5))
for i, q in enumerate(views[:6]):
    (line,) = ax.plot(q[:, 0], q[:, 1], ".", ms=3, label=f"view {i + 1}")
    ax.plot(*q[[0, 8, 53, 45, 0]].T, "-", lw=0.8, color=line.get_color())  # the board's outline
ax.set_xlim(-0.5, IMAGE_SIZE[0] - 0.5)
ax.set_ylim(IMAGE_SIZE[1] - 0.5, -0.5)
ax.set_aspect("equal")
ax.set_title("What the virtual camera sees (6 of 12 views)")
ax.set_xlabel("u (px)")
ax.set_ylabel("v (px)")
ax.legend(fontsize=9, ncol=2, loc="upper left", markerscale=3)
plt.show()


# %% [markdown]
# ## 1. The homography of one view
#
# A board point $(X, Y, 0)$ projects to $\lambda\,(u, v, 1)^T = K\,[r_1\; r_2\; t]\,(X, Y, 1)^T$:
# the third column of $R$ drops out because $Z = 0$. So $H = K [r_1\, r_2\, t]$, up to scale.
# Each correspondence gives two linear equations in the nine entries $h$ of $H$:
#
# $$\begin{bmatrix} X & Y & 1 & 0 & 0 & 0 & -uX & -uY & -u\\ 0 & 0 & 0 & X & Y & 1 & -vX & -vY &
# -v\end{bmatrix} h = 0 .$$
#
# Here $h = (H_{11}, H_{12}, H_{13}, H_{21}, \dots, H_{33})$ lists $H$ row by row (numpy:
# `H = h.reshape(3, 3)`). Stack the rows of all corners into $A h = 0$ and take $h$ as the right
# singular vector of $A$ with the smallest singular value, $\|h\| = 1$ (numpy:
# `h = np.linalg.svd(A)[2][-1]`, the last row of `Vt`).
#
# Pixels are in the hundreds and board coordinates in millimetres, so first **normalise** both
# point sets (Hartley, as in lab 01): for each set, with centroid $c$ and scale
# $s = \sqrt 2 / (\text{mean distance of the points from } c)$,
# $$T = \begin{bmatrix} s & 0 & -s c_x\\ 0 & s & -s c_y\\ 0 & 0 & 1\end{bmatrix},$$
# which moves the centroid to the origin and makes the mean distance $\sqrt 2$. With $T_s$ for the
# board points and $T_d$ for the pixels, fit $H_n$ on the normalised points and undo the
# normalisation: $H = T_d^{-1} H_n T_s$.
#
# **Exercise 1.** Write `fit_board_homography(src, dst)`: `src` is `(N, 2)` board points $(X, Y)$,
# `dst` is `(N, 2)` pixels. Return $H$ scaled so that `H[2, 2] == 1`.


# %%
def fit_board_homography(src, dst):
    """Normalised DLT: (N, 2) board points, (N, 2) pixels -> (3, 3) H with H[2, 2] = 1."""
    ### BEGIN SOLUTION
    src = np.asarray(src, dtype=float)[:, :2]
    dst = np.asarray(dst, dtype=float)

    def normaliser(p):
        c = p.mean(axis=0)
        s = np.sqrt(2) / np.sqrt(((p - c) ** 2).sum(axis=1)).mean()
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])

    Ts, Td = normaliser(src), normaliser(dst)
    sn = src @ Ts[:2, :2].T + Ts[:2, 2]
    dn = dst @ Td[:2, :2].T + Td[:2, 2]
    rows = []
    for (X, Y), (u, v) in zip(sn, dn, strict=True):
        rows.append([X, Y, 1, 0, 0, 0, -u * X, -u * Y, -u])
        rows.append([0, 0, 0, X, Y, 1, -v * X, -v * Y, -v])
    Hn = np.linalg.svd(np.array(rows))[2][-1].reshape(3, 3)
    H = np.linalg.inv(Td) @ Hn @ Ts
    return H / H[2, 2]
    ### END SOLUTION


# %%
labkit.check("fit_board_homography")

# %% [markdown]
# Your function on the first view, next to the library's `zhang.fit_homography` (until Exercise 1
# passes its check, this cell says so in one line; the cells after it do not need your code):

# %%
if labkit.ready("fit_board_homography"):
    H_mine = fit_board_homography(board[:, :2], views[0])
    print("your H for view 1 =\n", H_mine)
    H_lib = zhang.fit_homography(board, views[0])
    print(f"largest difference from the library's: {np.abs(H_mine - H_lib).max():.1e}")

# %% [markdown]
# From here on the notebook uses the library's versions of the six bricks (the same algorithms),
# so the rest runs even before your exercises pass. Without noise, the homography equals
# $K[r_1\,r_2\,t]$ up to scale, to machine precision:

# %%
Hs = [zhang.fit_homography(board, q) for q in views]
H_true = [cam.K @ np.column_stack([T.R[:, 0], T.R[:, 1], T.t]) for T in poses]
err_H = max(
    np.abs(H - Ht / Ht[2, 2]).max() / np.abs(H).max() for H, Ht in zip(Hs, H_true, strict=True)
)
print(f"largest relative difference from K [r1 r2 t]: {err_H:.1e}")

# %% [markdown]
# **Check yourself.** Why does `labkit.check` reject an H that fits the noisy corners just as
# well as the reference's, when it was computed without the normalisation?
#
# <details><summary>Answer</summary>
#
# With noise there is no exact solution, and the DLT minimises an *algebraic* error whose
# weighting depends on the coordinates: raw millimetres and pixels give a different (and
# worse-conditioned) problem than normalised ones, hence a different $H$. The exercise asks for
# the normalised DLT, so its $H$ must map the board like the normalised DLT's, to 0.005 px.
#
# </details>


# %% [markdown]
# ## 2. Two constraints per view: $V b = 0$
#
# $r_1$ and $r_2$ are orthonormal. With $h_i$ the columns of $H$ and $r_i \propto K^{-1} h_i$:
#
# $$h_1^T B\, h_2 = 0, \qquad h_1^T B\, h_1 = h_2^T B\, h_2, \qquad B = K^{-T} K^{-1}.$$
#
# ($B$ is called the *image of the absolute conic*, or "the conic" for short — hence the name
# `K_from_conic` in exercise 3. All you need here: it depends on $K$ only, and any non-zero
# multiple of it works as well.) Being symmetric, $B$ has six unknowns $b = (B_{11}, B_{12}, B_{22},
# B_{13}, B_{23}, B_{33})$, and $h_i^T B h_j = v_{ij}^T b$ with
#
# $$v_{ij} = \big(h_{i1}h_{j1},\; h_{i1}h_{j2} + h_{i2}h_{j1},\; h_{i2}h_{j2},\; h_{i3}h_{j1} +
# h_{i1}h_{j3},\; h_{i3}h_{j2} + h_{i2}h_{j3},\; h_{i3}h_{j3}\big)$$
#
# where $h_{ik}$ is entry $k$ of column $i$ (Zhang counts from 1; in numpy `H[k-1, i-1]`).
# Each view adds the rows $v_{12}^T$ and $(v_{11} - v_{22})^T$ to a matrix $V$.
#
# **Exercise 2.** Write `build_zhang_v(Hs)`: a list of $n$ homographies (`(3, 3)` arrays) in, the
# `(2n, 6)` matrix $V$ out, rows $v_{12}$ then $v_{11} - v_{22}$ for each view in turn. Use each
# $H$ as given (do not rescale it).


# %%
def build_zhang_v(Hs):
    """List of (3, 3) homographies -> (2V, 6) matrix V of Zhang's constraints."""

    ### BEGIN SOLUTION
    def v(H, i, j):
        a, b = H[:, i], H[:, j]
        return np.array(
            [
                a[0] * b[0],
                a[0] * b[1] + a[1] * b[0],
                a[1] * b[1],
                a[2] * b[0] + a[0] * b[2],
                a[2] * b[1] + a[1] * b[2],
                a[2] * b[2],
            ]
        )

    rows = []
    for H in Hs:
        H = np.asarray(H, dtype=float)
        rows.append(v(H, 0, 1))
        rows.append(v(H, 0, 0) - v(H, 1, 1))
    return np.array(rows)
    ### END SOLUTION


# %%
labkit.check("build_zhang_v")

# %% [markdown]
# $b$ is the null vector of $V$: the right singular vector of the smallest singular value. With 12
# views $V$ has 24 rows for 6 unknowns, 5 of them determined ($b$ has an arbitrary scale); without
# noise the smallest singular value is zero up to rounding, and the other five are clearly not.
# (The library first maps pixels to coordinates near 1, for the same reason as Hartley's
# normalisation; that changes $K$ by a known affine map, undone afterwards.)

# %%
N_pre = zhang.pixel_conditioning(Hs, IMAGE_SIZE)  # pixels -> about unit coordinates
V_all = zhang.zhang_v_matrix([N_pre @ H / np.linalg.norm(N_pre @ H) for H in Hs])
sv_V = np.linalg.svd(V_all, compute_uv=False)
print("V has shape", V_all.shape)
print(
    "singular values of V / the largest:",
    np.array2string(sv_V / sv_V[0], formatter={"float": "{:.1e}".format}),
)

# %% [markdown]
# **Check yourself.** How many views does Zhang's method need for $K$ with skew, and without?
#
# <details><summary>Answer</summary>
#
# $b$ has 6 entries and one free scale, so 5 unknowns; each view gives 2 equations. With skew
# that takes 3 views; with zero skew (the extra row $B_{12} = 0$) 2 views are enough — as long
# as the boards are not parallel (section 4's last example).
#
# </details>


# %% [markdown]
# ## 3. From $B$ to $K$
#
# $B = \lambda K^{-T} K^{-1}$ is known only up to the scale $\lambda$ (and the SVD may return $-B$,
# a negative $\lambda$). Zhang's Appendix B undoes it in closed form: every formula below gives the
# same result when $B$ is multiplied by any non-zero number, positive or negative (the computed
# $\lambda$ absorbs it). Writing
# $K = \begin{bmatrix}\alpha & \gamma & u_0\\ 0 & \beta & v_0\\ 0 & 0 & 1\end{bmatrix}$:
#
# $$v_0 = \frac{B_{12}B_{13} - B_{11}B_{23}}{B_{11}B_{22} - B_{12}^2},\quad
# \lambda = B_{33} - \frac{B_{13}^2 + v_0(B_{12}B_{13} - B_{11}B_{23})}{B_{11}},\quad
# \alpha = \sqrt{\lambda / B_{11}},$$
# $$\beta = \sqrt{\frac{\lambda B_{11}}{B_{11}B_{22} - B_{12}^2}},\quad
# \gamma = -\frac{B_{12}\,\alpha^2\beta}{\lambda},\quad
# u_0 = \frac{\gamma v_0}{\beta} - \frac{B_{13}\,\alpha^2}{\lambda}.$$
#
# **Exercise 3.** Write `K_from_conic(B)`: a symmetric `(3, 3)` $B$ of any scale and sign in, the
# `(3, 3)` $K$ out (with its skew $\gamma$; `K[2, 2] == 1`).


# %%
def K_from_conic(B):
    """(3, 3) B = lambda K^-T K^-1 (any scale, either sign) -> (3, 3) K."""
    ### BEGIN SOLUTION
    B = np.asarray(B, dtype=float)
    if B[0, 0] < 0:
        B = -B
    B11, B12, B22, B13, B23, B33 = B[0, 0], B[0, 1], B[1, 1], B[0, 2], B[1, 2], B[2, 2]
    v0 = (B12 * B13 - B11 * B23) / (B11 * B22 - B12**2)
    lam = B33 - (B13**2 + v0 * (B12 * B13 - B11 * B23)) / B11
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / (B11 * B22 - B12**2))
    gamma = -B12 * alpha**2 * beta / lam
    u0 = gamma * v0 / beta - B13 * alpha**2 / lam
    return np.array([[alpha, gamma, u0], [0, beta, v0], [0, 0, 1.0]])
    ### END SOLUTION


# %%
labkit.check("K_from_conic")

# %% [markdown]
# The whole closed form, homographies → $V$ → $b$ → $K$, is `zhang.intrinsics_from_homographies`.
# OpenCV assumes zero skew, and so do we (the default `skew=False` adds the row $B_{12} = 0$ to
# $V$, which is why two views are enough). Without noise it recovers the truth to machine precision:

# %%
K_closed = zhang.intrinsics_from_homographies(Hs, image_size=IMAGE_SIZE)
print("closed-form K =\n", K_closed)
print(f"largest relative error: {np.abs(K_closed - cam.K).max() / cam.K[0, 0]:.1e}")


# %% [markdown]
# ## 4. Where was the board? Extrinsics from $H$
#
# With $K$ known, $K^{-1} H$ is $[r_1\; r_2\; t]$ up to scale. Write $M = K^{-1} H$ with columns
# $m_1, m_2, m_3$; then
# $$r_1 = \lambda m_1,\quad r_2 = \lambda m_2,\quad t = \lambda m_3,\qquad \lambda = \pm 1 /
# \|m_1\|$$ (so that $\|r_1\| = 1$). $H$ may come with either sign, so choose the sign of $\lambda$
# that puts the board in front of the camera: $t_z = \lambda\, m_{3,z} > 0$. Then $r_3 = r_1 \times
# r_2$. With noise, $Q = [r_1\, r_2\, r_3]$ is not exactly a rotation; the nearest rotation (in the
# Frobenius norm) comes from its SVD $Q = U S W^T$ (numpy: `U, S, Wt = np.linalg.svd(Q)`):
# $R = U\, \mathrm{diag}(1, 1, \det(U W^T))\, W^T$, i.e. $U W^T$ with the last sign flipped if
# needed so that $\det R = +1$.
#
# **Exercise 4.** Write `pose_from_homography(K, H)` returning the tuple `(R, t)`: `R` a `(3, 3)`
# rotation, `t` a `(3,)` vector, the pose `T_cam_board` of the board in the camera frame.


# %%
def pose_from_homography(K, H):
    """(3, 3) K and H -> (R (3, 3), t (3,)) with t[2] > 0; R the nearest rotation (SVD)."""
    ### BEGIN SOLUTION
    M = np.linalg.solve(np.asarray(K, dtype=float), np.asarray(H, dtype=float))
    lam = 1.0 / np.linalg.norm(M[:, 0])
    if lam * M[2, 2] < 0:
        lam = -lam
    r1, r2, t = lam * M[:, 0], lam * M[:, 1], lam * M[:, 2]
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    return R, t
    ### END SOLUTION


# %%
labkit.check("pose_from_homography")

# %%
from labkit.geometry import rotation_angle_deg

poses_closed = [zhang.extrinsics_from_homography(K_closed, H) for H in Hs]  # (R, t) per view
rot_err_deg = max(rotation_angle_deg(R, T.R) for (R, t), T in zip(poses_closed, poses, strict=True))
t_err_mm = max(np.abs(t - T.t).max() for (R, t), T in zip(poses_closed, poses, strict=True))
print(f"largest rotation error: {rot_err_deg:.1e} deg")
print(f"largest translation error: {t_err_mm:.1e} mm")

# %% [markdown]
# **Check yourself.** $K^{-1} H$ gives $r_1, r_2, t$ up to one factor $\lambda$. Why must
# $\lambda$ sometimes be negative, and why is $[r_1\; r_2\; r_1 \times r_2]$ not returned as
# it is?
#
# <details><summary>Answer</summary>
#
# $H$ is known only up to scale, sign included; the sign that gives $t_z > 0$ puts the board in
# front of the camera, the other one behind it (and mirrors $r_1, r_2$). With noise, $r_1$ and
# $r_2$ are not exactly orthonormal, so the stacked matrix is not a rotation; the SVD gives the
# nearest one.
#
# </details>


# %% [markdown]
# ## 5. Lens distortion: a linear start
#
# Real lenses bend straight lines. OpenCV's (Brown–Conrady) model moves the ideal normalised point
# $(x, y)$ to $x_d = x(1 + k_1 r^2 + k_2 r^4) + \dots$ with $r^2 = x^2 + y^2$ (tangential and
# $k_3$ terms exist too); "normalised" means the pinhole image at unit depth, before $K$:
# $(x, y) = (X_c / Z_c, Y_c / Z_c)$ for a point in the camera frame. With $K$ and the poses from
# the closed form, the *ideal* (undistorted) pixels $(u, v) = (f_x x + u_0, f_y y + v_0)$ are
# known, and the observed distorted pixels $(\breve u, \breve v)$ are linear in $k_1, k_2$
# (Zhang's section 3.3, zero skew). Each point gives two equations, with $r$ computed from the
# *ideal* point, $x = (u - u_0)/f_x$, $y = (v - v_0)/f_y$:
#
# $$\begin{bmatrix}(u - u_0) r^2 & (u - u_0) r^4\\ (v - v_0) r^2 & (v - v_0) r^4\end{bmatrix}
# \begin{bmatrix}k_1\\ k_2\end{bmatrix} = \begin{bmatrix}\breve u - u\\ \breve v - v\end{bmatrix}.$$
#
# **Exercise 5.** Write `init_radial_distortion(K, q_ideal, q_observed)`: `K` is `(3, 3)` (zero
# skew), `q_ideal` and `q_observed` are `(N, 2)` pixels; return the array `[k1, k2]` of shape
# `(2,)`: stack the `2N` equations into a `(2N, 2)` matrix (any row order) and solve by linear least
# squares (`np.linalg.lstsq`).


# %%
def init_radial_distortion(K, q_ideal, q_observed):
    """Zhang's linear least squares for (k1, k2); K (3, 3), pixels (N, 2) -> array of 2."""
    ### BEGIN SOLUTION
    K = np.asarray(K, dtype=float)
    qi = np.asarray(q_ideal, dtype=float)
    qo = np.asarray(q_observed, dtype=float)
    du, dv = qi[:, 0] - K[0, 2], qi[:, 1] - K[1, 2]
    x, y = du / K[0, 0], dv / K[1, 1]
    r2 = x**2 + y**2
    D = np.zeros((2 * len(qi), 2))
    D[0::2, 0], D[0::2, 1] = du * r2, du * r2**2
    D[1::2, 0], D[1::2, 1] = dv * r2, dv * r2**2
    d = (qo - qi).ravel()
    return np.linalg.lstsq(D, d, rcond=None)[0]
    ### END SOLUTION


# %%
labkit.check("init_radial_distortion")

# %% [markdown]
# Now a camera *with* strong barrel distortion ($k_1 = -0.28$, $k_2 = 0.09$). If $K$ and the
# poses were exact, the linear solve would give $k_1, k_2$ exactly. In practice they come from the
# closed form, and the homographies of a curved board image are no longer exact (each absorbs part
# of the bending), so the linear $k_1, k_2$ can be far off — below even the sign of $k_1$ comes
# out wrong, because $k_1$ and $k_2$ trade off strongly against each other and the closed-form $K$
# is biased. That is fine: it is only the starting point, and the refinement of the next section
# converges from it to the truth.

# %%
from labkit.geometry import rvec_from_R
from labkit.models import BrownConrady, PinholeCamera

cam_d = PinholeCamera(
    531.3, 528.5, 331.1, 241.9, distortion=BrownConrady(k1=-0.28, k2=0.09), image_size=IMAGE_SIZE
)
poses_d = make_board_poses(np.random.default_rng(4), 12, board_points=board, camera=cam_d)
views_d = synthesize_views(cam_d, board, poses_d)
observed = np.vstack(views_d)

# (a) with the true K and poses
ideal_true = np.vstack([zhang.project_points(board, cam_d.K, None, T.rvec, T.t) for T in poses_d])
print("true k1, k2:            ", cam_d.dist_coeffs[:2])
print("linear, true K and poses:", zhang.fit_distortion_linear(cam_d.K, ideal_true, observed)[:2])

# (b) with the closed-form K and poses, as a calibration must
Hs_d = [zhang.fit_homography(board, q) for q in views_d]
K_closed_d = zhang.intrinsics_from_homographies(Hs_d, image_size=IMAGE_SIZE)
ideal = []
for H in Hs_d:
    R, t = zhang.extrinsics_from_homography(K_closed_d, H)
    ideal.append(zhang.project_points(board, K_closed_d, None, rvec_from_R(R), t))
k_lin_closed = zhang.fit_distortion_linear(K_closed_d, np.vstack(ideal), observed)[:2]
print("linear, closed-form start:", k_lin_closed)
print(f"closed-form fx = {K_closed_d[0, 0]:.2f} (true {cam_d.fx:.2f}): distortion biases it")

# %% [markdown]
# **Check yourself.** Why is $r$ computed from the *ideal* pixels, not the observed ones?
#
# <details><summary>Answer</summary>
#
# The model distorts the ideal point: $x_d = x\,(1 + k_1 r^2 + k_2 r^4)$ with $r$ the radius of
# the undistorted $x$. With $r$ from the observed point the equations describe another model,
# and the fitted $k_1, k_2$ come out wrong.
#
# </details>

# %% [markdown]
# ## 6. Refinement: the residual function
#
# The final step minimises the reprojection error over every parameter at once — the intrinsics
# $f_x, f_y, c_x, c_y, k_1, k_2$ and six pose parameters per view (rotation vector and translation):
#
# $$\min \sum_{\text{views } v}\sum_{\text{corners } i} \big\| q_{vi} - \pi(K, k, R_v, t_v,
# P_i)\big\|^2 .$$
#
# The prediction $\pi$ chains what you have seen: board point $P_i$ into the camera frame,
# $p = R_v P_i + t_v$; normalise, $x = p_x / p_z$, $y = p_y / p_z$; distort,
# $s = 1 + k_1 r^2 + k_2 r^4$ with $r^2 = x^2 + y^2$; to pixels (zero skew),
# $\hat u = f_x\, x s + c_x$, $\hat v = f_y\, y s + c_y$.
#
# Levenberg–Marquardt only needs the residual vector and its Jacobian. The Jacobian is sparse:
# a view's residuals depend on the intrinsics and on that view's pose only, so the library solves
# each step by reducing the normal equations to the intrinsics (a Schur complement, as in bundle
# adjustment).
#
# **Exercise 6.** Write `zhang_residuals(params, board, image_points)` for the model with $k_1,
# k_2$: `params = [fx, fy, cx, cy, k1, k2, rvec_1 (3), tvec_1 (3), ..., rvec_V, tvec_V]` (a flat
# array of `6 + 6V` numbers), `board` is `(N, 3)`, `image_points` a list of `V` arrays `(N, 2)`.
# Return the `(2NV,)` vector of **observed minus predicted** pixels, $(u - \hat u, v - \hat v)$ per
# corner, corner after corner, view after view (numpy: `(q - q_hat).ravel()` per view, then
# concatenate). Use `labkit.geometry.R_from_rvec` for the rotation.
#
# Observed minus predicted is labkit's sign for every residual (lab 01's `reprojection_error`,
# set in 2026 the other way round, accepted both); from here on only this sign passes, and the
# residual arrows of the figures below point from where the model puts a corner to where it was
# seen.

# %%
from labkit.geometry import R_from_rvec


def zhang_residuals(params, board, image_points):
    """Observed - predicted pixels for all views (model fx fy cx cy k1 k2), shape (2 N V,)."""
    ### BEGIN SOLUTION
    params = np.asarray(params, dtype=float)
    board = np.asarray(board, dtype=float)
    fx, fy, cx, cy, k1, k2 = params[:6]
    out = []
    for v, q in enumerate(image_points):
        rvec, tvec = params[6 + 6 * v : 9 + 6 * v], params[9 + 6 * v : 12 + 6 * v]
        p = board @ R_from_rvec(rvec).T + tvec
        x, y = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
        r2 = x**2 + y**2
        s = 1 + k1 * r2 + k2 * r2**2
        pred = np.column_stack([fx * x * s + cx, fy * y * s + cy])
        out.append((np.asarray(q, dtype=float) - pred).ravel())
    return np.concatenate(out)
    ### END SOLUTION


# %%
labkit.check("zhang_residuals")

# %% [markdown]
# ### The full calibration recovers the truth
#
# `zhang.calibrate_zhang` chains the six steps and refines with an analytic Jacobian. On the
# noise-free distorted views it recovers every parameter to machine precision:

# %%
cal_d = zhang.calibrate_zhang(board, views_d, IMAGE_SIZE, distortion="radial2")
print(cal_d)
print(f"K error: {np.abs(cal_d.K - cam_d.K).max() / cam_d.fx:.1e} (relative)")
print(f"k1, k2 error: {np.abs(cal_d.dist_coeffs[:2] - cam_d.dist_coeffs[:2]).max():.1e}")
print(f"RMS reprojection error: {cal_d.rms:.1e} px")

# %% [markdown]
# ### With noise: estimates, and how sure we are
#
# Add 0.3 px of Gaussian noise to every corner. The estimates move, and the calibration also says
# *by how much they could have moved*: the 1σ standard deviations from the covariance
# $\sigma^2 (J^T J)^{-1}$, where $\sigma^2$ is the residual variance. Compare the actual errors
# with the 1σ column: most should be within 1–2σ.
#
# The RMS reprojection error is defined as OpenCV defines it,
# $\sqrt{\sum \|q - \hat q\|^2 / N_\text{points}}$ (per point, not per coordinate), so for
# $\sigma = 0.3$ px noise expect about $0.3\sqrt 2 \approx 0.42$ px — a little less, because the
# fit absorbs part of the noise (78 parameters for 1296 residuals).

# %%
noisy = synthesize_views(cam_d, board, poses_d, noise_px=0.3, rng=np.random.default_rng(5))
cal_n = zhang.calibrate_zhang(board, noisy, IMAGE_SIZE, distortion="radial2")
truth = dict(
    fx=cam_d.fx,
    fy=cam_d.fy,
    cx=cam_d.cx,
    cy=cam_d.cy,
    k1=cam_d.dist_coeffs[0],
    k2=cam_d.dist_coeffs[1],
)
print(f"{'':>4} {'truth':>11} {'estimate':>11} {'error':>9} {'1 sigma':>9} {'error/sigma':>11}")
for name, value in zip(cal_n.param_names, cal_n.params, strict=True):
    s = cal_n.std[name]
    e = value - truth[name]
    print(f"{name:>4} {truth[name]:11.5f} {value:11.5f} {e:9.5f} {s:9.5f} {e / s:11.2f}")
print(f"RMS = {cal_n.rms:.3f} px")

# %% [markdown]
# **Check yourself.** The refinement reports σ(fx) = 0.5 px. Another calibration of the same
# camera gives an fx 2 px away. Are the two consistent?
#
# <details><summary>Answer</summary>
#
# Probably not: the difference of two independent estimates has σ ≈ 0.5·√2 ≈ 0.7 px, so 2 px is
# nearly 3σ. Before blaming the camera, check what changed — the views, the corner detector, the
# lens model, or the square size (only $t$ depends on it).
#
# </details>

# %% [markdown]
# ### Diagnostics
#
# Four pictures judge a calibration. **Per-view error**: a view far above the others (drawn in red
# when there is one; none here) has a bad detection or a blurred image. **Residual vectors**
# (magnified; the factor is in the title): without structure they are just noise; a swirl or arrows
# pointing outwards at the image corners mean a missing distortion term. **Extrinsics in 3-D**:
# boards (or camera positions) should be varied in tilt and cover the field of view.
# **Parameter uncertainty** (the separate bar chart, σ as % of each value): a large relative σ
# flags a poorly determined parameter. Here it is $k_2$, whose σ is most of its value: on this
# small field of view $k_2$ is hard to tell apart from $k_1$; $f$ and $c$ are known to a fraction
# of a percent.

# %%
fig = plt.figure(figsize=(10, 8.5))
plot_per_view_rms(cal_n, fig.add_subplot(2, 2, 1), view_colors=True)
legend_not_needed(
    plot_residuals(cal_n, fig.add_subplot(2, 2, 2)), "arrows coloured by view, like the bars"
)
plot_extrinsics(cal_n, fig.add_subplot(2, 2, 3, projection="3d"), frame="camera")
plot_extrinsics(cal_n, fig.add_subplot(2, 2, 4, projection="3d"), frame="board")
fig.tight_layout()

# %%
plot_std(cal_n)
plt.show()

# %% [markdown]
# ### When it cannot work: all boards parallel
#
# If every view shows the board at the same tilt (only shifted), all views give the *same*
# constraints on $B$ and $V$ loses rank: the focal length and principal point are not determined.
# The library checks for this before solving and says what to do:

# %%
from labkit.errors import DegenerateConfigurationError
from labkit.geometry import R_from_euler, RigidTransform

R_same = R_from_euler("x", [20], degrees=True)
parallel = [
    RigidTransform(R_same, [dx, dy, 600.0])
    for dx, dy in [(-120, -80), (-60, -60), (-90, -20), (-40, -90)]
]
try:
    zhang.calibrate_zhang(
        board, synthesize_views(cam, board, parallel), IMAGE_SIZE, distortion="none"
    )
except DegenerateConfigurationError as exc:
    print("DegenerateConfigurationError:", exc)

# %% [markdown]
# # Part B — a real stereo camera
#
# OpenCV ships 13 image pairs of a 9×6 chessboard seen by a stereo camera (J.-Y. Bouguet's "fifth
# calibration example"; the data set's `PROVENANCE.md` has the details). We detect the corners,
# calibrate both cameras and the pair, and compare with two published results.

# %%
import cv2

from labkit.calib.stereo import align_corner_order, calibrate_stereo
from labkit.data import dataset_path
from labkit.targets import detect_board

folder = dataset_path("opencv_stereo_chessboard")
names, left, right = [], [], []
for path in sorted(folder.glob("left*.jpg")):
    det_l = detect_board(cv2.imread(str(path), cv2.IMREAD_GRAYSCALE), (9, 6))
    det_r = detect_board(
        cv2.imread(str(folder / path.name.replace("left", "right")), cv2.IMREAD_GRAYSCALE), (9, 6)
    )
    if det_l.found and det_r.found:
        names.append(path.stem[4:])
        left.append(det_l.corners)
        right.append(det_r.corners)
    else:
        print(path.name, det_l.reason or det_r.reason)
# a corner grid looks the same turned 180 degrees; detect_board anchors the order to the squares'
# colours, and this guards against corners from a detector that does not
right = align_corner_order(left, right)
print(f"{len(left)} pairs with the board found in both images")

img = cv2.imread(str(folder / "left01.jpg"), cv2.IMREAD_GRAYSCALE)
fig, ax = plt.subplots(figsize=(6, 4.5))
ax.imshow(img, cmap="gray")
ax.plot(left[0][:, 0], left[0][:, 1], "r.-", ms=4, lw=0.6, label="detected corners, in order")
ax.plot(*left[0][0], "yo", ms=7, label="first corner")
label_image_axes(ax, "left01: detected corners (first corner in yellow)")
ax.legend(loc="lower right", fontsize=9)
plt.show()

# %% [markdown]
# ### Calibrate each camera and the pair
#
# Bouguet's toolbox estimates $k_1, k_2, p_1, p_2$ with $k_3 = 0$ — the library's model
# `"brown4"` (OpenCV: `CALIB_FIX_K3`). His squares are **30 mm**.
# `calibrate_stereo` refines both cameras' intrinsics, the relative pose
# `T_right_left` $= (R, t)$ with $p_\text{right} = R\,p_\text{left} + t$ (OpenCV's $R, T$),
# and every board pose jointly. Because the two cameras
# then share each board pose, the intrinsics differ from the single-camera ones printed first:
# by up to about a pixel here (the last lines print each difference and its single-camera σ).

# %%
board30 = make_chessboard((9, 6), square_size=30.0)
cal_l = zhang.calibrate_zhang(board30, left, IMAGE_SIZE, distortion="brown4")
cal_r = zhang.calibrate_zhang(board30, right, IMAGE_SIZE, distortion="brown4")
st = calibrate_stereo(board30, left, right, IMAGE_SIZE, distortion="brown4")
print(cal_l)
print(cal_r)
print(st)
for c, single in (("left", cal_l), ("right", cal_r)):
    single_value = dict(zip(single.param_names, single.params, strict=True))
    diffs = ", ".join(
        f"{p} {st.params[st.param_names.index(f'{c}.{p}')] - single_value[p]:+.2f}"
        f" (σ {single.std[p]:.2f})"
        for p in ("fx", "fy", "cx", "cy")
    )
    print(f"{c}: stereo minus single-camera, px: {diffs}")

# %% [markdown]
# ### Side by side with Bouguet and OpenCV
#
# Bouguet's published numbers (all 14 pairs, his own corner extractor) print **± about 3σ**;
# labkit prints **1σ** (as do OpenCV's `stdDeviations` outputs). So compare Bouguet's ± with our
# **3σ** column, not with the 1σ one: they agree closely. Our stereo estimates (13 pairs, OpenCV's
# corner detector) differ from his by less than his ±, i.e. within about 3σ — up to about a pixel
# for $c_x$, a few tenths of a pixel for $f$: normal between corner detectors and image subsets.
# The last line checks that. OpenCV's shipped `left_intrinsics.yml` used a different model (fixed
# aspect ratio $f_x = f_y$, five coefficients including $k_3 = 0.238$, not shown), so expect only
# rough agreement with it (its $k_2$ even has the other sign: $k_2$ and $k_3$ trade off).

# %%
bouguet = {  # PROVENANCE.md: Bouguet's stereo calibration; the +- values are about 3 sigma
    "left": dict(
        fx=(533.52331, 0.83147),
        fy=(533.52699, 0.84055),
        cx=(341.60376, 1.23937),
        cy=(235.19287, 1.20470),
        k1=(-0.28838, 0.00621),
        k2=(0.09714, 0.02155),
        p1=(0.00109, 0.00028),
        p2=(-0.00030, 0.00034),
    ),
    "right": dict(
        fx=(536.81377, 0.87631),
        fy=(536.47649, 0.86541),
        cx=(326.28657, 1.31444),
        cy=(250.10121, 1.16609),
        k1=(-0.28943, 0.00486),
        k2=(0.10690, 0.00883),
        p1=(-0.00059, 0.00022),
        p2=(0.00014, 0.00055),
    ),
}
opencv_left = dict(
    fx=535.9157,
    fy=535.9157,
    cx=342.2832,
    cy=235.5708,
    k1=-0.26637,
    k2=-0.03859,
    p1=0.00178,
    p2=-0.00028,
)

std = st.std
rvec_rl, t_rl = st.T_right_left.rvec, st.T_right_left.t
std_r = [std[n] for n in ("rx", "ry", "rz")]
std_t = [std[n] for n in ("tx", "ty", "tz")]
print(
    f"{'':>9} {'labkit':>10} {'1 sigma':>8} {'3 sigma':>8} | "
    f"{'Bouguet':>10} {'+-(~3s)':>8} | {'OpenCV yml':>10}"
)
for cam_name in ("left", "right"):
    for p in ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"):
        ours = st.params[st.param_names.index(f"{cam_name}.{p}")]
        s = std[f"{cam_name}.{p}"]
        b, bs = bouguet[cam_name][p]
        ocv = f"{opencv_left[p]:10.4f}" if cam_name == "left" else ""
        print(
            f"{cam_name + '.' + p:>9} {ours:10.4f} {s:8.4f} {3 * s:8.4f} | "
            f"{b:10.4f} {bs:8.4f} | {ocv}"
        )
om_b, om_bs = [0.00669, 0.00452, -0.00350], [0.00270, 0.00308, 0.00029]
T_b, T_bs = [-99.80198, 1.12443, 0.05041], [0.14200, 0.11352, 0.49773]
for k in range(3):
    print(
        f"{'om_' + 'xyz'[k]:>9} {rvec_rl[k]:10.5f} {std_r[k]:8.5f} "
        f"{3 * std_r[k]:8.5f} | {om_b[k]:10.5f} {om_bs[k]:8.5f} |"
    )
for k in range(3):
    print(
        f"{'T_' + 'xyz'[k] + ' mm':>9} {t_rl[k]:10.4f} {std_t[k]:8.4f} "
        f"{3 * std_t[k]:8.4f} | {T_b[k]:10.4f} {T_bs[k]:8.4f} |"
    )
print(f"baseline {st.baseline:.2f} mm, stereo RMS {st.rms:.3f} px")
ratios = [
    abs(st.params[st.param_names.index(f"{c}.{p}")] - bouguet[c][p][0]) / bouguet[c][p][1]
    for c in bouguet
    for p in bouguet[c]
]
ratios += [abs(rvec_rl[k] - om_b[k]) / om_bs[k] for k in range(3)]
ratios += [abs(t_rl[k] - T_b[k]) / T_bs[k] for k in range(3)]
print(f"largest |labkit - Bouguet| / Bouguet's +-: {max(ratios):.2f} (< 1: within his ~3 sigma)")

# %% [markdown]
# ### The square-size trap: 25 mm or 30 mm?
#
# OpenCV's `left_intrinsics.yml` says the squares are 25 mm; Bouguet, who took the pictures, says
# 30 mm. Does it matter? The intrinsics do not depend on the square size at all (scaling the board
# scales every $t_v$ by the same factor and leaves every pixel where it was). The translations do:
# with the wrong size, the baseline comes out 25/30 of the truth.

# %%
st25 = calibrate_stereo(make_chessboard((9, 6), 25.0), left, right, IMAGE_SIZE, distortion="brown4")
print(f"fx (left): 30 mm board {st.camera.fx:.6f}, 25 mm board {st25.camera.fx:.6f}")
print(f"t: 30 mm board {st.T_right_left.t}, 25 mm board {st25.T_right_left.t}")
print(f"ratio of baselines {st25.baseline / st.baseline:.6f} (25/30 = {25 / 30:.6f})")

# %% [markdown]
# ### Same corners, same model: OpenCV agrees
#
# `cv2.calibrateCamera` solves the same least-squares problem. On the same corners with matching
# flags (and tight stopping criteria: OpenCV's defaults stop early) both reach the same optimum.

# %%
crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 1000, 1e-15)
obj32 = [board30.astype(np.float32)] * len(left)  # OpenCV wants float32 points
img32 = [q.astype(np.float32) for q in left]  # (the detected corners are float32)
rms_cv, K_cv, d_cv = cv2.calibrateCamera(
    obj32, img32, IMAGE_SIZE, None, None, flags=cv2.CALIB_FIX_K3, criteria=crit
)[:3]
print(f"RMS: labkit {cal_l.rms:.10f}   OpenCV {rms_cv:.10f}")
print(f"largest relative difference in K: {np.abs(cal_l.K - K_cv).max() / K_cv[0, 0]:.1e}")
dk = np.abs(cal_l.dist_coeffs[:4] - d_cv.ravel()[:4]).max()
print(f"largest difference in k1 k2 p1 p2: {dk:.1e}")

# %% [markdown]
# ### Diagnostics of the real calibration (left camera)

# %%
fig = plt.figure(figsize=(10, 8.5))
plot_per_view_rms(cal_l, fig.add_subplot(2, 2, 1), labels=names, view_colors=True)
legend_not_needed(
    plot_residuals(cal_l, fig.add_subplot(2, 2, 2)), "arrows coloured by view, like the bars"
)
plot_extrinsics(cal_l, fig.add_subplot(2, 2, 3, projection="3d"), frame="camera")
plot_extrinsics(cal_l, fig.add_subplot(2, 2, 4, projection="3d"), frame="board")
fig.tight_layout()
print(cal_l.summary())

# %% [markdown]
# ### Explore: which views matter?
#
# Toggle views off and on (a view in use is blue with a tick, a view left out grey with a cross);
# every change recalibrates the left camera. Try: keep only 2–3 views and watch the σ of
# $c_x, c_y$ grow; switch the lens model to `none` and see the residual vectors organise into a
# pattern; raise the added noise and see all σ grow in proportion. *Reset* brings every view
# back. The buttons carry the image numbers: there is no 10 because the board was not found in
# both images of pair 10 (the detection cell above printed which image and why). The bars and
# the residual arrows share one colour per view.

# %%
from labkit.widgets.zhang_views import zhang_views_explorer

zhang_views_explorer(board30, left, IMAGE_SIZE, labels=names, distortion="brown4")

# %% [markdown]
# **Check yourself.**
#
# 1. A paper reports $f_x = 533.5 \pm 0.8$ px. Your calibration gives $534.6 \pm 0.3$ px (1σ).
#    Do they disagree?
# 2. You calibrate with the wrong square size (25 mm instead of 30 mm). Which of $K$, the
#    distortion, the board poses and the stereo baseline change?
#
# <details><summary>Answers</summary>
#
# 1. It depends on what ± means. If the paper's ± is about 3σ (as Bouguet's), its σ is about
#    0.27 px and the difference of 1.1 px is about 1.1 / √(0.27² + 0.3²) ≈ 2.7σ: suspicious. If
#    it is 1σ, the difference is about 1.3σ: consistent.
# 2. Only the translations: every $t$ and the baseline scale by 25/30. $K$, the distortion and
#    the rotations do not depend on the board's size.
#
# </details>

# %% [markdown]
# ## Summary
#
# - Each view of a flat board is a homography $H = K[r_1\,r_2\,t]$; two constraints per view on
#   $B = K^{-T}K^{-1}$ give $K$ in closed form, then each view's pose.
# - Distortion starts from a linear solve; Levenberg–Marquardt over all parameters, with a sparse
#   Jacobian, finishes the job and gives standard deviations.
# - Judge a calibration by per-view errors, residual patterns, pose variety and σ — and read
#   published ± values carefully (1σ or 3σ?) and check the square size before trusting $T$.
#
# Lab 03 measures errors properly: train/test splits and errors in image and object space.
#
# **Your progress.** The cell below checks every exercise of this lab and adds up the points of
# the public checks. Then save the notebook and, in JupyterLab's terminal (*File > New >
# Terminal*; it opens in the labs folder), run `labkit check 02_zhang_method.ipynb` — it runs the
# whole notebook in a fresh kernel, as the grader does — and hand it in as your course asks.

# %%
labkit.check()

# %% tags=["instructor-only"]
# Instructor self-test: the master's solutions match the library on fresh random cases.
from labkit.exercises import get_lab

_rng = np.random.default_rng(0)
for _ex in get_lab("02").exercises:
    for _case in list(_ex.public_cases()) + list(_ex.hidden_cases(_rng)):
        _got = globals()[_ex.name](*_case.args, **dict(_case.kwargs))
        _out = _ex.judge(_got, _ex.reference(*_case.args, **dict(_case.kwargs)), _case)
        assert _out.passed, (_ex.name, _out.message)
print("master solutions agree with the reference on public and hidden cases")
