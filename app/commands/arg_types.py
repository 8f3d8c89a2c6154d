"""argparse types for numeric options: each names its bound, so a bad value is refused at parse time.

``type=count(1, 10**6)`` refuses ``--count 0`` with ``argument --count: must be >= 1, got 0``
before any input file is read or any device opened; the upper bounds keep a typo
(``--samples 99999999999999999999``) from running unbounded or exhausting memory. The bounds
are also written into the help by :func:`bounds_text`, so ``--help`` says them.
"""
from __future__ import annotations

import argparse
import math
from typing import Callable


def _number(text: str, kind: type, what: str):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def count(minimum: int = 1, maximum: int | None = None) -> Callable[[str], int]:
    """An integer in ``[minimum, maximum]`` (``maximum`` None: no upper bound)."""
    def parse(text: str) -> int:
        value = _number(text, int, "an integer")
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum}, got {value}")
        return value
    parse.__name__ = "integer"
    return parse


def real(minimum: float | None = None, maximum: float | None = None, *, open_minimum: bool = False,
         open_maximum: bool = False) -> Callable[[str], float]:
    """A finite float with optional bounds; ``open_minimum`` makes the lower bound strict
    (``real(0, open_minimum=True)`` is "> 0")."""
    def parse(text: str) -> float:
        value = _number(text, float, "a number")
        if minimum is not None and (value <= minimum if open_minimum else value < minimum):
            raise argparse.ArgumentTypeError(f"must be {'>' if open_minimum else '>='} {minimum:g}, got {value:g}")
        if maximum is not None and (value >= maximum if open_maximum else value > maximum):
            raise argparse.ArgumentTypeError(f"must be {'<' if open_maximum else '<='} {maximum:g}, got {value:g}")
        return value
    parse.__name__ = "number"
    return parse


positive = real(0.0, open_minimum=True)           # > 0: lengths, rates, durations, tolerances
non_negative = real(0.0)                           # >= 0
fraction = real(0.0, 1.0)                          # [0, 1]


MAX_FRAME_SIZE = (7680, 4320)  # 8K UHD: the largest frame a camera or a GL framebuffer here is asked for


def frame_size(minimum: tuple[int, int] = (1, 1), maximum: tuple[int, int] = MAX_FRAME_SIZE) -> Callable[[str], tuple[int, int]]:
    """``WIDTHxHEIGHT`` in pixels -> ``(width, height)``, each within ``minimum`` .. ``maximum``."""
    def parse(text: str) -> tuple[int, int]:
        try:
            w, h = (int(v) for v in text.lower().split("x"))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels, e.g. 640x480, got {text!r}") from None
        if not (minimum[0] <= w <= maximum[0] and minimum[1] <= h <= maximum[1]):
            raise argparse.ArgumentTypeError(f"must be {minimum[0]}x{minimum[1]} .. {maximum[0]}x{maximum[1]}, got {text!r}")
        return w, h
    parse.__name__ = "frame size"
    return parse
