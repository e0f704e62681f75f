"""The detector's spool: what is written is read back whole, and a file cut anywhere (a
process killed mid-write) gives back exactly the records written before the cut."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from services.detector.spool import Spool, read

records = st.lists(st.one_of(
    st.tuples(st.just("P"), st.integers(0, 10**6), st.integers(0, 40)),
    st.tuples(st.just("F"), st.one_of(st.none(), st.integers(0, 10**6)), st.booleans()),
    st.tuples(st.just("R"), st.integers(0, 50), st.lists(st.integers(1, 99), max_size=4)),
), max_size=30)


def write(path: Path, recs, seed: int = 0) -> list:
    rng = np.random.default_rng(seed)
    spool, replay = Spool.open(path)
    assert replay.records == []
    expected = []
    for rec in recs:
        if rec[0] == "P":
            rows = rng.normal(size=(rec[2], 3)).astype(np.float32)
            spool.ping(rec[1], rows)
            expected.append(("P", rec[1], rows))
        elif rec[0] == "F":
            spool.feed(rec[1], rec[2])
            expected.append(("F", {"up_to": rec[1], "report": rec[2]}))
        else:
            spool.report(rec[1], 12.5, "fill", rec[2])
            expected.append(("R", {"seq": rec[1], "t_s": 12.5, "during": "fill",
                                   "new": rec[2]}))
    spool.close()
    return expected


def same(got, expected) -> bool:
    if len(got) != len(expected):
        return False
    for (kind, rec), want in zip(got, expected, strict=True):
        if kind != want[0]:
            return False
        if kind == "P":
            if rec[0] != want[1] or not np.array_equal(rec[1], want[2]):
                return False
        elif rec != want[1]:
            return False
    return True


@settings(max_examples=60, deadline=None)
@given(recs=records, data=st.data())
def test_a_spool_cut_anywhere_reads_back_the_records_before_the_cut(tmp_path_factory, recs,
                                                                    data):
    path = tmp_path_factory.mktemp("spool") / "s.bin"
    expected = write(path, recs)
    whole = read(path)
    assert same(whole.records, expected) and whole.torn_bytes == 0
    assert whole.pings == sum(r[0] == "P" for r in recs)
    raw = path.read_bytes()
    cut = data.draw(st.integers(0, len(raw)))
    path.write_bytes(raw[:cut])
    part = read(path)
    k = len(part.records)
    assert same(part.records, expected[:k])
    # every record that ends before the cut, and no other (the frame: 5 + payload + 4 bytes)
    ends = np.cumsum([9 + (8 + 12 * len(e[2]) if e[0] == "P" else
                           len(json.dumps(e[1]).encode())) for e in expected])
    assert k == int(np.sum(ends <= cut))
    assert part.torn_bytes == cut - (int(ends[k - 1]) if k else 0)
    # Reopened, the torn tail is cut back and new records follow the whole ones.
    spool, replay = Spool.open(path)
    assert same(replay.records, expected[:k])
    spool.feed(None, True)
    spool.close()
    again = read(path)
    assert same(again.records[:k], expected[:k]) and again.records[k] == (
        "F", {"up_to": None, "report": True}) and again.torn_bytes == 0


def test_a_corrupt_record_ends_the_reading_there(tmp_path: Path):
    path = tmp_path / "s.bin"
    expected = write(path, [("P", 1, 5), ("F", None, False), ("P", 2, 5)])
    raw = bytearray(path.read_bytes())
    first = 5 + 8 + 5 * 12 + 4
    raw[first + 6] ^= 0xFF  # a byte inside the second record's payload
    path.write_bytes(bytes(raw))
    got = read(path)
    assert same(got.records, expected[:1])
    assert got.torn_bytes == len(raw) - first
