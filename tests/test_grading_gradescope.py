"""The Gradescope bundle, and run_autograder against a fake /autograder layout."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile

import pytest

from labkit.grading.gradescope import write_bundle
from labkit.grading.release import find_repo_root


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
