"""What the frontseat does with what the backseat said between two steps."""

from __future__ import annotations

from dataclasses import dataclass, field

from structlog.testing import capture_logs

from schemas.frontseat import FrontseatCommand
from schemas.nav import Setpoint
from sim_frontseat.inputs import BackseatInputs


@dataclass
class FakeProtocol:
    calls: list[tuple] = field(default_factory=list)

    def request_control(self, t: float, reason: str = "") -> None:
        self.calls.append(("request_control", t, reason))

    def mission_done(self, t: float, reason: str = "") -> bool:
        self.calls.append(("mission_done", t, reason))
        return True


@dataclass
class FakeFrontseat:
    protocol: FakeProtocol = field(default_factory=FakeProtocol)


@dataclass
class FakeSim:
    t: float = 12.5
    outcome: str = "accepted"
    frontseat: FakeFrontseat = field(default_factory=FakeFrontseat)

    def setpoint(self, sp: Setpoint) -> str:
        self.frontseat.protocol.calls.append(("setpoint", self.t, sp.heading_rad))
        return self.outcome


def sp(heading: float, depth: float = 10.0) -> Setpoint:
    return Setpoint(t_s=1.0, heading_rad=heading, depth_m=depth, surge_mps=1.5)


def command(kind: str, reason: str = "") -> FrontseatCommand:
    return FrontseatCommand(t_s=1.0, kind=kind, reason=reason)


def test_every_command_in_order_then_only_the_newest_setpoint():
    inputs, sim = BackseatInputs(), FakeSim()
    inputs.on_setpoint(sp(0.1))
    inputs.on_command(command("request_control", "lost it"))
    inputs.on_setpoint(sp(0.2))
    inputs.on_command(command("mission_done", "all done"))
    inputs.apply(sim)
    assert sim.frontseat.protocol.calls == [("request_control", 12.5, "lost it"),
                                   ("mission_done", 12.5, "all done"),
                                   ("setpoint", 12.5, 0.2)]


def test_each_input_is_applied_once():
    inputs, sim = BackseatInputs(), FakeSim()
    inputs.on_setpoint(sp(0.3))
    inputs.on_command(command("request_control"))
    inputs.apply(sim)
    sim.frontseat.protocol.calls.clear()
    inputs.apply(sim)  # a silent backseat: nothing to re-apply, so its timeout can run
    assert sim.frontseat.protocol.calls == []


def test_a_clamped_setpoint_is_logged_at_debug():
    inputs, sim = BackseatInputs(), FakeSim(outcome="clamped")
    inputs.on_setpoint(sp(0.0, depth=500.0))
    with capture_logs() as logs:
        inputs.apply(sim)
    assert logs == [{"event": "setpoint_clamped", "log_level": "debug", "depth_m": 500.0,
                     "surge_mps": 1.5}]
    sim.outcome = "accepted"
    inputs.on_setpoint(sp(0.0))
    with capture_logs() as logs:
        inputs.apply(sim)
    assert logs == []
