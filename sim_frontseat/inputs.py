"""What the backseat has said to the frontseat since the last step, applied at the next one.

Every command counts, in the order sent; of the setpoints only the newest is flown, and only
once: a setpoint applied again at every step would keep the setpoint timeout from ever firing
when the backseat falls silent.
"""

from __future__ import annotations

from typing import Any

import structlog

from schemas.frontseat import FrontseatCommand
from schemas.nav import Setpoint
from sim_frontseat.simulation import Simulation


class BackseatInputs:
    def __init__(self, log: Any = None) -> None:
        self.log = log if log is not None else structlog.get_logger()
        self.commands: list[FrontseatCommand] = []
        self.setpoint: Setpoint | None = None

    def on_setpoint(self, sp: Setpoint) -> None:
        self.setpoint = sp  # the newest wins

    def on_command(self, cmd: FrontseatCommand) -> None:
        self.commands.append(cmd)

    def apply(self, sim: Simulation) -> None:
        """Hand everything heard to the simulated frontseat, at its current time."""
        protocol = sim.frontseat.protocol
        commands, self.commands = self.commands, []
        for cmd in commands:
            if cmd.kind == "request_control":
                protocol.request_control(sim.t, cmd.reason)
            else:
                protocol.mission_done(sim.t, cmd.reason)
        if self.setpoint is not None:
            sp, self.setpoint = self.setpoint, None
            if sim.setpoint(sp) == "clamped":
                self.log.debug("setpoint_clamped", depth_m=sp.depth_m, surge_mps=sp.surge_mps)
