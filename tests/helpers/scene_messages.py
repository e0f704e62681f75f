"""Messages of a small mission, for the scene's tests: one of everything it draws."""

from __future__ import annotations

import math

import numpy as np

from runtime.tools import scene as sc
from schemas.bathymetry import BathymetryModel
from schemas.detection import CoverageGap, DetectedTarget, DetectionReport
from schemas.foxglove import FoxgloveMessage
from schemas.frontseat import FrontseatEvent, FrontseatStatus, Mode, SurveyLane, SurveyPlan
from schemas.log import LogRecord
from schemas.mission import MissionStatus, Phase
from schemas.nav import NavState, Setpoint
from schemas.planning import FollowPath, PathProgress, Route

T0_NS = 1_765_000_000_123_456_789


def nav(t_s: float, n: float, e: float, d: float, heading: float = 0.0) -> NavState:
    return NavState(t_s=t_s, north_m=n, east_m=e, depth_m=d, altitude_m=20.0,
                    heading_rad=heading, surge_mps=1.5, depth_rate_mps=0.05)


def survey(origin: tuple[float, float] | None = (math.radians(41.185), math.radians(-8.706))
           ) -> SurveyPlan:
    return SurveyPlan(area_m=[(0, 0), (0, 100), (80, 100), (80, 0)], depth_m=10.0,
                      start_m=(-30.0, 0.0), origin_rad=origin,
                      lanes=[SurveyLane(lane=0, start_m=(-30, 10), end_m=(110, 10)),
                             SurveyLane(lane=1, start_m=(110, 60), end_m=(-30, 60))])


def report(seq: int, targets: list[DetectedTarget]) -> DetectionReport:
    gap = CoverageGap(id=0, polygon_m=[(10, 10), (10, 30), (20, 30), (20, 10)], area_m2=200.0,
                      cells=8)
    return DetectionReport(t_s=100.0 + seq, seq=seq, soundings=1000, cell_m=5.0,
                           targets=targets, gaps=[gap], detect_s=0.1)


def target(i: int, n: float, e: float, yaw: float = 0.3) -> DetectedTarget:
    return DetectedTarget(id=i, center_m=(n, e), size_m=(8.0, 4.0, 2.0), yaw_rad=yaw,
                          top_depth_m=28.0, points=50)


def every_message_type() -> list[tuple[str, FoxgloveMessage]]:
    """One of everything the scene says, from a small mission's worth of messages."""
    s = sc.Scene()
    rows, cols = 3, 4
    planes = np.zeros((rows, cols, 3))
    planes[..., 0] = 30.0
    msgs = [
        survey(), nav(0.0, -30, 0, 0.5), nav(3.0, -28, 0, 2.0, 0.1),
        BathymetryModel(t_s=5.0, origin_m=(0, 0), cell_m=5.0, planes=planes),
        report(0, [target(0, 40, 50)]),
        FollowPath(t_s=6.0, path=Route(path_id="p", points=np.array([[0, 0, 10], [1, 1, 10]]),
                                       speed_mps=1.5), kind="transit", label="inspect:0"),
        PathProgress(t_s=6.5, path_id="p", along_m=0.5, length_m=1.4, cross_track_m=-0.2,
                     queued=0),
        Setpoint(t_s=6.5, heading_rad=0.8, depth_m=10.0, surge_mps=1.5),
        FrontseatStatus(t_s=6.5, mode=Mode.BACKSEAT, mode_since_s=6.0, mission_timeout_s=7200),
        MissionStatus(t_s=6.5, phase=Phase.INSPECTING, subareas_total=2, subareas_done=0),
        FrontseatEvent(t_s=6.0, kind="control_granted", mode=Mode.BACKSEAT,
                       previous_mode=Mode.HANDOVER),
        LogRecord(service="planner", vehicle="auv1", level="warning", event="plan_slow",
                  wall="2026-12-17T18:00:00Z", t_s=6.1, fields={"planning_s": 1.2}),
    ]
    out = []
    for k, m in enumerate(msgs):
        out += s.feed(m, T0_NS + k)
    return out
