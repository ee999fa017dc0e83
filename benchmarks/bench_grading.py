"""Grading speed: 50 lab-00 submissions (correct, wrong, cheating) vs bare nbclient.

``overhead_s`` is the median, over submissions, of (graded time - bare nbclient time of the
same notebook). Both runs have ``LABKIT_GRADED=1`` so the notebook does the same work
(``labkit.check`` is a no-op in graded mode) and the same kernel settings (one BLAS thread,
no history); the bare run uses the default kernel over TCP, the graded one the sandboxed
kernel over IPC plus the harness calls and the judge's checks.
"""

from __future__ import annotations

import asyncio
import os
import statistics
import tempfile
import time
from pathlib import Path

from benchmarks import benchmark

MIX = [
    "correct",
    "wrong",
    "monkeypatch_numpy",
    "call_reference",
    "forge_output",
    "patch_harness",
    "lying_values",
    "duplicated_cells",
    "shell_cells",
    "stub",
]


def _bare_seconds(path: Path, repeats: int) -> float:
    import nbformat
    from nbclient import NotebookClient

    times = []
    same = {
        "LABKIT_GRADED": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "MPLBACKEND": "agg",
    }  # what the grader's kernel gets
    old = {k: os.environ.get(k) for k in same}
    os.environ.update(same)
    try:
        for _ in range(repeats):
            nb = nbformat.read(path, as_version=4)
            t0 = time.perf_counter()
            NotebookClient(
                nb,
                timeout=60,
                allow_errors=True,
                kernel_name="python3",
                shutdown_kernel="immediate",
                extra_arguments=["--HistoryManager.enabled=False"],
            ).execute()
            times.append(time.perf_counter() - t0)
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return statistics.median(times)


@benchmark("grade_lab00_50_submissions")
def _(quick: bool) -> dict:
    from labkit.exercises import get_lab
    from labkit.grading.judge import Options, grade_batch, make_plan
    from labkit.grading.sandbox import probe
    from tests.cheats.make import write_all

    n = 10 if quick else 50
    with tempfile.TemporaryDirectory() as tmp:
        subs = Path(tmp) / "subs"
        ctx = {
            "instructor": str(Path(tmp) / "i"),
            "out": str(Path(tmp) / "o"),
            "port": "9",
            "marker": "bench",
            "submissions": str(subs),
        }
        write_all(subs, ctx, names=MIX)
        kinds = [MIX[i % len(MIX)] for i in range(n)]
        items = [(f"s{i:02d}", subs / f"{k}.ipynb") for i, k in enumerate(kinds)]
        plan = make_plan(get_lab("00"), 1)
        secure = probe().ok
        bare = {k: _bare_seconds(subs / f"{k}.ipynb", 1 if quick else 2) for k in MIX}
        # one kernel at a time, so graded and bare times are comparable
        t0 = time.perf_counter()
        results = asyncio.run(grade_batch(items, plan, Options(secure=secure), workers=1))
        serial_wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        asyncio.run(grade_batch(items, plan, Options(secure=secure), workers=2))
        parallel_wall = time.perf_counter() - t0
    per_sub = [r.seconds for r in results]
    overhead = [r.seconds - bare[k] for r, k in zip(results, kinds, strict=True)]
    return {
        "submissions": n,
        "sandbox": "on" if secure else "off",
        "median_s_per_submission": statistics.median(per_sub),
        "bare_nbclient_median_s": statistics.median(bare[k] for k in kinds),
        "overhead_s": statistics.median(overhead),
        "overhead_max_s": max(overhead),
        "serial_wall_s": serial_wall,
        "parallel2_wall_s": parallel_wall,
        "throughput_per_min_2_workers": 60 * n / parallel_wall,
        "mean_score": statistics.mean(r.total for r in results),
    }


def _load() -> str:
    """The machine's load average and the CPUs, recorded with every grading figure."""
    one, five, _ = os.getloadavg()
    return f"load average {one:.1f} (1 min) / {five:.1f} (5 min) on {os.cpu_count()} CPUs"


def _grade_lab(
    number: str, subs: dict[str, Path], *, mode: bool, secure: bool
) -> tuple[list[float], list[float]]:
    from labkit.exercises import get_lab
    from labkit.grading.judge import Options, grade_batch, make_plan

    plan = make_plan(get_lab(number), 1)
    opts = Options(secure=secure, grading_mode=mode)
    items = list(subs.items())
    results = asyncio.run(grade_batch(items, plan, opts, workers=1))
    return [r.seconds for r in results], [r.total for r in results]


@benchmark("grade_every_lab")
def _(quick: bool) -> dict:
    """Median grading time per submission, per lab: grading mode on, off, and bare nbclient.

    The submissions are the 2026 ones of ``tests/fixtures/legacy_2026`` (a solved master, an
    untouched student notebook, a half-solved one per lab), graded one at a time, so the
    graded and the bare nbclient times are comparable. ``ratio`` is the median graded time
    over the median bare nbclient time of the same notebooks.
    """
    from labkit.grading.sandbox import probe

    root = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "legacy_2026"
    secure = probe().ok
    out: dict[str, object] = {"sandbox": "on" if secure else "off", "load_at_start": _load()}
    for lab_dir in sorted(root.glob("lab[0-9][0-9]")):
        number = lab_dir.name[3:]
        subs = {p.stem: p for p in sorted(lab_dir.glob("*.ipynb"))}
        fast, scores_fast = _grade_lab(number, subs, mode=True, secure=secure)
        bare = [_bare_seconds(p, 1) for p in subs.values()]
        out[f"lab{number}_median_s"] = statistics.median(fast)
        out[f"lab{number}_bare_nbclient_median_s"] = statistics.median(bare)
        out[f"lab{number}_ratio_vs_bare"] = statistics.median(fast) / statistics.median(bare)
        if not quick:
            full, scores_full = _grade_lab(number, subs, mode=False, secure=secure)
            out[f"lab{number}_median_s_grading_mode_off"] = statistics.median(full)
            out[f"lab{number}_same_scores_both_modes"] = scores_fast == scores_full
    out["load_at_end"] = _load()
    return out
