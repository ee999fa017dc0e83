"""Every catalogued mistake of every lab loses points and is named by the feedback.

The catalogues live in the labs' specifications (``Exercise.mistakes``, see
``instructor/README.md``, "Mistake catalogues"). This file needs no edit when a lab adds
mistakes:

- fast: each mistake through ``labkit.check`` in-process (a public case fails and the
  message names it; an accepted equivalent answer passes), hidden cases through the judge's
  comparison in-process; every hidden case has a category; every concept a case claims
  (``Case.requires``) is failed by a mistake that lacks it; no label claims a concept without
  ``requires``;
- slow: one ``labkit grade`` batch per lab through the real judge (sandboxed kernels), the
  master with the mistakes pasted in, asserting points lost and the feedback naming each.
"""

from __future__ import annotations

import asyncio
import re
from pathlib import Path

import numpy as np
import pytest

from labkit.exercises import all_labs
from labkit.grading import catalogue
from labkit.grading.notebook import check, run_case

ROOT = Path(__file__).resolve().parents[1]
LABS = all_labs()
CATALOGUE = [(lab, ex, m) for lab in LABS for ex in lab.exercises for m in ex.mistakes]

#: Labs whose catalogue / hidden-case categories are still to be written (per-lab work of
#: issue 14). Remove a lab when its content lands; the tests are strict xfails until then.
_NO_CATALOGUE_YET: set[str] = set()
_NO_CATEGORIES_YET: set[str] = set()
_UNBACKED_LABELS_YET: set[str] = set()  # e.g. "(needs the normalisation)", no requires=


def _xfail_if(number: str, pending: set[str], what: str):
    return pytest.param(
        number,
        marks=[pytest.mark.xfail(strict=True, reason=f"lab {number}: {what} (issue 14)")]
        if number in pending
        else [],
        id=f"lab{number}",
    )


def _id(item) -> str:
    lab, ex, m = item
    return f"lab{lab.number}-{ex.name}-{m.name}"


@pytest.mark.parametrize("item", CATALOGUE, ids=[_id(i) for i in CATALOGUE])
def test_catalogued_mistake_fails_the_check_and_is_named(item):
    lab, ex, mistake = item
    report = check(ex.name, mistake.implementation)
    if not mistake.loses_points:
        assert report.passed, f"an equivalent answer must be accepted:\n{report}"
        return
    if mistake.public:
        assert not report.passed, (
            f"{ex.name}: the public check passes the catalogued mistake {mistake.name!r}"
        )
        missing = catalogue.named_in(report.failures, mistake.names)
        assert not missing, f"the check's message does not name {missing}:\n{report}"


@pytest.mark.parametrize("item", CATALOGUE, ids=[_id(i) for i in CATALOGUE])
def test_catalogued_mistake_loses_points_on_hidden_cases_and_is_named(item):
    lab, ex, mistake = item
    if ex.hidden_cases is None:
        pytest.skip(f"{ex.name} has no hidden cases")
    k = lab.exercises.index(ex)
    told, failed = [], 0
    for seed in (0, 1):
        for case in ex.hidden_cases(np.random.default_rng([seed, k])):
            out = run_case(ex, mistake.implementation, case, timeout=ex.time_limit)
            if not out.passed:
                failed += 1
                told.append(out.diagnosis)
    if not mistake.loses_points:
        assert failed == 0, f"an equivalent answer fails hidden cases: {told}"
        return
    if not mistake.costs_points:  # named by an unscored check case; hidden cases may pass
        return
    if not mistake.public:
        assert failed, f"{mistake.name!r} is said to be caught by hidden cases; none fails"
    if failed:
        missing = catalogue.named_in(" ".join(told), mistake.names)
        assert not missing, (
            f"a failing hidden case must name {missing} without values; told: {told}"
        )


@pytest.mark.parametrize(
    "number",
    [_xfail_if(lab.number, _NO_CATEGORIES_YET, "hidden cases without a category") for lab in LABS],
)
def test_every_hidden_case_has_a_category(number):
    lab = next(x for x in LABS if x.number == number)
    bare = []
    for k, ex in enumerate(lab.exercises):
        if ex.hidden_cases is None:
            continue
        for case in ex.hidden_cases(np.random.default_rng([0, k])):
            if not case.category.strip():
                bare.append(ex.name)
    assert not bare, f"hidden cases without a category in {sorted(set(bare))}"


@pytest.mark.parametrize(
    "number", [_xfail_if(lab.number, _NO_CATALOGUE_YET, "no mistake catalogue yet") for lab in LABS]
)
def test_every_exercise_has_a_mistake_catalogue(number):
    lab = next(x for x in LABS if x.number == number)
    bare = [ex.name for ex in lab.exercises if not any(m.loses_points for m in ex.mistakes)]
    assert not bare, f"exercises without catalogued mistakes: {bare}"


def _concept_cases():
    out = []
    for lab in LABS:
        for k, ex in enumerate(lab.exercises):
            cases = list(ex.public_cases())
            if ex.hidden_cases is not None:
                cases += list(ex.hidden_cases(np.random.default_rng([0, k])))
            for concept in sorted({c for case in cases for c in case.requires}):
                out.append(
                    pytest.param(lab, ex, concept, id=f"lab{lab.number}-{ex.name}-{concept}")
                )
    return out


@pytest.mark.parametrize(("lab", "ex", "concept"), _concept_cases())
def test_a_case_claiming_a_concept_fails_a_mistake_lacking_it(lab, ex, concept):
    k = lab.exercises.index(ex)
    cases = list(ex.public_cases())
    if ex.hidden_cases is not None:
        cases += list(ex.hidden_cases(np.random.default_rng([0, k])))
    lacking = [m for m in ex.mistakes if concept in m.lacks]
    assert lacking, (
        f"cases of {ex.name} claim {concept!r} (requires=...) but no catalogued mistake "
        f"lacks it (Mistake(..., lacks=({concept!r},)))"
    )
    for case in cases:
        if concept not in case.requires:
            continue
        for m in lacking:
            out = run_case(ex, m.implementation, case, timeout=ex.time_limit)
            assert not out.passed, (
                f"{ex.name}: the case {case.label or case.category!r} claims {concept!r}, but "
                f"{m.name!r}, which lacks it, passes it"
            )


#: How a label claims a concept: "(needs the normalisation)", "(the RQ signs need fixing)",
#: "(skipping normalisation fails here)", "(the reflection trap)".
_CLAIM = re.compile(r"\b(needs?|requires?|fails? here|trap)\b", re.I)


@pytest.mark.parametrize(
    "number",
    [
        _xfail_if(lab.number, _UNBACKED_LABELS_YET, "labels claim concepts without requires")
        for lab in LABS
    ],
)
def test_no_label_claims_a_concept_without_requires(number):
    lab = next(x for x in LABS if x.number == number)
    bad = []
    for ex in lab.exercises:
        for case in ex.public_cases():
            if _CLAIM.search(case.label) and not case.requires:
                bad.append(f"{ex.name}: {case.label!r}")
    assert not bad, "labels that claim a concept need Case(requires=(...)): " + "; ".join(bad)


def test_mistake_sources_paste_into_a_notebook():
    for _lab, ex, m in CATALOGUE:
        src = catalogue.mistake_source(ex, m)
        namespace: dict = {}
        exec(compile(src, f"<{ex.name}/{m.name}>", "exec"), namespace)  # noqa: S102
        assert callable(namespace[ex.name]), (ex.name, m.name)
        assert "self" not in namespace


# ------------------------------------------------------------------------ the real judge


def _masters() -> dict[str, Path]:
    return {p.name[:2]: p for p in sorted((ROOT / "instructor" / "source").glob("[0-9][0-9]_*.py"))}


@pytest.mark.slow
@pytest.mark.parametrize(
    "number", [lab.number for lab in LABS if any(ex.mistakes for ex in lab.exercises)]
)
def test_catalogued_mistakes_lose_points_in_labkit_grade(number, tmp_path):
    from labkit.exercises import get_lab
    from labkit.grading import feedback
    from labkit.grading.judge import Options, grade_batch, make_plan
    from labkit.grading.sandbox import probe

    lab = get_lab(number)
    books = catalogue.mistake_notebooks(lab, _masters()[number])
    items = []
    for student, data, _placed in books:
        path = tmp_path / f"{student}.ipynb"
        path.write_bytes(data)
        items.append((student, path))
    plan = make_plan(lab, 20261218)
    results = asyncio.run(grade_batch(items, plan, Options(secure=probe().ok), workers=2))
    problems = []
    for (_student, _data, placed), res in zip(books, results, strict=True):
        by_name = {e.name: e for e in res.exercises}
        sections = feedback.feedback_markdown(res, lab.title).split("\n## ")
        for ex, m in placed:
            er = by_name[ex.name]
            text = next(s for s in sections if s.startswith(f"{ex.name} "))
            if not m.loses_points:
                if er.points < er.max_points:
                    problems.append(
                        f"{ex.name}/{m.name}: an equivalent answer lost points:\n{text}"
                    )
                continue
            if m.costs_points and er.points >= er.max_points:
                problems.append(f"{ex.name}/{m.name}: full marks in labkit grade:\n{text}")
                continue
            missing = catalogue.named_in(text, m.names)
            if missing:
                problems.append(
                    f"{ex.name}/{m.name}: the feedback does not name {missing}:\n{text}"
                )
    assert not problems, "\n\n".join(problems)
