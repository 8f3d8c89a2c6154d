"""Framing an OpenIGTLink byte stream into messages, dropping and counting garbage.

Every message is a 58-byte big-endian header and a body (OpenIGTLink protocol description,
"Message Structure")::

    uint16 version | char[12] type | char[20] device name | uint64 timestamp | uint64 body size | uint64 CRC

The CRC is CRC-64 ECMA-182 (polynomial 0x42F0E1EBA9EA3693, no reflection, zero start and
xor) of the body. A version 2 header puts a 12-byte extended header before the content
(``uint16`` its own size, ``uint16`` metadata header size, ``uint32`` metadata size,
``uint32`` message id) and the metadata after it; :attr:`Message.content` is the content
alone, whatever the version.

Why not pyigtl's receiver (0.3.4, ``comm.py``/``messages.py``): it never checks the CRC,
trusts any body size, decodes the name with ``bytes.decode()`` (a garbage byte raises and its
thread prints a traceback and drops the connection), and keeps only the newest message per
device (a reader slower than one message per poll loses readings). So this module parses the
header with ``struct`` and checks it; only crcmod's CRC function (the one pyigtl itself uses)
is borrowed.

Garbage is never passed on. A header is *plausible* when its version is 1 or 2, its type is
printable ASCII padded with NULs, its device name printable ASCII padded with NULs, and its
body size at most :data:`MAX_BODY_BYTES` (16 MiB) and, for the types whose content has a
fixed size (:data:`CONTENT_SIZES`), exactly that content (plus the v2 extended header and
metadata it declares). A message is *good* when its header is plausible and its CRC
matches. Anything else is counted in :attr:`MessageReader.dropped` under the reason seen
(``bad_header``, ``bad_size``, ``bad_crc``), and the reader **resyncs**: it scans forward from
the byte after the rejected header for the next plausible header. It does not reopen the
connection: TCP neither loses nor reorders bytes, so garbage means a sender wrote bytes
that are not a message; the messages after them are still there, whole, and a reconnect
would lose those in flight and everything sent while reconnecting. Scanning from one byte
after the rejected header (not after its claimed body) recovers the next message even when
the body size lied; while resyncing, a candidate header must also claim at most
:data:`RESYNC_MAX_BODY_BYTES`, so garbage that happens to look like a header cannot make
the reader wait for megabytes that will never be a message.
"""
from __future__ import annotations

import math
import re
import struct
from dataclasses import dataclass

import crcmod

HEADER = struct.Struct(">H12s20sQQQ")
HEADER_SIZE = HEADER.size  # 58
EXTENDED_HEADER = struct.Struct(">HHII")  # v2: its size, metadata header size, metadata size, message id
EXTENDED_HEADER_SIZE = EXTENDED_HEADER.size  # 12
VERSIONS = (1, 2)
MAX_BODY_BYTES = 16 * 2**20
RESYNC_MAX_BODY_BYTES = 64 * 2**10
#: content sizes (bytes) of the types read here: TRANSFORM 12 float32; POSITION xyz, xyz + 3
#: quaternion components, xyz + 4 (OpenIGTLink's igtl_position.h sizes)
CONTENT_SIZES = {"TRANSFORM": (48,), "POSITION": (12, 24, 28)}
DROP_REASONS = ("bad_header", "bad_size", "bad_crc")

crc64 = crcmod.mkCrcFun(0x142F0E1EBA9EA3693, rev=False, initCrc=0, xorOut=0)

_PADDED_NAME = re.compile(rb"[\x20-\x7e]*\x00*")  # printable ASCII, then NUL padding only
_PADDED_TYPE = re.compile(rb"[\x21-\x7e][\x20-\x7e]*\x00*")
_CANDIDATE = re.compile(rb"\x00[\x01\x02]")  # a version field


@dataclass(frozen=True, slots=True)
class Message:
    """One good message. ``t_sender_s``: header timestamp, seconds since 1970 UTC (NaN: not set)."""

    version: int
    type: str
    device: str
    t_sender_s: float
    content: bytes


def sender_seconds(stamp: int) -> float:
    """The header's 64-bit timestamp in seconds: high 32 bits seconds, low 32 bits a fraction
    of 2^32; 0 means "not set" (NaN)."""
    return math.nan if stamp == 0 else (stamp >> 32) + (stamp & 0xFFFFFFFF) / 2.0**32


def sender_stamp(t_s: float) -> int:
    """The inverse of :func:`sender_seconds` (to the nearest 2^-32 s)."""
    seconds = int(t_s)
    return (seconds << 32) | min(int(round((t_s - seconds) * 2.0**32)), 0xFFFFFFFF)


def pack_message(type_: str, device: str, content: bytes, t_sender_s: float | None = None) -> bytes:
    """A version 1 message (header + content, CRC set): what a test sender or benchmark writes."""
    stamp = 0 if t_sender_s is None else sender_stamp(t_sender_s)
    return HEADER.pack(1, type_.encode("ascii"), device.encode("ascii"), stamp, len(content), crc64(content)) + content


class MessageReader:
    """Feed it bytes as they arrive; it returns the good messages completed so far.

    ``dropped`` counts rejected messages by reason, ``garbage_bytes`` the bytes skipped
    while resyncing, ``messages`` the good messages returned.
    """

    def __init__(self, max_body_bytes: int = MAX_BODY_BYTES):
        self.max_body_bytes = max_body_bytes
        self._buf = bytearray()
        self._resyncing = False
        self.messages = 0
        self.garbage_bytes = 0
        self.dropped = dict.fromkeys(DROP_REASONS, 0)

    def reset(self) -> int:
        """Forget a partial message (the connection was lost); returns the bytes forgotten."""
        n = len(self._buf)
        self._buf.clear()
        self._resyncing = False
        return n

    def feed(self, data: bytes) -> list[Message]:
        buf = self._buf
        buf += data
        out: list[Message] = []
        pos = 0
        while len(buf) - pos >= HEADER_SIZE:
            verdict, size = self._check(buf, pos)
            if verdict is None:
                break  # a plausible header whose body has not all arrived yet
            if isinstance(verdict, Message):
                out.append(verdict)
                pos += size
                self._resyncing = False
                continue
            if not self._resyncing:
                self.dropped[verdict] += 1
                self._resyncing = True
            pos = self._skip(buf, pos)
        del buf[:pos]
        self.messages += len(out)
        return out

    def _skip(self, buf: bytearray, pos: int) -> int:
        """The next candidate header position after ``pos`` (counting the skipped bytes)."""
        found = _CANDIDATE.search(buf, pos + 1)
        nxt = found.start() if found else max(pos + 1, len(buf) - 1)  # keep a trailing 0x00
        self.garbage_bytes += nxt - pos
        return nxt

    def _check(self, buf: bytearray, pos: int):
        """``(Message, its size in bytes)``, ``(drop reason, 0)``, or ``(None, 0)``: wait for more bytes."""
        version, type_raw, name_raw, stamp, body_size, crc = HEADER.unpack_from(buf, pos)
        if (version not in VERSIONS or not _PADDED_TYPE.fullmatch(type_raw)
                or not _PADDED_NAME.fullmatch(name_raw)):
            return "bad_header", 0
        limit = RESYNC_MAX_BODY_BYTES if self._resyncing else self.max_body_bytes
        if body_size > limit:
            return "bad_size", 0
        type_ = type_raw.rstrip(b"\x00").decode("ascii")
        sizes = CONTENT_SIZES.get(type_)
        first, last = 0, body_size  # the content's span in the body
        if version == 2:
            if body_size < EXTENDED_HEADER_SIZE:
                return "bad_size", 0
            if len(buf) - pos < HEADER_SIZE + EXTENDED_HEADER_SIZE:
                return None, 0
            ext_size, meta_header, meta_size, _ = EXTENDED_HEADER.unpack_from(buf, pos + HEADER_SIZE)
            first, last = ext_size, body_size - meta_header - meta_size
            if ext_size < EXTENDED_HEADER_SIZE or last < first:
                return "bad_size", 0
        if sizes is not None and last - first not in sizes:
            return "bad_size", 0
        end = pos + HEADER_SIZE + body_size
        if len(buf) < end:
            return None, 0
        body = bytes(buf[pos + HEADER_SIZE:end])
        if crc64(body) != crc:
            return "bad_crc", 0
        return Message(version, type_, name_raw.rstrip(b"\x00").decode("ascii"), sender_seconds(stamp),
                       body[first:last]), HEADER_SIZE + body_size
