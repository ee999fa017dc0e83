"""``labkit calibrate`` as a tool: calibration files, report, warnings, outliers, model choice.

This package sits on top of the library (it uses :mod:`labkit.calib`,
:mod:`labkit.diagnostics`, :mod:`labkit.plots` and the capture coach's rules) and below the
command line (:mod:`labkit.calibtool.cli`):

- :mod:`~labkit.calibtool.files` - OpenCV FileStorage YAML/XML/JSON and ROS ``camera_info``
  files: :class:`~labkit.calibtool.files.CalibrationRecord`, ``write_calibration``,
  ``read_calibration``.
- :mod:`~labkit.calibtool.outliers` - robust per-corner outlier flags and the refit
  without them.
- :mod:`~labkit.calibtool.advice` - warnings with a fix (model too weak, more than one
  camera, poor coverage or tilt, too few views).
- :mod:`~labkit.calibtool.model_choice` - lens models compared by held-out error
  (``--model auto``).
- :mod:`~labkit.calibtool.report` - the HTML report (``--report DIR``).
- :mod:`~labkit.calibtool.images` - the images (folder, glob or capture session) and the
  boards found in them.
- :mod:`~labkit.calibtool.pipeline` - detections to a calibration with its checks: what the
  command runs, usable from Python.
"""
