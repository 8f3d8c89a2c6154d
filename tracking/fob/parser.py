"""Incremental parser for a stream of Flock of Birds records.

Bytes arrive in any chunking; :meth:`StreamParser.feed` returns the complete records
found so far. The framing rule is exact: a record is a phasing byte followed by exactly
``n_bytes - 1`` bytes without the phasing bit, *and then the next phasing byte* (a run
between two phasing bytes that is shorter or longer than one record is discarded whole
and counted as one resync). Checking the run length on both sides matters: a byte lost
or inserted inside a record (garbage on the line, a duplicated fragment) changes the run
length, so the damaged record is dropped instead of emitted shifted by a byte.

The record at the end of the data has no next phasing byte yet. Two policies:

* ``tail="accept"`` (default): the end of a chunk counts as the end of the record. Right
  for a reply whose length is known (POINT) and for whole-stream decoding; if more
  non-phasing bytes follow in the next chunk the record was over-long and
  :attr:`StreamParser.overruns` counts it (it may have been mis-framed).
* ``tail="hold"``: the record waits for the next phasing byte, or for :meth:`flush`,
  which the caller invokes once the line has gone idle (the driver's streaming mode).
  Fed in any chunking and flushed at the end, it emits exactly what
  :func:`naive_parse` emits for the whole stream.

What framing cannot see (there is no checksum in the protocol): a payload bit flipped in
place, a random garbage burst that happens to look like a record, and a splice whose
net byte count is a whole number of records (e.g. exactly ``n_bytes`` bytes lost across
a record boundary). ``tests/tracking/fob/test_parser_fuzz.py`` measures all three.

A read of a few clean records back to back (a stream in sync, read one record group at a
time: the live case) is checked and decoded in plain Python, where numpy's per-call cost would
be most of the work; anything else goes through the vectorised path: phasing bytes located
with numpy and all complete records in a chunk decoded in one go. Both give the same batches.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arreg.tracking.fob.records import PHASING_BIT, Layout, decode_words, decode_words_one

TAIL_POLICIES = ("accept", "hold")
MAX_ALIGNED_RECORDS = 8  # up to this many clean records in a buffer are checked and decoded in plain Python


@dataclass
class RecordBatch:
    """Records decoded from one chunk.

    words : (M, n_words) signed 16-bit values.
    address : (M,) group-mode address bytes, or None outside group mode.
    button : (M,) button bytes, or None without BUTTON MODE.
    metal : (M,) metal bytes, or None without METAL.
    offset : (M,) stream offset (bytes fed since the parser was made) of each record's
        phasing byte.
    after_discard : (M,) bool, the bytes right before the record were discarded. Such a
        record may be damaged: garbage inserted inside a record can end in a phasing byte
        that frames the record's genuine tail (see :mod:`arreg.tracking.fob.driver`).
    """

    words: np.ndarray
    address: np.ndarray | None
    button: np.ndarray | None
    metal: np.ndarray | None = None
    offset: np.ndarray | None = None
    after_discard: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.words)


class StreamParser:
    """Bytes in, :class:`RecordBatch` out; never raises on garbage.

    Attributes
    ----------
    resyncs : number of maximal runs of discarded bytes (each one loss of framing).
    discarded_bytes : total bytes thrown away.
    records : total records emitted.
    overruns : records emitted at a chunk end (``tail="accept"``) or by :meth:`flush`
        that turned out to be followed by more non-phasing bytes.
    """

    def __init__(self, layout: Layout, tail: str = "accept"):
        if tail not in TAIL_POLICIES:
            raise ValueError(f"tail must be one of {TAIL_POLICIES}, got {tail!r}")
        self.layout = layout
        self.tail = tail
        self._buf = bytearray()
        self._offset = 0  # stream offset of _buf[0]
        self._discarding = False  # the last bytes seen were being discarded (run still open)
        self._tail_emitted = False  # a record was emitted right before _buf[0] without a next phasing byte
        self.resyncs = 0
        self.discarded_bytes = 0
        self.records = 0
        self.overruns = 0

    def reset(self, layout: Layout | None = None) -> None:
        """Drop buffered bytes (after a re-initialisation); counters are kept."""
        if layout is not None:
            self.layout = layout
        self._offset += len(self._buf)
        self._buf.clear()
        self._discarding = self._tail_emitted = False

    @property
    def pending(self) -> int:
        """Bytes buffered waiting for the rest of a record (or, when holding, its confirmation)."""
        return len(self._buf)

    @property
    def holding(self) -> bool:
        """Whether the buffer is exactly one complete record waiting for confirmation."""
        n = self.layout.n_bytes
        return len(self._buf) == n and self._is_record(self._buf)

    def _is_record(self, rec) -> bool:
        return bool(rec[0] & PHASING_BIT) and not any(b & PHASING_BIT for b in rec[1:])

    def flush(self) -> RecordBatch:
        """Emit a held complete record: the caller saw the line go idle after it."""
        if not self.holding:
            return self._empty()
        return self._take_whole_buffer()

    def _take_whole_buffer(self) -> RecordBatch:
        batch = self._split_records(self._buf, 1, self._offset, self._discarding)
        self._offset += len(self._buf)
        self._buf.clear()
        self._tail_emitted = True
        self._discarding = False
        self.records += 1
        return batch

    def _aligned_records(self) -> int:
        """k when the buffer is exactly k >= 1 clean records back to back, else 0: the
        stream in sync, a read of one record group (checked byte by byte: numpy's calls
        cost more than a few dozen bytes)."""
        buf, n = self._buf, self.layout.n_bytes
        k, rest = divmod(len(buf), n)
        if not k or rest or k > MAX_ALIGNED_RECORDS:
            return 0
        for i, b in enumerate(buf):
            if bool(b & PHASING_BIT) != (i % n == 0):
                return 0
        return k

    def feed(self, data: bytes) -> RecordBatch:
        if not data:
            return self._empty()
        self._buf += data
        n_rec = self.layout.n_bytes
        if self.tail == "accept" and len(self._buf) == n_rec and self._is_record(self._buf):
            # exactly one clean record (POINT, or a stream read record by record): skip the scan
            return self._take_whole_buffer()
        if self.tail == "hold" and (k := self._aligned_records()):
            # a stream in sync read a record group at a time: all but the last record are
            # confirmed by the next one's phasing byte, the last is held; what the scan below
            # gives for these bytes, without it
            self._tail_emitted = False
            if k == 1:
                return self._empty()
            confirmed = (k - 1) * n_rec
            batch = self._split_records(self._buf[:confirmed], k - 1, self._offset, self._discarding)
            self._discarding = False
            self.records += k - 1
            self._consume(confirmed)
            return batch
        arr = np.frombuffer(bytes(self._buf), dtype=np.uint8)
        n = arr.size
        starts = np.flatnonzero(arr >= PHASING_BIT)
        if starts.size == 0:
            self._overrun_check(n)
            if not self._discarding:
                self.resyncs += 1
            self.discarded_bytes += n
            self._consume(n)
            self._discarding = True
            return self._empty()
        prefix = int(starts[0])
        self._overrun_check(prefix)
        run = np.empty_like(starts)
        run[:-1] = starts[1:] - starts[:-1]
        last_run = n - int(starts[-1])
        run[-1] = last_run
        good = run == n_rec
        held = last_run < n_rec or (last_run == n_rec and self.tail == "hold")
        bad = ~good
        if held:
            good[-1] = bad[-1] = False
        # flags: discarded segments in stream order (the prefix, then each start), one resync
        # per maximal run of them; a held last start is neither
        flags = bad[:-1] if held else bad
        if prefix:
            flags = np.concatenate(([True], flags))
        if flags.size:
            self.resyncs += int(flags[0] and not self._discarding) + int(np.count_nonzero(flags[1:] & ~flags[:-1]))
        self.discarded_bytes += prefix + int(run[bad].sum())
        after = np.concatenate(([bool(prefix) or self._discarding], bad[:-1]))  # per start
        if held:
            keep_from = int(starts[-1])
            # the held start is scanned again next time: remember what came before it
            self._discarding, self._tail_emitted = bool(after[-1]), False
        else:
            keep_from = n
            self._discarding = bool(bad[-1])
            self._tail_emitted = bool(good[-1])
        first = starts[good]
        offsets = self._offset + first
        self._consume(keep_from)
        if first.size == 0:
            return self._empty()
        rec = arr[first[:, None] + np.arange(n_rec)]
        self.records += len(rec)
        return self._split(rec, offsets, after[good])

    def _overrun_check(self, prefix: int) -> None:
        """Non-phasing bytes right after a record emitted without a next phasing byte."""
        if prefix and self._tail_emitted:
            self.overruns += 1
        self._tail_emitted = False

    def _consume(self, upto: int) -> None:
        del self._buf[:upto]
        self._offset += upto

    def _split(self, rec: np.ndarray, offset: np.ndarray, after: np.ndarray) -> RecordBatch:
        nb = 2 * self.layout.format.n_words
        words = decode_words(rec[:, :nb])
        button = rec[:, nb] if self.layout.button else None
        metal = rec[:, nb + int(self.layout.button)] if self.layout.metal else None
        address = rec[:, -1] if self.layout.group else None
        return RecordBatch(words, address, button, metal, offset, after)

    def _split_records(self, data: bytearray, k: int, offset: int, after_first: bool) -> RecordBatch:
        """:meth:`_split` of ``k`` clean records at the start of ``data`` (stream offset
        ``offset``), decoded in plain Python: the serving path reads one group at a time."""
        lay, n = self.layout, self.layout.n_bytes
        nw, nb = lay.format.n_words, 2 * lay.format.n_words
        starts = range(0, k * n, n)
        words = np.array([decode_words_one(data[s:s + nb], nw) for s in starts], dtype=np.int32)
        button = np.array([data[s + nb] for s in starts], dtype=np.uint8) if lay.button else None
        metal = np.array([data[s + nb + int(lay.button)] for s in starts], dtype=np.uint8) if lay.metal else None
        address = np.array([data[s + n - 1] for s in starts], dtype=np.uint8) if lay.group else None
        offsets = np.array([offset + s for s in starts], dtype=np.int64)
        after = np.zeros(k, dtype=bool)
        after[0] = after_first
        return RecordBatch(words, address, button, metal, offsets, after)

    def _empty(self) -> RecordBatch:
        nw = self.layout.format.n_words
        empty = np.zeros(0, dtype=np.uint8)
        lay = self.layout
        return RecordBatch(np.zeros((0, nw), dtype=np.int32), empty if lay.group else None,
                           empty if lay.button else None, empty if lay.metal else None,
                           np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool))


def naive_parse(data: bytes, layout: Layout) -> list[tuple[list[int], int | None]]:
    """Byte-by-byte reference decoder (benchmark baseline and test oracle).

    Returns ``[(words, address), ...]`` with the framing rules of :class:`StreamParser`
    for the whole of ``data`` at once (the end of the data ends the last record).
    """
    out = []
    record: list[int] | None = None
    n_rec = layout.n_bytes
    nb = 2 * layout.format.n_words

    def emit(rec: list[int]) -> None:
        words = []
        for i in range(0, nb, 2):
            w = ((rec[i + 1] & 0x7F) << 9) | ((rec[i] & 0x7F) << 2)
            words.append(w - 0x10000 if w >= 0x8000 else w)
        out.append((words, rec[-1] if layout.group else None))

    for byte in data:
        if byte & PHASING_BIT:
            if record is not None and len(record) == n_rec:
                emit(record)  # confirmed: the next phasing byte follows exactly
            record = [byte]
        elif record is not None:
            record.append(byte)
            if len(record) > n_rec:
                record = None  # over-long run: discard up to the next phasing byte
    if record is not None and len(record) == n_rec:
        emit(record)
    return out
