"""The static site: every lab rendered read-only with its outputs, never its solutions."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_site_shows_outputs_and_stubs_but_no_solution(tmp_path):
    out = tmp_path / "site"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "build_site.py"), "--out", str(out), "--lab", "00"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    page = (out / "00_orientation.html").read_text(encoding="utf-8")
    index = (out / "index.html").read_text(encoding="utf-8")
    assert "NotImplementedError" in page  # the stubs
    assert "data:image/png;base64" in page  # the master's figures
    assert "labkit-check" in page  # the check reports the master produced
    assert "A read-only copy of this lab" in page
    assert "np.hstack([p, np.ones((p.shape[0], 1))])" not in page  # a solution line
    assert "master solutions agree" not in page  # the instructor-only cell is gone
    assert 'href="00_orientation.html"' in index and '.ipynb"' not in index
    assert 'href="01_least_squares_calibration.html"' in page  # the link to the next lab


def test_site_refuses_a_page_that_would_leak_a_solution():
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import build_site
    finally:
        sys.path.pop(0)
    import nbformat

    master = nbformat.v4.new_notebook(
        cells=[
            nbformat.v4.new_code_cell(
                "def f(x):\n    ### BEGIN SOLUTION\n    return secret_formula(x) * 2\n"
                "    ### END SOLUTION\n"
            )
        ]
    )
    secrets = build_site.solution_lines(master)
    assert secrets == {"return secret_formula(x) * 2"}
    page = build_site.site_notebook(master, "97", ["97"])
    assert build_site.leaked(page, secrets) == []
    page.cells[1]["outputs"] = [
        nbformat.v4.new_output("stream", text="return secret_formula(x) * 2")
    ]
    assert build_site.leaked(page, secrets) == ["return secret_formula(x) * 2"]
