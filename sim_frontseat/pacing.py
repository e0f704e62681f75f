"""When the clock's owner sends a tick, and the pace it says it keeps.

Ticks keep a wall-time rate whatever the speed, so followers stay in step even when the
simulation runs behind; each says the pace really kept over the last second or so (mission
seconds per wall second), which followers run their time at between ticks.
"""

from __future__ import annotations

from collections import deque

from sim_frontseat.protocol.ticks import TICK_PERIOD_WALL_S

PACE_TICKS = 20  # the pace is measured over this many ticks (a second)
PACE_MIN_SPAN_WALL_S = 0.1  # below this the pace is not measured yet
# Until it is, followers are told at most this: they run their time on at the pace between
# ticks, and a time that ran ahead holds still until the owner catches up (at `--speed max`
# the limit itself would send them minutes ahead).
UNMEASURED_PACE_MAX = 100.0


class TickPacer:
    def __init__(self, wall_s: float, t_s: float) -> None:
        self._last_wall_s = wall_s
        self._marks: deque[tuple[float, float]] = deque([(wall_s, t_s)], maxlen=PACE_TICKS)

    def reset(self, wall_s: float, t_s: float) -> None:
        """The clock changed its speed: measure the pace afresh from here."""
        self._marks.clear()
        self._marks.append((wall_s, t_s))

    def due(self, wall_s: float, t_s: float, speed: float) -> tuple[bool, float]:
        """(a tick is due now, the pace to send with it); `speed` is the clock's limit, sent
        (but no more than UNMEASURED_PACE_MAX) before the pace can be measured."""
        if wall_s - self._last_wall_s < TICK_PERIOD_WALL_S:
            return False, None
        w0, t0 = self._marks[0]
        pace = ((t_s - t0) / (wall_s - w0) if wall_s - w0 > PACE_MIN_SPAN_WALL_S
                else min(speed, UNMEASURED_PACE_MAX))
        self._marks.append((wall_s, t_s))
        self._last_wall_s = wall_s
        return True, pace
