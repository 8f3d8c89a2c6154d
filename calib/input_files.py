"""Read a JSON or TOML input file; every failure is an :class:`InputError` naming the place.

Lab and fixture TOMLs, calibration results (camera intrinsics, head-camera, auxiliary
transforms) and pipeline configurations are read through here, so a bad file always reads
``FILE: line L, column C: ...`` (a syntax error; ``line N, end of file`` when it ends early),
``FILE: byte N: not UTF-8 text`` or ``FILE: cannot open: ...``.
"""
from __future__ import annotations

import json
import os
import re
import tomllib

from arreg.calib.errors import InputError

# Python 3.11's TOMLDecodeError has no position attributes (3.14 adds them); its message
# ends "(at line L, column C)".
_AT = re.compile(r"(.*) \(at (line \d+, column \d+)\)")


def read_text(path: str | os.PathLike) -> tuple[str, bytes]:
    """``(text, raw bytes)`` of a UTF-8 file; a missing or unreadable file and non-UTF-8 bytes
    (``byte N``) raise :class:`InputError`."""
    try:
        with open(path, "rb") as handle:
            raw = handle.read()
    except FileNotFoundError:
        raise InputError(path, None, "cannot open: no such file") from None
    except OSError as exc:
        raise InputError(path, None, f"cannot open: {exc.strerror}") from None
    try:
        return raw.decode("utf-8"), raw
    except UnicodeDecodeError as exc:
        raise InputError(path, f"byte {exc.start}", "not UTF-8 text") from None


def load_json(path: str | os.PathLike):
    """The parsed JSON document; a syntax error is located ``line L, column C``."""
    text, _ = read_text(path)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(path, f"line {exc.lineno}, column {exc.colno}", f"not valid JSON: {exc.msg}") from None


def load_toml(path: str | os.PathLike) -> dict:
    """The parsed TOML document; a syntax error is located ``line L, column C``."""
    text, raw = read_text(path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = _AT.fullmatch(str(exc))
        where, reason = (m.group(2), m.group(1)) if m else (None, str(exc))
        if reason.endswith(" (at end of document)"):
            last_line = raw.count(b"\n") + 1
            where, reason = f"line {last_line}, end of file", reason.removesuffix(" (at end of document)")
        raise InputError(path, where, f"not TOML, invalid TOML syntax: {reason}") from None
