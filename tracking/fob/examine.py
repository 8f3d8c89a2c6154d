"""EXAMINE / CHANGE VALUE parameters and decoding of their replies.

Replies are plain bytes, words low byte first, with no phasing bit. (The fact sheet says
bit 7 is clear in replies, but the status word's master bit 15 and the flock-status
``accessible`` bit 7 are set in real replies, as VRPN's check of ``0x80 | 0x40`` shows:
replies are read by length, never through the record parser.)
"""
from __future__ import annotations

from dataclasses import dataclass

from arreg.tracking.fob.records import Format


@dataclass(frozen=True)
class Parameter:
    number: int
    name: str
    examine_len: int  # reply bytes (flock status: normal addressing; see reply_length)
    change_len: int | None  # data bytes after the parameter number; None: read-only


# Reply and data lengths follow Ascension's own host program CBIRD (``sercmds.c``,
# Vlad Kogan 1996, tables ``examine_value_response`` and ``change_value_cmdsize``; the
# change sizes there count the 'P' and the parameter byte too), cross-checked with the
# parameter list of David Gobbi's Atamai ``flock.h`` and the laserBIRD manual's CHANGE
# table (same RS-232 command set). Disagreements, kept as the fact sheet has them:
# * 29 (report rate): CBIRD 1996 lists it "not used"; the fact sheet (manual Rev B 2002) has it.
# * 19 (addressing mode), 21 (FBB address), 25..27 (serial numbers): CBIRD sends CHANGE
#   data for them, but the modes and addresses are DIP switches and the laserBIRD manual
#   says serial numbers "cannot be changed": read-only here.
PARAMETERS = {p.number: p for p in (
    Parameter(0, "bird status", 2, None),
    Parameter(1, "software revision", 2, None),
    Parameter(2, "crystal speed", 2, None),
    Parameter(3, "position scaling", 2, 2),
    Parameter(4, "filter on/off status", 2, 2),
    Parameter(5, "DC filter alpha min", 14, 14),
    Parameter(6, "measurement rate count", 2, 2),
    Parameter(7, "measurement rate", 2, 2),
    Parameter(8, "data ready output", 1, 1),
    Parameter(9, "data ready character", 1, 1),
    Parameter(10, "error code", 1, None),
    Parameter(11, "error detect mask", 1, 1),
    Parameter(12, "DC filter Vm", 14, 14),
    Parameter(13, "DC filter alpha max", 14, 14),
    Parameter(14, "sudden output change lock", 1, 1),
    Parameter(15, "model id", 10, None),
    Parameter(16, "expanded error code", 2, None),
    Parameter(17, "XYZ reference frame", 1, 1),
    Parameter(18, "transmitter operation mode", 1, 1),
    Parameter(19, "FBB addressing mode", 1, None),
    Parameter(20, "filter line frequency", 1, 1),
    Parameter(21, "FBB address", 1, None),
    Parameter(22, "hemisphere", 2, 2),
    Parameter(23, "angle align2", 6, 6),
    Parameter(24, "reference frame2", 6, 6),
    Parameter(25, "bird serial number", 2, None),
    Parameter(26, "sensor serial number", 2, None),
    Parameter(27, "transmitter serial number", 2, None),
    Parameter(29, "report rate", 1, 1),
    Parameter(32, "FBB host response delay", 2, 2),
    Parameter(33, "FBB configuration", 5, 5),
    Parameter(35, "group mode", 1, 1),
    Parameter(36, "flock system status", 14, None),
    Parameter(50, "FBB auto-configuration", 5, 1),
)}
FLOCK_STATUS_LEN = {"normal": 14, "expanded": 30, "super-expanded": 126}
#: Parameters whose reply grows beyond normal addressing. CBIRD: 33 and 50 answer 7 bytes
#: and 36 answers 30 when the flock has more than 14 addresses; 126 bytes of 36 in
#: super-expanded mode are from Atamai's flock.h. No source gives 33/50 there: 7 assumed.
_WIDE_REPLY = {33: 7, 36: None, 50: 7}


def reply_length(number: int, addressing: str = "normal") -> int:
    """Bytes of the EXAMINE reply to parameter ``number`` under an FBB addressing mode."""
    p = PARAMETERS[number]
    if addressing == "normal" or number not in _WIDE_REPLY:
        return p.examine_len
    return FLOCK_STATUS_LEN[addressing] if number == 36 else _WIDE_REPLY[number]

#: Error codes (EXAMINE 10). Texts checked against three public drivers' tables: FreeVR's
#: Flock input (``error_codes[]``, with the manual's fatal/warning classes), VR Juggler's
#: ``FlockStandalone.cpp`` (``getErrorDescription``) and the ROS ``PointATC3DG`` driver
#: (``check_bird_errors``). They agree on 0..27, 29..31 and 35 up to wording; where they
#: differ this table takes the majority: 5 and 32 say "Sensor" (FreeVR, PointATC3DG, the
#: fact sheet), 28, 33 and 34 are FreeVR's (the only source listing them) with "Error".
ERROR_TEXT = {
    0: "No Errors", 1: "System RAM Failure", 2: "Non-Volatile Storage Write Failure",
    3: "PCB Configuration Data Corrupt", 4: "Bird Transmitter Calibration Data Corrupt or Not Connected",
    5: "Bird Sensor Calibration Data Corrupt or Not Connected", 6: "Invalid RS232 Command",
    7: "Not an FBB Master", 8: "No Birds Accessible in Device List", 9: "Bird is Not Initialized",
    10: "FBB Serial Port Receive Error - Intra Bird Bus", 11: "RS232 Serial Port Receive Error",
    12: "FBB Serial Port Receive Error - FBB Host Bus", 13: "No FBB Command Response",
    14: "Invalid FBB Host Command", 15: "FBB Run Time Error", 16: "Invalid CPU Speed",
    17: "No FBB Data", 18: "Illegal Baud Rate", 19: "Slave Acknowledge Error",
    20: "Intel 80186 CPU Error (unused interrupt)", 21: "Intel 80186 CPU Error (divide by zero)",
    22: "Intel 80186 CPU Error (single step)", 23: "Intel 80186 CPU Error (non-maskable interrupt)",
    24: "Intel 80186 CPU Error (breakpoint)", 25: "Intel 80186 CPU Error (overflow)",
    26: "Intel 80186 CPU Error (bounds)", 27: "Intel 80186 CPU Error (invalid opcode)",
    28: "CRT Synchronization Error", 29: "Transmitter Not Accessible",
    30: "Extended Range Transmitter Not Attached", 31: "CPU Time Overflow",
    32: "Sensor Saturated", 33: "Slave Configuration Error", 34: "Watch Dog Timer Error",
    35: "Over Temperature",
}


def error_text(code: int) -> str:
    return ERROR_TEXT.get(code, f"unknown error code {code}")


def word(reply: bytes) -> int:
    """Unsigned 16-bit word of a 2-byte reply, low byte first."""
    return reply[0] | (reply[1] << 8)


def to_reply_word(value: int) -> bytes:
    return bytes([value & 0xFF, (value >> 8) & 0xFF])


@dataclass(frozen=True)
class BirdStatus:
    """EXAMINE 0, the bird-status word."""

    master: bool
    initialised: bool
    error: bool
    running: bool
    sleeping: bool
    format: Format | None
    streaming: bool
    crt_sync: bool = False  # bit 9, as in Atamai's flock.h (FB_STATUS_CRT_SYNC)

    @classmethod
    def from_reply(cls, reply: bytes) -> "BirdStatus":
        w = word(reply)
        code = (w >> 1) & 0xF
        return cls(bool(w & 0x8000), bool(w & 0x4000), bool(w & 0x2000), bool(w & 0x1000),
                   bool(w & 0x20), Format(code) if code in Format._value2member_map_ else None, bool(w & 1),
                   bool(w & 0x200))

    def to_reply(self) -> bytes:
        w = (self.master << 15) | (self.initialised << 14) | (self.error << 13) | (self.running << 12)
        w |= (self.crt_sync << 9) | (self.sleeping << 5) | ((int(self.format or 0) & 0xF) << 1) | int(self.streaming)
        return to_reply_word(w)


@dataclass(frozen=True)
class UnitStatus:
    """One byte of EXAMINE 36 (flock system status)."""

    address: int
    accessible: bool
    running: bool
    has_sensor: bool
    ert: bool
    transmitters: int  # bit mask of transmitters present

    @classmethod
    def from_byte(cls, address: int, b: int) -> "UnitStatus":
        return cls(address, bool(b & 0x80), bool(b & 0x40), bool(b & 0x20), bool(b & 0x10), b & 0x0F)

    def to_byte(self) -> int:
        return (self.accessible << 7) | (self.running << 6) | (self.has_sensor << 5) | (self.ert << 4) | self.transmitters


def decode_flock_status(reply: bytes) -> list[UnitStatus]:
    """Units at addresses 1..len(reply)."""
    return [UnitStatus.from_byte(i + 1, b) for i, b in enumerate(reply)]


def decode_revision(reply: bytes) -> str:
    return f"{reply[0]}.{reply[1]:02d}"


def decode_model_id(reply: bytes) -> str:
    return reply.decode("ascii", errors="replace").strip(" \x00")


def measurement_rate_hz(count: int, crystal_mhz: float) -> float:
    """The manual's formula: 1000 / (4 * count * (8 / MHz) / 1000 + 0.3)."""
    return 1000.0 / (4.0 * count * (8.0 / crystal_mhz) / 1000.0 + 0.3)


def count_for_rate(rate_hz: float, crystal_mhz: float) -> int:
    """Inverse of :func:`measurement_rate_hz` rounded to a whole count."""
    return int(round((1000.0 / rate_hz - 0.3) / 4.0 * 1000.0 * crystal_mhz / 8.0))
