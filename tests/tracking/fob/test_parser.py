import numpy as np
import pytest
from numpy.testing import assert_array_equal

from arreg.tracking.fob.parser import StreamParser, naive_parse
from arreg.tracking.fob.records import PHASING_BIT, Format, Layout, encode_record

GROUP = Layout(Format.POSITION_QUATERNION, group=True)


def clean_stream(rng, n, layout=GROUP):
    words = (rng.integers(-8192, 8192, size=(n, layout.format.n_words)) * 4)
    addresses = rng.integers(2, 6, size=n)
    data = b"".join(encode_record(w, layout, address=int(a)) for w, a in zip(words, addresses))
    return data, words, addresses


def feed_all(parser, data, cuts):
    words, addresses = [], []
    for a, b in zip([0] + cuts, cuts + [len(data)]):
        batch = parser.feed(data[a:b])
        words += list(batch.words)
        if batch.address is not None:
            addresses += list(batch.address)
    return np.array(words).reshape(-1, parser.layout.format.n_words), np.array(addresses)


def test_any_chunking_gives_the_same_records(rng):
    data, words, addresses = clean_stream(rng, 50)
    for cuts in ([], sorted(rng.choice(len(data), 40, replace=False).tolist()), list(range(1, len(data)))):
        p = StreamParser(GROUP)
        got_w, got_a = feed_all(p, data, cuts)
        assert_array_equal(got_w, words)
        assert_array_equal(got_a, addresses)
        assert p.resyncs == 0 and p.discarded_bytes == 0 and p.pending == 0


def test_standalone_layout_has_no_address():
    layout = Layout(Format.POSITION_ANGLES)
    data = encode_record(np.arange(6) * 4, layout)
    batch = StreamParser(layout).feed(data)
    assert batch.address is None and list(batch.words[0]) == [0, 4, 8, 12, 16, 20]


def test_phasing_error_discards_to_next_record_and_counts_one_resync(rng):
    data, words, _ = clean_stream(rng, 6)
    broken = bytearray(data)
    broken[15 * 2 + 5] |= PHASING_BIT  # a stray phasing bit inside record 2
    p = StreamParser(GROUP)
    got, _ = feed_all(p, bytes(broken), [])
    assert_array_equal(got, np.delete(words, 2, axis=0))
    assert p.resyncs == 1 and p.discarded_bytes == 15


def test_matches_the_naive_decoder_on_garbage(rng):
    data, _, _ = clean_stream(rng, 200)
    b = np.frombuffer(data, np.uint8).copy()
    flips = rng.random(b.size) < 0.01
    b[flips] ^= 0x80
    garbage = b.tobytes()
    p = StreamParser(GROUP, tail="hold")  # chunking-invariant: random cuts, then the line goes idle
    got, addr = feed_all(p, garbage, sorted(rng.choice(len(garbage), 30, replace=False).tolist()))
    last = p.flush()
    got, addr = np.concatenate([got, last.words]), np.concatenate([addr, last.address])
    naive = naive_parse(garbage, GROUP)
    assert_array_equal(got, np.array([w for w, _ in naive]))
    assert_array_equal(addr, [a for _, a in naive])


def test_an_inserted_byte_inside_a_record_drops_it_instead_of_shifting_it(rng):
    """Regression found by the parser fuzz campaign: a run longer than one record used to be
    emitted, shifted by a byte."""
    data, words, _ = clean_stream(rng, 4)
    broken = bytearray(data)
    broken.insert(15 + 4, broken[15 + 3])  # record 1 gets a duplicated byte
    for tail in ("accept", "hold"):
        p = StreamParser(GROUP, tail=tail)
        got, _ = feed_all(p, bytes(broken), [])
        got = np.concatenate([got, p.flush().words]) if tail == "hold" else got
        assert_array_equal(got, np.delete(words, 1, axis=0))
        assert p.resyncs == 1 and p.discarded_bytes == 16


def test_hold_mode_waits_for_the_next_phasing_byte_or_flush(rng):
    data, words, _ = clean_stream(rng, 2)
    p = StreamParser(GROUP, tail="hold")
    assert len(p.feed(data[:15])) == 0 and p.holding
    assert_array_equal(p.feed(data[15:16]).words, words[:1])  # record 0 confirmed by record 1's phasing byte
    assert len(p.flush()) == 0 and not p.holding  # record 1 is incomplete: nothing to flush
    batch = p.feed(data[16:])
    assert len(batch) == 0 and p.holding
    batch = p.flush()
    assert_array_equal(batch.words, words[1:])
    assert list(batch.offset) == [15] and p.pending == 0


def test_accept_mode_counts_an_overrun_after_a_record_that_ended_a_chunk(rng):
    data, words, _ = clean_stream(rng, 2)
    p = StreamParser(GROUP)
    assert_array_equal(p.feed(data[:15]).words, words[:1])  # the chunk end ends the record
    assert len(p.feed(b"\x01\x02")) == 0  # ...but more record bytes follow: it may have been mis-framed
    assert p.overruns == 1 and p.resyncs == 1
    assert_array_equal(p.feed(data[15:]).words, words[1:])
    with pytest.raises(ValueError, match="tail must be one of"):
        StreamParser(GROUP, tail="wait")
