"""Run lab notebooks fresh, many times, and catch any cell that hangs in the act.

Each run starts a new kernel and executes the notebook cell by cell with nbclient. A cell
that runs longer than ``--budget`` seconds is not interrupted at once: first
``py-spy dump`` (if installed) and a ``faulthandler`` dump of every thread of the stuck
kernel are written to ``--out``, so the hang can be read off a real stack, then the cell
is interrupted. ``--burn K`` starts K CPU-burning processes for the whole run (the load
the hang was seen under).

    python scripts/notebook_probe.py instructor/source/04_fisheye_star_posture.py \
        --runs 20 --parallel 2 --burn 6 --budget 60 --out /tmp/probe

Prints one line per run (seconds per slow cell) and a summary.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_FAULTHANDLER = (
    "import faulthandler as _fh, signal as _sig, os as _os\n"
    "_fh_file = open(_os.environ['LABKIT_PROBE_DUMP'], 'a')\n"
    "_fh.register(_sig.SIGUSR1, file=_fh_file, all_threads=True)\n"
)


def _burn(stop_at: float) -> None:  # pragma: no cover - a load generator
    x = 0
    while time.time() < stop_at:
        x += 1


def _await_chain(coro) -> list[str]:
    """Where a suspended coroutine waits: each frame down to the Future it awaits."""
    out = []
    while coro is not None:
        frame = getattr(coro, "cr_frame", None) or getattr(coro, "gi_frame", None)
        if frame is None:
            out.append(repr(coro)[:300])
            break
        out.append(
            f"{frame.f_code.co_name} ({Path(frame.f_code.co_filename).name}:{frame.f_lineno})"
        )
        coro = getattr(coro, "cr_await", None) or getattr(coro, "gi_yieldfrom", None)
    return out


def _instrument(client) -> dict:
    """Record every execute request sent and every IOPub message nbclient processes."""
    log: dict = {"requests": [], "iopub": []}
    kc = client.kc
    real_execute = kc.execute

    def execute(*a, **kw):
        msg_id = real_execute(*a, **kw)
        log["requests"].append((time.monotonic(), msg_id))
        return msg_id

    kc.execute = execute
    real_process = client.process_message

    def process_message(msg, cell, cell_index):
        log["iopub"].append(
            (
                time.monotonic(),
                msg["msg_type"],
                msg.get("parent_header", {}).get("msg_id"),
                msg.get("content", {}).get("execution_state"),
            )
        )
        return real_process(msg, cell, cell_index)

    client.process_message = process_message
    return log


async def _diagnose(client, log: dict) -> dict:
    """What the client side knows about a cell that has not answered."""
    import zmq

    kc = client.kc
    msg_id = log["requests"][-1][1]
    t_req = log["requests"][-1][0]
    seen = [(round(t - t_req, 3), m, s) for t, m, p, s in log["iopub"] if p == msg_id]
    shell = kc.shell_channel.socket
    diag = {
        "msg_id": msg_id,
        "seconds_since_request": round(time.monotonic() - t_req, 1),
        "iopub_for_request": seen,
        "client_shell_EVENTS_POLLIN": bool(shell.getsockopt(zmq.EVENTS) & zmq.POLLIN),
        "client_iopub_EVENTS_POLLIN": bool(
            kc.iopub_channel.socket.getsockopt(zmq.EVENTS) & zmq.POLLIN
        ),
    }
    # does a second request on the same shell socket wake the first one up?
    t0 = time.monotonic()
    info_id = kc.kernel_info()
    diag["kernel_info_sent"] = info_id
    replies = []
    end = time.monotonic() + 15
    while time.monotonic() < end:
        try:
            m = await kc.shell_channel.get_msg(timeout=1)
        except Exception:  # noqa: BLE001 - queue.Empty
            continue
        pid = m["parent_header"].get("msg_id")
        replies.append(
            (round(time.monotonic() - t0, 3), m["msg_type"], pid == msg_id, pid == info_id)
        )
        if pid == info_id:
            break
    diag["shell_replies_after_kernel_info"] = replies
    return diag


async def _one_run(
    path: Path, budget: float, out: Path, k: int, hard: float, client_mode: str = "default"
) -> dict:
    import nbformat
    from jupyter_client import AsyncKernelManager
    from nbclient import NotebookClient

    from labkit.grading.release import read_master

    nb = read_master(path) if path.suffix == ".py" else nbformat.read(path, as_version=4)
    work = Path(tempfile.mkdtemp(prefix=f"probe{k}-"))
    dump = out / f"run{k:03d}.threads.txt"
    env = {**os.environ, "LABKIT_PROBE_DUMP": str(dump)}
    km = AsyncKernelManager(kernel_name="python3")
    await km.start_kernel(env=env, cwd=str(work))
    extra = {"widget_registry": {}} if client_mode == "no-output-mimic" else {}
    client = NotebookClient(nb, km=km, timeout=int(hard), allow_errors=True, **extra)
    await client.async_start_new_kernel_client()
    log = _instrument(client)
    pid = km.provisioner.process.pid
    slow, hung, t_all = {}, [], time.perf_counter()
    try:
        await client.async_execute_cell(nbformat.v4.new_code_cell(_FAULTHANDLER), 0)
        for i, cell in enumerate(nb.cells):
            if cell.cell_type != "code":
                continue
            t0 = time.perf_counter()
            task = asyncio.ensure_future(client.async_execute_cell(cell, i))
            done, _ = await asyncio.wait({task}, timeout=budget)
            if not done:
                hung.append(i)
                (out / f"run{k:03d}.cell{i}.src.txt").write_text(cell.source)
                chains = {
                    t.get_name(): _await_chain(t.get_coro())
                    for t in asyncio.all_tasks()
                    if t is not asyncio.current_task()
                }
                (out / f"run{k:03d}.cell{i}.tasks.json").write_text(json.dumps(chains, indent=1))
                task.cancel()
                await asyncio.gather(task, return_exceptions=True)
                diag = await _diagnose(client, log)
                (out / f"run{k:03d}.cell{i}.client.json").write_text(json.dumps(diag, indent=1))
                if shutil.which("py-spy"):
                    res = subprocess.run(
                        ["py-spy", "dump", "--pid", str(pid), "--locals"],
                        capture_output=True,
                        text=True,
                        timeout=60,
                    )
                    (out / f"run{k:03d}.cell{i}.pyspy.txt").write_text(res.stdout + res.stderr)
                    res = subprocess.run(
                        ["py-spy", "dump", "--pid", str(pid), "--native"],
                        capture_output=True,
                        text=True,
                        timeout=60,
                    )
                    (out / f"run{k:03d}.cell{i}.native.txt").write_text(res.stdout + res.stderr)
                os.kill(pid, signal.SIGUSR1)
                await asyncio.sleep(1)
            dt = time.perf_counter() - t0
            if dt > 2:
                slow[i] = round(dt, 1)
    finally:
        await km.shutdown_kernel(now=True)
        shutil.rmtree(work, ignore_errors=True)
    return {"run": k, "seconds": round(time.perf_counter() - t_all, 1), "slow": slow, "hung": hung}


async def _main(args: argparse.Namespace) -> list[dict]:
    sem = asyncio.Semaphore(args.parallel)
    results = []

    async def run(k: int) -> None:
        async with sem:
            r = await _one_run(args.notebook, args.budget, args.out, k, args.hard, args.client)
            print(json.dumps(r), flush=True)
            results.append(r)

    await asyncio.gather(*(run(k) for k in range(args.runs)))
    return results


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("notebook", type=Path)
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--parallel", type=int, default=1)
    p.add_argument("--burn", type=int, default=0, help="CPU-burning processes")
    p.add_argument("--budget", type=float, default=60.0, help="seconds before a cell is dumped")
    p.add_argument("--hard", type=float, default=120.0, help="nbclient cell timeout")
    p.add_argument("--out", type=Path, default=Path("probe-out"))
    p.add_argument(
        "--client",
        choices=["default", "no-output-mimic", "no-shell-send"],
        default="default",
        help="nbclient as is; without its Output-widget mimic (widget_registry={}); or with "
        "the mimic kept but never sending its state back on the shell channel",
    )
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    if args.client == "no-shell-send":
        from nbclient.output_widget import OutputWidget

        OutputWidget.sync_state = lambda self: None  # the mimic's only shell-channel send
    stop_at = time.time() + 24 * 3600
    burners = [
        multiprocessing.Process(target=_burn, args=(stop_at,), daemon=True)
        for _ in range(args.burn)
    ]
    for b in burners:
        b.start()
    try:
        results = asyncio.run(_main(args))
    finally:
        for b in burners:
            b.terminate()
    n_hung = sum(bool(r["hung"]) for r in results)
    print(f"{len(results)} runs, {n_hung} with a cell over {args.budget:g} s", file=sys.stderr)
    return 1 if n_hung else 0


if __name__ == "__main__":
    sys.exit(main())
