"""Flock of Birds output records: 14-bit words, record layouts, and poses.

Wire format (manual p. 89 ff.): a record is ``2 * n_words`` bytes, each signed 16-bit
word sent low byte first as ``P b8..b2`` then ``0 b15..b9``; the phasing bit ``P``
(0x80) is set on the record's first byte only. In group mode one address byte follows
the record; with BUTTON MODE 1 a button byte follows too, and with METAL on a metal
byte. Their relative order is ambiguous in the manual: here it is button, metal, then
the address byte last (as VRPN reads it).

Frames and the orientation conventions (the part worth reading twice)
-------------------------------------------------------------------
The device reports the receiver's pose in the transmitter frame (X forward, Y right,
Z down). In arreg's naming that is ``receiver2transmitter``: ``R`` maps receiver
coordinates into transmitter coordinates and ``p`` is the receiver origin in the
transmitter frame.

* ANGLES are ``(azimuth Z, elevation Y, roll X)`` with ``R = Rz(A) Ry(E) Rx(R)``.
* MATRIX is the manual's direction-cosine matrix ``M`` whose first row is
  ``(cos E cos A, cos E sin A, -sin E)``: that is ``R.T`` (transmitter2receiver),
  sent column by column (``M11 M21 M31 M12 ...``).
* QUATERNION is the manual's quaternion derived from ``M``, i.e. the quaternion of
  transmitter2receiver: the conjugate of arreg's ``q_receiver2transmitter``. This is
  why most drivers (VESS, VR Juggler, OpenTracker, Syzygy) conjugate it; VRPN does
  not. :func:`decode_pose` therefore conjugates by default (``quaternion="conjugate"``)
  and :func:`encode_pose` writes the conjugate, so the emulator and the default driver
  agree; ``quaternion="as-is"`` reproduces VRPN's reading.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot
from arreg.tracking.fob import scaling

PHASING_BIT = 0x80
QUATERNION_CONVENTIONS = ("conjugate", "as-is")


class Format(IntEnum):
    """Output formats, numbered as in the bird-status word (bits 4..1)."""

    POSITION = 1
    ANGLES = 2
    MATRIX = 3
    POSITION_ANGLES = 4
    POSITION_MATRIX = 5
    QUATERNION = 7
    POSITION_QUATERNION = 8

    @property
    def n_words(self) -> int:
        return _N_WORDS[self]

    @property
    def has_position(self) -> bool:
        return self in (Format.POSITION, Format.POSITION_ANGLES, Format.POSITION_MATRIX,
                        Format.POSITION_QUATERNION)

    @property
    def has_orientation(self) -> bool:
        return self is not Format.POSITION


_N_WORDS = {Format.POSITION: 3, Format.ANGLES: 3, Format.MATRIX: 9, Format.POSITION_ANGLES: 6,
            Format.POSITION_MATRIX: 12, Format.QUATERNION: 4, Format.POSITION_QUATERNION: 7}


@dataclass(frozen=True)
class Layout:
    """Byte layout of one record: format plus optional button, metal and group-address bytes."""

    format: Format = Format.POSITION_ANGLES
    group: bool = False
    button: bool = False
    metal: bool = False

    @property
    def n_bytes(self) -> int:
        return 2 * self.format.n_words + int(self.button) + int(self.metal) + int(self.group)


# --- words <-> bytes ------------------------------------------------------------------------

def encode_words(words: ArrayLike) -> bytes:
    """Record bytes for signed 16-bit words, shape (n,); phasing bit on the first byte.

    Bits 1..0 of each word are not transmitted (14-bit data).
    """
    w = np.asarray(words, dtype=np.int64) & 0xFFFF
    out = np.empty(2 * w.size, dtype=np.uint8)
    out[0::2] = (w >> 2) & 0x7F
    out[1::2] = (w >> 9) & 0x7F
    out[0] |= PHASING_BIT
    return out.tobytes()


def decode_words(data: ArrayLike) -> np.ndarray:
    """Signed words (..., n) from record bytes (..., 2n); the phasing bit is ignored.

    ``word = ((hi & 0x7F) << 9) | ((lo & 0x7F) << 2)`` read as signed 16-bit.
    """
    b = np.asarray(data, dtype=np.uint8).astype(np.int32)
    w = ((b[..., 1::2] & 0x7F) << 9) | ((b[..., 0::2] & 0x7F) << 2)
    return np.where(w >= 0x8000, w - 0x10000, w)


def decode_words_one(record: bytes | bytearray, n_words: int) -> list[int]:
    """:func:`decode_words` of one record, in plain Python: the same signed words as ints.

    A stream reading at a time is a few bytes; numpy's per-call overhead would be most of
    the cost (the serving path, :mod:`arreg.tracking.fob.driver`)."""
    out = []
    for i in range(0, 2 * n_words, 2):
        w = ((record[i + 1] & 0x7F) << 9) | ((record[i] & 0x7F) << 2)
        out.append(w - 0x10000 if w >= 0x8000 else w)
    return out


# --- poses <-> words ------------------------------------------------------------------------

def encode_pose(position_m: ArrayLike, quat_r2t: ArrayLike, fmt: Format,
                position_full_scale_in: float) -> np.ndarray:
    """Words (n_words,) the device sends for a receiver2transmitter pose.

    Parameters
    ----------
    position_m : shape (3,), receiver origin in the transmitter frame, metres.
    quat_r2t : shape (4,), ``q_receiver2transmitter`` (w, x, y, z).
    fmt : output format.
    position_full_scale_in : 36, 72 or 144 (ERT) inches.
    """
    fmt = Format(fmt)
    parts = []
    if fmt.has_position:
        parts.append(scaling.to_word(np.asarray(position_m, float) / scaling.INCH_M, position_full_scale_in))
    if fmt in (Format.ANGLES, Format.POSITION_ANGLES):
        deg = np.degrees(rot.euler_zyx_from_quat(quat_r2t))
        parts.append(scaling.to_word(deg, scaling.ANGLE_FULL_SCALE_DEG))
    elif fmt in (Format.MATRIX, Format.POSITION_MATRIX):
        # the columns of M = R.T are the rows of R, so M column by column is R row by row
        parts.append(scaling.to_word(rot.matrix_from_quat(quat_r2t).reshape(9), scaling.UNIT_FULL_SCALE))
    elif fmt in (Format.QUATERNION, Format.POSITION_QUATERNION):
        q_dev = rot.canonical(rot.quat_conjugate(rot.normalize(quat_r2t)))
        parts.append(scaling.to_word(q_dev, scaling.UNIT_FULL_SCALE))
    return np.concatenate(parts)


def decode_pose(words: ArrayLike, fmt: Format, position_full_scale_in: float,
                quaternion: str = "conjugate") -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(position_m (..., 3) or None, q_receiver2transmitter (..., 4) or None)`` from words.

    Batched over leading axes of ``words`` (..., n_words). ``quaternion`` chooses how the
    QUATERNION words are read: ``"conjugate"`` (default, see the module docstring) or
    ``"as-is"``. Orientation comes back normalised with ``w >= 0``.
    """
    if quaternion not in QUATERNION_CONVENTIONS:
        raise ValueError(f"quaternion convention must be one of {QUATERNION_CONVENTIONS}, got {quaternion!r}")
    fmt = Format(fmt)
    w = np.asarray(words)
    position = quat = None
    rest = w
    if fmt.has_position:
        position = scaling.from_word(w[..., :3], position_full_scale_in) * scaling.INCH_M
        rest = w[..., 3:]
    if fmt in (Format.ANGLES, Format.POSITION_ANGLES):
        a = np.radians(scaling.from_word(rest, scaling.ANGLE_FULL_SCALE_DEG))
        quat = rot.canonical(rot.quat_from_euler_zyx(a[..., 0], a[..., 1], a[..., 2]))
    elif fmt in (Format.MATRIX, Format.POSITION_MATRIX):
        cols = scaling.from_word(rest, scaling.UNIT_FULL_SCALE).reshape(rest.shape[:-1] + (3, 3))
        # cols[..., j, :] is column j of M = row j of R_receiver2transmitter
        quat = rot.quat_from_matrix(cols)
    elif fmt in (Format.QUATERNION, Format.POSITION_QUATERNION):
        q = rot.normalize(scaling.from_word(rest, scaling.UNIT_FULL_SCALE))
        quat = rot.canonical(rot.quat_conjugate(q) if quaternion == "conjugate" else q)
    # + 0.0 turns the -0.0 of conjugated zero components into 0.0
    return position, None if quat is None else quat + 0.0


def encode_record(words: ArrayLike, layout: Layout, address: int | None = None,
                  button: int | None = None, metal: int | None = None) -> bytes:
    """Complete record bytes: words, then the button, metal and group address bytes."""
    if len(np.atleast_1d(words)) != layout.format.n_words:
        raise ValueError(f"{layout.format.name} needs {layout.format.n_words} words")
    out = bytearray(encode_words(words))
    if layout.button:
        out.append((button or 0) & 0x7F)
    if layout.metal:
        out.append((metal or 0) & 0x7F)
    if layout.group:
        if address is None or not 0 <= address <= 0x7F:
            raise ValueError(f"group mode needs an address byte 0..127, got {address!r}")
        out.append(address)
    return bytes(out)


#: formats :func:`decode_pose_one` decodes (the others go through :func:`decode_pose`)
SCALAR_FORMATS = frozenset({Format.POSITION, Format.QUATERNION, Format.POSITION_QUATERNION})


def decode_pose_one(words: list[int], fmt: Format, position_full_scale_in: float,
                    quaternion: str = "conjugate") -> tuple[list[float] | None, list[float] | None]:
    """:func:`decode_pose` of one record's words for :data:`SCALAR_FORMATS`, in plain Python.

    The same operations in the same order as the numpy path, so the same bits (pinned by
    ``tests/tracking/fob/test_records.py``); a zero quaternion raises ValueError like it.
    """
    position = quat = None
    rest = words
    if fmt.has_position:
        fs = position_full_scale_in
        position = [w / 32768.0 * fs * scaling.INCH_M for w in words[:3]]
        rest = words[3:]
    if fmt is not Format.POSITION:
        q = [w / 32768.0 * scaling.UNIT_FULL_SCALE for w in rest]
        n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        if n == 0:
            raise ValueError("zero-length quaternion")
        q = [c / n for c in q]
        if quaternion == "conjugate":
            q = [q[0], -q[1], -q[2], -q[3]]
        elif quaternion not in QUATERNION_CONVENTIONS:
            raise ValueError(f"quaternion convention must be one of {QUATERNION_CONVENTIONS}, got {quaternion!r}")
        if q[0] < 0:
            q = [-c for c in q]
        quat = [c + 0.0 for c in q]
    return position, quat
