"""A region of rotation space: the receiver orientations within (or beyond) an angle of a centre.

Written ``CENTER:RADIUS_DEG`` — ``level:70`` or ``0,0,90:45`` (CENTER a receiver2transmitter
rotation as roll,pitch,yaw deg, the simulator's z-y-x azimuth/elevation/roll, or a name in
:data:`NAMED_CENTERS`) — and ``!CENTER:RADIUS_DEG`` for its complement. The distance is the
geodesic one, the angle of ``q_center^-1 q`` (deg), which is a metric on rotations: a
training set ``level:A`` and a test set ``!level:A+G`` are at least ``G`` deg apart, every
test orientation from every training one (triangle inequality).

Parsing needs no numpy (a command's argparse type); :meth:`OrientationRegion.contains` does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# roll, pitch, yaw deg: "level" is the receiver's axes along the transmitter's, as the human
# profile holds it at azimuth 0 (its mean tilt).
NAMED_CENTERS = {"level": (0.0, 0.0, 0.0), "level-back": (0.0, 0.0, 180.0)}
SYNTAX = "[!]CENTER:RADIUS_DEG, CENTER roll,pitch,yaw deg or " + "|".join(NAMED_CENTERS)


@dataclass(frozen=True)
class OrientationRegion:
    """Orientations within ``radius_deg`` of ``center_rpy_deg`` (or, ``outside``, at least that far)."""

    center_rpy_deg: tuple[float, float, float]
    radius_deg: float
    outside: bool = False
    center_name: str | None = None

    def __post_init__(self):
        if not 0.0 <= self.radius_deg <= 180.0 or not math.isfinite(self.radius_deg):
            raise ValueError(f"region radius must be 0..180 deg, got {self.radius_deg}")

    @classmethod
    def parse(cls, text: str) -> "OrientationRegion":
        """``[!]CENTER:RADIUS_DEG`` (see the module docstring); ValueError naming the syntax."""
        body = text.strip()
        outside = body.startswith("!")
        body = body[1:] if outside else body
        center, sep, radius = body.rpartition(":")
        if not sep or not center:
            raise ValueError(f"expected {SYNTAX}, got {text!r}")
        try:
            radius_deg = float(radius)
        except ValueError:
            raise ValueError(f"radius {radius!r} is not a number of deg (expected {SYNTAX})") from None
        if not (math.isfinite(radius_deg) and 0.0 <= radius_deg <= 180.0):
            raise ValueError(f"radius must be 0..180 deg, got {radius!r}")
        name = center.strip().lower()
        if name in NAMED_CENTERS:
            return cls(NAMED_CENTERS[name], radius_deg, outside, name)
        try:
            rpy = tuple(float(v) for v in center.split(","))
        except ValueError:
            raise ValueError(f"centre {center!r} is neither roll,pitch,yaw deg nor one of "
                             f"{', '.join(NAMED_CENTERS)}") from None
        if len(rpy) != 3 or not all(math.isfinite(v) for v in rpy):
            raise ValueError(f"centre {center!r}: expected three finite angles roll,pitch,yaw deg")
        return cls(rpy, radius_deg, outside)

    def __str__(self) -> str:
        center = self.center_name or ",".join(f"{v:g}" for v in self.center_rpy_deg)
        return f"{'!' if self.outside else ''}{center}:{self.radius_deg:g}"

    def complement(self, gap_deg: float = 0.0) -> "OrientationRegion":
        """The orientations at least ``gap_deg`` from every one of this (inside) region."""
        if self.outside:
            raise ValueError("the complement of an outside region is not a ball")
        return OrientationRegion(self.center_rpy_deg, min(180.0, self.radius_deg + gap_deg), True, self.center_name)

    def center_wxyz(self):
        """The centre as a receiver2transmitter quaternion (4,)."""
        import numpy as np

        from arreg.calib import rotations as rot

        roll, pitch, yaw = np.radians(self.center_rpy_deg)
        return rot.quat_from_euler_zyx(yaw, pitch, roll)

    def distance_deg(self, quat_wxyz):
        """Geodesic angle (...,) deg of each receiver2transmitter quaternion (..., 4) from the centre."""
        import numpy as np

        from arreg.calib import rotations as rot

        q = np.asarray(quat_wxyz, float)
        return rot.angle_between_deg(np.broadcast_to(self.center_wxyz(), q.shape), q)

    def contains(self, quat_wxyz):
        """Boolean mask (...,): which quaternions (..., 4) lie in the region (the radius itself included)."""
        d = self.distance_deg(quat_wxyz)
        return d >= self.radius_deg if self.outside else d <= self.radius_deg

    def to_json(self) -> dict:
        return {"region": str(self), "center_roll_pitch_yaw_deg": list(self.center_rpy_deg),
                "radius_deg": self.radius_deg, "outside": self.outside}
