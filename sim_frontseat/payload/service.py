"""The simulated payload as a service, for a frontseat that has no multibeam of ours (DUNE):
it hears the vehicle's navigation and sends the pings our seabed and targets would give.

Our own simulated frontseat runs the same payload inside its step instead, so that its pings
keep lockstep with its physics at any speed.
"""

from __future__ import annotations

from typing import Any

from runtime.service import Service
from runtime.tasks import run_with_daemons
from schemas.frontseat import Mode
from schemas.mission import MissionSetup
from schemas.nav import NavState
from schemas.topic import Policy
from schemas.topics import FRONTSEAT_STATUS, MULTIBEAM, NAV
from sim_frontseat.payload.payload import Payload
from sim_frontseat.protocol.params import ScenarioParams

SONAR_SILENT = (Mode.SURFACE, Mode.ENDED)
NAV_BACKLOG = 1024  # fixes: almost a minute of DUNE's 20 Hz


class PayloadSimulator(Service):
    name = "payload"
    Params = ScenarioParams
    reads = (NAV, FRONTSEAT_STATUS)
    writes = (MULTIBEAM,)

    @classmethod
    def mission_params(cls, setup: MissionSetup) -> dict[str, Any]:
        return {"scenario_file": setup.scenario_file}

    async def run(self) -> None:
        payload = Payload(self.params.scenario)
        pings = self.ctx.publisher(MULTIBEAM)
        status = self.ctx.latest(FRONTSEAT_STATUS)
        # Every fix, not the newest: a sonar keeps its schedule however late a busy host
        # delivers them (one ping a period, at the first fix of the period).
        navs = self.ctx.subscribe(NAV, policy=Policy.LOSSLESS, capacity=NAV_BACKLOG)

        def on_nav(nav: NavState) -> None:
            st = status.value
            if st is None:
                return  # the frontseat has not said what it is doing yet: the sonar waits
            if payload.due(nav.t_s, nav.depth_m, running=st.mode not in SONAR_SILENT):
                pings.put(payload.sound(nav.t_s, nav.north_m, nav.east_m, nav.depth_m,
                                        nav.heading_rad))
                self.ctx.detail = f"{payload.pings} pings"

        self.ctx.ready()
        await run_with_daemons(navs.feed(on_nav))
