"""Which pings the detector keeps, and how it hands them to detection."""

from __future__ import annotations

import numpy as np

from schemas.multibeam import MultibeamPing
from services.detector.soundings import PingBuffer, plausible


def ping(seq: int, soundings, beams: int = 256) -> MultibeamPing:
    return MultibeamPing(t_s=float(seq), seq=seq, north_m=0.0, east_m=0.0, depth_m=5.0,
                         heading_rad=0.0, beams=beams,
                         soundings=np.asarray(soundings, dtype=np.float32).reshape(-1, 3))


def below(n: int, depth: float = 30.0) -> np.ndarray:
    return np.column_stack([np.zeros(n), np.linspace(-20, 20, n), np.full(n, depth)])


def test_plausible_pings_pass_and_impossible_ones_say_why():
    assert plausible(ping(0, below(10)), 150.0) is None
    assert plausible(ping(0, np.zeros((0, 3))), 150.0) is None
    assert "soundings from 4 beams" in plausible(ping(0, below(5), beams=4), 150.0)
    assert "beyond the sonar's 150 m" in plausible(ping(0, [[5000.0, 0.0, 30.0]]), 150.0)


def test_pings_are_taken_in_ping_order_up_to_a_ping_and_the_rest_wait():
    buf = PingBuffer(150.0, 1000)
    for seq, n in ((2, 4), (1, 3), (4, 5), (3, 2)):  # arriving out of order
        assert buf.add(ping(seq, below(n, depth=float(seq)))).kept
    survey = buf.take(up_to_seq=3)
    assert survey.dtype == np.float32
    assert list(survey[:, 2]) == [1.0] * 3 + [2.0] * 4 + [3.0] * 2
    assert (buf.count, buf.pings, buf.last_seq, buf.waiting_soundings) == (14, 4, 4, 5)
    assert list(buf.take()[:, 2]) == [4.0] * 5
    assert buf.take().shape == (0, 3)


def test_an_implausible_ping_is_refused_with_its_reason():
    buf = PingBuffer(150.0, 1000)
    taken = buf.add(ping(1, [[5000.0, 0.0, 30.0]]))
    assert not taken.kept and "beyond" in taken.implausible
    assert buf.refused == 1 and buf.count == 0 and buf.last_seq == 1


def test_beyond_the_limit_pings_are_refused_quietly():
    buf = PingBuffer(150.0, max_soundings=10)
    assert buf.add(ping(1, below(8))).kept
    full = buf.add(ping(2, below(3)))
    assert not full.kept and full.implausible is None
    assert buf.add(ping(3, below(2))).kept  # what still fits is kept
    assert (buf.count, buf.refused) == (10, 1)
