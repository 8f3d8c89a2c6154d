"""Calibration workflows: the camera's intrinsics, the head-to-camera transform, the transformation loop.

Each module takes typed arguments and returns a result dataclass whose ``to_json()`` is the
document the matching ``arreg`` command writes; the commands, the demo and a notebook all call
them the same way. The algorithms they orchestrate live in :mod:`arreg.calib`.
"""
