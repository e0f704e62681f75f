"""The one table of the vehicle's key expressions, their message types and delivery policies.

Every key lives under `auv/<vehicle>/`. The framework's own topics (clock, health, log,
presence) are declared in `schemas.system` and listed here too; how a topic is declared
(policies, retention) is in `schemas.topic`.
"""

from __future__ import annotations

from schemas.base import Message
from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectionReport, DetectRequest, RelocateRequest, Relocation
from schemas.frontseat import FrontseatCommand, FrontseatEvent, FrontseatStatus, SurveyPlan
from schemas.mission import MissionStatus
from schemas.multibeam import MultibeamPing
from schemas.nav import DriftEstimate, NavState, Setpoint
from schemas.planning import FollowPath, PathProgress, PlanReply, PlanRequest
from schemas.query import QueryError

# The framework's own topics, listed here with the vehicle's so that tools see every key.
from schemas.system import CLOCK, COMPUTE, HEALTH, LOG, PRESENCE  # noqa: F401 - re-exported
from schemas.topic import Policy, QueryTopic, Topic

NAV = Topic(
    "nav", "auv/{vehicle}/nav", "navigation state, 10 Hz mission time",
    NavState, Policy.LATEST, capacity=1, retained=1,
)
# Commands: never dropped, so every invalid one is counted; the frontseat still flies only
# the newest. Never retained: a stale setpoint must not be replayed to a late frontseat.
SETPOINT = Topic(
    "setpoint", "auv/{vehicle}/setpoint", "backseat setpoints; each supersedes the last",
    Setpoint, Policy.LOSSLESS, capacity=256,
)
FRONTSEAT_STATUS = Topic(
    "frontseat_status", "auv/{vehicle}/frontseat/status", "mode, deadlines, setpoint counts",
    FrontseatStatus, Policy.LATEST, capacity=1, retained=1,
)
FRONTSEAT_EVENT = Topic(
    "frontseat_event", "auv/{vehicle}/frontseat/event", "mode changes, survey done, timeouts",
    FrontseatEvent, Policy.LOSSLESS, capacity=256, retained=32,
)
FRONTSEAT_COMMAND = Topic(
    "frontseat_command", "auv/{vehicle}/frontseat/command", "request control, mission done",
    FrontseatCommand, Policy.LOSSLESS, capacity=64,
)
SURVEY_PLAN = Topic(
    "survey_plan", "auv/{vehicle}/frontseat/survey", "the programmed survey: area, lanes, origin",
    SurveyPlan, Policy.LATEST, capacity=1, retained=1,
)
# The newest pings are kept by the publisher (some 3 MB), so that a detector restarted
# mid-mission gets those sent while it was down (its spool has the rest).
MULTIBEAM = Topic(
    "multibeam", "auv/{vehicle}/multibeam/ping", "soundings of each ping",
    MultibeamPing, Policy.LOSSLESS, capacity=4096, retained=1024,
)
DETECTION = Topic(
    "detection", "auv/{vehicle}/detector/report",
    "targets and gaps: at the survey's end, then after each backseat pass",
    DetectionReport, Policy.LOSSLESS, capacity=16, retained=1,
)
BATHYMETRY = Topic(
    "bathymetry", "auv/{vehicle}/detector/bathymetry", "the seabed as a grid of planes",
    BathymetryModel, Policy.LATEST, capacity=1, retained=1,
)
FOLLOW_PATH = Topic(
    "follow_path", "auv/{vehicle}/follower/path", "paths for the follower to fly",
    FollowPath, Policy.LOSSLESS, capacity=256,
)
PATH_PROGRESS = Topic(
    "path_progress", "auv/{vehicle}/follower/progress", "progress along the current path",
    PathProgress, Policy.LATEST, capacity=1, retained=1,
)
MISSION_STATUS = Topic(
    "mission_status", "auv/{vehicle}/mission/status", "phase and subareas done",
    MissionStatus, Policy.LATEST, capacity=1, retained=1,
)
DRIFT = Topic(
    "drift", "auv/{vehicle}/mission/drift",
    "the navigation's drift since the survey, as targets seen again show it",
    DriftEstimate, Policy.LATEST, capacity=1, retained=1,
)

PLAN = QueryTopic(
    "plan", "auv/{vehicle}/planner/plan", "start-to-goal path planning",
    PlanRequest, PlanReply,
)

TOPICS: dict[str, Topic] = {
    t.name: t
    for t in (
        CLOCK, NAV, SETPOINT, FRONTSEAT_STATUS, FRONTSEAT_EVENT, FRONTSEAT_COMMAND, SURVEY_PLAN,
        MULTIBEAM,
        DETECTION, BATHYMETRY, FOLLOW_PATH, PATH_PROGRESS, MISSION_STATUS, DRIFT, HEALTH, LOG,
        COMPUTE,
    )
}
DETECT = QueryTopic(
    "detect", "auv/{vehicle}/detector/detect", "detect again, over every sounding so far",
    DetectRequest, DetectionReport,
)

RELOCATE = QueryTopic(
    "relocate", "auv/{vehicle}/detector/relocate",
    "find a target again in the newest soundings, in today's navigation frame",
    RelocateRequest, Relocation,
)

QUERIES: dict[str, QueryTopic] = {q.name: q for q in (PLAN, DETECT, RELOCATE)}


def message_types() -> list[type[Message]]:
    """Every message type that travels on the bus, once each."""
    seen: dict[str, type[Message]] = {}
    for t in TOPICS.values():
        seen[t.type.__name__] = t.type
    for q in QUERIES.values():
        seen[q.request.__name__] = q.request
        seen[q.reply.__name__] = q.reply
    seen[QueryError.__name__] = QueryError
    return list(seen.values())
