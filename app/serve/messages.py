"""A pose as an OpenIGTLink TRANSFORM message: metres and (w, x, y, z) in, millimetres out.

OpenIGTLink, PLUS and 3D Slicer put translations in millimetres; arreg works in metres, so
this is the one boundary where the served poses change units. The body is the upper 3x4 of
the 4x4 matrix, column by column (R11 R21 R31 R12 ... R33 TX TY TZ, float32 big-endian), the
layout :func:`arreg.tracking.igtl.server.transform_message` writes from a matrix; here it is
packed straight from the quaternion in scalar code with ``struct`` because, for one pose,
numpy's per-call overhead costs more than the arithmetic: about 65 us instead of 125 us per
message on the 2 shared cores, cache-cold as each reading finds them (the service sends two
per reading; ``tests/app/serve/test_messages.py`` pins the bytes to ``transform_message``'s).
"""
from __future__ import annotations

import struct

from arreg.tracking.igtl.wire import pack_message

MM_PER_M = 1000.0
_BODY = struct.Struct(">12f")


def transform_body(position_m, quat_wxyz) -> bytes:
    """The 48-byte TRANSFORM content of a ``receiver2transmitter`` pose (translation in mm)."""
    x, y, z = position_m.tolist() if hasattr(position_m, "tolist") else map(float, position_m)
    w, a, b, c = quat_wxyz.tolist() if hasattr(quat_wxyz, "tolist") else map(float, quat_wxyz)
    n = w * w + a * a + b * b + c * c
    s = 2.0 / n if n else 0.0
    return _BODY.pack(1 - s * (b * b + c * c), s * (a * b + w * c), s * (a * c - w * b),
                      s * (a * b - w * c), 1 - s * (a * a + c * c), s * (b * c + w * a),
                      s * (a * c + w * b), s * (b * c - w * a), 1 - s * (a * a + b * b),
                      x * MM_PER_M, y * MM_PER_M, z * MM_PER_M)


def pose_message(device: str, position_m, quat_wxyz, t_unix_s: float | None) -> bytes:
    """The TRANSFORM message of one pose, header stamped ``t_unix_s`` (seconds since 1970 UTC).
    ``device`` must already fit the 20-byte field (:mod:`.names` checks it once)."""
    return pack_message("TRANSFORM", device, transform_body(position_m, quat_wxyz), t_unix_s)
