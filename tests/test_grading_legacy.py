"""This year's submissions grade the same after every refactor.

``tests/fixtures/legacy_2026/labNN/`` holds notebooks made against the labs as they were
released before the architecture step (a solved master, an untouched student notebook and a
half-solved one), with the gradebook that day's code gave them. Today's grader must give
every exercise the same points.
"""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest

from labkit.grading.cli_grade import grade_folder
from labkit.grading.judge import Options
from labkit.grading.sandbox import probe

FIXTURES = Path(__file__).parent / "fixtures" / "legacy_2026"
LABS = sorted(p.name[3:] for p in FIXTURES.glob("lab[0-9][0-9]"))

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not probe().ok, reason=f"sandbox unavailable: {probe().reason}"),
]


def _book(path: Path) -> dict[str, dict[str, str]]:
    with open(path, newline="") as fh:
        return {row["student"]: row for row in csv.DictReader(fh)}


def test_fixtures_are_there():
    assert LABS == ["00", "01", "02", "03", "04"]


@pytest.mark.parametrize("number", LABS)
def test_legacy_submissions_grade_the_same(number, tmp_path):
    src = FIXTURES / f"lab{number}"
    subs = tmp_path / "subs"
    subs.mkdir()
    for nb in src.glob("*.ipynb"):
        shutil.copy(nb, subs / nb.name)
    out = tmp_path / "out"
    grade_folder(subs, number, out, opts=Options(), workers=2, seed=20261217)
    expected = _book(src / "expected_gradebook.csv")
    got = _book(out / "gradebook.csv")
    assert set(got) == set(expected)
    for student, row in expected.items():
        for column, value in row.items():
            if column == "student":
                continue
            assert got[student][column] == value, (
                f"lab {number}, {student}: {column} was {value} with the 2026 code, "
                f"now {got[student][column]}"
            )
