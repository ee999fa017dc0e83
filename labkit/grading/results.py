"""What the judge decides about a submission: per case, per exercise, per submission."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

__all__ = ["CaseResult", "ExerciseResult", "SubmissionResult"]


@dataclass
class CaseResult:
    """One case's verdict (hidden cases carry no inputs or expected values)."""

    label: str
    public: bool
    passed: bool
    message: str = ""


@dataclass
class ExerciseResult:
    """Points and feedback for one exercise."""

    name: str
    title: str
    max_points: float
    points: float = 0.0
    status: str = "not graded"
    message: str = ""
    cases: list[CaseResult] = field(default_factory=list)


@dataclass
class SubmissionResult:
    """Everything the judge decided about one submission.

    ``seed`` is the seed of this submission's hidden cases (drawn from the batch seed,
    the student id and the notebook's content, so a changed notebook gets new ones);
    ``seconds`` is the only timing field.
    """

    student: str
    path: str
    sha256: str
    lab: str
    seed: int
    status: str = "ok"
    notes: list[str] = field(default_factory=list)
    exercises: list[ExerciseResult] = field(default_factory=list)
    seconds: float = 0.0
    sandboxed: bool = True

    @property
    def total(self) -> float:
        """Points scored."""
        return float(sum(e.points for e in self.exercises))

    @property
    def max_total(self) -> float:
        """Points available."""
        return float(sum(e.max_points for e in self.exercises))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (for the manifest)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SubmissionResult:
        """Inverse of :meth:`to_dict`."""
        exs = [
            ExerciseResult(**{**e, "cases": [CaseResult(**c) for c in e["cases"]]})
            for e in d["exercises"]
        ]
        known = {f for f in cls.__dataclass_fields__}
        return cls(**{**{k: v for k, v in d.items() if k in known}, "exercises": exs})
