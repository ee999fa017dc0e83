"""Slider-to-redraw time of every lab's main widget, in a real JupyterLab in headless Chromium.

What a student waits for: from the key press that moves the widget's first control to the
moment the browser shows a different figure (kernel callback, message round trip, repaint).
Each lab's master is opened and run (Run All) once; then the first control is moved
``steps`` times, alternately right and left, each step waiting for the figure to change.
Goal (issue 19): 0.3 s per step on the 2-core reference machine.

Needs the browser stack of the e2e tests (``bash .ci/e2e-setup.sh .venv``); the figures are
skipped, with the reason, when it is missing. Run: ``python -m benchmarks browser_redraw``.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks import benchmark

ROOT = Path(__file__).resolve().parents[1]


def _harness() -> Any:
    sys.path.insert(0, str(ROOT / "tests" / "e2e"))
    try:
        import harness  # tests/e2e/harness.py: the browser tests' own driver
    finally:
        sys.path.pop(0)
    return harness


def _steps(h: Any, page: Any, nb_copy: Path, steps: int) -> list[float]:
    """Move the first control ``steps`` times; return each step's key-press-to-new-figure time."""
    sel = f"{h.NOTEBOOK} .{h.MAIN_WIDGET_CLASS}"
    widget = page.locator(sel).first
    widget.wait_for(state="visible", timeout=60_000)
    h._scroll_to(widget)
    shown = h._wait_figure(page, sel, 60)
    if shown is None:
        raise RuntimeError(f"{nb_copy.name}: the main widget shows no figure")
    slider = widget.locator(".widget-slider .noUi-handle")
    times = []
    for i in range(steps):
        before = shown[0]
        t0 = time.perf_counter()
        if slider.count():
            slider.first.focus()
            page.keyboard.press("ArrowRight" if i % 2 == 0 else "ArrowLeft")
        else:
            h._move_control(page, widget)
        shown = h._wait_figure(page, sel, 60, differs_from=before)
        if shown is None:
            raise RuntimeError(f"{nb_copy.name}: the figure did not change within 60 s")
        times.append(shown[1] - t0)
        h._settle(page, sel, nb_copy.name)
    return times


@benchmark("browser_redraw")
def browser_redraw(quick: bool = False) -> dict[str, Any]:
    h = _harness()
    problem = h.requirements_problem()
    if problem is not None:
        return {"skipped": problem}
    from playwright.sync_api import sync_playwright

    steps = 3 if quick else 8
    masters = h.lab_notebooks(ROOT / "instructor" / "source")
    figures: dict[str, Any] = {"steps_per_lab": steps, "goal_s": 0.3}
    with tempfile.TemporaryDirectory() as tmp:
        root, home = Path(tmp, "served"), Path(tmp, "home")
        root.mkdir()
        home.mkdir()
        with h.LabServer(root, home) as server, sync_playwright() as pw:
            browser = h.launch_browser(pw)
            try:
                for nb in masters:
                    context = browser.new_context(viewport=h.VIEWPORT)
                    context.set_default_timeout(60_000)
                    page = context.new_page()
                    try:
                        copy = h.copy_clean_notebook(nb, server.root)
                        h.run_notebook(page, server, copy)
                        times = _steps(h, page, copy, steps)
                    finally:
                        context.close()
                        server.shutdown_sessions()
                    lab = nb.name[:2]
                    figures[f"lab{lab}_median_s"] = round(statistics.median(times), 3)
                    figures[f"lab{lab}_max_s"] = round(max(times), 3)
            finally:
                browser.close()
    figures["load_avg_1min"] = round(os.getloadavg()[0], 2)
    return figures
