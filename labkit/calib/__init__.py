"""Estimators: each takes validated observations and returns a frozen result.

Every estimator returns the result contract of :mod:`labkit.calib.result` (``camera``,
``residuals`` observed minus predicted, ``rms``, ``param_names``, ``params``,
``covariance``, ``std``, ``poses``) and projects through the :mod:`labkit.models` kernel.

- :mod:`labkit.calib.bundle` the shared engine: sparse Levenberg-Marquardt over global and
  per-view parameters, Schur complement, covariance (Zhang, stereo, board pose, posture)
- :mod:`labkit.calib.dlt` direct linear transform and P -> K, R, t (lab 01)
- :mod:`labkit.calib.glsdc` weighted Gauss-Newton differential correction (lab 01)
- :mod:`labkit.calib.refine` GLSDC refinement of a pinhole + Brown-Conrady camera (lab 01)
- :mod:`labkit.calib.homography`, :mod:`labkit.calib.closed_form`,
  :mod:`labkit.calib.views` and :mod:`labkit.calib.zhang` Zhang's planar method (lab 02)
- :mod:`labkit.calib.stereo` a stereo pair (lab 02)
- :mod:`labkit.calib.board_pose` the pose of a board with known intrinsics (lab 03)
- :mod:`labkit.calib.wahba` Wahba's problem, :mod:`labkit.calib.posture` the star posture
  (lab 04)
- :mod:`labkit.calib.linear_sensor` linear-sensor camera by GLSDC, pose, triangulation (lab 06)
- :mod:`labkit.calib.mocap_system` many cameras and a beacon rig, gauge null space (lab 06)

Import the submodule you need, e.g. ``from labkit.calib.dlt import calibrate_dlt``.
"""
