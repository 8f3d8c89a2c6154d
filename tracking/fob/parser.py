"""Incremental parser for a stream of Flock of Birds records.

Bytes arrive in any chunking; :meth:`StreamParser.feed` returns the complete records
found so far. A record is accepted only if its first byte has the phasing bit and the
next ``n_bytes - 1`` bytes do not. Anything else is discarded up to the next phasing
byte and counted as one resync. Because a real phasing byte always starts the next
record, a stray phasing bit inside a record can never frame a false record, so after
corruption the parser is back in step within one record.

The hot path is vectorised: phasing bytes are located with numpy and all complete
records in a chunk are decoded in one go.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tracking.fob.records import PHASING_BIT, Layout, decode_words


@dataclass
class RecordBatch:
    """Records decoded from one chunk.

    words : (M, n_words) signed 16-bit values.
    address : (M,) group-mode address bytes, or None outside group mode.
    button : (M,) button bytes, or None without BUTTON MODE.
    metal : (M,) metal bytes, or None without METAL.
    """

    words: np.ndarray
    address: np.ndarray | None
    button: np.ndarray | None
    metal: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.words)


class StreamParser:
    """Bytes in, :class:`RecordBatch` out; never raises on garbage.

    Attributes
    ----------
    resyncs : number of times bytes had to be discarded to regain framing.
    discarded_bytes : total bytes thrown away.
    records : total records emitted.
    """

    def __init__(self, layout: Layout):
        self.layout = layout
        self._buf = bytearray()
        self.resyncs = 0
        self.discarded_bytes = 0
        self.records = 0

    def reset(self, layout: Layout | None = None) -> None:
        """Drop buffered bytes (after a re-initialisation); counters are kept."""
        if layout is not None:
            self.layout = layout
        self._buf.clear()

    @property
    def pending(self) -> int:
        """Bytes buffered waiting for the rest of a record."""
        return len(self._buf)

    def feed(self, data: bytes) -> RecordBatch:
        self._buf += data
        n_rec = self.layout.n_bytes
        buf = self._buf
        if len(buf) == n_rec and buf[0] & PHASING_BIT and not any(b & PHASING_BIT for b in buf[1:]):
            # exactly one clean record (POINT, or a stream read record by record): skip the scan
            rec = np.frombuffer(bytes(buf), dtype=np.uint8)[None]
            buf.clear()
            self.records += 1
            return self._split(rec)
        arr = np.frombuffer(bytes(self._buf), dtype=np.uint8)
        n = arr.size
        starts = np.flatnonzero(arr & PHASING_BIT)
        if starts.size == 0:
            self._discard(n, n)
            return self._empty()
        following = np.append(starts[1:], n + n_rec)
        complete = (following - starts >= n_rec) & (starts + n_rec <= n)
        # The last phasing byte may still be filling up; keep it for the next chunk.
        tail_open = starts[-1] + n_rec > n
        good = starts[complete]
        # Runs of discarded bytes: before the first start and every start that is not
        # a complete record (or the gap after a complete record up to the next start).
        ends = np.where(complete, starts + n_rec, starts)
        gaps = np.append(starts[0], np.append(starts[1:], starts[-1] if tail_open else n) - ends)
        # gap j+1 continues gap j when start j was not a record: one resync per run
        lost = gaps > 0
        continues = np.append(False, lost[:-1] & ~complete)
        self.resyncs += int(np.count_nonzero(lost & ~continues))
        self.discarded_bytes += int(gaps.sum())
        keep_from = int(starts[-1]) if tail_open else n
        del self._buf[:keep_from]
        if good.size == 0:
            return self._empty()
        rec = arr[good[:, None] + np.arange(n_rec)]
        self.records += len(rec)
        return self._split(rec)

    def _discard(self, count: int, upto: int) -> None:
        if count:
            self.resyncs += 1
            self.discarded_bytes += count
        del self._buf[:upto]

    def _split(self, rec: np.ndarray) -> RecordBatch:
        nb = 2 * self.layout.format.n_words
        words = decode_words(rec[:, :nb])
        button = rec[:, nb] if self.layout.button else None
        metal = rec[:, nb + int(self.layout.button)] if self.layout.metal else None
        address = rec[:, -1] if self.layout.group else None
        return RecordBatch(words, address, button, metal)

    def _empty(self) -> RecordBatch:
        nw = self.layout.format.n_words
        empty = np.zeros(0, dtype=np.uint8)
        lay = self.layout
        return RecordBatch(np.zeros((0, nw), dtype=np.int32), empty if lay.group else None,
                           empty if lay.button else None, empty if lay.metal else None)


def naive_parse(data: bytes, layout: Layout) -> list[tuple[list[int], int | None]]:
    """Byte-by-byte reference decoder (benchmark baseline and test oracle).

    Returns ``[(words, address), ...]`` with the same framing rules as :class:`StreamParser`.
    """
    out = []
    record: list[int] | None = None
    n_rec = layout.n_bytes
    nb = 2 * layout.format.n_words
    for byte in data:
        if byte & PHASING_BIT:
            record = [byte]
        elif record is not None:
            record.append(byte)
        if record is not None and len(record) == n_rec:
            words = []
            for i in range(0, nb, 2):
                w = ((record[i + 1] & 0x7F) << 9) | ((record[i] & 0x7F) << 2)
                words.append(w - 0x10000 if w >= 0x8000 else w)
            out.append((words, record[-1] if layout.group else None))
            record = None
    return out
