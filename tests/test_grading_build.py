"""The grading build: a lab's references and banned labkit functions are not in it."""

from __future__ import annotations

import inspect
import subprocess
import sys
import textwrap

import pytest

from labkit.exercises import all_labs, get_lab
from labkit.grading.build import make_build, stub_targets
from labkit.grading.oracle import resolve_real


@pytest.fixture(scope="module", params=[lab.number for lab in all_labs()])
def build(request, tmp_path_factory):
    lab = get_lab(request.param)
    return lab, make_build(lab, tmp_path_factory.mktemp(f"build{lab.number}"), compile=False)


def _body(name: str) -> str:
    """The original source of a stubbed function's body (without its docstring)."""
    raw, suffix = resolve_real(name)
    fn = {"": getattr(raw, "fget", None), "fset": getattr(raw, "fset", None)}.get(suffix)
    fn = fn or getattr(raw, "__func__", None) or getattr(raw, "func", None) or raw
    src = textwrap.dedent(inspect.getsource(fn))
    tree_lines = src.splitlines()
    doc = inspect.getdoc(fn) or ""
    body = [ln.strip() for ln in tree_lines[1:] if ln.strip() and ln.strip() not in doc]
    return "\n".join(body[-8:])  # enough lines that two functions never share them


def test_every_reference_and_banned_labkit_name_is_removed(build):
    lab, b = build
    targets, kept = stub_targets(lab)
    assert kept == [] and b.kept == []  # today's labs: everything is defined in labkit
    for ex in lab.exercises:
        assert ex.reference_name.split(".")[-1] in "".join(b.stubs)
        banned_here = b.banned_for(ex.name)
        assert any(n.endswith(ex.reference_name.rsplit(".", 1)[-1]) for n in banned_here)
    assert {e for s in b.stubs.values() for e in s.exercises} <= {e.name for e in lab.exercises}
    assert len(b.stubs) >= len(targets)


def test_the_original_code_is_nowhere_in_the_build(build):
    lab, b = build
    text = "\n".join(
        ln.strip() for p in b.package.rglob("*.py") for ln in p.read_text().splitlines()
    )
    left = []
    for name in b.stubs:
        body = _body(name)
        if len(body) > 30 and body in text:
            left.append(name)
    assert left == []
    assert not list(b.package.rglob("*.ipynb"))


@pytest.mark.slow
def test_a_removed_reference_asks_the_judge(build):
    """Without a judge it cannot run at all; its source is the stub."""
    lab, b = build
    ex = lab.exercises[0]
    mod, _, attr = ex.reference_name.rpartition(".")
    code = (
        f"import inspect, {mod} as m\n"
        f"f = getattr(m, {attr!r})\n"
        "src = inspect.getsource(f)\n"
        "assert '_labkit_oracle_call' in src, src\n"
        "sig = inspect.signature(f)\n"
        "args = [None for p in sig.parameters.values() if p.default is p.empty\n"
        "        and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]\n"
        "try:\n    f(*args)\nexcept Exception as e:\n    print(type(e).__name__, e)\n"
    )
    env = {"PYTHONPATH": str(b.root), "PATH": "/usr/bin:/bin", "LABKIT_GRADED": "1"}
    res = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        cwd=b.root,  # not the clone: python -c puts the current folder first
    )
    assert res.returncode == 0, res.stderr
    assert "ReferenceUnavailable" in res.stdout and "no judge" in res.stdout


def test_exclusive_private_helpers_go_with_their_reference():
    """``_wahba_svd`` serves only the removed Wahba solver: it goes too; shared helpers stay."""
    lab = get_lab("04")
    targets, _ = stub_targets(lab)
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        b = make_build(lab, Path(tmp), compile=False)
        assert "labkit.calib.wahba._wahba_svd" in b.stubs
        assert not any(n.startswith("labkit._validate") for n in b.stubs)
