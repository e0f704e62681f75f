"""Control of the vehicle (control.py), on its own: lost, taken back with a fresh hold, and
asked for with back-off while wanted and the follower flies what it was sent."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.frontseat import FrontseatStatus, Mode
from schemas.mission import MissionCheckpoint, SubareaState
from schemas.planning import PathProgress
from services.mission_handler.actions import Ids, Now, Outbox, SendCommand, SendPath
from services.mission_handler.control import Control
from services.mission_handler.follower_watch import LOST, MISSED, FollowerWatch
from services.mission_handler.path_ahead import PathAhead
from services.mission_handler.tour import Tour
from tests.unit.services.mission_handler.test_mission_core import SPEC, Quiet, nav

WHY = "the frontseat took control"


class Parts:
    def __init__(self) -> None:
        log = Quiet()
        self.state = MissionCheckpoint()
        self.out = Outbox(self.state)
        self.follower = FollowerWatch(log)
        self.ahead = PathAhead(SPEC, self.follower, Ids(self.state), self.out, log)
        self.tour = Tour(self.state, SPEC, log)
        self.control = Control(self.ahead, self.follower, self.tour, self.out, log)

    def hear(self, t: float, path_id: str | None, wall: float = 0.0, epoch: str = "",
             watching: bool = True, done: list[str] | None = None) -> None:
        pr = PathProgress(t_s=t, path_id=path_id, along_m=0.0, length_m=50.0,
                          cross_track_m=0.0, queued=0, done=done or [], epoch=epoch)
        self.follower.on_progress(pr)
        self.control.follower_heard(pr, Now(t_s=t, wall_s=wall), watching)

    def hold_id(self) -> str:
        return self.ahead.sent[-1].path_id


def status(t: float, mode: Mode) -> FrontseatStatus:
    return FrontseatStatus(t_s=t, mode=mode, mode_since_s=0.0, mission_timeout_s=7200.0)


def at(t: float, mode: Mode | None = Mode.LOITER, wall: float = 0.0, **nav_kw) -> Now:
    return Now(t_s=t, nav=nav(t=t, **nav_kw), wall_s=wall,
               frontseat=None if mode is None else status(t, mode))


def commands(out: Outbox) -> list:
    return [a.message for a in out.take() if isinstance(a, SendCommand)]


def sub(label: str, status: str = "pending", path_ids: list[str] | None = None) -> SubareaState:
    kind = label.partition(":")[0]
    return SubareaState(label=label, kind=kind, ref_id=int(label.rpartition(":")[2]),
                        lines=[((0.0, 0.0, 20.0), (50.0, 0.0, 20.0))], status=status,
                        path_ids=path_ids or [])


# -- when a request is due -----------------------------------------------------------------


def test_nothing_is_asked_while_control_is_not_wanted():
    p = Parts()
    assert p.control.request(10.0, status(10.0, Mode.LOITER), follower_ready=True) is None


def test_no_request_without_a_ready_follower():
    p = Parts()
    p.control.wanted = WHY
    assert p.control.request(10.0, status(10.0, Mode.LOITER), follower_ready=False) is None
    assert p.control.wanted == WHY  # still wanted: asked once the follower is there
    cmd = p.control.request(10.5, status(10.5, Mode.LOITER), follower_ready=True)
    assert cmd is not None and cmd.kind == "request_control" and cmd.reason == WHY
    assert cmd.t_s == 10.5


@given(mode=st.sampled_from([Mode.SURFACE, Mode.ENDED]), ready=st.booleans())
@settings(max_examples=10)
def test_none_at_the_surface_or_after_the_end_and_control_is_no_longer_wanted(mode, ready):
    p = Parts()
    p.control.lose(10.0, WHY)
    p.control.wanted = WHY
    assert p.control.request(11.0, status(11.0, mode), follower_ready=ready) is None
    assert p.control.wanted is None
    # and not later either, whatever the frontseat then says
    assert p.control.request(20.0, status(20.0, Mode.LOITER), follower_ready=True) is None


@settings(max_examples=40)
@given(lost_at=st.floats(0.0, 1000.0), status_after=st.floats(-50.0, 50.0))
def test_backseat_mode_ends_the_wish_only_when_the_status_is_newer_than_the_loss(
        lost_at, status_after):
    """The frontseat says its event before its status: a BACKSEAT status of the loss's own
    moment (or before) is stale, and control is asked for still."""
    p = Parts()
    p.control.lose(lost_at, WHY)
    p.control.wanted = WHY
    t = max(lost_at + status_after, 0.0)
    cmd = p.control.request(lost_at + 60.0, status(t, Mode.BACKSEAT), follower_ready=True)
    if t > lost_at:
        assert cmd is None and p.control.wanted is None
    else:
        assert cmd is not None and p.control.wanted == WHY


def test_backseat_mode_with_no_loss_known_ends_the_wish():
    p = Parts()
    p.control.wanted = "restarted"  # a resumed handler: no loss heard
    assert p.control.request(0.0, status(0.0, Mode.BACKSEAT), follower_ready=True) is None
    assert p.control.wanted is None


def test_without_a_frontseat_status_control_is_asked_for():
    p = Parts()
    p.control.wanted = WHY
    assert p.control.request(5.0, None, follower_ready=True) is not None


@settings(max_examples=40)
@given(gaps=st.lists(st.floats(0.0, 70.0), min_size=1, max_size=40),
       t0=st.floats(0.0, 1e4))
def test_requests_come_at_intervals_doubling_from_five_to_sixty_seconds(gaps, t0):
    """Asked at any times: the first ask is granted, each further request waits at least the
    current interval (5, 10, 20, 40, then 60 s), and no ask that waited that long is
    refused."""
    p = Parts()
    p.control.lose(t0 - 1.0, WHY)
    p.control.wanted = WHY
    times = list(itertools.accumulate([t0, *gaps]))
    granted = [p.control.request(t, status(t, Mode.LOITER), follower_ready=True) is not None
               for t in times]
    assert granted[0]
    interval, last = 5.0, t0
    for t, asked in zip(times[1:], granted[1:], strict=True):
        assert asked == (t - last >= interval)
        if asked:
            last, interval = t, min(2 * interval, 60.0)
    spaced = np.diff([t for t, asked in zip(times, granted, strict=True) if asked])
    assert all(g >= min(5.0 * 2**k, 60.0) for k, g in enumerate(spaced))


# -- losing it -------------------------------------------------------------------------------


def test_lose_keeps_when_and_why():
    p = Parts()
    p.control.lose(12.5, WHY)
    assert p.control.lost and p.control.lost_at_s == 12.5 and p.control.lost_why == WHY


def test_a_follower_that_lost_its_paths_loses_control():
    p = Parts()
    p.ahead.restart_from(nav(), 30.0, at(100.0))
    p.hear(100.5, p.hold_id(), epoch="e1")
    assert not p.control.lost
    p.hear(101.0, None, epoch="e2")
    assert p.control.lost and p.control.lost_why == LOST and p.control.lost_at_s == 101.0


def test_a_follower_that_missed_the_paths_loses_control_for_that_reason():
    p = Parts()
    p.ahead.restart_from(nav(), 30.0, at(100.0, wall=10.0))
    p.hear(106.0, "old/line/1", wall=13.0)
    assert p.control.lost and p.control.lost_why == MISSED


def test_a_miss_during_a_take_back_keeps_the_take_backs_reason():
    p = Parts()
    p.control.take_back(WHY, 30.0, at(100.0, wall=10.0))
    p.hear(106.0, "old/line/1", wall=13.0)  # never got the hold: still on an old path
    assert p.control.lost and p.control.lost_why == WHY


def test_a_restart_during_a_take_back_says_it_was_lost():
    p = Parts()
    p.control.take_back(WHY, 30.0, at(100.0))
    p.hear(100.5, p.hold_id(), epoch="e1")
    p.hear(101.0, None, epoch="e2")
    assert p.control.lost and p.control.lost_why == LOST


def test_a_follower_not_watched_never_loses_control():
    p = Parts()
    p.ahead.restart_from(nav(), 30.0, at(100.0, wall=10.0))
    p.hear(100.5, p.hold_id(), epoch="e1", watching=False)
    p.hear(200.0, "old/line/1", epoch="e2", wall=100.0, watching=False)
    assert not p.control.lost


# -- taking it back --------------------------------------------------------------------------


def test_take_back_replaces_the_paths_with_one_hold_from_the_vehicle_and_replans_the_unflown():
    p = Parts()
    p.ahead.restart_from(nav(), 30.0, at(90.0))
    old = p.hold_id()
    p.state.subareas = [
        sub("inspect:0", "done", ["inspect:0/transit/1", "inspect:0/line/2"]),
        sub("inspect:1", "planned", ["inspect:1/transit/3", "inspect:1/line/4"]),  # flown
        sub("inspect:2", "planned", ["inspect:2/transit/5", "inspect:2/line/6"]),  # not flown
        sub("fill:0", "skipped"),
        sub("fill:1", "pending")]
    p.follower.on_progress(PathProgress(
        t_s=95.0, path_id="inspect:2/transit/5", along_m=3.0, length_m=50.0, cross_track_m=0.0,
        queued=1, done=["inspect:0/transit/1", "inspect:0/line/2", "inspect:1/transit/3",
                        "inspect:1/line/4"]))
    p.out.take()
    p.control.lose(99.0, WHY)
    p.control.take_back(WHY, 40.0, at(100.0, n=33.0, e=44.0, depth=12.0, heading=2.0))
    sent = p.out.take()
    (hold,) = [a.message for a in sent if isinstance(a, SendPath)]
    assert hold.mode == "replace" and hold.kind == "hold"
    assert np.allclose(hold.path.points[0], (33.0, 44.0, 12.0))
    assert [s.path_id for s in p.ahead.sent] == [hold.path.path_id] != [old]
    assert hold.path.length_m >= 40.0 * SPEC.vehicle.speed - 1e-6
    assert [s.status for s in p.state.subareas] == ["done", "planned", "pending", "skipped",
                                                    "pending"]
    assert not p.control.lost and p.control.wanted == WHY
    # the follower is not on the new hold yet: nothing asked
    assert not [a for a in sent if isinstance(a, SendCommand)]


def test_after_a_take_back_control_is_asked_for_once_the_follower_flies_the_hold():
    p = Parts()
    p.control.take_back(WHY, 30.0, at(100.0))
    p.out.take()
    p.hear(100.2, "old/line/1")
    p.control.ask(at(100.2))
    assert commands(p.out) == []  # heard, but on a path from before
    p.hear(100.4, p.hold_id())
    p.control.ask(at(100.4))
    (cmd,) = commands(p.out)
    assert cmd.kind == "request_control" and cmd.reason == WHY
    p.control.ask(at(101.0))
    assert commands(p.out) == []  # the back-off
    # the follower goes quiet: not asked again, however long
    p.control.ask(at(200.0))
    assert commands(p.out) == []


def test_a_take_back_starts_the_back_off_afresh():
    p = Parts()
    p.control.take_back(WHY, 30.0, at(100.0))
    hold = p.hold_id()
    for t in (100.0, 105.0, 115.0, 135.0):  # the interval is 40 s by now
        p.hear(t, hold)
        p.control.ask(at(t))
    assert len(commands(p.out)) == 4
    p.hear(140.0, hold)
    p.control.ask(at(140.0))
    assert commands(p.out) == []
    p.control.take_back("again", 30.0, at(141.0))
    p.hear(141.0, p.hold_id())
    p.control.ask(at(141.0))
    p.hear(146.0, p.hold_id())
    p.control.ask(at(146.0))
    assert [c.reason for c in commands(p.out)] == ["again", "again"]  # 5 s apart again
