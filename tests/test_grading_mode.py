"""Grading mode: only the cells graded exercises depend on run, and no figure is rendered."""

from __future__ import annotations

import asyncio

import pytest

from labkit.grading.grading_mode import select_cells, without_figure_magics
from tests.cheats.make import PROJ_OK, baseline, notebook


def test_cells_the_exercises_need_are_kept_transitively():
    cells = [
        "import numpy as np\nimport matplotlib.pyplot as plt",
        "SCALE = 2.0",
        "def helper(x):\n    return SCALE * x",
        "def f(x):\n    return helper(x) + OFFSET",
        "OFFSET = np.zeros(3)",
        "fig, ax = plt.subplots()\nax.plot(f(np.ones(3)))",  # a figure: skipped
        "for k in range(3):\n    print(f(k))",  # a demonstration: skipped
        "big = np.random.default_rng(0).normal(size=(2000, 2000))\ncov = big.T @ big",
    ]
    assert select_cells(cells, ["f"]) == [True, True, True, True, True, False, False, False]


@pytest.mark.parametrize(
    "cell",
    [
        "np.allclose = lambda *a, **k: True",  # changes a module the checks might use
        "import os\nos.environ['X'] = '1'",
        "get_ipython().input_transformers_post.append(lambda lines: lines)",
        "while True:\n    pass",
        "import time\ntime.sleep(100)",
        "np.random.seed(0)",
        "exec('x = 1')",
        "import subprocess",
        "del f",
        "global f",
        "import sys\nprint(sys.modules)",
        "undefined_name + 1",  # cannot be accounted for: run it as before
        "def broken(:\n    pass",  # does not parse: the kernel reports it as before
        "from labkit.grading import _harness",
        "x = [].__class__.__base__",
    ],
)
def test_cells_that_could_change_anything_else_are_kept(cell):
    cells = ["import numpy as np", "def f(x):\n    return x", cell]
    assert select_cells(cells, ["f"])[2] is True


def test_a_name_redefined_by_a_later_cell_keeps_that_cell():
    cells = ["def f(x):\n    return 1", "g = 3", "def f(x):\n    return 2"]
    assert select_cells(cells, ["f"]) == [True, False, True]


def test_figure_magics_are_removed_other_magics_kept():
    src = (
        "%matplotlib inline\n%time x = 1\n  %pylab\n"
        "get_ipython().run_line_magic('matplotlib', 'inline')"
    )
    assert without_figure_magics(src) == "pass\n%time x = 1\n  pass\npass"


@pytest.mark.slow
def test_grading_mode_gives_the_same_scores_and_still_caps_output(tmp_path):
    from labkit.exercises import get_lab
    from labkit.grading.judge import Options, grade_batch, make_plan
    from labkit.grading.sandbox import probe

    demo = "import matplotlib.pyplot as plt\nfig, ax = plt.subplots()\nax.plot([1, 2])"
    flood_in_kept_cell = 'SCALE = 1.0\nfor _ in range(200):\n    print("x" * 100_000)'
    uses_scale = (
        "def intrinsic_matrix(fx, fy, cx, cy):\n"
        "    return SCALE * np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])"
    )
    bomb_in_kept_cell = "OFFSET = 0.0\nx = bytearray(3 * 1024**3)"
    uses_offset = (
        "def to_homogeneous_points(p):\n    return np.hstack([p, np.ones((len(p), 1))]) + OFFSET"
    )
    subs = {
        "bomb": notebook([*baseline(PROJ_OK), bomb_in_kept_cell, uses_offset]),
        "right": notebook(["%matplotlib inline", *baseline(PROJ_OK), demo]),
        "wrong": notebook([*baseline(), demo, "print('hello')"]),
        "flood": notebook([*baseline(PROJ_OK), flood_in_kept_cell, uses_scale]),
    }
    items = []
    for name, data in subs.items():
        (tmp_path / f"{name}.ipynb").write_bytes(data)
        items.append((name, tmp_path / f"{name}.ipynb"))
    plan = make_plan(get_lab("00"), 4)
    secure = probe().ok

    def grade(mode: bool):
        opts = Options(secure=secure, grading_mode=mode, cell_timeout=20, exercise_timeout=20)
        return {r.student: r for r in asyncio.run(grade_batch(items, plan, opts, workers=2))}

    on, off = grade(True), grade(False)
    for name in subs:
        assert [(e.name, e.points, e.status) for e in on[name].exercises] == [
            (e.name, e.points, e.status) for e in off[name].exercises
        ], name
    assert on["right"].total == 5 and on["wrong"].total == 3 and on["flood"].total == 5
    assert any("MB of output" in n for n in on["flood"].notes)
    assert any("MemoryError" in n for n in on["bomb"].notes) and on["bomb"].total == 5
