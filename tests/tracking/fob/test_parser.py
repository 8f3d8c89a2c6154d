import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from tracking.fob.parser import StreamParser, naive_parse
from tracking.fob.records import PHASING_BIT, Format, Layout, encode_record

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
    got, addr = feed_all(StreamParser(GROUP), garbage, sorted(rng.choice(len(garbage), 30, replace=False).tolist()))
    naive = naive_parse(garbage, GROUP)
    assert_array_equal(got, np.array([w for w, _ in naive]))
    assert_array_equal(addr, [a for _, a in naive])


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=400), st.lists(st.integers(0, 400), max_size=8))
def test_any_byte_stream_never_crashes_and_emits_only_framed_records(data, cuts):
    p = StreamParser(GROUP)
    cuts = sorted({c for c in cuts if c < len(data)})
    out = []
    for a, b in zip([0] + cuts, cuts + [len(data)]):
        batch = p.feed(data[a:b])
        assert batch.words.shape[1:] == (7,)
        out += list(batch.address)
    # every emitted record must be a phasing byte followed by 14 bytes without one in the input
    framed = naive_parse(data, GROUP)
    assert out == [a for _, a in framed]
    assert p.records == len(framed)


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 8), st.sampled_from(["flip", "drop", "insert"]))
def test_after_corruption_resyncs_within_one_record(seed, k, kind):
    rng = np.random.default_rng(seed)
    data, words, _ = clean_stream(rng, 10)
    pos = k * 15 + int(rng.integers(0, 15))  # somewhere in record k
    b = bytearray(data)
    if kind == "flip":
        b[pos] ^= 1 << int(rng.integers(0, 8))
    elif kind == "drop":
        del b[pos]
    else:
        b.insert(pos, int(rng.integers(0, 256)))
    got, _ = feed_all(StreamParser(GROUP), bytes(b), [])
    # records before k and from k+2 on are always intact (k+1 may absorb an inserted byte)
    rows = {tuple(r) for r in got}
    for i in list(range(k)) + list(range(k + 2, 10)):
        assert tuple(words[i]) in rows
    assert len(got) <= 10
