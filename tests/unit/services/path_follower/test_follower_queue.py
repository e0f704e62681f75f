"""The follower's path queue: replace and append, advancing, the done list, idle spells."""

from __future__ import annotations

import numpy as np
import pytest
from structlog.testing import capture_logs

from schemas.nav import NavState
from schemas.planning import FollowPath, Route
from services.path_follower.los import LosParams
from services.path_follower.queue import PathQueue


def cmd(path_id: str, mode: str = "append", points=None, label: str = "") -> FollowPath:
    pts = np.array(points if points is not None else [[0, 0, 5], [0, 100, 5]], float)
    return FollowPath(t_s=0.0, path=Route(path_id=path_id, points=pts, speed_mps=1.5),
                      mode=mode, label=label)


@pytest.fixture
def queue() -> PathQueue:
    return PathQueue(LosParams())


def events(logs: list[dict]) -> list[str]:
    return [r["event"] for r in logs]


def test_appended_paths_are_flown_in_order(queue):
    with capture_logs() as logs:
        queue.receive(cmd("a", label="inspect:0"))
        queue.receive(cmd("b"))
    assert events(logs) == ["path_received", "path_received"]
    assert logs[0] == {"event": "path_received", "log_level": "info", "path_id": "a",
                       "mode": "append", "label": "inspect:0", "length_m": 100.0, "queued": 1}
    assert logs[1]["queued"] == 2
    assert queue.current().path_id == "a"
    assert list(c.path.path_id for c in queue.waiting) == ["b"]
    with capture_logs() as logs:
        queue.finish()
    assert logs == [{"event": "path_done", "log_level": "info", "path_id": "a",
                     "label": "inspect:0"}]
    assert queue.active.path_id == "b"  # the next one at once, not a step later
    queue.finish()
    assert queue.current() is None
    assert queue.done == ["a", "b"]


def test_replace_drops_the_current_path_and_the_queue(queue):
    for name in ("a", "b", "c"):
        queue.receive(cmd(name))
    queue.current()
    with capture_logs() as logs:
        queue.receive(cmd("new", mode="replace"))
    assert logs[0] == {"event": "path_replaced", "log_level": "info", "old": "a", "new": "new",
                       "dropped": 2}
    assert logs[1]["queued"] == 1
    assert queue.current().path_id == "new"
    assert queue.done == []  # dropped, not done


def test_replace_with_nothing_active_clears_the_queue_quietly(queue):
    queue.receive(cmd("a"))
    with capture_logs() as logs:
        queue.receive(cmd("b", mode="replace"))
    assert events(logs) == ["path_received"]
    assert queue.current().path_id == "b"


def test_a_degenerate_path_is_refused_and_counted_done(queue):
    queue.receive(cmd("dot", points=[[0, 0, 5], [0, 0, 6]]))  # no length in the plane
    queue.receive(cmd("b"))
    with capture_logs() as logs:
        assert queue.current().path_id == "b"
    assert logs[0]["event"] == "path_refused" and logs[0]["path_id"] == "dot"
    assert logs[0]["log_level"] == "warning"
    assert queue.done == ["dot"]


def test_idle_is_said_once_per_spell_and_only_after_a_path(queue):
    with capture_logs() as logs:
        queue.idle()  # nothing flown yet: nothing to say
    assert logs == []
    queue.receive(cmd("a"))
    queue.current()
    queue.flying()
    queue.finish()
    with capture_logs() as logs:
        queue.idle()
        queue.idle()
    assert logs == [{"event": "follower_idle", "log_level": "info", "paths_done": 1}]
    queue.receive(cmd("b"))
    queue.current()
    with capture_logs() as logs:
        queue.idle()  # a path to fly, but no fresh navigation: not idle
    assert logs == []
    queue.flying()
    queue.finish()
    with capture_logs() as logs:
        queue.idle()
    assert events(logs) == ["follower_idle"]


def test_progress_describes_the_active_path(queue):
    idle = queue.progress(3.0, cross_track_m=2.0)
    assert idle.path_id is None and idle.along_m == 0.0 and idle.cross_track_m == 0.0
    queue.receive(cmd("a"))
    queue.receive(cmd("b"))
    active = queue.current()
    active.los.update(1.0, 0.0, 30.0)
    p = queue.progress(4.0, cross_track_m=-0.5)
    assert (p.t_s, p.path_id, p.queued, p.done) == (4.0, "a", 1, [])
    assert p.along_m == pytest.approx(30.0, abs=0.5)
    assert p.length_m == pytest.approx(100.0) and p.cross_track_m == -0.5


def test_progress_lists_only_the_newest_done_paths(queue):
    for i in range(60):
        queue.receive(cmd(f"p{i}"))
        queue.current()
        queue.finish()
    done = queue.progress(0.0, 0.0).done
    assert len(done) == 50 and done[-1] == "p59" and done[0] == "p10"


def fix(t: float, n: float = 0.0, e: float = 0.0) -> NavState:
    return NavState(t_s=t, north_m=n, east_m=e, depth_m=5.0, heading_rad=0.0, surge_mps=1.5,
                    depth_rate_mps=0.0)


def test_a_step_on_fresh_navigation_steers_along_the_path(queue):
    queue.receive(cmd("a", points=[[0, 0, 5], [0, 100, 5]]))  # due east
    step = queue.step(10.0, fix(9.9, n=3.0, e=10.0), "follower")
    sp = step.setpoint
    assert sp is not None and sp.source == "follower" and sp.t_s == 10.0
    assert sp.depth_m == pytest.approx(5.0) and sp.surge_mps == 1.5
    # north of an eastward line: it steers back south of east
    assert 0.5 * np.pi < sp.heading_rad < np.pi
    assert step.progress is not None and step.progress.path_id == "a"


def test_stale_navigation_or_nothing_to_fly_sends_no_setpoint(queue):
    assert queue.step(10.0, fix(9.0), "f").setpoint is None  # nothing to fly
    queue.receive(cmd("a"))
    assert queue.step(10.0, None, "f").setpoint is None
    assert queue.step(20.0, fix(17.5), "f").setpoint is None  # 2.5 s old
    assert queue.step(20.0, fix(18.5), "f").setpoint is not None


def test_progress_comes_once_a_mission_second_and_at_once_when_a_path_is_done(queue):
    queue.receive(cmd("a", points=[[0, 0, 5], [0, 20, 5]]))
    queue.receive(cmd("b", points=[[0, 20, 5], [0, 200, 5]]))
    said = [t for t in np.arange(0.0, 3.0, 0.2)
            if queue.step(float(t), fix(float(t), e=1.0), "f").progress is not None]
    assert np.allclose(said, [0.0, 1.0, 2.0])
    done = queue.step(2.9, fix(2.9, e=19.0), "f")  # at the end of "a", before 3.0: at once
    assert done.progress is not None and done.progress.done == ["a"]
    assert done.progress.path_id == "b"
