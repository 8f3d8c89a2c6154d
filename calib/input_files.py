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


# A place in a TOML document as the loaders' errors name it: "[section]", "[section] key",
# "[section] key[i]" or, for an array of tables, "[section[k]] key" (the k-th [[section]]).
_PLACE = re.compile(r"\[(?P<table>[\w.-]+)(?:\[(?P<table_index>\d+)\])?\](?: (?P<key>[\w-]+)(?:\[(?P<index>\d+)\])?)?")
_HEADER = re.compile(r"\s*\[(\[)?\s*([\w.-]+)\s*\]\]?\s*(#.*)?$")


def _array_element_line(lines: list[str], row: int, col: int, index: int) -> int | None:
    """The line (0-based) where element ``index`` of the array opening at ``lines[row][col]`` starts."""
    depth, count, expecting, in_string = 0, -1, False, None
    for r in range(row, len(lines)):
        line, c = lines[r], (col if r == row else 0)
        while c < len(line):
            ch = line[c]
            if in_string:
                if ch == "\\" and in_string == '"':
                    c += 1
                elif ch == in_string:
                    in_string = None
            elif ch == "#":
                break
            elif depth == 1 and expecting and not ch.isspace() and ch not in ",]":
                count, expecting = count + 1, False
                if count == index:
                    return r
                continue  # look at the same character again as part of the element
            elif ch in "\"'":
                in_string = ch
            elif ch in "[{":
                depth += 1
                expecting = depth == 1
            elif ch in "]}":
                depth -= 1
                if depth == 0:
                    return None
            elif ch == "," and depth == 1:
                expecting = True
            c += 1
    return None


def toml_line(text: str, place: str) -> int | None:
    """The 1-based line of ``place`` (``"[tags] size_m"``, ``"[tags] layout[3]"``,
    ``"[circles[1]] centre"``, ``"[grid]"``) in TOML ``text``: a missing key's is its table
    header's, a place not there at all None. Keys are found as written at the start of a line
    under their table's header; dotted keys and inline tables are not followed."""
    m = _PLACE.fullmatch(place)
    if m is None:
        return None
    table, key = m["table"], m["key"]
    want_k = int(m["table_index"]) if m["table_index"] is not None else None
    lines = text.splitlines()
    current, k, header_row = None, -1, None
    key_re = re.compile(rf"\s*(?:{re.escape(key)}|\"{re.escape(key)}\")\s*=" if key else r"$^")
    for r, line in enumerate(lines):
        h = _HEADER.match(line)
        if h:
            current = h[2]
            if current == table:
                k = k + 1 if h[1] else 0
                if want_k is None or k == want_k:
                    header_row = r
            continue
        if current != table or (want_k is not None and k != want_k) or key is None:
            continue
        km = key_re.match(line)
        if km:
            if m["index"] is None:
                return r + 1
            col = line.index("[", km.end()) if "[" in line[km.end():] else None
            found = None if col is None else _array_element_line(lines, r, col, int(m["index"]))
            return None if found is None else found + 1
    return None if header_row is None else header_row + 1


def locate_toml_error(exc: InputError, text: str) -> InputError:
    """``exc`` with the line of its place in ``text`` in front (``line 17: [tags] size_m``), when
    that place is a TOML key found there; ``exc`` itself otherwise."""
    line = toml_line(text, exc.where) if exc.where else None
    if line is None:
        return exc
    return InputError(exc.path, f"line {line}: {exc.where}", exc.reason)
