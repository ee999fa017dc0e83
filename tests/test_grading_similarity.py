"""Similarity report: planted copies are found, honest independent solutions are not."""

from __future__ import annotations

import ast
import csv
import io
import io as _io
import tokenize

import pytest

from labkit.exercises import get_lab
from labkit.grading.similarity import (
    REFERENCE,
    compare,
    extract_exercise_code,
    find_matches,
    fingerprint,
    reference_source,
    write_report,
)

# --- three honest, independently written solutions of lab 04's star_residuals -------------

HONEST_A = '''
def star_residuals(params, pixels, directions):
    """(2N,) residuals (predicted - measured pixels)."""
    params = np.asarray(params, dtype=float)
    R = Rotation.from_rotvec(params[:3]).as_matrix()
    f, cx, cy = params[3:]
    p = np.asarray(directions, dtype=float) @ R.T
    theta = np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
    phi = np.arctan2(p[:, 1], p[:, 0])
    r = 2.0 * f * np.sin(theta / 2.0)
    pred = np.column_stack([cx + r * np.cos(phi), cy + r * np.sin(phi)])
    return (pred - np.asarray(pixels, dtype=float)).ravel()
'''

HONEST_B = """
def star_residuals(params, pixels, directions):
    rot = Rotation.from_rotvec(params[0:3])
    focal, u0, v0 = float(params[3]), float(params[4]), float(params[5])
    out = np.empty((len(pixels), 2))
    for k, m in enumerate(directions):
        x, y, z = rot.apply(m)
        ang = math.atan2(math.sqrt(x * x + y * y), z)
        rad = 2 * focal * math.sin(ang / 2)
        az = math.atan2(y, x)
        out[k, 0] = u0 + rad * math.cos(az) - pixels[k][0]
        out[k, 1] = v0 + rad * math.sin(az) - pixels[k][1]
    return out.reshape(-1)
"""

HONEST_C = """
def star_residuals(params, pixels, directions):
    rx, ry, rz, f, cx, cy = params
    M = Rotation.from_rotvec([rx, ry, rz]).as_matrix()
    cam = np.einsum("ij,nj->ni", M, np.asarray(directions))
    rho = np.linalg.norm(cam[:, :2], axis=1)
    theta = np.arctan2(rho, cam[:, 2])
    safe = np.where(rho > 0, rho, 1.0)
    scale = np.where(rho > 0, 2 * f * np.sin(theta / 2) / safe, 0.0)
    uv = np.stack([cx + scale * cam[:, 0], cy + scale * cam[:, 1]], axis=1)
    return (uv - np.asarray(pixels)).reshape(-1)
"""

# --- a copy of HONEST_A: names changed, independent statements reordered, comments added --

COPY_OF_A = '''
def star_residuals(x, meas, dirs):
    """My own residual function."""
    x = np.asarray(x, dtype=float)  # parameters
    # the lens first, then the rotation
    focal, u_c, v_c = x[3:]
    rot = Rotation.from_rotvec(x[:3]).as_matrix()
    cam = np.asarray(dirs, dtype=float) @ rot.T   # into the camera frame
    azim = np.arctan2(cam[:, 1], cam[:, 0])
    zen = np.arctan2(np.hypot(cam[:, 0], cam[:, 1]), cam[:, 2])
    rad = 2.0 * focal * np.sin(zen / 2.0)   # equisolid
    guess = np.column_stack([u_c + rad * np.cos(azim), v_c + rad * np.sin(azim)])
    return (guess - np.asarray(meas, dtype=float)).ravel()
'''


def _rename_locals(source: str, prefix: str = "zz") -> str:
    """Rename every argument and local of the first function (a copier's disguise)."""
    fn = ast.parse(source).body[0]
    assert isinstance(fn, ast.FunctionDef)
    names = {a.arg for a in fn.args.args} | {
        n.id for n in ast.walk(fn) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)
    }
    mapping = {n: f"{prefix}{i}" for i, n in enumerate(sorted(names))}
    out, prev = [], None
    for tok in tokenize.generate_tokens(_io.StringIO(source).readline):
        text = tok.string
        if tok.type == tokenize.NAME and text in mapping and prev != ".":
            text = mapping[text]
        out.append((tok.type, text))
        prev = tok.string
    return tokenize.untokenize(out)


def _with_comments(source: str) -> str:
    lines = source.splitlines()
    return "\n".join(
        line + ("  # step" if line.strip() and not line.rstrip().endswith(("(", ",")) else "")
        for line in lines
    )


def _ex(lab: str, name: str):
    return next(e for e in get_lab(lab).exercises if e.name == name)


def test_renaming_and_comments_do_not_change_the_token_fingerprints():
    src = reference_source(_ex("04", "radec_to_enu"))
    disguised = _with_comments(_rename_locals(src))
    assert disguised != src
    assert fingerprint(disguised).tokens.keys() == fingerprint(src).tokens.keys()


def test_a_copy_with_renamed_reordered_statements_is_found():
    matches = find_matches("star_residuals", {"ana": HONEST_A, "ben": COPY_OF_A}, None)
    assert [(m.a, m.b) for m in matches] == [("ana", "ben")]
    m = matches[0]
    assert m.statement_score >= 0.9  # the statements are the same, in another order
    assert len(m.lines_a) >= 8 and len(m.lines_b) >= 8


def test_honest_independent_solutions_are_not_listed():
    codes = {"ana": HONEST_A, "bob": HONEST_B, "cleo": HONEST_C}
    ref = reference_source(_ex("04", "star_residuals"))
    assert find_matches("star_residuals", codes, ref) == []
    for a, b in (("ana", "bob"), ("ana", "cleo"), ("bob", "cleo")):
        tok, stm, _, _ = compare(fingerprint(codes[a]), fingerprint(codes[b]))
        assert max(tok, stm) < 0.5, (a, b, tok, stm)


@pytest.mark.parametrize(
    "lab, name",
    [("04", "radec_to_enu"), ("01", "decompose_projection_matrix"), ("01", "glsdc_step")],
)
def test_a_disguised_copy_of_the_reference_is_found(lab, name):
    ex = _ex(lab, name)
    ref = reference_source(ex)
    body = ref.replace(ex.reference.__name__, name, 1)  # the student's function name
    copied = _with_comments(_rename_locals(body))
    honest = {"ana": HONEST_A, "bob": HONEST_B}  # other students, other code
    matches = find_matches(name, {**honest, "copier": copied}, ref)
    assert [(m.a, m.b) for m in matches] == [("copier", REFERENCE)]
    assert matches[0].score >= 0.9


def test_the_code_is_read_statically_with_its_helpers():
    cells = [
        "%matplotlib inline\nimport numpy as np",
        "def helper(v):\n    return v / np.linalg.norm(v)",
        "def wahba_svd(a, b, w):\n    raise NotImplementedError('stub')",
        "def angular_error_deg(a, b):\n    return np.degrees(np.arccos(helper(a) @ helper(b)))",
        "!rm -rf /",
        "def wahba_svd(a, b, w):\n    return np.eye(3)",
        "def stereo_depth_error(r, b, d):\n    raise NotImplementedError",
    ]
    got = extract_exercise_code(cells, ["wahba_svd", "angular_error_deg", "stereo_depth_error"])
    assert set(got) == {"wahba_svd", "angular_error_deg"}  # a stub is not compared
    assert got["wahba_svd"].strip() == "def wahba_svd(a, b, w):\n    return np.eye(3)"
    assert "def helper(v)" in got["angular_error_deg"]


def test_report_lists_pairs_side_by_side_and_escapes_what_students_wrote(tmp_path):
    lab = get_lab("04")
    evil = "<script>alert(1)</script>"
    sources = {
        "ana": {"star_residuals": HONEST_A},
        evil: {"star_residuals": COPY_OF_A},
        "=cmd": {"star_residuals": HONEST_B + "\n# </pre><b>forged</b>\n"},
    }
    matches = write_report(tmp_path, lab, sources)
    assert [(m.a, m.b) for m in matches] == [(evil, "ana")] or [(m.a, m.b) for m in matches] == [
        ("ana", evil)
    ]
    page = (tmp_path / "similarity.html").read_text()
    assert "<script>" not in page and "&lt;script&gt;" in page
    assert "<b>forged</b>" not in page
    assert page.count("class='m'") >= 16  # highlighted lines on both sides
    rows = list(csv.DictReader(io.StringIO((tmp_path / "similarity.csv").read_text())))
    assert len(rows) == 1 and rows[0]["exercise"] == "star_residuals"
    assert float(rows[0]["score"]) >= 0.9
    assert (tmp_path / "similarity-sources.json").is_file()


def test_links_fifos_and_devices_are_never_read(tmp_path):
    """A FIFO opened for reading would block the batch; a link could read another's work."""
    import os
    from pathlib import Path

    from labkit.grading.similarity import notebook_cell_sources

    real = tmp_path / "real.ipynb"
    real.write_text('{"cells": [{"cell_type": "code", "source": "x = 1"}]}')
    assert notebook_cell_sources(real) == ["x = 1"]
    (tmp_path / "link.ipynb").symlink_to(real)
    assert notebook_cell_sources(tmp_path / "link.ipynb") == []
    os.mkfifo(tmp_path / "fifo.ipynb")
    assert notebook_cell_sources(tmp_path / "fifo.ipynb") == []  # returns at once, no writer
    assert notebook_cell_sources(Path("/dev/zero")) == []


def test_giant_notebooks_are_not_compared(tmp_path):
    """Tokenising a notebook of millions of statements would stall the batch in the judge."""
    import json

    from labkit.exercises import get_lab
    from labkit.grading.similarity import MAX_CODE_CHARS, collect_sources

    def nb(src: str) -> str:
        return json.dumps({"cells": [{"cell_type": "code", "source": src}]})

    (tmp_path / "a.ipynb").write_text(nb("def to_homogeneous_points(p):\n    return p\n"))
    (tmp_path / "b.ipynb").write_text(nb("x = 1\n" * (MAX_CODE_CHARS // 6 + 1)))
    items = [("a", tmp_path / "a.ipynb"), ("b", tmp_path / "b.ipynb")]
    assert list(collect_sources(items, get_lab("00"))) == ["a"]


def test_code_too_deep_to_fingerprint_is_skipped():
    from labkit.grading.similarity import find_matches

    honest = "def f(x):\n    y = x + 1\n    z = y * 2\n    return z - x\n"
    deep = "def f(x):\n    return " + "(" * 5000 + "x" + ")" * 5000 + "\n"
    assert find_matches("f", {"a": honest, "b": deep}, None) == []
