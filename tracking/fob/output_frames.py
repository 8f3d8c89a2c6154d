"""What ANGLE ALIGN, REFERENCE FRAME, BORESIGHT and OFFSET do to a bird's reported pose.

Definitions (Ascension's RS-232 command reference; the Flock manual's text was not
readable from here, so the wording is that of the laserBIRD Installation and Operation
Guide, which documents the same commands and command bytes):

* ANGLE ALIGN (``J`` sines/cosines, ``q`` angles; CHANGE/EXAMINE 23): "mathematically
  change the sensor's X, Y and Z axes"; a sensor reading (A, E, R) at rest reads zero
  after ANGLE ALIGN (A, E, R). It "only affects the computation of orientation". So with
  ``q_A = quat_from_euler_zyx(A, E, R)`` the reported orientation is
  ``q_r2t * conj(q_A)``, a rotation in the sensor frame.
* REFERENCE FRAME (``H`` sines/cosines, ``r`` angles; CHANGE/EXAMINE 24): the angles
  "required to align the physical axes of the transmitter to the X, Y, and Z axes of the
  new reference frame", so ``ref2transmitter = q_A`` and the orientation is reported as
  ``conj(q_A) * q_r2t`` (the laserBIRD text speaks of orientation only). Position follows
  the new frame, ``R(A)^T p``, when XYZ REFERENCE FRAME (CHANGE 17, so named in CBIRD's
  and Atamai's parameter tables) is 1. No source readable here states the default's
  effect on position; the emulator keeps it in the transmitter frame while 17 is 0.
* OFFSET (``K``, 3 position words at the current position scale): the reported position
  is that of a point offset from the sensor centroid, the offset "measured in the
  reference frame attached to the sensor": ``p + R_r2t d``.
* BORESIGHT (``u``) / BORESIGHT REMOVE (``v``), fact sheet only: the orientation at the
  moment of the command reads as zero from then on (a sensor-frame correction after the
  alignment), and REMOVE drops that correction.

Command data are plain 16-bit words low byte first, no phasing bits (laserBIRD CHANGE
VALUE text); angle words have full scale 180 degrees, sine/cosine words 1.0 (Ascension's
CBIRD ``bird_anglealign_serial`` / ``bird_anglealign_sincos_serial``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from arreg.calib import rotations as rot
from arreg.tracking.fob import scaling

ZERO_ANGLES = bytes(6)


def _words(data: bytes) -> np.ndarray:
    return np.frombuffer(bytes(data), dtype="<i2").astype(float)


def angles_from_words(data: bytes) -> np.ndarray:
    """(azimuth, elevation, roll) radians, shape (3,), from 6 bytes of angle words."""
    return np.radians(_words(data) / 32768.0 * scaling.ANGLE_FULL_SCALE_DEG)


def words_from_angles(angles_rad) -> bytes:
    """6 bytes of angle words (full scale 180 degrees) for (azimuth, elevation, roll) in radians."""
    deg = np.degrees(np.asarray(angles_rad, dtype=float).reshape(3))
    w = np.clip(np.round(deg / scaling.ANGLE_FULL_SCALE_DEG * 32768.0), -32768, 32767)
    return w.astype("<i2").tobytes()


def angles_from_sincos(data: bytes) -> np.ndarray:
    """Angles (3,) radians from the 12 bytes ``sin A, cos A, sin E, cos E, sin R, cos R``."""
    w = _words(data).reshape(3, 2)
    return np.arctan2(w[:, 0], w[:, 1])


def offset_from_words(data: bytes, full_scale_in: float) -> np.ndarray:
    """OFFSET data (3 position words) in metres, shape (3,)."""
    return _words(data) / 32768.0 * full_scale_in * scaling.INCH_M


def _quat(angles_rad: np.ndarray) -> np.ndarray:
    return rot.quat_from_euler_zyx(*angles_rad)


@dataclass
class OutputFrames:
    """One bird's output transforms. Angle words are kept as sent, for EXAMINE 23/24."""

    align_words: bytes = ZERO_ANGLES
    reference_words: bytes = ZERO_ANGLES
    xyz_reference: bool = False  # CHANGE 17: position in the REFERENCE FRAME too
    offset_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    boresight_wxyz: np.ndarray = field(default_factory=lambda: rot.IDENTITY_WXYZ.copy())

    @property
    def is_identity(self) -> bool:
        return (self.align_words == ZERO_ANGLES and self.reference_words == ZERO_ANGLES
                and not self.offset_m.any() and bool(np.all(self.boresight_wxyz == rot.IDENTITY_WXYZ)))

    def set_align(self, angles_rad) -> None:
        self.align_words = words_from_angles(angles_rad)

    def set_reference(self, angles_rad) -> None:
        self.reference_words = words_from_angles(angles_rad)

    def _aligned(self, position_m, quat_r2t) -> tuple[np.ndarray, np.ndarray]:
        q = np.asarray(quat_r2t, dtype=float)
        p = np.asarray(position_m, dtype=float) + rot.rotate(q, self.offset_m)  # offset in the sensor frame
        q_ref = _quat(angles_from_words(self.reference_words))
        q_out = rot.quat_multiply(rot.quat_conjugate(q_ref),
                                  rot.quat_multiply(q, rot.quat_conjugate(_quat(angles_from_words(self.align_words)))))
        if self.xyz_reference:
            p = rot.rotate(rot.quat_conjugate(q_ref), p)
        return p, q_out

    def apply(self, position_m, quat_r2t) -> tuple[np.ndarray, np.ndarray]:
        """Reported ``(position (3,) m, quaternion (4,))`` for the sensor's receiver2transmitter pose."""
        if self.is_identity:
            return position_m, quat_r2t
        p, q = self._aligned(position_m, quat_r2t)
        return p, rot.normalize(rot.quat_multiply(q, rot.quat_conjugate(self.boresight_wxyz)))

    def boresight(self, position_m, quat_r2t) -> None:
        """BORESIGHT: the orientation reported for this pose becomes zero."""
        self.boresight_wxyz = rot.normalize(self._aligned(position_m, quat_r2t)[1])

    def boresight_remove(self) -> None:
        self.boresight_wxyz = rot.IDENTITY_WXYZ.copy()
