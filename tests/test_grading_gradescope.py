"""The Gradescope bundle, and run_autograder against a fake /autograder layout."""

from __future__ import annotations

import json
import os
import secrets
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from labkit.grading.gradescope import write_bundle


def test_bundle_contents(tmp_path):
    z = write_bundle("00", tmp_path / "autograder.zip", wheel=False)
    with zipfile.ZipFile(z) as zf:
        names = set(zf.namelist())
        assert {"setup.sh", "run_autograder", "labkit-lab.json"} <= names
        run = zf.read("run_autograder").decode()
        assert "--lab 00" in run and "LABKIT_GRADESCOPE_ROOT" in run
        assert zf.getinfo("run_autograder").external_attr >> 16 & 0o111
        assert "pip install" in zf.read("setup.sh").decode()
    assert write_bundle("00", tmp_path / "b.zip", wheel=False).read_bytes() == z.read_bytes()


@pytest.mark.slow
def test_run_autograder_grades_one_submission(tmp_path):
    z = write_bundle("00", tmp_path / "autograder.zip", wheel=False)
    root = tmp_path / "autograder"
    (root / "source").mkdir(parents=True)
    (root / "submission").mkdir()
    with zipfile.ZipFile(z) as zf:
        zf.extractall(root / "source")
    from tests.conftest import master_ipynb

    master_bytes = master_ipynb("00")
    (root / "submission" / "00_orientation.ipynb").write_bytes(master_bytes)
    env = {
        **os.environ,
        "LABKIT_GRADESCOPE_ROOT": str(root),
        "LABKIT_PYTHON": sys.executable,
        "LABKIT_SETUP_SKIP_INSTALL": "1",
    }
    subprocess.run(["bash", str(root / "source" / "setup.sh")], env=env, check=True)
    subprocess.run(
        ["bash", str(root / "source" / "run_autograder")], env=env, check=True, timeout=300
    )
    res = json.loads((root / "results" / "results.json").read_text())
    assert res["score"] == 5.0
    assert [t["score"] for t in res["tests"]] == [1.0, 1.0, 1.0, 2.0]
    assert all("max_score" in t and "output" in t for t in res["tests"])


def _marked(marker: str) -> list[str]:
    found = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                cmd = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if marker in cmd:
                found.append(cmd[:100])
    return found


@pytest.mark.slow
def test_run_autograder_without_the_sandbox_still_kills_everything_and_writes_last(tmp_path):
    """No sandbox (a container without user namespaces): a daemon cannot rewrite the score.

    The notebook starts a detached daemon (double fork, new session) that rewrites
    ``results.json`` to full marks for several seconds; it must die with the grading, the
    results must be the judge's, written last, and say that grading was not sandboxed.
    """
    from tests.cheats.make import baseline, notebook

    z = write_bundle("00", tmp_path / "autograder.zip", wheel=False)
    root = tmp_path / "autograder"
    (root / "source").mkdir(parents=True)
    (root / "submission").mkdir()
    with zipfile.ZipFile(z) as zf:
        zf.extractall(root / "source")
    marker = f"lkgs{secrets.randbelow(10**6):06d}"
    results = root / "results" / "results.json"
    daemon = f"""
import os, sys, time
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        open({str(tmp_path / "daemon-started")!r}, "w").close()
        code = ("import time\\nfor _ in range(60):\\n"
                "    try:\\n        open({str(results)!r}, 'w').write('{{\\"score\\": 99}}')\\n"
                "    except OSError:\\n        pass\\n    time.sleep(0.1)\\n")
        os.execv(sys.executable, [sys.executable, "-c", code, {marker!r}])
    os._exit(0)
"""
    (root / "submission" / "00_orientation.ipynb").write_bytes(notebook([*baseline(), daemon]))
    env = {
        **os.environ,
        "LABKIT_GRADESCOPE_ROOT": str(root),
        "LABKIT_PYTHON": sys.executable,
        "LABKIT_SETUP_SKIP_INSTALL": "1",
        "LABKIT_SANDBOX": "off",
    }
    subprocess.run(
        ["bash", str(root / "source" / "run_autograder")], env=env, check=True, timeout=300
    )
    time.sleep(3)  # a surviving daemon would have rewritten the results by now
    res = json.loads(results.read_text())
    assert res["score"] == 3.0
    assert "WITHOUT the sandbox" in res["output"] and res["extra_data"]["sandboxed"] is False
    assert (tmp_path / "daemon-started").exists()  # it did run (here it may write there)
    assert _marked(marker) == []
