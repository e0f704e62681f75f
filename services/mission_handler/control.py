"""Control of the vehicle, kept or taken back: lost when the frontseat falls back to its idle
circle (or the follower loses its paths), taken back with a fresh hold from where the vehicle
is, and asked for while wanted, once the follower flies the hold, with back-off while the
frontseat does not give it."""

from __future__ import annotations

from typing import Any

from schemas.frontseat import FrontseatCommand, FrontseatStatus, Mode
from schemas.planning import PathProgress
from services.mission_handler.actions import Now, Outbox, SendCommand
from services.mission_handler.follower_watch import MISSED, FollowerWatch
from services.mission_handler.path_ahead import PathAhead
from services.mission_handler.tour import Tour

# A request not answered by control is repeated after this (mission s), doubled each time up
# to the most.
CONTROL_RETRY_MISSION_S = 5.0
CONTROL_RETRY_MAX_MISSION_S = 60.0


class Control:
    def __init__(self, ahead: PathAhead, follower: FollowerWatch, tour: Tour, out: Outbox,
                 log: Any) -> None:
        self.ahead = ahead
        self.follower = follower
        self.tour = tour
        self.out = out
        self.log = log
        self.lost = False  # the vehicle is not ours to steer: take it back
        self.lost_at_s: float | None = None  # mission time of the latest loss
        self.lost_why = ""
        self.wanted: str | None = None  # why control is to be asked back (None: it is not)
        self._asked_t_s: float | None = None  # the last request
        self._retry_s = CONTROL_RETRY_MISSION_S  # the wait before the next

    def lose(self, t_s: float, why: str) -> None:
        self.lost = True
        self.lost_at_s = t_s
        self.lost_why = why

    def follower_heard(self, pr: PathProgress, now: Now, watching: bool) -> None:
        """The follower's progress: lost when it no longer flies what it was sent."""
        ahead = self.ahead
        why = self.follower.lost_paths(pr, now.wall_s, ahead.sent_ids(), ahead.sent_t_s,
                                       ahead.sent_wall_s, watching)
        if why is not None:
            # Still taking control back after a miss: the reason for that stands.
            self.lose(pr.t_s, (self.wanted or why) if why == MISSED else why)

    def take_back(self, why: str, need_s: float, now: Now) -> None:
        """Steer again from where the vehicle is: what was planned and not flown is planned
        again, a hold `need_s` long replaces the follower's paths, and control is asked
        for."""
        assert now.nav is not None
        self.tour.replan_unflown(self.follower.done)
        self.ahead.restart_from(now.nav, need_s, now)
        self.lost = False
        self.wanted = why
        self._asked_t_s = None
        self._retry_s = CONTROL_RETRY_MISSION_S
        self.ask(now)

    def ask(self, now: Now) -> None:
        """Ask the frontseat for control if a request is due now."""
        ready = self.follower.ready(now.t_s, self.ahead.sent_ids())
        cmd = self.request(now.t_s, now.frontseat, ready)
        if cmd is not None:
            self.out.put(SendCommand(cmd))

    def request(self, t_s: float, frontseat: FrontseatStatus | None,
                follower_ready: bool) -> FrontseatCommand | None:
        """The request for control due now, if any: while control is wanted and the follower
        is heard on a path sent since; again after a back-off while it does not come."""
        why = self.wanted
        if why is None:
            return None
        fs = frontseat
        # The frontseat says the event before its status: only a status newer than the loss
        # can say that control is already back.
        if fs is not None and (fs.mode in (Mode.SURFACE, Mode.ENDED) or (
                fs.mode is Mode.BACKSEAT and (self.lost_at_s is None or fs.t_s > self.lost_at_s))):
            self.wanted = None
            return None
        if not follower_ready:
            return None
        last = self._asked_t_s
        if last is not None:
            if t_s - last < self._retry_s:
                return None
            self._retry_s = min(2.0 * self._retry_s, CONTROL_RETRY_MAX_MISSION_S)
        self._asked_t_s = t_s
        self.log.info("control_requested", reason=why, again=last is not None)
        return FrontseatCommand(t_s=t_s, kind="request_control", reason=why)
