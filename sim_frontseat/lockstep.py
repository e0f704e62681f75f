"""Lockstep with the backseat's control loop: the simulated frontseat steps only while the
backseat keeps up, so a host too busy to run it never costs the vehicle its control.

While the backseat has control (or is being handed it), each step waits until a setpoint has
answered navigation no older than `window_s` of mission time, for at most `grace_s` of wall
time. A backseat that misses the grace has lapsed: time goes on without waiting for it, at
real time (the service's pace), until it answers again or loses control. So a dead or stopped
backseat still loses control to the setpoint timeout, as in the water, and a starved one has
the timeout's real seconds to come back, not a fiftieth of them. Pure: the service waits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from schemas.frontseat import BACKSEAT_STEERS, Mode
from schemas.nav import Setpoint


@dataclass
class Lockstep:
    window_s: float = 0.0  # mission: how far the answers may trail the navigation
    grace_s: float = 0.5  # wall: how long a step waits for them
    answered_s: float = -math.inf  # the newest navigation time a setpoint answered
    lapsed: bool = False
    waits: int = 0
    wait_s: float = 0.0
    lapses: int = 0

    def on_setpoint(self, sp: Setpoint) -> None:
        if sp.nav_t_s is not None and sp.nav_t_s > self.answered_s:
            self.answered_s = sp.nav_t_s

    def kept_up(self, nav_t_s: float) -> bool:
        """The backseat has answered navigation recent enough for a step after `nav_t_s`."""
        return self.answered_s >= nav_t_s - self.window_s - 1e-9

    def must_wait(self, mode: Mode, nav_t_s: float) -> bool:
        """Whether the next step waits: the backseat is due to answer and has not, and has
        not lapsed. An answer that catches up ends a lapse."""
        if self.lapsed and (self.kept_up(nav_t_s) or mode not in BACKSEAT_STEERS):
            self.lapsed = False  # back in step, or control lost: nothing to wait for
        return mode in BACKSEAT_STEERS and not self.lapsed and not self.kept_up(nav_t_s)

    def waited(self, wall_s: float, answered: bool) -> None:
        """One wait is over, after `wall_s`: answered in time, or lapsed."""
        self.waits += 1
        self.wait_s += wall_s
        if not answered:
            self.lapsed = True
            self.lapses += 1
