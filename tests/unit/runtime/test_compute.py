"""Saying a service computes: the states sent, and the clock owner's view of them."""

from __future__ import annotations

import pytest

from runtime.compute import LEASE_WALL_S, ComputeTracker, ComputeWatch
from schemas.compute import ComputeState


def test_each_computation_is_said_at_its_start_and_end():
    sent: list[ComputeState] = []
    track = ComputeTracker("planner", sent.append)
    with track("plan"):
        assert sent[-1].jobs == 1 and sent[-1].what == "plan"
        with track("plan"):
            assert sent[-1].jobs == 2
        assert sent[-1].jobs == 1
    assert [s.jobs for s in sent] == [1, 2, 1, 0]
    assert track.jobs == 0


def test_a_computation_that_fails_still_ends():
    sent: list[ComputeState] = []
    track = ComputeTracker("detector", sent.append)
    with pytest.raises(RuntimeError), track("detect"):
        raise RuntimeError("boom")
    assert sent[-1].jobs == 0


def state(service: str, jobs: int) -> ComputeState:
    return ComputeState(service=service, jobs=jobs, lease_s=LEASE_WALL_S)


def test_the_watch_sees_who_computes_until_they_stop_or_their_lease_runs_out():
    watch = ComputeWatch()
    watch.on_state(state("planner", 1), wall_s=10.0)
    watch.on_state(state("detector", 1), wall_s=10.5)
    assert watch.active(11.0) == ["detector", "planner"]
    watch.on_state(state("detector", 0), wall_s=11.0)
    assert watch.active(11.0) == ["planner"]
    # The planner went silent (died mid-plan): its lease runs out, time runs on.
    assert watch.active(10.0 + LEASE_WALL_S + 0.01) == []


def test_a_renewal_extends_the_lease():
    watch = ComputeWatch()
    watch.on_state(state("planner", 1), wall_s=0.0)
    watch.on_state(state("planner", 1), wall_s=LEASE_WALL_S - 0.1)
    assert watch.active(LEASE_WALL_S + 0.5) == ["planner"]


def test_work_held_by_state_is_said_only_when_it_changes():
    sent: list[ComputeState] = []
    track = ComputeTracker("mission", sent.append)
    track.hold("mission", False)
    assert sent == []
    track.hold("mission", True)
    track.hold("mission", True)
    assert [s.jobs for s in sent] == [1]
    track.hold("mission", False)
    assert [s.jobs for s in sent] == [1, 0]
