"""Headless execution time of every lab notebook (budget: 45 s per lab on 2 cores).

Masters run to the end; student versions run until their first exercise stub. Times include
the kernel start, as a student's "Restart and Run All" would.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from benchmarks import benchmark

ROOT = Path(__file__).resolve().parents[1]


def _run(path: Path) -> float:
    import tempfile

    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    if path.suffix == ".py":
        from labkit.grading.release import read_master

        nb = read_master(path)
    else:
        nb = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory() as tmp:
        client = NotebookClient(
            nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": tmp}}
        )
        t0 = time.perf_counter()
        try:
            client.execute()
        except CellExecutionError as exc:
            if exc.ename != "NotImplementedError":
                raise
        return time.perf_counter() - t0


@benchmark("notebooks_headless_seconds")
def _(quick: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for folder, kind, ext in (("instructor/source", "master", "py"), ("labs", "student", "ipynb")):
        if quick and kind == "student":
            continue
        for path in sorted((ROOT / folder).glob(f"[0-9][0-9]_*.{ext}")):
            out[f"{path.stem[:2]}_{kind}_s"] = round(_run(path), 2)
    out["max_s"] = max(v for v in out.values())
    out["budget_s"] = 45.0
    return out
