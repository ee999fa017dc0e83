"""Widget update time for the labs whose explorers need no data (labs 00 and 01).

A slider change runs the widget's Python callback (recompute, draw, render the PNG into its
Output). That is what the 200 ms budget covers, so it is timed inside a real IPython kernel,
where ``display`` renders figures through the inline backend exactly as in JupyterLab. The
browser's own repaint is covered by the e2e tests. Labs 02-04 have their own redraw benchmarks.
"""

from __future__ import annotations

import json
from typing import Any

from benchmarks import benchmark

_CODE = """
import json, time
import numpy as np
import ipywidgets as w
%matplotlib inline
from {module} import {factory}

def _first_slider(x):
    if isinstance(x, (w.FloatSlider, w.IntSlider)):
        return x
    for c in getattr(x, "children", ()):
        s = _first_slider(c)
        if s is not None:
            return s

t0 = time.perf_counter(); box = {factory}(); build = time.perf_counter() - t0
s = _first_slider(box)
times = []
for i in range({n}):
    step = s.step if i % 2 == 0 else -s.step
    t0 = time.perf_counter()
    s.value = min(s.max, max(s.min, s.value + step))
    times.append(time.perf_counter() - t0)
print("RESULT" + json.dumps({{"build_s": build, "median_update_s": float(np.median(times)),
      "max_update_s": float(np.max(times)), "slider": s.description, "updates": {n}}}))
"""


def _in_kernel(module: str, factory: str, n: int) -> dict[str, Any]:
    from jupyter_client.manager import start_new_kernel

    km, kc = start_new_kernel(kernel_name="python3")
    try:
        out: list[str] = []

        def hook(msg: dict[str, Any]) -> None:
            if msg["msg_type"] == "stream":
                out.append(msg["content"]["text"])
            elif msg["msg_type"] == "error":
                out.append("\n".join(msg["content"]["traceback"]))

        kc.execute_interactive(
            _CODE.format(module=module, factory=factory, n=n), timeout=300, output_hook=hook
        )
    finally:
        kc.stop_channels()
        km.shutdown_kernel(now=True)
    text = "".join(out)
    line = next((ln for ln in text.splitlines() if ln.startswith("RESULT")), None)
    if line is None:
        raise RuntimeError(f"widget benchmark produced no result:\n{text}")
    return json.loads(line[len("RESULT") :])


@benchmark("widget_update_lab00_pinhole")
def _(quick: bool) -> dict[str, Any]:
    return _in_kernel("labkit.widgets.pinhole", "pinhole_explorer", 4 if quick else 12)


@benchmark("widget_update_lab01_dlt_noise")
def _(quick: bool) -> dict[str, Any]:
    return _in_kernel("labkit.widgets.dlt_noise", "dlt_noise_explorer", 4 if quick else 12)
