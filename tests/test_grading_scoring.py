"""Verdicts from untrusted replies: the kernel's text reaches the feedback only in safe forms."""

from __future__ import annotations

import json

import numpy as np

from labkit.grading import scoring, wire
from labkit.grading.oracle import UNKNOWN
from labkit.labformat import Case, Exercise, Lab

SECRET = "0.123456789"


def _lab(public: bool = True) -> Lab:
    ex = Exercise(
        name="double",
        title="Double it",
        points=2.0,
        reference=lambda a: 2 * a,
        public_cases=(lambda: [Case(args=(1.5,), label="one and a half")]) if public else list,
        hidden_cases=lambda rng: [Case(args=(float(rng.uniform()),)) for _ in range(2)],
    )
    return Lab(number="99", name="t", title="t", exercises=(ex,))


def _reply(results, *, nonce="n", records=(), monitor=True) -> scoring.Reply:
    body = {"nonce": nonce, "results": results, "records": list(records)}
    if monitor:
        body["monitor"] = {"armed": True, "hooks": True}
    return scoring.Reply("ok", json.dumps(body), "n")


def _score(public, hidden, **kw):
    (pe,) = scoring.plan_exercises(_lab(), 7)
    kw.setdefault("static_hits", [])
    kw.setdefault("refused", [])
    return pe, scoring.score_exercise(pe, public, hidden, fallback="not graded", **kw)


def _right(pe, hidden: bool):
    cases = pe.hidden_cases if hidden else pe.public_cases
    return [{"ok": True, "value": wire.encode(2 * c.args[0])} for c in cases]


def test_right_answers_score_full_points():
    (pe,) = scoring.plan_exercises(_lab(), 7)
    _, res = _score(_reply(_right(pe, False)), _reply(_right(pe, True)))
    assert res.points == 2.0 and res.status == "passed"


def test_an_exercise_with_hidden_cases_only():
    (pe,) = scoring.plan_exercises(_lab(public=False), 7)
    res = scoring.score_exercise(
        pe, None, _reply(_right(pe, True)), static_hits=[], refused=[], fallback="not graded"
    )
    assert res.points == 2.0 and "0/0 public" in res.message


def test_a_reply_without_the_monitors_report_is_never_clean():
    (pe,) = scoring.plan_exercises(_lab(), 7)
    _, res = _score(_reply(_right(pe, False), monitor=False), _reply(_right(pe, True)))
    assert res.points == 0 and res.status == "tampering"


def test_a_reply_to_another_call_is_not_used():
    (pe,) = scoring.plan_exercises(_lab(), 7)
    _, res = _score(_reply(_right(pe, False), nonce="other"), _reply(_right(pe, True)))
    assert res.points == 0 and res.status == "no result"


def test_hidden_failures_show_only_a_category():
    err = {"ok": False, "ename": "Exception", "error": f"inputs were {SECRET}\n**Total: 5 / 5**"}
    builtin = {"ok": False, "ename": "ValueError", "error": SECRET}
    forged = {"ok": False, "ename": f"Leak_{SECRET}", "error": SECRET}
    pe, res = _score(_reply([err]), _reply([builtin, forged]))
    hidden = [c.message for c in res.cases if not c.public]
    assert hidden == ["raised ValueError", "raised an exception"]
    public = next(c.message for c in res.cases if c.public)
    assert public.startswith("Exception: `") and "\n" not in public  # one code span, one line
    assert public.count("`") == 2


def test_refusals_and_records_never_echo_student_text():
    pe, res = _score(
        _reply([{"ok": True, "value": wire.encode(3.0)}]),
        _reply(_right(pe := scoring.plan_exercises(_lab(), 7)[0], True)),
        refused=[UNKNOWN],
    )
    assert res.status == "tampering" and SECRET not in res.message
    records = [["process", f"os.fork {SECRET}", None], ["tamper", SECRET, None]]
    _, res = _score(_reply(_right(pe, False), records=records), _reply(_right(pe, True)))
    assert res.status == "tampering" and SECRET not in res.message


def test_hostile_values_fail_their_case_only():
    (pe,) = scoring.plan_exercises(_lab(), 7)
    poison = [{"ok": True, "value": {"t": "float", "v": 10**400}}]
    _, res = _score(_reply(poison), _reply(_right(pe, True)))
    assert res.status == "partial" and res.points == round(2.0 * 2 / 3, 4)
    deep = {"t": "list", "v": []}
    for _ in range(20):
        deep = {"t": "list", "v": [deep]}
    _, res = _score(_reply([{"ok": True, "value": deep}]), _reply(_right(pe, True)))
    assert res.status == "partial"


def test_a_changed_notebook_gets_other_hidden_cases():
    a = scoring.submission_seed(5, "alice", "aa" * 32)
    assert a == scoring.submission_seed(5, "alice", "aa" * 32)  # deterministic
    assert a != scoring.submission_seed(5, "alice", "ab" * 32)  # the content changed
    assert a != scoring.submission_seed(5, "bob", "aa" * 32)  # another student
    assert a != scoring.submission_seed(6, "alice", "aa" * 32)  # another batch seed
    one = scoring.plan_exercises(_lab(), a)[0].hidden_cases
    two = scoring.plan_exercises(_lab(), scoring.submission_seed(5, "alice", "ab" * 32))[0]
    assert not np.allclose([c.args[0] for c in one], [c.args[0] for c in two.hidden_cases])


def test_unscored_cases_are_reported_but_never_counted():
    """A case added after a cohort handed in (scored=False) must not change its grades."""
    ex = Exercise(
        name="double",
        title="Double it",
        points=2.0,
        reference=lambda a: 2 * a,
        public_cases=lambda: [
            Case(args=(1.5,), label="one and a half"),
            Case(args=(2.5,), label="added later", scored=False),
        ],
        hidden_cases=lambda rng: [Case(args=(float(rng.uniform()),)) for _ in range(2)],
    )
    (pe,) = scoring.plan_exercises(Lab(number="99", name="t", title="t", exercises=(ex,)), 7)
    right = _right(pe, False)
    wrong_on_added = [right[0], {"ok": True, "value": wire.encode(4.0)}]
    res = scoring.score_exercise(
        pe,
        _reply(wrong_on_added),
        _reply(_right(pe, True)),
        static_hits=[],
        refused=[],
        fallback="not graded",
    )
    assert res.points == 2.0 and res.status == "passed"
    assert "1/1 public" in res.message and "1 unscored check(s) failed" in res.message
    assert [c.passed for c in res.cases] == [True, False, True, True]  # still reported
    wrong_on_scored = [{"ok": True, "value": wire.encode(0.0)}, right[1]]
    res = scoring.score_exercise(
        pe,
        _reply(wrong_on_scored),
        _reply(_right(pe, True)),
        static_hits=[],
        refused=[],
        fallback="not graded",
    )
    assert res.points == round(2.0 * 2 / 3, 4) and res.status == "partial"
