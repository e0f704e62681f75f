"""One example of every message type, with nothing left at its default, for round trips."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from schemas.base import Message
from schemas.bathymetry import BathymetryModel
from schemas.clock import ClockTick
from schemas.compute import ComputeState
from schemas.detection import (
    CoverageGap,
    DetectedTarget,
    DetectionReport,
    DetectRequest,
    RelocateRequest,
    Relocation,
)
from schemas.frontseat import (
    FrontseatCommand,
    FrontseatEvent,
    FrontseatStatus,
    Mode,
    SurveyLane,
    SurveyPlan,
)
from schemas.health import Health, TopicCounters
from schemas.log import LogRecord
from schemas.mission import MissionStatus, Phase
from schemas.multibeam import MultibeamPing
from schemas.nav import DriftEstimate, NavState, Setpoint
from schemas.planning import (
    FollowPath,
    Obstacle,
    PathProgress,
    PlanReply,
    PlanRequest,
    Pose,
    Route,
    VehicleLimits,
)
from schemas.query import QueryError
from tests.helpers.messages import Probe

_rng = np.random.default_rng(3)
_POINTS = np.cumsum(_rng.normal(size=(40, 3)), axis=0)
_SOUNDINGS = (_rng.normal(size=(256, 3)) * [50, 50, 2] + [0, 0, 45]).astype("<f4")
_PLANES = _rng.normal(size=(6, 8, 3))
_PATH = Route(path_id="p-7", points=_POINTS, speed_mps=1.5)
_BATHY = BathymetryModel(t_s=12.5, origin_m=(-10.0, 5.0), cell_m=5.0, planes=_PLANES)
_LIMITS = VehicleLimits(speed_mps=1.5, min_turn_radius_m=15, max_vertical_speed_mps=0.3,
                        min_altitude_m=4, max_depth_m=100)

EXAMPLES: dict[type[Message], Callable[[], Message]] = {
    ClockTick: lambda: ClockTick(t_s=101.25, speed=50.0, seq=9, compute_speed=1.0),
    ComputeState: lambda: ComputeState(service="planner", jobs=1, what="plan", lease_s=2.0),
    NavState: lambda: NavState(
        t_s=3.5, north_m=-12.25, east_m=400.5, depth_m=10.1, altitude_m=34.9,
        heading_rad=1.25, surge_mps=1.49, depth_rate_mps=-0.05, yaw_rate_rps=0.01,
        velocity_north_mps=0.5, velocity_east_mps=1.5, position_sigma_m=2.25,
    ),
    Setpoint: lambda: Setpoint(t_s=8.0, heading_rad=3.0, depth_m=12.0, surge_mps=1.5,
                               source="follower"),
    FrontseatStatus: lambda: FrontseatStatus(
        t_s=900.0, mode=Mode.HANDOVER, mode_since_s=899.0, handover_deadline_s=909.0,
        mission_timeout_s=7200.0, setpoints_accepted=3, setpoints_rejected=1,
        setpoints_clamped=2,
    ),
    FrontseatEvent: lambda: FrontseatEvent(
        t_s=899.0, kind="handover", mode=Mode.HANDOVER, previous_mode=Mode.SURVEY,
        reason="survey done", deadline_s=909.0, survey_depth_m=10.0, survey_speed_mps=1.5,
    ),
    SurveyPlan: lambda: SurveyPlan(
        area_m=[(0.0, 0.0), (0.0, 400.0), (300.0, 400.0), (300.0, 0.0)], depth_m=10.0,
        start_m=(-30.0, 0.0), origin_rad=(0.7188, -0.1519),
        lanes=[SurveyLane(lane=0, start_m=(-30.0, 28.5), end_m=(330.0, 28.5)),
               SurveyLane(lane=2, start_m=(330.0, 168.5), end_m=(-30.0, 168.5))]),
    FrontseatCommand: lambda: FrontseatCommand(t_s=950.0, kind="mission_done", reason="all done"),
    MultibeamPing: lambda: MultibeamPing(
        t_s=44.5, seq=89, north_m=10.0, east_m=20.0, depth_m=10.0, heading_rad=0.3,
        beams=256, soundings=_SOUNDINGS,
    ),
    DetectionReport: lambda: DetectionReport(
        t_s=1310.0, seq=2, during="fill", new_ids=[1], soundings=1_234_567, cell_m=5.0,
        targets=[DetectedTarget(id=0, center_m=(120.0, 180.0), size_m=(14.0, 12.0, 3.0),
                                yaw_rad=0.52, top_depth_m=42.0, points=4000, found_t_s=901.0),
                 DetectedTarget(id=1, center_m=(60.0, 215.0), size_m=(20.0, 8.0, 5.0),
                                yaw_rad=1.2, top_depth_m=38.0, points=900, found_t_s=1310.0,
                                found_in="fill")],
        gaps=[CoverageGap(id=0, polygon_m=[(0, 200), (300, 200), (300, 230), (0, 230)],
                          area_m2=9000.0, cells=360)],
        detect_s=0.4,
    ),
    DetectRequest: lambda: DetectRequest(t_s=1309.5, during="fill", label="fill:0"),
    RelocateRequest: lambda: RelocateRequest(
        t_s=2210.0, target_id=3, expected_m=(121.5, 178.25), search_radius_m=18.0,
        size_m=(14.0, 12.0, 3.0), yaw_rad=0.52, since_t_s=2150.0),
    Relocation: lambda: Relocation(t_s=2209.5, target_id=3, seen=True, center_m=(122.75, 177.5),
                                   top_depth_m=41.5, points=812),
    DriftEstimate: lambda: DriftEstimate(t_s=2210.5, shift_m=(1.25, -0.5), sigma_m=0.75,
                                         updates=2),
    BathymetryModel: lambda: _BATHY,
    PlanRequest: lambda: PlanRequest(
        request_id="r-1", start=Pose(north_m=0, east_m=0, depth_m=10, heading_rad=0),
        goal=Pose(north_m=100, east_m=50, depth_m=25, heading_rad=1.5), limits=_LIMITS,
        budget_s=1.0, seed=4, bathymetry=_BATHY,
        obstacles=[Obstacle(center_m=(50, 20), size_m=(14, 12), yaw_rad=0.5, top_depth_m=40,
                            bottom_depth_m=45)],
        area_m=[(0, 0), (0, 400), (300, 400), (300, 0)],
    ),
    PlanReply: lambda: PlanReply(request_id="r-1", path=_PATH, stage="smoothed",
                                 planning_s=0.8, length_m=_PATH.length_m, note="ok"),
    QueryError: lambda: QueryError(reason="no_path", detail="nothing within 1 s"),
    FollowPath: lambda: FollowPath(t_s=905.0, path=_PATH, mode="replace", label="inspect:0",
                                   kind="inspect", ref_id=0, planning_s=0.7),
    PathProgress: lambda: PathProgress(t_s=906.0, path_id="p-7", along_m=12.5, length_m=80.0,
                                       cross_track_m=-0.4, queued=2, done=["p-6"]),
    MissionStatus: lambda: MissionStatus(t_s=907.0, phase=Phase.INSPECTING, subareas_total=4,
                                         subareas_done=1, subareas_skipped=1,
                                         current="inspect:0", detail="on target 0"),
    Health: lambda: Health(
        service="planner", state="running", pid=1234, host="backseat", uptime_s=12.0, t_s=5.0,
        topics=[TopicCounters(key="auv/x/nav", direction="in", messages=10,
                              rejected={"garbage": 2}, dropped=3)],
        detail="2 queries in flight",
    ),
    LogRecord: lambda: LogRecord(service="planner", vehicle="auv1", level="info",
                                 event="plan_done", wall="2026-12-12T10:00:00Z", t_s=9.5,
                                 fields={"length_m": 123.4, "stage": "smoothed", "n": [1, 2]}),
    Probe: lambda: Probe(seq=5, t_s=1.5, wall=2.5, rss_kb=100, note="x", values=[1.0, 2.5]),
}


def example(msg_type: type[Message]) -> Message:
    return EXAMPLES[msg_type]()
