"""Fixtures for the browser end-to-end tests (``pytest -m e2e tests/e2e``).

One private JupyterLab server and one headless Chromium per test session; a fresh browser
context per test, and every kernel session ended after each test. When Playwright or Chromium
is missing the tests skip, unless ``LABKIT_E2E_REQUIRED=1`` (CI), where they fail.
Screenshots go to ``tests/e2e/screenshots/`` (gitignored; override: ``LABKIT_E2E_SCREENSHOTS``);
their paths and the timings of every lab are printed at the end of the run.

The harness lives in ``harness.py`` next to this file; it is loaded by path because the suite
runs with ``--import-mode=importlib`` (no package, nothing on ``sys.path``).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
SOURCE_DIR = REPO / "instructor" / "source"
FIXTURES_DIR = HERE / "fixtures"


def _load_harness() -> Any:
    name = "labkit_e2e_harness"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, HERE / "harness.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


harness = _load_harness()
_RUNS: list[Any] = []
_SETUP: dict[str, float | None] = {}


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """Parametrise ``master_notebook`` over every master notebook with a main widget."""
    if "master_notebook" in metafunc.fixturenames:
        labs = harness.lab_notebooks(SOURCE_DIR)
        metafunc.parametrize("master_notebook", labs, ids=[p.stem for p in labs])


@pytest.fixture(scope="session")
def e2e_harness() -> Any:
    return harness


@pytest.fixture(scope="session")
def source_dir() -> Path:
    return SOURCE_DIR


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    return FIXTURES_DIR


@pytest.fixture(scope="session")
def shot_dir() -> Path:
    return Path(os.environ.get("LABKIT_E2E_SCREENSHOTS") or HERE / "screenshots")


@pytest.fixture(scope="session")
def e2e_ready() -> None:
    """Skip (or, with LABKIT_E2E_REQUIRED=1, fail) when the browser stack is missing."""
    problem = harness.requirements_problem()
    if problem is None:
        return
    if harness.is_required():
        pytest.fail(
            f"{harness.REQUIRED_ENV}=1 but the browser tests cannot run: {problem}", pytrace=False
        )
    pytest.skip(f"browser e2e tests skipped: {problem}")


@pytest.fixture(scope="session")
def lab_server(e2e_ready: None, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """A private JupyterLab serving an (initially empty) temporary folder."""
    root = tmp_path_factory.mktemp("served")
    home = tmp_path_factory.mktemp("jupyter-home")
    with harness.LabServer(root, home) as server:
        _SETUP["jupyter lab start"] = server.start_s
        yield server


@pytest.fixture(scope="session")
def e2e_browser(e2e_ready: None) -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    t0 = time.perf_counter()
    pw = sync_playwright().start()
    try:
        browser = harness.launch_browser(pw)
        _SETUP["chromium launch"] = round(time.perf_counter() - t0, 2)
        try:
            yield browser
        finally:
            browser.close()
    finally:
        pw.stop()


@pytest.fixture
def lab_page(e2e_browser: Any, lab_server: Any) -> Iterator[Any]:
    """A page in a fresh browser context; kernels are shut down afterwards."""
    context = e2e_browser.new_context(viewport=harness.VIEWPORT)
    context.set_default_timeout(30_000)
    page = context.new_page()
    try:
        yield page
    finally:
        context.close()
        lab_server.shutdown_sessions()


@pytest.fixture(scope="session")
def e2e_runs() -> list[Any]:
    """Where tests record their ``LabRun`` for the end-of-session summary."""
    return _RUNS


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if not _RUNS:
        return
    tr = terminalreporter
    tr.section("labkit browser e2e")
    if _SETUP:
        tr.write_line("session setup (s): " + ", ".join(f"{k} {v}" for k, v in _SETUP.items()))
    for run in _RUNS:
        times = ", ".join(f"{k}={v}" for k, v in run.timings.items())
        tr.write_line(f"{run.notebook}: {times}")
        if run.control:
            lat = (
                ""
                if run.update_latency_s is None
                else f"; figure changed {run.update_latency_s} s after the first input"
            )
            tr.write_line(f"    widget: {run.control}{lat}")
        if run.stderr:
            tr.write_line(
                f"    stderr outputs (not errors): {len(run.stderr)}; first: "
                f"{run.stderr[0].splitlines()[0][:150]!r}"
            )
        for shot in run.screenshots:
            tr.write_line(f"    screenshot: {shot}")
    shots = {p.parent for run in _RUNS for p in run.screenshots}
    if len(shots) == 1:  # a machine-readable copy of the above, next to the screenshots
        record = shots.pop() / "e2e-runs.json"
        rows = [
            {**dataclasses.asdict(run), "screenshots": [str(p) for p in run.screenshots]}
            for run in _RUNS
        ]
        record.write_text(json.dumps({"setup_s": _SETUP, "runs": rows}, indent=1) + "\n")
        tr.write_line(f"timings: {record}")
