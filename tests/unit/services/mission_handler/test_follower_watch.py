"""The follower watched through its progress (follower_watch.py), on its own: what it has
finished, whether it lost or missed the paths sent, and whether it is ready for control."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.planning import PathProgress
from services.mission_handler.follower_watch import LOST, MISSED, FollowerWatch
from tests.unit.services.mission_handler.test_mission_core import Quiet

SENT = ["inspect:0/transit/1", "inspect:0/line/2"]


def progress(t: float, path_id: str | None = None, along: float = 0.0, queued: int = 0,
             done: list[str] | None = None, epoch: str = "") -> PathProgress:
    return PathProgress(t_s=t, path_id=path_id, along_m=along, length_m=100.0,
                        cross_track_m=0.0, queued=queued, done=done or [], epoch=epoch)


def watch() -> FollowerWatch:
    return FollowerWatch(Quiet())


def lost(f: FollowerWatch, pr: PathProgress, wall: float = 0.0, sent=SENT,
         sent_t: float | None = 100.0, sent_wall: float = 0.0,
         watching: bool = True) -> str | None:
    return f.lost_paths(pr, wall, list(sent), sent_t, sent_wall, watching)


# -- its word ------------------------------------------------------------------------------


def test_progress_gives_only_the_paths_finished_since_the_last():
    f = watch()
    assert f.on_progress(progress(1.0, "a", 3.0, done=["x"])) == {"x"}
    assert (f.path_id, f.along_m, f.heard_t_s) == ("a", 3.0, 1.0)
    assert f.on_progress(progress(2.0, "b", done=["x", "a"])) == {"a"}
    assert f.on_progress(progress(3.0, "b", done=["x", "a"])) == set()
    # a follower that forgets (restarted) does not un-finish what it finished
    assert f.on_progress(progress(4.0, None, done=[])) == set()
    assert f.done == {"x", "a"} and f.path_id is None


# -- a restarted follower: its epoch -------------------------------------------------------


def test_a_new_epoch_with_unfinished_paths_sent_is_a_loss():
    f = watch()
    assert lost(f, progress(101.0, SENT[0], epoch="e1")) is None  # the first heard: no loss
    assert lost(f, progress(101.1, None, epoch="e2")) == LOST
    assert f.epoch == "e2"
    assert lost(f, progress(101.2, None, epoch="e2")) is None  # known now


@settings(max_examples=30)
@given(times=st.lists(st.floats(100.0, 10_000.0), min_size=1, max_size=20),
       on_path=st.lists(st.booleans(), min_size=20, max_size=20))
def test_the_same_epoch_is_never_a_loss(times, on_path):
    """Idle or not, however long after the send: a follower that says the same epoch still
    has what it was sent."""
    f = watch()
    for t, on in zip(sorted(times), on_path, strict=False):
        assert lost(f, progress(t, SENT[1] if on else None, epoch="same")) is None


def test_a_new_epoch_with_every_path_sent_finished_is_no_loss():
    f = watch()
    f.on_progress(progress(101.0, None, done=SENT, epoch="e1"))
    lost(f, progress(101.0, None, done=SENT, epoch="e1"))
    assert lost(f, progress(102.0, None, epoch="e2")) is None
    assert f.epoch == "e2"


def test_not_watching_never_reports_a_loss_but_follows_the_epoch():
    f = watch()
    assert lost(f, progress(101.0, None, epoch="e1"), watching=False) is None
    assert lost(f, progress(102.0, None, epoch="e2"), watching=False) is None
    assert f.epoch == "e2"
    # watching again: e2 is the one it knows, and only a newer one is a restart
    assert lost(f, progress(103.0, None, epoch="e2")) is None
    assert lost(f, progress(104.0, None, epoch="e3")) == LOST


@settings(max_examples=30)
@given(t=st.floats(100.0, 1000.0), wall=st.floats(0.0, 100.0), epoch=st.sampled_from(["", "e"]),
       path_id=st.sampled_from([None, "old/line/1", SENT[0]]), queued=st.integers(0, 3))
def test_not_watching_never_reports_a_loss(t, wall, epoch, path_id, queued):
    f = watch()
    f.epoch = "before"
    assert lost(f, progress(t, path_id, queued=queued, epoch=epoch), wall=wall,
                watching=False) is None
    if epoch:
        assert f.epoch == epoch


# -- a follower that says no epoch: idle long after a send --------------------------------


@settings(max_examples=30)
@given(idle_s=st.floats(0.0, 30.0), sent_t=st.floats(0.0, 5000.0))
def test_a_follower_with_no_epoch_idle_after_a_send_is_lost_only_after_five_seconds(idle_s,
                                                                                     sent_t):
    f = watch()
    t = sent_t + idle_s
    why = lost(f, progress(t, None), sent_t=sent_t)
    assert why == (LOST if t >= sent_t + 5.0 else None)


def test_an_idle_follower_is_not_lost_while_it_has_a_path_or_a_queue_or_nothing_was_sent():
    late = 200.0  # long after the send at 100
    assert lost(watch(), progress(late, SENT[1])) is None
    assert lost(watch(), progress(late, None, queued=1)) is None
    assert lost(watch(), progress(late, None), sent_t=None) is None
    assert lost(watch(), progress(late, None), sent=[]) is None  # nothing sent to lose


def test_an_idle_follower_that_finished_everything_is_not_lost():
    f = watch()
    f.on_progress(progress(150.0, None, done=SENT))
    assert lost(f, progress(200.0, None, done=SENT)) is None
    f2 = watch()
    f2.on_progress(progress(150.0, None, done=SENT[:1]))
    assert lost(f2, progress(200.0, None, done=SENT[:1])) == LOST  # the line is not flown


# -- a follower still on a path replaced: it missed the replacement ----------------------


@settings(max_examples=30)
@given(after_s=st.floats(0.0, 20.0), wall_after_s=st.floats(0.0, 6.0),
       sent_wall=st.floats(0.0, 1e4))
def test_the_missed_check_needs_five_mission_seconds_and_two_wall_seconds(after_s,
                                                                         wall_after_s,
                                                                         sent_wall):
    f = watch()
    t, wall = 100.0 + after_s, sent_wall + wall_after_s
    why = lost(f, progress(t, "old/line/7", 3.0, queued=2), wall=wall, sent_wall=sent_wall)
    assert why == (MISSED if t >= 105.0 and wall >= sent_wall + 2.0 else None)


def test_a_follower_on_a_path_sent_never_missed_it():
    f = watch()
    assert lost(f, progress(500.0, SENT[0]), wall=500.0) is None


def test_missed_is_not_said_while_not_watching_or_before_anything_was_sent():
    assert lost(watch(), progress(500.0, "old/line/7"), wall=500.0, watching=False) is None
    assert lost(watch(), progress(500.0, "old/line/7"), wall=500.0, sent_t=None) is None


# -- ready for control ---------------------------------------------------------------------


@settings(max_examples=30)
@given(heard_t=st.floats(0.0, 1e4), later_s=st.floats(0.0, 10.0))
def test_ready_only_within_three_seconds_of_its_last_word_and_on_a_path_sent(heard_t,
                                                                             later_s):
    f = watch()
    f.on_progress(progress(heard_t, SENT[1]))
    t = heard_t + later_s
    assert f.ready(t, SENT) == (t - heard_t <= 3.0)
    assert not f.ready(t, ["something/else/9"])


def test_never_heard_or_idle_is_not_ready():
    f = watch()
    assert not f.ready(0.0, SENT)
    f.on_progress(progress(10.0, None))
    assert not f.ready(10.0, SENT)
