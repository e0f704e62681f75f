"""The path follower, watched through its progress: where it is on which path, what it has
flown, and whether it has lost the paths it was sent (restarted, or cut off from the bus)."""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

from schemas.planning import PathProgress

# Control is asked back only while the follower is heard on a path of ours: its setpoints are
# what take control, so a request without them would only be granted and lost again.
FOLLOWER_FRESH_MISSION_S = 3.0  # its progress is this recent
# A follower idle this long after a path was sent that it never finished has lost its queue:
# it was restarted. The lockstep keeps it within a step of the navigation, so a path it was
# sent has long arrived by then.
FOLLOWER_FORGOT_MISSION_S = 5.0
# A follower still heard on a path that our last replacement took away, this long after it
# (in mission time, and in wall time: a hop on a loaded host), never got the replacement: it
# was cut off from the bus meanwhile (stopped past its session's lease, so its messages were
# lost).
FOLLOWER_MISSED_WALL_S = 2.0

MISSED = "the follower missed the paths sent"
LOST = "the follower lost its paths"


class FollowerWatch:
    def __init__(self, log: Any) -> None:
        self.log = log
        self.path_id: str | None = None  # the path it is on
        self.along_m = 0.0  # how far along it
        self.heard_t_s: float | None = None  # mission time of its last word
        self.done: set[str] = set()  # every path it has finished
        self.epoch: str | None = None  # its own, as last heard: a new one is a restart

    def on_progress(self, pr: PathProgress) -> set[str]:
        """Takes its word; returns the paths it finished since the last."""
        self.path_id, self.along_m, self.heard_t_s = pr.path_id, pr.along_m, pr.t_s
        new = set(pr.done) - self.done
        self.done |= new
        return new

    def lost_paths(self, pr: PathProgress, wall_s: float, sent: list[str],
                   sent_t_s: float | None, sent_wall_s: float, watching: bool) -> str | None:
        """Why the follower no longer flies what it was sent, or None. A restarted follower is
        known by a new epoch in its progress; one that says none, by having nothing to fly
        long after paths were sent that it never finished. One still on a path replaced long
        ago missed the replacement. `watching`: the backseat has the vehicle, so a loss
        matters (the epoch is followed whatever it is)."""
        if (watching and pr.path_id is not None and sent_t_s is not None
                and pr.path_id not in sent
                and pr.t_s >= sent_t_s + FOLLOWER_FORGOT_MISSION_S
                and wall_s >= sent_wall_s + FOLLOWER_MISSED_WALL_S):
            self.log.warning("follower_missed_paths", flying=pr.path_id, sent=sent[:5],
                             t_s=pr.t_s)
            return MISSED
        if pr.epoch:
            before, self.epoch = self.epoch, pr.epoch
            if before is None or before == pr.epoch:
                return None
        elif pr.path_id is not None or pr.queued or sent_t_s is None \
                or pr.t_s < sent_t_s + FOLLOWER_FORGOT_MISSION_S:
            return None
        if not watching:
            return None
        missing = [p for p in sent if p not in self.done]
        if not missing:
            return None
        self.log.warning("follower_lost_paths", paths=missing[:5], t_s=pr.t_s)
        return LOST

    def ready(self, t_s: float, sent: Collection[str]) -> bool:
        """Heard lately, and on (or queued with) one of the paths `sent`."""
        if self.heard_t_s is None or t_s - self.heard_t_s > FOLLOWER_FRESH_MISSION_S:
            return False
        return self.path_id in sent
