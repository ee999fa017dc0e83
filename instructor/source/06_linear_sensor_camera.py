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
# # Lab 06 — A motion-capture camera with linear sensors
#
# A motion-capture camera of the PhaseSpace kind has no image. Behind its front plate sit two
# **linear sensors** — single rows of pixels — each behind its own slit. An LED beacon lights
# one spot on each row, so each sensor reports one number $\xi$ per beacon, and a camera two.
# Several cameras together locate a beacon in 3-D hundreds of times a second. This lab
# calibrates such a camera the way a student team at Texas A&M did in 2009: A. Soto and
# Z. Sunberg (PSONA team, Texas A&M University), *PhaseSpace Optical Navigation Development &
# Multi-UAV Closed-Loop Control Demonstration*, telecon with Boeing, 7 December 2009. We read
# their slides as you would read any talk: the equations were images and are lost, the
# "true camera" table is blank, one formula is misprinted. We rebuild all of it.
#
# **Learning objectives.** After this lab you can
#
# 1. derive the projection of a linear sensor from its geometry and check it two independent
#    ways;
# 2. recover numbers a talk does not print from the percentages it does;
# 3. calibrate the camera by GLSDC (Gaussian least-squares differential correction) and read
#    its covariance: which parameters the data determine and which they only couple;
# 4. locate a beacon from the planes its readings define;
# 5. calibrate a whole system of cameras and a moving beacon rig, and find the directions no
#    measurement can see (the gauge).
#
# **Prerequisites.** Lab 01 (GLSDC, $\Delta x = (H^\top W H)^{-1} H^\top W \Delta y$,
# covariance $(H^\top W H)^{-1}$), NumPy, and rotations $b = R u + t$ (Lab 00). About two
# hours.
#
# The notebook cites the talk's slides by number ("slide 10"), but you do not need the
# slides: every number used is quoted here.
#
# Lengths are in inches and angles in degrees, as in the talk. Each exercise is a function:
# write it, run the `labkit.check("name")` cell under it, and ask `labkit.hint("name")` when
# stuck. The cells between exercises use the library's implementation, so *Run All* reaches
# the end at any time; cells that show *your* result say so in one line until your function
# is written. The last section shows your progress and how to hand in.

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import HTML, display

import labkit
from labkit.calib.glsdc import glsdc_step
from labkit.calib.linear_sensor import (
    calibrate_linear_camera,
    simulation_study,
    triangulate_beacons,
)
from labkit.calib.mocap_system import (
    calibrate_system,
    gauge_names,
    gauge_null_space,
    initialize_system,
    system_jacobian,
    system_param_names,
)
from labkit.diagnostics.percent import percent_error, simplest_true_value
from labkit.exercises.lab06.scene import (
    BEACONS_CAM,
    BEACONS_WORLD,
    IDEAL,
    NOISE_SIGMA,
    PARAMS,
    SLIDE10_PERCENT,
    SLIDE11_PERCENT,
    TRUE,
    look_at,
    make_rig_system,
)
from labkit.models.linear_sensor import LinearSensor
from labkit.widgets.linear_sensor import draw_section_figure

np.set_printoptions(precision=5, suppress=True)
SYMBOL = {"alpha": "α", "beta": "β", "s_x": "sₓ′", "s_z": "s_z", "p_x": "pₓ′", "p_z": "p_z"}


def yours(fn, *args):
    """Call one of your exercise functions; say so in one line while it is not written."""
    try:
        return fn(*args)
    except NotImplementedError:
        print(f"(write `{fn.__name__}` above to see your own result here)")
        return None


def table(head, rows):
    """Show a small HTML table."""
    h = "".join(f"<th>{x}</th>" for x in head)
    b = "".join("<tr>" + "".join(f"<td>{x}</td>" for x in r) + "</tr>" for r in rows)
    display(HTML(f"<table><tr>{h}</tr>{b}</table>"))


# %% [markdown]
# ## 1. One linear sensor behind a slit
#
# The camera frame has x right, y down and z forward (out of the front plate); its origin is
# the *mounting point* $u_0$. Slide 7 names six intrinsic parameters per sensor:
#
# | symbol | in code | meaning |
# |---|---|---|
# | $\alpha$ | `alpha` | angle of the sensor's axis from horizontal (x) in the ideal plane (⊥ z) |
# | $\beta$ | `beta` | angle between the sensor and the ideal plane (a tilt towards z) |
# | $s_{x'}$ | `s_x` | distance from the mount to the sensor centre along the sensor's axis |
# | $s_z$ | `s_z` | depth of the sensor centre |
# | $p_{x'}$ | `p_x` | distance from the mount to the pinhole (the slit) along the sensor's axis |
# | $p_z$ | `p_z` | depth of the pinhole |
#
# The sensor axis is $e = (\cos\alpha, \sin\alpha, 0)$. The "pinhole" of a linear sensor is a
# **slit** (a cylindrical lens) along $e_\perp = (-\sin\alpha, \cos\alpha, 0)$: it focuses the
# light of a beacon into a line across the sensor, wherever the beacon is along the slit.
# So a beacon's position along $e_\perp$ does not matter, and everything happens in the
# sensor's **section**, the plane spanned by $e$ and the optical axis $e_z$. A camera-frame
# point $b$ has the section coordinates $(b \cdot e,\ b_z)$. In the section:
#
# * the slit is the point $P = (p_{x'}, p_z)$;
# * the sensor is the line $S + \xi\, d$ through its centre $S = (s_{x'}, s_z)$, with
#   direction $d = (\cos\beta, \sin\beta)$; the reading $\xi$ is the signed distance from the
#   centre;
# * the ray from the beacon through the slit is $P - t\, g$ ($t > 0$), with
#   $g = (g_x, g_z) = (b \cdot e - p_{x'},\ b_z - p_z)$.
#
# The ray meets the sensor where $S + \xi d = P - t g$, that is $\xi\, d + t\, g = P - S =
# (\delta, f)$: two linear equations in $\xi$ and $t$. Cramer's rule solves them. With the
# intermediate values slide 8 names ($b_0$, $f$, $\delta$), here are its four equations:
#
# $$b_0 = R\,(u - u_0), \qquad f = p_z - s_z, \qquad \delta = p_{x'} - s_{x'}, \qquad
# \xi = \frac{\delta\, g_z - f\, g_x}{g_z \cos\beta - g_x \sin\beta},$$
#
# where $u$ is the beacon and $R$ the camera's rotation (from its Euler angles), and
# $g_x = b_0 \cdot e - p_{x'}$, $g_z = b_0 \cdot e_z - p_z$. For $\beta = 0$ this is the pinhole
# law $\xi = \delta - f\, g_x / g_z$. It is a pinhole camera with focal length $f$ at the
# slit, its image projected onto the sensor axis. The minus sign is there because the image
# through a slit is inverted.
#
# **Exercise 1.** Write `sensor_reading(sensor, points_cam)`. `sensor` is the `(6,)` array
# `[alpha, beta, s_x, s_z, p_x, p_z]` (degrees, inches) and `points_cam` the `(N, 3)` beacons
# in the camera frame. Return the `(N,)` readings $\xi$.


# %%
def sensor_reading(sensor, points_cam):
    """(6,) sensor [alpha, beta, s_x, s_z, p_x, p_z] and (N, 3) points -> (N,) readings xi."""
    ### BEGIN SOLUTION
    alpha, beta, s_x, s_z, p_x, p_z = np.asarray(sensor, dtype=float)
    a, b = np.radians(alpha), np.radians(beta)
    pts = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    gx = pts @ e - p_x
    gz = pts[:, 2] - p_z
    f, delta = p_z - s_z, p_x - s_x
    return (delta * gz - f * gx) / (gz * np.cos(b) - gx * np.sin(b))
    ### END SOLUTION


# %%
labkit.check("sensor_reading")

# %% [markdown]
# **Two independent checks.** First, a direct intersection in 3-D, with no section
# coordinates: the rays from a beacon $b$ through the slit line fill the plane with normal
# $m = e_\perp \times (b - P)$, and that plane cuts the sensor line $S + \xi d$ (in 3-D) at
# $\xi = m \cdot (P - S) / (m \cdot d)$. Second, for $\beta = 0$: OpenCV's
# `cv2.projectPoints` with a camera of focal length $f$ placed at the slit gives an image
# point $q$, and $\xi = \delta - e \cdot q$.

# %%
import cv2

true1 = TRUE.sensors[0]  # the talk's "true" sensor 1 (section 2 recovers it)
m = np.cross(true1.slit, BEACONS_CAM - true1.pinhole)
xi_direct = (m @ (true1.pinhole - true1.centre)) / (m @ true1.direction)
xi_model = true1.measure(BEACONS_CAM)
print(f"model vs direct 3-D intersection: max |diff| = {np.abs(xi_model - xi_direct).max():.1e} in")

flat = true1.replace(beta=0.0)
K = np.array([[flat.f, 0, 0], [0, flat.f, 0], [0, 0, 1.0]])
q, _ = cv2.projectPoints(BEACONS_CAM.reshape(-1, 1, 3), np.zeros(3), -flat.pinhole, K, np.zeros(5))
xi_cv = flat.delta - q.reshape(-1, 2) @ flat.axis[:2]
print(
    f"beta = 0, model vs cv2.projectPoints: {np.abs(flat.measure(BEACONS_CAM) - xi_cv).max():.1e}"
)
mine = yours(sensor_reading, true1.params, BEACONS_CAM)
if mine is not None:
    print(f"your sensor_reading vs the model: {np.abs(mine - xi_model).max():.1e} in")

# %% [markdown]
# Here is the section of sensor 1 with one beacon 60 in away. On the left it is to scale,
# and the camera is a dot. On the right is the inside of the camera: the slit in the front
# plate, the slightly tilted sensor, the ray and the reading.

# %%
fig, xi = draw_section_figure(true1, [6.0, -4.0, 60.0])
display(fig)
plt.close("all")

# %% [markdown]
# **Self-check.** A beacon moves 10 in along the slit direction
# $e_\perp$. How does the reading change? And what if the sensor is moved along $e_\perp$?
#
# <details><summary>Answer</summary>
#
# Neither changes anything. The slit spreads the light along $e_\perp$, so only the
# section coordinates $(b \cdot e, b_z)$ enter $\xi$. This is also why slide 7 gives the
# positions of the slit and the sensor only *along the sensor's axis* ($p_{x'}$, $s_{x'}$)
# and in depth. A position across the axis would be a parameter no reading could see.
# </details>
#
# **Self-check.** Why does a camera need *two* sensors?
#
# <details><summary>Answer</summary>
#
# One reading places the beacon on a plane, so two readings place it on a line. Two sensors
# at $\alpha = \mp 45°$ act like the two image coordinates of an ordinary camera. A second
# camera then fixes the position along the line (section 5).
# </details>

# %% [markdown]
# ## 2. Reading the talk: the true camera from a table of percentages
#
# The simulation of slides 9–11 started GLSDC at an "ideal camera". It generated the
# readings of eight beacons from a biased "true camera" and compared. The true camera's table
# is blank in the slides. But slide 10 prints the error of the ideal camera against the true
# one, $100\,|{\rm ideal} - {\rm true}| / |{\rm true}|$:
#
# | error (ideal) | sensor 1 | sensor 2 |
# |---|---|---|
# | $\alpha$ | 5.263 % | 7.143 % |
# | $\beta$ | 100.0 % | 100.0 % |
# | $s_{x'}$ | 2.210 % | 1.724 % |
# | $s_z$ | 4.762 % | 5.263 % |
# | $p_{x'}$ | 0.568 % | 1.667 % |
# | $p_z$ | 0.556 % | 1.630 % |
#
# The ideal values are $\alpha = \mp 45°$, $\beta = 0$, $s_{x'} = p_{x'} = 1.77$ in,
# $s_z = 0.100$ in and $p_z = 1.81$ in (slide 9). With the fraction $\varepsilon$ = percent / 100,
# $|{\rm ideal} - {\rm true}| = \varepsilon\,|{\rm true}|$ has two solutions: the truth lies
# below or above the ideal value.
#
# **Exercise 2.** Write `true_value_candidates(ideal, percent)` for `(N,)` arrays. Return the
# `(N, 2)` array of both candidates, ${\rm ideal}/(1 + \varepsilon)$ and
# ${\rm ideal}/(1 - \varepsilon)$ (either column order is accepted).


# %%
def true_value_candidates(ideal, percent):
    """(N,) ideal values and (N,) percent errors against the truth -> (N, 2) candidate truths."""
    ### BEGIN SOLUTION
    ideal = np.asarray(ideal, dtype=float)
    e = np.asarray(percent, dtype=float) / 100.0
    return np.column_stack([ideal / (1 + e), ideal / (1 - e)])
    ### END SOLUTION


# %%
labkit.check("true_value_candidates")

# %% [markdown]
# A simulation's true values are typed in by hand, so they are usually round. For every
# entry we keep the candidate that needs the fewest decimals to reproduce the printed
# percentage (`simplest_true_value`).

# %%
rows = []
for name in PARAMS:
    if name == "beta":
        continue
    for k in range(2):
        ideal = IDEAL.sensors[k].params[PARAMS.index(name)]
        printed = SLIDE10_PERCENT[name][k]
        e = float(printed) / 100
        c = (ideal / (1 + e), ideal / (1 - e))
        value, places = simplest_true_value(ideal, printed)
        rows.append(
            [
                f"{SYMBOL[name]} {k + 1}",
                f"{ideal:g}",
                f"{printed} %",
                f"{c[0]:.5f}",
                f"{c[1]:.5f}",
                f"<b>{value:g}</b> ({places} decimal{'' if places == 1 else 's'})",
            ]
        )
table(["parameter, sensor", "ideal", "slide 10", "ideal/(1+ε)", "ideal/(1−ε)", "true"], rows)

# %% [markdown]
# Most choices are clear: 42 against 48.4615, or 1.81 against 1.73173. One is less clear.
# Sensor 1's $\alpha$ could be $-47.5°$ (one decimal) or $-42.75°$ (two). We take the rounder
# one, which is a reading, not a proof. $\beta$ cannot be recovered at all: against an ideal
# $\beta = 0$, *every* nonzero truth is "100.0 %" wrong. We assume
# $\beta = 1.5°$ for both sensors. It is round, and section 4 shows that over 300 noisy
# trials it gives about the talk's 0.34 % average error (five trials scatter too much to
# tell).
#
# Now rebuild slide 10 from the recovered camera. Every percentage should come back to the
# printed decimals.

# %%
rows = []
for j, name in enumerate(PARAMS):
    pct = [
        percent_error([IDEAL.sensors[k].params[j]], [TRUE.sensors[k].params[j]])[0] for k in (0, 1)
    ]
    printed = SLIDE10_PERCENT[name]
    places = [len(p.split(".")[1]) for p in printed]
    again = [f"{v:.{d}f}" for v, d in zip(pct, places, strict=True)]
    ok = "✓" if list(printed) == again else "✗"
    truth = ", ".join(f"{TRUE.sensors[k].params[j]:g}" for k in (0, 1))
    rows.append(
        [SYMBOL[name], truth, f"{printed[0]} / {printed[1]}", f"{again[0]} / {again[1]}", ok]
    )
table(["", "true (sensor 1, 2)", "slide 10 (%)", "recomputed (%)", ""], rows)

# %% [markdown]
# **Self-check.** A paper reports "error 4.762 %" for a value whose
# estimate is 0.100. List the possible true values. Which extra information would decide?
#
# <details><summary>Answer</summary>
#
# $0.100 / 1.04762 = 0.09545$ or $0.100 / 0.95238 = 0.105$. A round number decides it here
# (0.105). So could a physical bound, the sign of a bias, or a second table that uses the same
# true value.
# </details>

# %% [markdown]
# ## 3. Calibrating by GLSDC
#
# GLSDC (lab 01; J. L. Crassidis and J. L. Junkins, *Optimal Estimation of Dynamic Systems*,
# section 1.4) repeats four steps: simulate the readings $\hat y(x)$, compare
# $\Delta y = y - \hat y$, linearise $H = \partial \hat y / \partial x$, and correct
#
# $$\Delta x = (H^\top W H)^{-1} H^\top W\, \Delta y .$$
#
# Slide 17 prints $\Delta x = (H^\top W H)^{-1}\, W H^\top \Delta y$. That cannot be right,
# because its factors do not even multiply: $(H^\top W H)^{-1}$ is $n \times n$ (12 parameters)
# and $W$ is $m \times m$ (16 readings).

# %%
H = TRUE.params_jacobian(BEACONS_WORLD).reshape(-1, 12)
W = np.eye(H.shape[0])
print("(H^T W H)^-1:", np.linalg.inv(H.T @ W @ H).shape, "  W:", W.shape, "  H^T:", H.T.shape)
try:
    np.linalg.inv(H.T @ W @ H) @ W @ H.T @ np.zeros(16)
except ValueError:
    print(
        "slide 17's order: NumPy refuses the product (H^T W H)^-1 W, a (12, 12) matrix "
        "times a (16, 16) one"
    )
print("correct order: dx has shape", (np.linalg.inv(H.T @ W @ H) @ H.T @ W @ np.zeros(16)).shape)

# %% [markdown]
# The camera sits on a known mount (pose known), so every sensor can be calibrated on its
# own from the beacons in the camera frame. Its Jacobian comes from $\xi = N / D$ with
# $N = \delta g_z - f g_x$ and $D = g_z\cos\beta - g_x\sin\beta$, by the quotient rule
# $\partial\xi = (\partial N - \xi\,\partial D) / D$:
#
# $$\frac{\partial\xi}{\partial\alpha} = \frac{(\xi\sin\beta - f)\, b_{y'}}{D},\quad
# \frac{\partial\xi}{\partial\beta} = \frac{\xi\,(g_z\sin\beta + g_x\cos\beta)}{D},\quad
# \frac{\partial\xi}{\partial s_{x'}} = -\frac{g_z}{D},\quad
# \frac{\partial\xi}{\partial s_z} = \frac{g_x}{D},$$
# $$\frac{\partial\xi}{\partial p_{x'}} = \frac{g_z + f - \xi\sin\beta}{D},\quad
# \frac{\partial\xi}{\partial p_z} = \frac{\xi\cos\beta - \delta - g_x}{D},$$
#
# with $b_{y'} = b \cdot e_\perp$ (the derivative of $b \cdot e$ with respect to $\alpha$). The
# angles here are in radians: the parameters are in degrees, so multiply the first two
# columns by $\pi / 180$.
#
# **Exercise 3.** Write `reading_jacobian(sensor, points_cam)`, returning the `(N, 6)`
# Jacobian, columns in the order `alpha, beta, s_x, s_z, p_x, p_z` (per degree, per inch).


# %%
def reading_jacobian(sensor, points_cam):
    """(N, 6) derivative of the readings by [alpha, beta, s_x, s_z, p_x, p_z] (per deg, per in)."""
    ### BEGIN SOLUTION
    alpha, beta, s_x, s_z, p_x, p_z = np.asarray(sensor, dtype=float)
    a, b = np.radians(alpha), np.radians(beta)
    pts = np.asarray(points_cam, dtype=float)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    gx, gz = pts @ e - p_x, pts[:, 2] - p_z
    f, delta = p_z - s_z, p_x - s_x
    D = gz * np.cos(b) - gx * np.sin(b)
    xi = (delta * gz - f * gx) / D
    deg = np.pi / 180
    return np.column_stack(
        [
            (xi * np.sin(b) - f) * (pts @ e_perp) / D * deg,
            xi * (gz * np.sin(b) + gx * np.cos(b)) / D * deg,
            -gz / D,
            gx / D,
            (gz + f - xi * np.sin(b)) / D,
            (xi * np.cos(b) - delta - gx) / D,
        ]
    )
    ### END SOLUTION


# %%
labkit.check("reading_jacobian")

# %% [markdown]
# **Exercise 4.** Write `calibrate_sensor(points_cam, readings, start)`: GLSDC for one sensor.
# Start from `x = start` (the ideal sensor). In every iteration, simulate the readings and
# take $\Delta y$ = readings − simulated (observed − predicted, the residual sign labkit uses
# everywhere). Linearise to get $H$, correct with
# `glsdc_step(H, dy)` (from lab 01, imported above; equal weights), and stop when the
# simulated readings no longer change: $\|\Delta y_k - \Delta y_{k-1}\| < 10^{-13}$, or
# after 50 iterations. Return the `(6,)` parameters. To simulate and linearise, use the
# library's model, `LinearSensor.from_params(x).measure(points_cam)` and
# `.params_jacobian(points_cam)`. They compute the same as your exercises 1 and 3, so a slip
# there does not cost you here. You may also use your own functions.


# %%
def calibrate_sensor(points_cam, readings, start):
    """GLSDC: (N, 3) beacons (camera frame), (N,) readings, (6,) start -> (6,) parameters."""
    ### BEGIN SOLUTION
    x = np.array(start, dtype=float)
    y = np.asarray(readings, dtype=float)
    dy_prev = None
    for _ in range(50):
        model = LinearSensor.from_params(x)
        dy = y - model.measure(points_cam)
        if dy_prev is not None and np.linalg.norm(dy - dy_prev) < 1e-13:
            break
        x = x + glsdc_step(model.params_jacobian(points_cam), dy)
        dy_prev = dy
    return x
    ### END SOLUTION


# %%
labkit.check("calibrate_sensor")

# %% [markdown]
# The library's `calibrate_linear_camera` does the same for the whole camera: both sensors,
# 12 parameters, beacons in the world and the camera's pose, with standard deviations and
# correlations. From noise-free readings it recovers the true camera (the "0.000 %" column of
# slide 10). Your `calibrate_sensor` should agree on sensor 1.

# %%
y_true = TRUE.measure(BEACONS_WORLD)
exact = calibrate_linear_camera(IDEAL, BEACONS_WORLD, y_true)
pct = percent_error(exact.camera.params, TRUE.params)
print(
    f"{exact.iterations} GLSDC iterations; largest error {pct.max():.1e} %, printed: "
    f"{', '.join(f'{p:.3f} %' for p in pct[:6])} ..."
)
mine = yours(calibrate_sensor, BEACONS_CAM, y_true[:, 0], IDEAL.sensors[0].params)
if mine is not None:
    print(
        "your calibrate_sensor on sensor 1 agrees:", np.allclose(mine, TRUE.params[:6], rtol=1e-9)
    )

# %% [markdown]
# Slide 12 calibrated two real cameras from three arrangements of six beacons, "GLSDC run on
# all three data sets simultaneously". With the beacons of every arrangement in one world
# frame, that is simply one calibration from all 18 beacons:

# %%
rng = np.random.default_rng(12)
arrangements = [
    TRUE.T_cam_world.inverse.apply(BEACONS_CAM[rng.choice(8, 6, replace=False)] * [1.0, 1.0, s])
    for s in (0.6, 1.0, 1.4)
]
U18 = np.vstack(arrangements)
joint = calibrate_linear_camera(
    IDEAL, U18, TRUE.measure(U18) + rng.normal(scale=NOISE_SIGMA, size=(18, 2))
)
print(
    f"18 beacons, 3 arrangements: residual RMS {joint.rms * 25400:.2f} µm, "
    f"sigma(s1.p_z) = {joint.std['s1.p_z']:.4f} in"
)

# %% [markdown]
# Slide 13 then measured the lens distortion, which this model leaves out. The camera was
# rolled by ±45° so that one sensor was horizontal and the other vertical, and levelled until
# the vertical sensor read the same for a beacon at either end of the field of view. A beacon
# was then swept across the field. The departure of the horizontal sensor's readings from
# the pinhole law above is the distortion, which a real calibration would add as a
# polynomial in $\xi$.
#
# **Self-check.** Your loop stops when $\Delta y$ stops changing, not when
# $\Delta y = 0$. Why?
#
# <details><summary>Answer</summary>
#
# With noise, the readings never fit exactly. The minimum leaves residuals of the size of the
# noise. What stops changing at the minimum is the simulated readings, which is slide 16's
# "while difference in Y > tolerance".
# </details>

# %% [markdown]
# ## 4. Why the depth is less accurate
#
# Slide 11 adds noise "slightly greater than the maximum observed in testing" and reports
# the average and maximum error over 5 trials. The slides give neither the noise level nor
# the beacon positions. Our eight beacons sit at 40 and 80 in, four corners each
# (`BEACONS_WORLD`). We chose the noise, $\sigma = 0.6\ \mu$m on the sensor, so that the
# average error of $s_z$ comes out near the talk's 2.9 %. The errors of $\alpha$, $s_{x'}$,
# $p_{x'}$ and $p_z$ are then predictions. $\beta$'s is not, because its size was guessed from
# this table (section 2).

# %%
five = simulation_study(TRUE, IDEAL, BEACONS_WORLD, sigma=NOISE_SIGMA, trials=5, rng=2009)
rows = [
    [
        SYMBOL[n],
        f"{five[..., j].mean():.3f}",
        f"{five[..., j].max():.3f}",
        SLIDE11_PERCENT[n][0],
        SLIDE11_PERCENT[n][1],
    ]
    for j, n in enumerate(PARAMS)
]
table(["", "5 trials: average %", "max %", "slide 11: average %", "max %"], rows)

# %% [markdown]
# Five trials are few, so the numbers scatter. Over 300 trials the pattern is clear: $\alpha$
# is best, then $s_{x'}$ and $p_{x'}$ (equal), then $p_z$, and $s_z$ is about 18 times worse
# than $p_z$. In the talk, $2.896 / 0.160 = 18.1$.

# %%
many = simulation_study(TRUE, IDEAL, BEACONS_WORLD, sigma=NOISE_SIGMA, trials=300, rng=2009)
mean = many.mean(axis=(0, 1))
print(
    "average % error over 300 trials:",
    {SYMBOL[n]: round(float(v), 4) for n, v in zip(PARAMS, mean, strict=True)},
)
print(
    f"s_z / p_z: {mean[3] / mean[5]:.1f}   (the talk: 18.1; p_z / s_z of the true camera: "
    + " and ".join(f"{s.p_z / s.s_z:.1f}" for s in TRUE.sensors)
    + ")"
)

# %% [markdown]
# Why? The readings depend on $f = p_z - s_z$ and $\delta = p_{x'} - s_{x'}$ strongly. The depth
# $p_z$ and the offset $p_{x'}$ enter *on their own* only through $g = b - P$, the beacon's
# position relative to the slit: a shift of 0.01 in against beacons 40–80 in away. So the
# data pin down $f$, and $p_z$ and $s_z$ may slide together. Their errors are almost equal in
# inches, and $s_z$ is 18 times smaller than $p_z$, so its *percent* error is 18 times larger.
# That is the whole of "sensor depth was estimated less accurately". The same holds for
# $s_{x'}$ and $p_{x'}$, which are about equal in size, so their percentages match. The
# covariance $(H^\top W H)^{-1}$ shows it before any trial is run: the correlations are near 1.
#
# **Exercise 5.** Write `parameter_correlation(H, weights)`: the correlation matrix
# $\rho_{ij} = C_{ij} / (\sigma_i \sigma_j)$ of $C = (H^\top W H)^{-1}$, $W = {\rm diag}$(weights),
# $\sigma_i = \sqrt{C_{ii}}$.


# %%
def parameter_correlation(H, weights):
    """(m, n) Jacobian and (m,) weights 1/sigma^2 -> (n, n) correlation of (H^T W H)^-1."""
    ### BEGIN SOLUTION
    H = np.asarray(H, dtype=float)
    w = np.asarray(weights, dtype=float)
    C = np.linalg.inv(H.T @ (w[:, None] * H))
    s = np.sqrt(np.diag(C))
    return C / np.outer(s, s)
    ### END SOLUTION


# %%
labkit.check("parameter_correlation")

# %%
cal = calibrate_linear_camera(IDEAL, BEACONS_WORLD, y_true, sigma=NOISE_SIGMA)
rho = cal.correlation[:6, :6]  # sensor 1 (the two sensors are independent)
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.4))
im = ax1.imshow(rho, cmap="RdBu_r", vmin=-1, vmax=1)
labels = [SYMBOL[n] for n in PARAMS]
ax1.set_xticks(range(6), labels)
ax1.set_yticks(range(6), labels)
for i in range(6):
    for j in range(6):
        shade = "white" if abs(rho[i, j]) > 0.6 else "black"
        value = f"{rho[i, j]:.4f}".replace("-0.0000", "0.0000")
        ax1.text(j, i, value, ha="center", va="center", fontsize=9, color=shade)
ax1.set_title("correlations of sensor 1's parameters", fontsize=11)
ax1.set_xlabel("parameter")
ax1.set_ylabel("parameter")
fig.colorbar(im, ax=ax1, label="correlation ρ", shrink=0.85)
draws = []  # signed errors, for the scatter
g = np.random.default_rng(7)
for _ in range(150):
    r = calibrate_linear_camera(
        IDEAL, BEACONS_WORLD, y_true + g.normal(scale=NOISE_SIGMA, size=y_true.shape)
    )
    draws.append(r.camera.sensors[0].params)
draws = np.array(draws)
ax2.plot(
    draws[:, 5] - TRUE.sensors[0].p_z,
    draws[:, 3] - TRUE.sensors[0].s_z,
    ".",
    ms=4,
    label="150 calibrations",
)
lim = np.abs(draws[:, 5] - TRUE.sensors[0].p_z).max() * 1.1
ax2.plot([-lim, lim], [-lim, lim], "k--", lw=1, label="f = p_z − s_z unchanged")
ax2.set_xlim(-lim, lim)
ax2.set_ylim(-lim, lim)
ax2.set_xlabel("error of p_z (in)")
ax2.set_ylabel("error of s_z (in)")
ax2.set_title("sensor 1: depth errors move together", fontsize=11)
ax2.legend(fontsize=10)
fig.tight_layout()
plt.show()
C = cal.covariance
i, j = cal.param_names.index("s1.s_z"), cal.param_names.index("s1.p_z")
print(
    f"sigma(p_z) = {cal.std['s1.p_z'] * 1000:.2f} mil, "
    f"sigma(s_z) = {cal.std['s1.s_z'] * 1000:.2f} mil, "
    f"but sigma(f) = {np.sqrt(C[i, i] + C[j, j] - 2 * C[i, j]) * 1000:.3f} mil  (1 mil = 0.001 in)"
)
mine = yours(parameter_correlation, cal.fit.jacobian, np.full(16, 1 / NOISE_SIGMA**2))
if mine is not None:
    print("your correlation matrix agrees:", np.allclose(mine, cal.correlation, atol=1e-8))

# %% [markdown]
# **Self-check.** In inches, which is known better: the depth of the slit
# $p_z$ or that of the sensor $s_z$? And in percent?
#
# <details><summary>Answer</summary>
#
# In inches about equally well (badly): their errors nearly cancel in $f$, so they are almost
# the same size. In percent $s_z$ is far worse, because $s_z$ is 18 times smaller. A percent
# error says as much about the size of the true value as about the estimate.
# </details>

# %% [markdown]
# ## 5. Explore
#
# The sliders move one sensor's six parameters and a beacon (camera frame). The noise slider
# re-runs the 5-trial study of slide 11, whose numbers are the red markers. Tilt $\beta$ and
# watch the reading move while the beacon stands still. Move $p_z$ and $s_z$ together (same
# $f$) and see how little the reading changes. That is the correlation of section 4.
# Raise the noise: every error grows in proportion, and the order of the parameters stays
# the same.

# %%
from labkit.widgets.linear_sensor import linear_sensor_explorer

linear_sensor_explorer()

# %% [markdown]
# **Self-check.** You may redesign the calibration: what would make
# $p_z$ and $s_z$ separable?
#
# <details><summary>Answer</summary>
#
# Beacons whose depths differ a lot and, above all, beacons close to the camera. $p_z$ enters
# through $g_z = b_z - p_z$, and its effect relative to $b_z$ grows as $b_z$ shrinks. Without
# that, only $f$ can be trusted. Note that $f$ is what a motion-capture system needs.
# </details>

# %% [markdown]
# ## 6. A reading is a plane; two cameras locate a beacon
#
# All beacons that give the reading $\xi$ lie on one plane: the plane through the slit line
# and the sensor point $Q = S + \xi d$ (in 3-D, $S = s_{x'} e + s_z e_z$,
# $d = \cos\beta\, e + \sin\beta\, e_z$, $P = p_{x'} e + p_z e_z$). Its normal is perpendicular
# to the slit and to $Q - P$:
#
# $$n = \frac{e_\perp \times (Q - P)}{\|e_\perp \times (Q - P)\|}, \qquad c = -n \cdot P,
# \qquad \text{plane: } n \cdot x + c = 0 .$$
#
# **Exercise 6.** Write `reading_plane(sensor, xi)`, returning the `(N, 4)` planes
# `[n_x, n_y, n_z, c]` (camera frame, unit normals) of the `(N,)` readings. A plane and its
# negative, $(-n, -c)$, are the same plane: either sign of each row is accepted.


# %%
def reading_plane(sensor, xi):
    """(6,) sensor and (N,) readings -> (N, 4) planes [n, c] (unit n, n . x + c = 0)."""
    ### BEGIN SOLUTION
    alpha, beta, s_x, s_z, p_x, p_z = np.asarray(sensor, dtype=float)
    a, b = np.radians(alpha), np.radians(beta)
    e = np.array([np.cos(a), np.sin(a), 0.0])
    e_perp = np.array([-np.sin(a), np.cos(a), 0.0])
    ez = np.array([0.0, 0.0, 1.0])
    P = p_x * e + p_z * ez
    d = np.cos(b) * e + np.sin(b) * ez
    Q = (s_x * e + s_z * ez) + np.asarray(xi, dtype=float)[:, None] * d
    n = np.cross(e_perp, Q - P)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    return np.column_stack([n, -(n @ P)])
    ### END SOLUTION


# %%
labkit.check("reading_plane")

# %% [markdown]
# A camera's two planes meet in a line, the beacon's line of sight. A second camera adds two
# more planes, and four planes meet (with noise, nearly) in one point. Write each plane as
# $n_i \cdot x = -c_i$ and solve the $(M, 3)$ system in least squares. With unit normals,
# $n_i \cdot x + c_i$ is the distance from the plane, so this minimises the sum of squared
# distances.
#
# **Exercise 7.** Write `triangulate_from_planes(planes)` for `(M, 4)` planes, $M \ge 3$, that
# may be scaled (normals of any length). Return the `(3,)` point.


# %%
def triangulate_from_planes(planes):
    """(M, 4) planes [n, c] (any scale), M >= 3 -> (3,) least-squares intersection point."""
    ### BEGIN SOLUTION
    P = np.asarray(planes, dtype=float)
    norm = np.linalg.norm(P[:, :3], axis=1)
    return np.linalg.lstsq(P[:, :3] / norm[:, None], -P[:, 3] / norm, rcond=None)[0]
    ### END SOLUTION


# %%
labkit.check("triangulate_from_planes")

# %%
cam_a = TRUE.with_pose(look_at(np.array([-50.0, -90.0, 40.0]), np.zeros(3)))
cam_b = TRUE.with_pose(look_at(np.array([60.0, -80.0, 30.0]), np.zeros(3)))
beacon = np.array([[3.0, -2.0, 5.0]])
rng = np.random.default_rng(6)
reads = [c.measure(beacon) + rng.normal(scale=NOISE_SIGMA, size=(1, 2)) for c in (cam_a, cam_b)]
located = triangulate_beacons([cam_a, cam_b], reads)[0]
print(
    f"beacon at {beacon[0]}, located at {located.round(4)} from 4 noisy readings "
    f"(error {np.linalg.norm(located - beacon[0]) * 1000:.2f} mil)"
)
planes = np.vstack([c.reading_planes(r)[0] for c, r in zip((cam_a, cam_b), reads, strict=True)])
mine = yours(triangulate_from_planes, planes)
if mine is not None:
    print("your triangulate_from_planes agrees:", np.allclose(mine, located, atol=1e-9))
try:
    triangulate_beacons([cam_a], [reads[0]])
except ValueError as exc:
    print("one camera only:", exc)

# %% [markdown]
# **Self-check.** The planes of one camera are nearly parallel to its line
# of sight. How should the second camera be placed for the best fix in depth?
#
# <details><summary>Answer</summary>
#
# At a wide angle from the first, ideally 90°. Its planes then cut the first camera's line of
# sight steeply. Two cameras side by side at a small angle locate a beacon well across the
# view but poorly along it.
# </details>

# %% [markdown]
# ## 7. Many cameras, a beacon rig, and the gauge
#
# The talk's calibration software (slides 15–17) calibrates a whole room at once. The
# cameras watch a **rig**, a circle of beacons carried through the room in many positions and
# orientations. From the readings alone it estimates every camera's intrinsics and pose, and
# the rig's pose in every frame ("of no use to us", as the talk says). Here there are three
# cameras 100 in from the centre and a rig of 8 beacons on a 10 in circle, seen in 8 frames.
# Camera 0 is the talk's true camera; the others have their own biases. The unknowns are
# 3 × (12 intrinsics + 6 pose) + 8 × 6 rig poses = 102 parameters, and the data are
# 3 × 8 × 8 × 2 = 384 readings.
#
# **Exercise 8.** Write `rig_residuals(camera_params, T_cam_world, rig_points, T_world_rig,
# readings)`. The inputs are `camera_params` `(C, 12)` (sensor 1's six parameters, then
# sensor 2's), `T_cam_world` `(C, 4, 4)`, `rig_points` `(K, 3)` in the rig frame, `T_world_rig`
# `(F, 4, 4)` per frame, and `readings` `(C, F, K, 2)`. Return the observed minus predicted
# readings, shape `(C, F, K, 2)`: the $\Delta y$ of slide 17. A frame's beacons are in the world
# at $u = R_f p + t_f$; camera $c$ sees them at $b = R_c u + t_c$. Compute the readings with
# `LinearSensor.from_params(...).measure(b)` (or your `sensor_reading`).


# %%
def rig_residuals(camera_params, T_cam_world, rig_points, T_world_rig, readings):
    """(C, 12), (C, 4, 4), (K, 3), (F, 4, 4), (C, F, K, 2) -> (C, F, K, 2) observed - predicted."""
    ### BEGIN SOLUTION
    cp = np.asarray(camera_params, dtype=float)
    Tc = np.asarray(T_cam_world, dtype=float)
    p = np.asarray(rig_points, dtype=float)
    Tr = np.asarray(T_world_rig, dtype=float)
    y = np.asarray(readings, dtype=float)
    out = np.empty_like(y)
    for f in range(Tr.shape[0]):
        u = p @ Tr[f, :3, :3].T + Tr[f, :3, 3]
        for c in range(cp.shape[0]):
            b = u @ Tc[c, :3, :3].T + Tc[c, :3, 3]
            for k in range(2):
                model = LinearSensor.from_params(cp[c, 6 * k : 6 * k + 6])
                out[c, f, :, k] = y[c, f, :, k] - model.measure(b)
    return out
    ### END SOLUTION


# %%
labkit.check("rig_residuals")

# %% [markdown]
# **The gauge.** Not every direction of these 102 parameters can be seen.
#
# * Move the whole world rigidly, cameras and rig together. That gives 6 directions, since
#   nothing outside the system fixes the world frame.
# * Move one camera's origin by $v$ while its slits and sensors stay put. Every $p_{x'}$ and
#   $s_{x'}$ drops by $v \cdot e$, and every $p_z$ and $s_z$ by $v_z$. Shifts along a slit
#   do not matter. That gives 3 directions per camera.
# * Turn one camera about its optical axis while both $\alpha$ turn back. That gives 1
#   direction per camera.
#
# For 3 cameras that makes $6 + 4 \times 3 = 18$ directions in which the Jacobian is exactly
# zero (its *null space*). GLSDC's $H^\top W H$ is then singular, and no step is defined. The
# singular values of $H$ (columns scaled to unit length) show it:

# %%
system = make_rig_system(6)
y_sys = system.measure()
names = system_param_names(system)
J = system_jacobian(system)
Js = J / np.linalg.norm(J, axis=0)
s_free = np.linalg.svd(Js, compute_uv=False)
N, labels = gauge_null_space(system)
fixed = set(gauge_names(system, anchor="rig"))
keep = [i for i, n in enumerate(names) if n not in fixed]
s_fixed = np.linalg.svd(Js[:, keep], compute_uv=False)
print(
    f"{J.shape[1]} parameters; {int(np.sum(s_free < 1e-12 * s_free[0]))} singular values are 0 "
    f"with the gauge free; predicted: {N.shape[1]}; |J N| / (|J| |N|) = "
    f"{np.abs(J @ N).max() / (np.abs(J).max() * np.abs(N).max()):.1e}"
)
print("predicted null directions:", "; ".join(labels[:7]) + "; ...")
fig, ax = plt.subplots(figsize=(7.5, 3.6))
ax.semilogy(
    np.arange(1, s_free.size + 1),
    s_free / s_free[0],
    ".-",
    label=f"gauge free ({s_free.size} parameters)",
)
ax.semilogy(
    np.arange(1, s_fixed.size + 1),
    s_fixed / s_fixed[0],
    ".-",
    label=f"gauge fixed ({s_fixed.size} parameters)",
)
ax.axhline(1e-12, color="0.5", lw=0.8, ls=":")
ax.set_xlabel("index of the singular value")
ax.set_ylabel("singular value / largest")
ax.set_title("singular values of the system's Jacobian (columns scaled)", fontsize=11)
ax.legend(fontsize=9)
fig.tight_layout()
plt.show()

# %% [markdown]
# Fixing the gauge means holding parameters that remove exactly these directions. The talk
# assumes "the initial rig state is zero": the rig's pose in frame 0 *defines* the world,
# which removes 6. For each camera we also hold $\alpha$ of sensor 1, $p_{x'}$ of both sensors
# and $p_z$ of sensor 1 at their typical values, so the camera frame is defined by its
# sensors. That removes 4 per camera. Holding camera 0's pose instead of the rig's works as
# well (`anchor="camera"`).
#
# The talk's pipeline (slide 16) has four steps. Load typical intrinsics. Assume rig state 0.
# Estimate each camera's pose from its readings of frame 0: each plane is linear in
# $(R, t)$, and GLSDC polishes the result. Then estimate the rig's pose in every other frame
# from the cameras: triangulate each beacon and fit a rigid motion. After that, GLSDC
# iterates on everything together.

# %%
start = initialize_system(IDEAL, system.rig_points, y_sys)
res = calibrate_system(start, y_sys)
print(res, f"(rms in inches: {res.rms:.1e} in, exact readings)")
mine = yours(
    rig_residuals,
    np.stack([c.params for c in res.cameras]),
    np.stack([c.T_cam_world.as_matrix() for c in res.cameras]),
    system.rig_points,
    np.stack([T.as_matrix() for T in res.rig_poses]),
    y_sys,
)
if mine is not None:
    print(f"your rig_residuals at the solution: RMS {np.sqrt(np.mean(mine**2)):.1e} in")

# %% [markdown]
# The readings fit exactly, yet the calibrated $p_z$ is *not* the true $p_z$. It was held at
# its typical 1.81 in, and the camera's origin moved to make up for it. Only quantities the
# gauge cannot change can be compared with the truth: $f$, $\delta$, $\beta$, the angle
# $\alpha_2 - \alpha_1$ between the sensors, the rig's motion from frame to frame.

# %%
rows = []
for c, (est, tru) in enumerate(zip(res.cameras, system.cameras, strict=True)):
    for k in range(2):
        se, st = est.sensors[k], tru.sensors[k]
        rows.append(
            [
                f"camera {c}, sensor {k + 1}",
                f"{st.p_z:.4f} / {se.p_z:.4f}",
                f"{st.f:.6f} / {se.f:.6f}",
                f"{st.delta:+.6f} / {se.delta:+.6f}",
                f"{st.beta:.5f} / {se.beta:.5f}",
            ]
        )
table(["", "p_z (in): true / calibrated", "f (in)", "δ (in)", "β (deg)"], rows)

# %% [markdown]
# With noise, GLSDC also reports a standard deviation for every free parameter. A calibrated
# system then locates beacons: the eight beacons of one frame, triangulated from all three
# cameras, lie on a circle of the rig's radius (a distance, so it does not depend on the gauge).

# %%
rng = np.random.default_rng(17)
y_noisy = y_sys + rng.normal(scale=NOISE_SIGMA, size=y_sys.shape)
noisy = calibrate_system(
    initialize_system(IDEAL, system.rig_points, y_noisy), y_noisy, sigma=NOISE_SIGMA
)
for c in range(3):
    # p_z of sensor 1 is held by the gauge, so sigma(f) of sensor 1 is sigma(s_z)
    print(
        f"camera {c}, sensor 1: sigma(f) = {noisy.std[f'cam{c}.s1.s_z'] * 1000:.2f} mil, "
        f"sigma(beta) = {noisy.std[f'cam{c}.s1.beta']:.4f} deg"
    )
frame = 5
pts = triangulate_beacons(noisy.cameras, [y_noisy[c, frame] for c in range(3)])
radius = np.linalg.norm(pts - pts.mean(axis=0), axis=1)
print(
    f"frame {frame}: triangulated rig radius {radius.mean():.4f} ± {radius.std():.4f} in (true 10)"
)

# %% [markdown]
# **Self-check.** A colleague calibrates with `anchor=None` and
# nothing fixed. What happens, and what does the error message list?
#
# <details><summary>Answer</summary>
#
# GLSDC refuses to start: the free parameters still contain the 18 null directions, and no
# correction is defined. The message names them (world translations and rotations, each
# camera's origin and roll) and suggests fixing a gauge.
# </details>
#
# **Self-check.** Which of these can two labs compare after calibrating
# the same camera with different gauges: $p_z$, $f$, the mount position, the distance between
# two cameras' slits?
#
# <details><summary>Answer</summary>
#
# $f$ and the distance between the slits (a physical distance). $p_z$ and the mount position
# depend on the gauge.
# </details>

# %% [markdown]
# ## 8. What to write in your report
#
# 1. The projection of a linear sensor in your own words, with the four equations, and the
#    two checks of section 1.
# 2. The true camera you recovered from slide 10, with the two ambiguous cases (sensor 1's
#    $\alpha$, and $\beta$) and how you decided them.
# 3. Your noise-study table next to slide 11, and the 300-trial ratio $s_z / p_z$. Explain
#    "sensor depth was estimated less accurately" with the correlations and with
#    $\sigma(f)$ against $\sigma(p_z)$.
# 4. The gauge: how many directions are unobservable for your system, what they are, and
#    which quantities you can compare with another calibration.

# %% [markdown]
# ## Your progress and handing in
#
# `labkit.check()` lists every exercise of this lab with its points: passed, failed or
# still to do. Before you hand in, save the notebook and, in JupyterLab's terminal (which
# opens in the labs folder), run
#
# ```
# labkit check 06_linear_sensor_camera.ipynb
# ```
#
# It runs the whole notebook in a fresh kernel, as the grader does, and checks every
# exercise: code that only worked because of a cell you ran earlier shows up there.

# %%
labkit.check()

# %% tags=["instructor-only"]
# Instructor self-test: the master's solutions match the references on fresh random cases.
from labkit.exercises import get_lab

_rng = np.random.default_rng(0)
for _ex in get_lab("06").exercises:
    for _case in list(_ex.public_cases()) + list(_ex.hidden_cases(_rng)):
        _got = globals()[_ex.name](*_case.args, **dict(_case.kwargs))
        _out = _ex.judge(_got, _ex.reference(*_case.args, **dict(_case.kwargs)), _case)
        assert _out.passed, (_ex.name, _out.message)
print("master solutions agree with the reference on public and hidden cases")
