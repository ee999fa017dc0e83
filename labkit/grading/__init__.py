"""In-notebook checks, release and the secure autograder.

The lab format itself (:class:`Case`, :class:`Exercise`, :class:`Lab`, :class:`Outcome`)
lives in :mod:`labkit.labformat`; it is re-exported here for convenience.

- :mod:`labkit.grading.notebook` ``check``/``hint``/``show_solution`` for students
- :mod:`labkit.grading.release` master -> student notebooks (``labkit release``)
- :mod:`labkit.grading.judge` the trusted grading process and its sandboxed kernels
- :mod:`labkit.grading.sandbox` the sandbox (namespaces, allow-list root, limits) and its probe
- :mod:`labkit.grading.wire` plain-data transport (JSON + ``.npy``, never pickle)
- :mod:`labkit.grading.static_scan` what the judge reads from a submission before running it
- :mod:`labkit.grading.feedback` gradebook, feedback, Gradescope results, manifest
- :mod:`labkit.grading.cli_grade`, :mod:`~labkit.grading.cli_check`,
  :mod:`~labkit.grading.gradescope` the ``labkit grade``/``check``/``gradescope`` commands
"""

from labkit.labformat import Case, Exercise, Lab, Outcome

__all__ = ["Case", "Exercise", "Lab", "Outcome"]
