"""Fault injection for the emulator's output: drop, corrupt or delay bytes, stall, errors.

Faults act on what the device sends, as a bad cable or a busy device would: dropped and
corrupted bytes (one random bit flipped, which may forge or erase a phasing bit), extra
latency, windows in which nothing is sent (a stall), and error codes raised at given
times (read back with EXAMINE 10 and flagged in the status word).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Faults:
    """Output faults; all off by default. Probabilities are per byte."""

    drop_prob: float = 0.0
    corrupt_prob: float = 0.0
    delay_s: float = 0.0
    stalls: list[tuple[float, float]] = field(default_factory=list)  # (start_s, end_s)
    errors: list[tuple[float, int]] = field(default_factory=list)  # (t_s, error code)
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("drop_prob", "corrupt_prob"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        self._rng = np.random.default_rng(self.seed)

    def stall(self, start_s: float, duration_s: float) -> None:
        """Send nothing from ``start_s`` for ``duration_s`` seconds (device clock)."""
        self.stalls.append((start_s, start_s + duration_s))

    def error(self, t_s: float, code: int) -> None:
        """Raise device error ``code`` at ``t_s``."""
        self.errors.append((t_s, code))
        self.errors.sort()

    def stalled(self, t_s: float) -> bool:
        return any(a <= t_s < b for a, b in self.stalls)

    def due_errors(self, t_s: float) -> list[int]:
        due = [code for t, code in self.errors if t <= t_s]
        self.errors = [(t, c) for t, c in self.errors if t > t_s]
        return due

    def apply(self, data: bytes, t_s: float) -> tuple[bytes, float]:
        """``(bytes actually sent, time they are sent)`` for ``data`` ready at ``t_s``."""
        if self.stalled(t_s):
            return b"", t_s
        if not (self.drop_prob or self.corrupt_prob):
            return data, t_s + self.delay_s
        b = np.frombuffer(data, dtype=np.uint8).copy()
        flip = self._rng.random(b.size) < self.corrupt_prob
        b[flip] ^= (1 << self._rng.integers(0, 8, size=int(flip.sum()))).astype(np.uint8)
        keep = self._rng.random(b.size) >= self.drop_prob
        return b[keep].tobytes(), t_s + self.delay_s
