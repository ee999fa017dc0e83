from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import pytest

from labkit import labs_launcher as L


@pytest.fixture
def shipped(tmp_path):
    src = tmp_path / "shipped"
    src.mkdir()
    (src / "00_intro.ipynb").write_text('{"v": 1}')
    (src / "01_dlt.ipynb").write_text('{"v": 1}')
    return src


def _args(*argv):
    parser = argparse.ArgumentParser()
    L.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_copies_then_never_overwrites_work(tmp_path, shipped):
    me = tmp_path / "me"
    rep = L.prepare_folder(me, source=shipped, data=False)
    assert sorted(rep.copied) == ["00_intro.ipynb", "01_dlt.ipynb"]
    (me / "00_intro.ipynb").write_text('{"v": 1, "my": "answer"}')  # the student works
    rep = L.prepare_folder(me, source=shipped, data=False)
    assert rep.kept == ["00_intro.ipynb"] and rep.new_versions == [] and not rep.copied
    # a new release: the untouched notebook is updated, the worked one is kept
    (shipped / "00_intro.ipynb").write_text('{"v": 2}')
    (shipped / "01_dlt.ipynb").write_text('{"v": 2}')
    rep = L.prepare_folder(me, source=shipped, data=False)
    assert rep.updated == ["01_dlt.ipynb"] and rep.kept == ["00_intro.ipynb"]
    assert rep.new_versions == ["00_intro.new.ipynb"]
    assert json.loads((me / "00_intro.ipynb").read_text())["my"] == "answer"
    assert json.loads((me / "00_intro.new.ipynb").read_text())["v"] == 2
    assert json.loads((me / "01_dlt.ipynb").read_text())["v"] == 2


def test_copies_data(tmp_path, shipped):
    me = tmp_path / "me"
    L.prepare_folder(me, source=shipped)
    assert (me / "data" / "bsc5" / "bsc5.csv").is_file()
    assert (me / "data" / "opencv_stereo_chessboard" / "PROVENANCE.md").is_file()


def test_clone_opens_labs_in_place(capsys):
    assert L.run(_args("--no-launch", "--no-browser")) == 0
    out = capsys.readouterr().out
    assert "jupyterlab" in out and "--no-browser" in out
    assert f"--ServerApp.root_dir={L.shipped_labs_dir()}" in out


def test_dir_option_prepares_a_folder(tmp_path, capsys):
    target = tmp_path / "labs-here"
    assert L.run(_args("--dir", str(target), "--no-launch", "--port", "8999")) == 0
    out = capsys.readouterr().out
    assert "--port=8999" in out and str(target) in out
    assert sorted(p.name for p in target.glob("*.ipynb")) == sorted(
        p.name for p in L.shipped_labs_dir().glob("*.ipynb")
    )


def test_command():
    cmd = L.jupyter_command(L.shipped_labs_dir(), no_browser=True, port=8888)
    assert cmd[1:3] == ["-m", "jupyterlab"] and "--no-browser" in cmd and "--port=8888" in cmd


def test_command_opens_the_start_page_quietly_with_a_known_token():
    cmd = L.jupyter_command(L.shipped_labs_dir(), port=8890, token="t0k", start_page="index.ipynb")
    assert "--IdentityProvider.token=t0k" in cmd
    assert "--LabApp.default_url=/lab/tree/index.ipynb" in cmd
    assert "--ServerApp.log_level=WARN" in cmd
    if os.name != "nt":  # terminals: a non-login shell keeps the venv's PATH
        shell = [c for c in cmd if c.startswith("--ServerApp.terminado_settings=")]
        assert shell and "-l" not in shell[0].split()
    assert L.lab_url(8890, "t0k", "index.ipynb") == (
        "http://localhost:8890/lab/tree/index.ipynb?token=t0k"
    )
    assert (L.shipped_labs_dir() / "index.ipynb").is_file()
    from labkit.grading.startpage import START_PAGE

    assert L.START_PAGE == START_PAGE


def test_labkit_is_first_on_the_path_jupyterlab_gets():
    env = L.launch_env({"PATH": "/usr/bin:/bin", "HOME": "/nowhere"})
    first = env["PATH"].split(os.pathsep)[0]
    assert first == os.path.dirname(sys.executable)
    assert (Path(first) / "labkit").exists() or os.name == "nt"
    assert env["HOME"] == "/nowhere"


def test_no_launch_prints_the_command_with_a_free_port(capsys):
    assert L.run(_args("--no-launch")) == 0
    out = capsys.readouterr().out
    assert "--port=" in out and "--IdentityProvider.token=" in out


@pytest.mark.slow
def test_hand_in_command_works_from_labs_in_a_shell_without_the_venv(tmp_path):
    """What a student types in JupyterLab's terminal (cwd labs/, venv not activated)."""
    import subprocess

    labs = L.shipped_labs_dir()
    env = L.launch_env({"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "LANG": "C.UTF-8"})
    for typed in ("labkit check 00_orientation.ipynb", "labkit check labs/00_orientation.ipynb"):
        proc = subprocess.run(
            ["sh", "-c", typed], cwd=labs, env=env, capture_output=True, text=True, timeout=300
        )
        assert "to_homogeneous_points" in proc.stdout, (typed, proc.stdout, proc.stderr)
        assert "no such file" not in proc.stderr and "not found" not in proc.stderr
        assert proc.returncode == 1  # the untouched notebook: exercises to do


@pytest.mark.slow
def test_really_starts_jupyterlab(tmp_path):
    """`labkit lab --no-browser` execs a JupyterLab server that serves the labs folder."""
    import os
    import signal
    import socket
    import subprocess
    import sys
    import time
    import urllib.request

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(
        os.environ,
        JUPYTER_TOKEN="labkit-test",
        JUPYTER_CONFIG_DIR=str(tmp_path / "cfg"),
        JUPYTER_RUNTIME_DIR=str(tmp_path / "rt"),
    )
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "labkit.cli",
            "lab",
            "--dir",
            str(tmp_path / "labs"),
            "--no-browser",
            "--port",
            str(port),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    try:
        deadline = time.time() + 90
        listing = None
        while time.time() < deadline and proc.poll() is None:
            try:
                url = f"http://127.0.0.1:{port}/api/contents?token=labkit-test"
                with urllib.request.urlopen(url, timeout=2) as resp:
                    listing = json.loads(resp.read())
                break
            except OSError:
                time.sleep(0.5)
        assert listing is not None, "JupyterLab did not answer"
        names = {item["name"] for item in listing["content"]}
        assert any(n.endswith(".ipynb") for n in names) and "data" in names
        assert "index.ipynb" in names  # the start page
        with open(f"/proc/{proc.pid}/environ", "rb") as fh:  # the exec'd JupyterLab's env
            path = dict(kv.split(b"=", 1) for kv in fh.read().split(b"\0") if b"=" in kv)[
                b"PATH"
            ].decode()
        assert path.split(os.pathsep)[0] == os.path.dirname(sys.executable)
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            out, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, _ = proc.communicate(timeout=10)
    lines = [line for line in out.decode().splitlines() if line.strip()]
    url = f"http://localhost:{port}/lab/tree/index.ipynb?token=labkit-test"
    assert any(line.strip() == url for line in lines[:4]), lines[:6]
