"""Estimators: each takes validated observations and returns a frozen result.

- :mod:`labkit.calib.dlt` direct linear transform and P -> K, R, t (lab 01)
- :mod:`labkit.calib.glsdc` weighted Gauss-Newton differential correction (lab 01)
- :mod:`labkit.calib.refine` GLSDC refinement of a pinhole + Brown-Conrady camera (lab 01)
- :mod:`labkit.calib.zhang` Zhang's planar method and stereo (lab 02)
- :mod:`labkit.calib.posture` Wahba solvers and star posture (lab 04)
- :mod:`labkit.calib.linear_sensor` linear-sensor camera by GLSDC, pose, triangulation (lab 06)
- :mod:`labkit.calib.mocap_system` many cameras and a beacon rig, gauge null space (lab 06)

Import the submodule you need, e.g. ``from labkit.calib.dlt import calibrate_dlt``.
"""
