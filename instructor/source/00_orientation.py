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
# # Lab 00 — Orientation: homogeneous coordinates and the pinhole camera
#
# This short lab teaches how every lab of the course works, on four warm-up exercises you will
# reuse all term. It takes about 20 minutes.
#
# **Learning objectives.** After this lab you can
#
# - write points as homogeneous coordinates and back (append a 1, divide by the last one);
# - build the intrinsic matrix $K$ of a pinhole camera from $f_x, f_y, c_x, c_y$;
# - project 3-D points to pixels with $K$, $R$ and $t$, one point per row;
# - use the lab format: write a function, check it, ask for hints, hand it in.
#
# **Prerequisites.** Python and a little NumPy: arrays, slicing (`a[:, :2]`), `np.hstack`, and
# `@` for matrix products. No camera, no calibration knowledge.
#
# **How a lab works**
#
# Run the cells from top to bottom (Shift+Enter runs one cell and moves to the next). Code cells
# share their variables, so a cell only knows the functions of the cells you have already run;
# after a kernel restart, run them again.
#
# 1. Each exercise is a function whose body is one line,
#    `raise NotImplementedError(...)`. Delete that line and write your code in its place, then
#    run the cell: that defines the function (it prints nothing).
# 2. Run the `labkit.check("name")` cell below it. It calls your function on a few *public*
#    cases and shows, for each, whether it passed, what was expected (shape, tolerance, how many
#    elements are wrong and where), what you probably did, and a hint. Change your code, run
#    both cells again, repeat. When you hand the notebook in, *hidden* cases are graded too, so
#    write code that works for any valid input, not only the shown ones.
# 3. Stuck? `labkit.hint("name")` shows the next hint each time you call it (type it in a new
#    cell, or under the check). Working alone (not for a grade)?
#    `labkit.show_solution("name")` shows a reference solution.
#
# A cell that needs an exercise you have not finished yet says so in one line ("Skipped: this
# cell needs ...") instead of stopping: *Run All* always reaches the end of the notebook.
# `labkit.check()` with no name, at the end, shows every exercise with its points.
#
# You may add cells, move them, and write helper functions: only the function names matter.
# Keep the names of the exercise functions exactly as given, and write them with NumPy yourself:
# a shortcut that does the whole job (OpenCV's `cv2.projectPoints`, labkit's own camera
# models) earns no points, even where `labkit.check` passes. Do not change the arrays your
# function is given (no `ph /= ...` on an argument): the checks catch it.
#
# Before you hand in, run the whole notebook in a fresh kernel, as the grader does: open
# JupyterLab's terminal (*File > New > Terminal*; it starts in this folder) and type
# `labkit check 00_orientation.ipynb`. That also catches code that only worked because of a
# cell you have since deleted.
#
# Points are row-stacked in every lab: an `(N, 2)` array holds N pixels, one `(u, v)` per row,
# and an `(N, 3)` array N points in 3-D, one `(X, Y, Z)` per row.

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import labkit

# %% [markdown]
# ## 1. Homogeneous coordinates
#
# A pixel $(u, v)$ can be written as the *homogeneous* vector $(u, v, 1)$; so can any multiple
# $(wu, wv, w)$ with $w \neq 0$. With homogeneous coordinates the pinhole projection becomes one
# matrix product followed by one division, which is why every calibration method starts here.
#
# **Exercise 1.** Write `to_homogeneous_points(p)`: it takes row-stacked points, an array of
# shape `(N, d)` (N points with d coordinates each), and returns a new `(N, d + 1)` NumPy array
# of floats with a 1 appended to every row. For example `[[2, 3], [5, 7]]` becomes
# `[[2., 3., 1.], [5., 7., 1.]]`. The input may be a list (one of the checks passes exactly that
# list): `np.asarray(p, dtype=float)` turns it into an array of floats.


# %%
def to_homogeneous_points(p):
    """(N, d) points -> (N, d + 1) homogeneous points (a 1 appended to each row)."""
    ### BEGIN SOLUTION
    p = np.asarray(p, dtype=float)
    return np.hstack([p, np.ones((p.shape[0], 1))])
    ### END SOLUTION


# %%
labkit.check("to_homogeneous_points")


# %% [markdown]
# **Exercise 2.** Write `from_homogeneous_points(ph)`: the inverse. `ph` has shape
# `(N, d + 1)`; divide the first `d` coordinates of each row by that row's last coordinate and
# return the `(N, d)` result as floats. For example `[[4, 6, 2]]` becomes `[[2., 3.]]`, and
# `[[1, 2, 3]]` becomes `[[0.333..., 0.666...]]`: the answer need not be a whole number, even for
# an input of ints. The last coordinate may be negative: $(3, -6, -3)$ is the point $(-1, 2)$.
# As in exercise 1 the input may be a list. Do not change `ph` itself (an in-place `/=` would):
# return a new array.


# %%
def from_homogeneous_points(ph):
    """(N, d + 1) homogeneous points -> (N, d) points (divide by the last coordinate)."""
    ### BEGIN SOLUTION
    ph = np.asarray(ph, dtype=float)
    return ph[:, :-1] / ph[:, -1:]
    ### END SOLUTION


# %%
labkit.check("from_homogeneous_points")

# %% [markdown]
# **Check yourself.**
#
# 1. Which pixel is the homogeneous vector $(6, -4, 2)$? And $(-6, 4, -2)$?
# 2. Why does `ph[:, :-1] / ph[:, -1]` give wrong numbers (or an error) while
#    `ph[:, :-1] / ph[:, -1:]` is right?
# 3. `ph[:, :-1] // ph[:, -1:]` passes a check whose answers are all whole numbers. Why is it
#    still wrong?
#
# <details><summary>Answers</summary>
#
# 1. Both are the pixel $(3, -2)$: dividing by the last coordinate removes any common factor,
#    including a negative one.
# 2. `ph[:, -1]` has shape `(N,)`, which NumPy lines up with the *columns* of the `(N, d)`
#    array; `ph[:, -1:]` keeps shape `(N, 1)`, which lines up with the *rows*.
# 3. `//` is floor division: it rounds every quotient down to a whole number, so $(1, 2, 3)$
#    would give $(0, 0)$ instead of $(1/3, 2/3)$. Pixels are real numbers; divide with `/`.
#
# </details>


# %% [markdown]
# ## 2. The intrinsic matrix
#
# A camera with focal lengths $f_x, f_y$ (in pixels) and principal point $(c_x, c_y)$ maps a
# direction $(X/Z, Y/Z)$ in its own frame (x right, y down, z forward) to the pixel
#
# $$\begin{pmatrix}u\\ v\\ 1\end{pmatrix} = K \begin{pmatrix}X/Z\\ Y/Z\\ 1\end{pmatrix},
# \qquad K = \begin{pmatrix} f_x & 0 & c_x\\ 0 & f_y & c_y\\ 0 & 0 & 1\end{pmatrix}.$$
#
# Pixel $(0, 0)$ is the centre of the top-left pixel, so a 640×480 image has its centre at
# $(319.5, 239.5)$.
#
# **Exercise 3.** Write `intrinsic_matrix(fx, fy, cx, cy)` returning the `(3, 3)` float array $K$
# above, laid out exactly as printed: `K[0, 2]` (row 0, column 2) is $c_x$.


# %%
def intrinsic_matrix(fx, fy, cx, cy):
    """Return the (3, 3) intrinsic matrix K of a pinhole camera without skew."""
    ### BEGIN SOLUTION
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], dtype=float)
    ### END SOLUTION


# %%
labkit.check("intrinsic_matrix")

# %% [markdown]
# **Check yourself.** A 1920×1080 camera has $f_x = f_y = 1000$ px and its principal point at
# the image centre. What are $c_x$ and $c_y$, and where is the pixel of the direction
# $(X/Z, Y/Z) = (0.1, 0)$?
#
# <details><summary>Answer</summary>
#
# $c_x = (1920 - 1)/2 = 959.5$ and $c_y = (1080 - 1)/2 = 539.5$, because pixel $(0, 0)$ is the
# centre of the top-left pixel. The direction lands at $u = 1000 \cdot 0.1 + 959.5 = 1059.5$,
# $v = 539.5$. (A calibrated principal point is wherever the lens and sensor put it, often a
# few pixels from the centre: the check's case "principal point (960, 540)" is just such a
# value, not the centre of an image.)
#
# </details>


# %% [markdown]
# ## 3. Projecting world points
#
# A world point $X$ is first moved into the camera frame by the camera's pose: $p = R X + t$
# ($R$ is a rotation matrix, $t$ a translation; together they map world coordinates into camera
# coordinates). Then $q \sim K p$, where $\sim$ means "equal up to a scale factor": multiply
# by $K$, which gives the homogeneous pixel $(wu, wv, w)$ with $w = Z$, the depth, and divide by
# that last coordinate.
#
# **Exercise 4.** Write `project_pinhole(K, R, t, X)`: `K` is `(3, 3)`, `R` is `(3, 3)`, `t` has
# shape `(3,)` and `X` is `(N, 3)`; return the `(N, 2)` pixels. The formulas above act on one
# point as a column; with one point per row, $R X + t$ for every row is `X @ R.T + t` and $K p$
# for every row is `p @ K.T` (note the transposes). Three steps, then: camera frame, times $K$,
# divide, which your `from_homogeneous_points` already does. Use NumPy, not
# `cv2.projectPoints`.


# %%
def project_pinhole(K, R, t, X):
    """Pixels (N, 2) of world points X (N, 3) seen by a camera with intrinsics K and pose (R, t)."""
    ### BEGIN SOLUTION
    K, R, t, X = (np.asarray(a, dtype=float) for a in (K, R, t, X))
    p_cam = X @ R.T + t
    return from_homogeneous_points(p_cam @ K.T)
    ### END SOLUTION


# %%
labkit.check("project_pinhole")

# %% [markdown]
# **Check yourself.** You project the same cube with $f = 800$ px and then with $f = 1600$ px.
# What happens to its image? What if instead you move the camera twice as far away?
#
# <details><summary>Answer</summary>
#
# Doubling $f$ doubles every offset from the principal point: the image is the same shape,
# twice as large. Moving twice as far away halves the image of a *far* object, but the near and
# far faces of the cube shrink by different factors (their depths do not simply double), so
# the perspective changes. That difference is what calibration exploits.
#
# </details>

# %% [markdown]
# ## 4. See it
#
# The explorer below has its own projection, so it works before you finish the exercises: a
# camera looks along $+z$ at a 0.5 m cube centred on the world origin, with the dots of a flat
# board 1 m behind it. `camera z` is the camera's position: −3 m puts it 3 m in front of the
# cube, and moving the slider right (towards −0.6 m) brings it closer.
#
# A longer focal length magnifies everything equally, while moving the camera closer magnifies
# the near face of the cube more than the far one — that difference is *perspective*, and it is
# what lets calibration recover depth. Try f = 500 px at z = −3 m, then f = 1000 px at
# z = −6 m: the front face keeps almost the same size, but the back face grows towards it and
# the board's dots spread out. *Reset* brings the starting values back.

# %%
from labkit.widgets.pinhole import pinhole_explorer

pinhole_explorer()

# %% [markdown]
# Now the same with your own functions: `intrinsic_matrix` and `project_pinhole` draw a unit cube
# seen by a 640×480 camera ($f$ = 500 px, $R = I$). The cube's centre is at
# $t = (0.3, 0.2, 3.0)$ m in the camera frame: 3 m ahead, 0.3 m to the right and 0.2 m down
# (y points down). So its image sits right of and below the image centre, and the smaller far
# face is shifted towards that centre: you see the cube a little from the side. The grey frame is
# the border of the image. Until exercises 3 and 4 pass their checks, this cell says so in one
# line and draws nothing.

# %%
cube = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
edges = [
    (0, 1),
    (0, 2),
    (0, 4),
    (1, 3),
    (1, 5),
    (2, 3),
    (2, 6),
    (3, 7),
    (4, 5),
    (4, 6),
    (5, 7),
    (6, 7),
]
if labkit.ready("intrinsic_matrix", "project_pinhole"):
    K = intrinsic_matrix(500.0, 500.0, 319.5, 239.5)
    q = project_pinhole(K, np.eye(3), np.array([0.3, 0.2, 3.0]), cube)
    fig, ax = plt.subplots(figsize=(5, 3.75))
    for k, (i, j) in enumerate(edges):
        ax.plot(
            q[[i, j], 0],
            q[[i, j], 1],
            "-",
            color="tab:blue",
            label="cube edges" if k == 0 else None,
        )
    ax.add_patch(
        plt.Rectangle(
            (-0.5, -0.5), 640, 480, fill=False, color="0.5", label="image border (640×480)"
        )
    )
    ax.set_xlim(-20, 660)
    ax.set_ylim(500, -20)  # image v grows downwards
    ax.set_aspect("equal")
    ax.set_title("your projection: a unit cube 3 m ahead, off-axis")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.legend(loc="upper left")
    plt.show()

# %% [markdown]
# ## What next
#
# You used the lab format: write, check, hint. Lab 01 estimates $K$, $R$ and $t$ from images of
# a known 3-D rig — the inverse of what you just did.
#
# **Your progress.** The cell below checks every exercise of this lab and adds up the points of
# the public checks. Then save the notebook, run `labkit check 00_orientation.ipynb` in
# JupyterLab's terminal, and hand it in as your course asks.

# %%
labkit.check()

# %% tags=["instructor-only"]
# Instructor self-test: the master's solutions match the library on fresh random cases.
from labkit.exercises import get_lab

_rng = np.random.default_rng(0)
for _ex in get_lab("00").exercises:
    for _case in list(_ex.public_cases()) + list(_ex.hidden_cases(_rng)):
        _got = globals()[_ex.name](*_case.args, **dict(_case.kwargs))
        _out = _ex.judge(_got, _ex.reference(*_case.args, **dict(_case.kwargs)), _case)
        assert _out.passed, (_ex.name, _out.message)
print("master solutions agree with the reference on public and hidden cases")
