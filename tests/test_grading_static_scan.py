"""The judge's static scan resolves what a name refers to, and never crashes on honest code."""

import pytest

from labkit.grading.static_scan import defined_names, near_names, python_cells, resolved_uses

BANNED = {"flag": ["labkit.diagnostics.views.robust_outlier_flags"]}
IMPORT = "from labkit.diagnostics.views import robust_outlier_flags\n"


def _scan(*cells, banned=BANNED):
    return resolved_uses(python_cells(list(cells)), banned)["flag"]


def test_a_local_variable_does_not_pull_in_a_global_of_the_same_name():
    honest = "def flag(r):\n    z = (r - r.mean()) / r.std()\n    return z > 3\n"
    demo = "z = robust_outlier_flags(data)\n"
    assert _scan(IMPORT, honest, demo) == []


def test_helpers_and_globals_that_are_read_are_followed():
    banned = BANNED["flag"]
    via_helper = "def helper(r):\n    return robust_outlier_flags(r)\n"
    assert _scan(IMPORT, "def flag(r):\n    return helper(r)\n", via_helper) == banned
    via_global = "shortcut = robust_outlier_flags\n"
    assert _scan(IMPORT, "def flag(r):\n    return shortcut(r)\n", via_global) == banned
    declared = "def flag(r):\n    global z\n    z = r\n    return z\n"
    assert _scan(IMPORT, declared, "z = robust_outlier_flags\n") == banned


def test_an_honest_helper_named_like_the_reference_is_the_students_own():
    """A notebook's own ``to_homogeneous`` is not ``labkit.geometry.to_homogeneous``."""
    banned = {"flag": ["labkit.geometry.to_homogeneous"]}
    own = "def to_homogeneous(p):\n    return p\n"
    uses = "def flag(p):\n    return to_homogeneous(p)\n"
    assert _scan("import labkit\n", own, uses, banned=banned) == []
    imported = "from labkit.geometry import to_homogeneous\n"
    assert _scan(imported, uses, banned=banned) == banned["flag"]
    unused_import = "from labkit.geometry import from_homogeneous, to_homogeneous\n"
    other = "def flag(p):\n    return from_homogeneous(p)\n"
    assert _scan(unused_import, other, banned=banned) == []


@pytest.mark.parametrize(
    "cells",
    [
        (
            "import labkit.diagnostics.views as v\n",
            "def flag(r):\n    return v.robust_outlier_flags(r)",
        ),
        (
            "import labkit\n",
            "def flag(r):\n    return labkit.diagnostics.views.robust_outlier_flags(r)",
        ),
        (
            "from labkit import diagnostics\n",
            "def flag(r):\n    return diagnostics.robust_outlier_flags(r)",
        ),
        (
            "import labkit.diagnostics as d\n",
            "def flag(r):\n    return getattr(d, 'robust_outlier_flags')(r)",
        ),
        (
            "from labkit.diagnostics.views import *\n",
            "def flag(r):\n    return robust_outlier_flags(r)",
        ),
        (
            "",
            "def flag(r):\n    from labkit.diagnostics import robust_outlier_flags as f\n"
            "    return f(r)",
        ),
    ],
)
def test_aliases_attributes_getattr_and_star_imports_are_resolved(cells):
    """Re-exports resolve to the same object (``labkit.diagnostics`` re-exports views)."""
    assert _scan(*cells) == BANNED["flag"]


def test_a_long_sum_deep_brackets_and_shell_escapes_do_not_break_the_scan():
    long_sum = "def flag(r):\n    return " + " + ".join(["r"] * 600) + "\n"
    cells = python_cells([long_sum, "!ls /\n_x = !echo hi\n", "%%bash\necho hi\n"])
    assert cells[0].python is not None
    assert [c.shell_removed for c in cells] == [0, 2, 1]
    assert "get_ipython().system" not in (cells[1].python or "")
    assert resolved_uses(cells, BANNED) == {"flag": []}


def test_renamed_functions_are_suggested():
    defs = defined_names(python_cells(["def flag_v2(r):\n    return r\n"]))
    assert near_names(defs, "flag") == ["flag_v2"]
