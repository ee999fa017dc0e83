"""Every master, run fresh many times under CPU load: no cell may exceed its budget.

The lab 04 master used to hang in its sky-chart cell in about one run in three on a loaded
machine (nbclient's mimic of an ``ipywidgets.Output`` wrote to the shell socket while the
reply poll waited on it; see ``labkit/widgets/sky_chart.py``). This test runs each master
``LABKIT_STRESS_RUNS`` times (10 for the issue's bar; it takes 10-15 minutes on 2 cores),
two kernels at a time, beside one CPU-burning process per core, and fails on any cell that
takes longer than ``LABKIT_STRESS_CELL_BUDGET`` seconds (default 60; honest cells take
under 6 s even then). It is slow and opt-in:

    LABKIT_STRESS_RUNS=10 python -m pytest -m slow tests/test_notebook_stress.py

``scripts/notebook_probe.py`` does the same and dumps a stuck kernel and client.
"""

from __future__ import annotations

import asyncio
import multiprocessing
import os
import tempfile
import time
from pathlib import Path

import nbformat
import pytest

from labkit.grading.release import read_master

ROOT = Path(__file__).resolve().parents[1]
MASTERS = sorted((ROOT / "instructor" / "source").glob("[0-9][0-9]_*.py"))
RUNS = int(os.environ.get("LABKIT_STRESS_RUNS", "0") or 0)
BUDGET = float(os.environ.get("LABKIT_STRESS_CELL_BUDGET", "60"))

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(RUNS < 1, reason="opt-in: set LABKIT_STRESS_RUNS (e.g. 10)"),
    # two kernels at a time; a loaded run of a master takes up to about a minute
    pytest.mark.timeout(max(600, 60 * RUNS * len(MASTERS))),
]


def _burn(stop_at: float) -> None:  # a CPU-bound loop with a hard end
    x = 0
    while time.time() < stop_at:
        x += 1


async def _run_once(path: Path, run: int) -> list[str]:
    """Run one fresh kernel through the notebook; return the cells over budget."""
    from jupyter_client import AsyncKernelManager
    from nbclient import NotebookClient

    nb = read_master(path)
    work = tempfile.mkdtemp(prefix="labkit-stress-")
    km = AsyncKernelManager(kernel_name="python3")
    await km.start_kernel(cwd=work, extra_arguments=["--HistoryManager.enabled=False"])
    client = NotebookClient(nb, km=km, timeout=int(BUDGET) + 30, allow_errors=False)
    over = []
    try:
        await client.async_start_new_kernel_client()
        for i, cell in enumerate(nb.cells):
            if cell.cell_type != "code":
                continue
            t0 = time.perf_counter()
            task = asyncio.ensure_future(client.async_execute_cell(cell, i))
            done, _ = await asyncio.wait({task}, timeout=BUDGET)
            if not done:
                first = cell.source.strip().splitlines()[0][:70] if cell.source.strip() else ""
                over.append(f"{path.name} run {run}: cell {i} ({first!r}) > {BUDGET:g} s")
                task.cancel()
                await asyncio.gather(task, return_exceptions=True)
                break
            task.result()  # a cell that raised fails the test with its error
            if time.perf_counter() - t0 > BUDGET:
                over.append(
                    f"{path.name} run {run}: cell {i} took {time.perf_counter() - t0:.0f} s"
                )
    finally:
        if client.kc is not None:
            client.kc.stop_channels()
        await km.shutdown_kernel(now=True)
    return over


async def _all(paths: list[Path], runs: int) -> list[str]:
    sem = asyncio.Semaphore(2)

    async def one(path: Path, run: int) -> list[str]:
        async with sem:
            return await _run_once(path, run)

    jobs = [one(p, r) for r in range(runs) for p in paths]
    return [msg for res in await asyncio.gather(*jobs) for msg in res]


def test_every_master_runs_fresh_under_load_without_a_slow_cell():
    n_cpu = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 2
    stop_at = time.time() + 3 * 3600  # the burners end by themselves in any case
    ctx = multiprocessing.get_context("spawn")
    burners = [ctx.Process(target=_burn, args=(stop_at,), daemon=True) for _ in range(n_cpu)]
    for b in burners:
        b.start()
    try:
        over = asyncio.run(_all(MASTERS, RUNS))
    finally:
        for b in burners:
            b.terminate()
            b.join(5)
    assert not over, "cells over budget (a hang?):\n" + "\n".join(over)


def test_the_stress_notebooks_are_the_masters():
    assert len(MASTERS) >= 5 and all(nbformat.validate(read_master(p)) is None for p in MASTERS)
