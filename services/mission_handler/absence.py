"""A service that a query found not there (being restarted, say): asked again with back-off,
for as long as the handler is willing to wait for it."""

from __future__ import annotations

from dataclasses import dataclass

# A query that finds no planner (or detector) is asked again after this, doubled each time:
ABSENT_RETRY_MISSION_S = 0.5
ABSENT_RETRY_MAX_MISSION_S = 8.0


@dataclass
class Absent:
    """Since when the service has been missing, and when to ask again (mission s)."""

    since_t_s: float
    retry_t_s: float
    wait_s: float = ABSENT_RETRY_MISSION_S

    def again(self, t_s: float) -> float:
        """Ask again later; the wait until then (mission s)."""
        wait = self.wait_s
        self.retry_t_s = t_s + wait
        self.wait_s = min(2.0 * wait, ABSENT_RETRY_MAX_MISSION_S)
        return wait

    def waiting(self, t_s: float) -> bool:
        """Still in the back-off: not yet time to ask again."""
        return t_s < self.retry_t_s


def still_absent(absent: Absent | None, t_s: float,
                 limit_s: float) -> tuple[Absent, float, float | None]:
    """A query found nobody at mission time `t_s`: the absence (since the first), how long it
    has lasted, and the wait before asking again; None once it has lasted `limit_s`."""
    absent = absent or Absent(since_t_s=t_s, retry_t_s=t_s)
    waited = t_s - absent.since_t_s
    if waited >= limit_s:
        return absent, waited, None
    return absent, waited, absent.again(t_s)
