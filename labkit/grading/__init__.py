"""In-notebook checks, release and the secure autograder.

The lab format itself (:class:`Case`, :class:`Exercise`, :class:`Lab`, :class:`Outcome`)
lives in :mod:`labkit.labformat`; it is re-exported here for convenience.

- :mod:`labkit.grading.notebook` ``check``/``hint``/``show_solution`` for students
- :mod:`labkit.grading.release` master -> student notebooks (``labkit release``)
- :mod:`labkit.grading.judge` the trusted grading process: batches, one submission's steps
- :mod:`labkit.grading.build` the grading build of labkit (the lab's references absent)
- :mod:`labkit.grading.oracle` what the sandbox may ask the judge to compute, and when
- :mod:`labkit.grading.worker` per-submission worker processes (their own limits)
- :mod:`labkit.grading.kernel` one sandboxed kernel: start, cells, calls, own-time limits
- :mod:`labkit.grading.sandbox` the sandbox (namespaces, allow-list root, limits) and its probe
- :mod:`labkit.grading.cgroups` cgroup limits for sandboxes (pids, memory, cpuacct)
- :mod:`labkit.grading.submissions` finding and opening submissions (no links, any names)
- :mod:`labkit.grading.scoring` cases, expected values and verdicts
- :mod:`labkit.grading.wire` plain-data transport (JSON + ``.npy``, never pickle)
- :mod:`labkit.grading.static_scan` what the judge reads from a submission before running it
- :mod:`labkit.grading.text` student-controlled text made safe for every output
- :mod:`labkit.grading.feedback` gradebook, feedback, Gradescope results, manifest
- :mod:`labkit.grading.results` the result records (case, exercise, submission)
- :mod:`labkit.grading.cli_grade`, :mod:`~labkit.grading.cli_check`,
  :mod:`~labkit.grading.gradescope` the ``labkit grade``/``check``/``gradescope`` commands
"""

from labkit.labformat import Case, Exercise, Lab, Outcome

__all__ = ["Case", "Exercise", "Lab", "Outcome"]
