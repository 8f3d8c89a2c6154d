"""Fault injection for the emulator's output: drop, corrupt, insert or delay bytes, stall, errors.

Faults act on what the device sends, as a bad cable or a busy device would: dropped and
corrupted bytes (one random bit flipped, which may forge or erase a phasing bit), bursts
of garbage (random bytes inserted at random places, at a Poisson rate or at given
times), extra latency, windows in which nothing is sent (a stall), and error codes
raised at given times (read back with EXAMINE 10 and flagged in the status word). A
port that disappears and returns is a fault of the link, not of the device: see
:meth:`arreg.tracking.fob.pty_link.PtyLink.vanish`.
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
    garbage_rate_hz: float = 0.0  # random garbage bursts per second of device time
    garbage_len: tuple[int, int] = (1, 32)  # burst length range in bytes (inclusive)
    bursts: list[tuple[float, int]] = field(default_factory=list)  # scheduled (t_s, n_bytes)
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("drop_prob", "corrupt_prob"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.garbage_rate_hz < 0 or not 1 <= self.garbage_len[0] <= self.garbage_len[1]:
            raise ValueError(f"garbage needs a rate >= 0 and lengths 1 <= lo <= hi, got "
                             f"{self.garbage_rate_hz} and {self.garbage_len}")
        self._rng = np.random.default_rng(self.seed)
        self._garbage_t: float | None = None  # device time up to which garbage was drawn
        self.garbage_bytes = 0  # bytes of garbage inserted so far
        self.garbage_bursts = 0

    def stall(self, start_s: float, duration_s: float) -> None:
        """Send nothing from ``start_s`` for ``duration_s`` seconds (device clock)."""
        self.stalls.append((start_s, start_s + duration_s))

    def error(self, t_s: float, code: int) -> None:
        """Raise device error ``code`` at ``t_s``."""
        self.errors.append((t_s, code))
        self.errors.sort()

    def garbage(self, t_s: float, n_bytes: int) -> None:
        """Insert ``n_bytes`` random bytes into the first output sent at or after ``t_s``."""
        self.bursts.append((t_s, n_bytes))
        self.bursts.sort()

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
        junk = self._due_garbage(t_s)
        if not (self.drop_prob or self.corrupt_prob or junk):
            return data, t_s + self.delay_s
        b = np.frombuffer(data, dtype=np.uint8).copy()
        flip = self._rng.random(b.size) < self.corrupt_prob
        b[flip] ^= (1 << self._rng.integers(0, 8, size=int(flip.sum()))).astype(np.uint8)
        b = b[self._rng.random(b.size) >= self.drop_prob]
        for n in junk:  # line noise: lands anywhere, even inside a record
            at = int(self._rng.integers(0, b.size + 1))
            b = np.insert(b, at, self._rng.integers(0, 256, size=n, dtype=np.uint8))
            self.garbage_bytes += n
            self.garbage_bursts += 1
        return b.tobytes(), t_s + self.delay_s

    def _due_garbage(self, t_s: float) -> list[int]:
        """Lengths of the garbage bursts due by ``t_s``: scheduled ones, then Poisson arrivals."""
        due = [n for t, n in self.bursts if t <= t_s]
        self.bursts = [(t, n) for t, n in self.bursts if t > t_s]
        if self.garbage_rate_hz and self._garbage_t is not None and t_s > self._garbage_t:
            k = int(self._rng.poisson(self.garbage_rate_hz * (t_s - self._garbage_t)))
            lo, hi = self.garbage_len
            due += self._rng.integers(lo, hi + 1, size=k).tolist()
        self._garbage_t = t_s if self._garbage_t is None else max(self._garbage_t, t_s)
        return due
