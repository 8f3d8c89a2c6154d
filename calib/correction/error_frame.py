"""Which side of the measured rotation the orientation error sits on.

* ``local`` (the paper's): ``q_measured * q_error = q_true`` — the error is a rotation
  in the receiver's own frame, applied before the measured rotation;
* ``world``: ``q_error * q_measured = q_true`` — the error rotates the transmitter frame.

A position-indexed table can only hold one of them as a function of position; which is
closer to constant over orientations at a point depends on the physics of the error.
Field distortion bends the field the receiver senses, i.e. it rotates the transmitter-side
frame, so the world-side error is what is (nearly) a function of position alone; the
local-side error ``q_m^-1 q_e q_m`` also depends on the receiver's orientation, which a
position-indexed table cannot hold. ``world`` is therefore arreg's default and corrects
better on held-out data (the comparison is in ``benchmarks/RESULTS.md``); the paper's
``local`` stays available with ``--error-frame local``.

Only names live here (commands offer them before numpy is imported); the quaternion
algebra on either side is :mod:`arreg.calib.correction.orientation_error`.
"""
from __future__ import annotations

ERROR_FRAMES = ("local", "world")
DEFAULT_ERROR_FRAME = "world"


def check_error_frame(frame: str) -> str:
    if frame not in ERROR_FRAMES:
        raise ValueError(f"error frame must be one of {', '.join(ERROR_FRAMES)}, got {frame!r}")
    return frame
