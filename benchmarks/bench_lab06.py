"""Lab 06: calibration times, the widget's updates in a real kernel, the notebooks headless.

- ``lab06_calibration``: one camera by GLSDC (12 parameters, 8 beacons) against
  ``scipy.optimize.least_squares`` on the same problem; the 300-trial noise study; the
  talk's system pipeline (3 cameras, 8 rig frames: initialisation + GLSDC on 84 parameters).
- ``lab06_widget_update``: the explorer's first slider (the beacon; redraws the section)
  and its noise slider (re-runs the 5-trial study), timed inside an IPython kernel.
- ``lab06_notebook_headless_seconds``: the master to the end, the student version to the
  end (its cells run on with one line per unwritten exercise). Budget 45 s.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import benchmark

ROOT = Path(__file__).resolve().parents[1]


def _best(fn: Any, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(min(times))


@benchmark("lab06_calibration")
def _(quick: bool) -> dict[str, Any]:
    from scipy.optimize import least_squares

    from labkit.calib.linear_sensor import calibrate_linear_camera, simulation_study
    from labkit.calib.mocap_system import calibrate_system, initialize_system
    from labkit.exercises.lab06.scene import (
        BEACONS_WORLD,
        IDEAL,
        NOISE_SIGMA,
        TRUE,
        make_rig_system,
    )

    rng = np.random.default_rng(1)
    y = TRUE.measure(BEACONS_WORLD) + rng.normal(scale=NOISE_SIGMA, size=(8, 2))

    def scipy_fit() -> None:
        least_squares(
            lambda x: IDEAL.with_params(x).measure(BEACONS_WORLD).ravel() - y.ravel(),
            IDEAL.params,
            jac=lambda x: IDEAL.with_params(x).params_jacobian(BEACONS_WORLD).reshape(-1, 12),
            method="lm",
        )

    repeat = 3 if quick else 10
    glsdc_s = _best(lambda: calibrate_linear_camera(IDEAL, BEACONS_WORLD, y), repeat)
    scipy_s = _best(scipy_fit, repeat)
    trials = 60 if quick else 300
    t0 = time.perf_counter()
    simulation_study(TRUE, IDEAL, BEACONS_WORLD, sigma=NOISE_SIGMA, trials=trials, rng=2009)
    study_s = time.perf_counter() - t0
    system = make_rig_system(6)
    ys = system.measure()
    t0 = time.perf_counter()
    start = initialize_system(IDEAL, system.rig_points, ys)
    init_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = calibrate_system(start, ys)
    system_s = time.perf_counter() - t0
    return {
        "camera_glsdc_s": round(glsdc_s, 4),
        "camera_scipy_lm_s": round(scipy_s, 4),
        f"noise_study_{trials}_trials_s": round(study_s, 3),
        "system_init_s": round(init_s, 3),
        "system_glsdc_s": round(system_s, 3),
        "system_params": len(res.param_names),
        "system_iterations": res.fit.iterations,
    }


_CODE = """
import json, time
import numpy as np
import ipywidgets as w
%matplotlib inline
from labkit.widgets.linear_sensor import linear_sensor_explorer

def sliders(x):
    if isinstance(x, w.FloatSlider):
        yield x
    for c in getattr(x, "children", ()):
        yield from sliders(c)

t0 = time.perf_counter(); box = linear_sensor_explorer(); build = time.perf_counter() - t0
found = list(sliders(box))
first, noise = found[0], next(s for s in found if s.description.startswith("noise"))
out = {{"build_s": build, "first_slider": first.description}}
for key, s in (("first", first), ("noise", noise)):
    times = []
    for i in range({n}):
        step = s.step if i % 2 == 0 else -s.step
        if key == "noise":
            step = 0.1 * (i + 1)  # new noise values: the study really re-runs
        t0 = time.perf_counter()
        s.value = min(s.max, max(s.min, s.value + step))
        times.append(time.perf_counter() - t0)
    out[key + "_median_update_s"] = float(np.median(times))
    out[key + "_max_update_s"] = float(np.max(times))
print("RESULT" + json.dumps(out))
"""


@benchmark("lab06_widget_update")
def _(quick: bool) -> dict[str, Any]:
    from jupyter_client.manager import start_new_kernel

    km, kc = start_new_kernel(kernel_name="python3")
    try:
        out: list[str] = []

        def hook(msg: dict[str, Any]) -> None:
            if msg["msg_type"] == "stream":
                out.append(msg["content"]["text"])
            elif msg["msg_type"] == "error":
                out.append("\n".join(msg["content"]["traceback"]))

        kc.execute_interactive(_CODE.format(n=4 if quick else 10), timeout=300, output_hook=hook)
    finally:
        kc.stop_channels()
        km.shutdown_kernel(now=True)
    text = "".join(out)
    line = next((ln for ln in text.splitlines() if ln.startswith("RESULT")), None)
    if line is None:
        raise RuntimeError(f"widget benchmark produced no result:\n{text}")
    res = json.loads(line[len("RESULT") :])
    return {k: round(v, 4) if isinstance(v, float) else v for k, v in res.items()}


def _run(path: Path) -> float:
    import tempfile

    import nbformat
    from nbclient import NotebookClient

    from labkit.grading.release import read_master

    nb = read_master(path) if path.suffix == ".py" else nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory() as tmp:
        client = NotebookClient(
            nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": tmp}}
        )
        t0 = time.perf_counter()
        client.execute()
        return time.perf_counter() - t0


@benchmark("lab06_notebook_headless_seconds")
def _(quick: bool) -> dict[str, Any]:
    out: dict[str, Any] = {
        "master_s": round(_run(ROOT / "instructor/source/06_linear_sensor_camera.py"), 2)
    }
    if not quick:
        out["student_s"] = round(_run(ROOT / "labs/06_linear_sensor_camera.ipynb"), 2)
    out["budget_s"] = 45.0
    return out
