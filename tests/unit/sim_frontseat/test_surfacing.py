"""Where the vehicle comes up (design 4.4): it climbs in a circle begun where SURFACE began, so
it surfaces within the loiter circle's diameter of there, in still water and in a current.
Pure simulation runs, the sonar off (nothing here needs its rays)."""

from __future__ import annotations

import math

from hypothesis import example, given
from hypothesis import strategies as st

from schemas.frontseat import Mode
from schemas.nav import Setpoint
from schemas.scenario import Scenario
from sim_frontseat.simulation import Simulation
from tests.helpers.budget import examples


def surfacing_scenario(*, depth: float, timeout: float, loiter: float, current=(0.0, 0.0),
                       tide: float = 0.0, navigation: dict | None = None) -> Scenario:
    return Scenario.model_validate({
        "start": [-20.0, 0.0],
        "seabed": {"depth": 80.0, "roughness": 0.0},
        "survey": {"area": [[0, 0], [0, 100], [300, 100], [300, 0]], "depth": depth,
                   "lane_spacing": 50.0, "sonar_off": [[0.0, 1e6]]},
        "vehicle": {"min_turn_radius": 15.0, "max_depth": 100.0},
        "frontseat": {"mission_timeout": timeout, "loiter_radius": loiter},
        "ocean": {"current": list(current),
                  "tide": {"amplitude": tide, "period": 600.0, "heading": 45.0}},
        "navigation": navigation or {},
    })


def surface(sim: Simulation, before_surface=None) -> tuple[tuple[float, float],
                                                            tuple[float, float]]:
    """Fly to the end; (where SURFACE began, where the vehicle came up), in truth."""
    began = None
    while sim.mode is not Mode.ENDED:
        assert sim.t < 5000.0, "never surfaced"
        if before_surface is not None and began is None:
            before_surface(sim)
        before = sim.vehicle.state
        sim.step()
        if began is None and sim.mode in (Mode.SURFACE, Mode.ENDED):
            # SURFACE began in the step just taken: where the truth was at its start.
            began = (before.north_m, before.east_m)
    s = sim.vehicle.state
    assert s.depth_m < 0.2
    return began, (s.north_m, s.east_m)


@examples(24)
@given(depth=st.floats(8.0, 60.0), timeout=st.floats(60.0, 500.0), loiter=st.floats(20.0, 40.0),
       speed=st.floats(0.0, 0.5), direction=st.floats(0.0, 2 * math.pi),
       tide=st.floats(0.0, 0.1))
@example(depth=60.0, timeout=200.0, loiter=25.0, speed=0.0, direction=0.0, tide=0.0)
@example(depth=60.0, timeout=200.0, loiter=25.0, speed=0.5, direction=1.0, tide=0.1)
def test_the_mission_timer_surfaces_it_within_the_loiter_diameter(depth, timeout, loiter,
                                                                  speed, direction, tide):
    current = (speed * math.cos(direction), speed * math.sin(direction))
    sc = surfacing_scenario(depth=depth, timeout=timeout, loiter=loiter, current=current,
                            tide=tide)
    began, came_up = surface(Simulation(sc))
    assert math.dist(began, came_up) <= 2 * loiter


def test_a_long_climb_in_a_current_comes_up_where_a_straight_one_would_not():
    """Eighty seconds of climb in 0.4 m/s: a vehicle carried by the water would be 30 m
    downstream besides its own run; circling against it, it is near where it began."""
    sc = surfacing_scenario(depth=40.0, timeout=150.0, loiter=25.0, current=(0.0, 0.4))
    sim = Simulation(sc)
    began, came_up = surface(sim)
    assert math.dist(began, came_up) <= 50.0
    assert sim.t > 150.0 + 40.0 / sc.vehicle.max_vertical_speed * 0.9  # it did climb long


@examples(12)
@given(speed=st.floats(0.0, 0.4), direction=st.floats(0.0, 2 * math.pi),
       turn=st.sampled_from([-1.0, 1.0]), bias=st.floats(-3.0, 3.0))
def test_mission_done_mid_turn_surfaces_within_the_loiter_diameter(speed, direction, turn,
                                                                   bias):
    """The backseat ends its mission while it swings hard either way, with navigation errors:
    the climb still ends within the loiter circle's diameter of where it began."""
    current = (speed * math.cos(direction), speed * math.sin(direction))
    sc = surfacing_scenario(depth=30.0, timeout=3000.0, loiter=25.0, current=current,
                            navigation={"heading_bias": bias, "velocity_scale_error": 0.01,
                                        "random_walk": 0.02})
    sim = Simulation(sc)
    while sim.mode is not Mode.HANDOVER:
        sim.step()
    turning_s = None

    def steer(sim: Simulation) -> None:
        nonlocal turning_s
        est = sim.estimate.state
        sim.setpoint(Setpoint(t_s=sim.t, heading_rad=(est.heading_rad + turn) % (2 * math.pi),
                              depth_m=30.0, surge_mps=1.5))
        turning_s = turning_s if turning_s is not None else sim.t
        if sim.t - turning_s > 20.0:  # a good while into the turn
            sim.frontseat.protocol.mission_done(sim.t, "done")

    began, came_up = surface(sim, before_surface=steer)
    assert math.dist(began, came_up) <= 2 * 25.0
