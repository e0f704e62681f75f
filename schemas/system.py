"""The framework's own topics: the mission clock, each service's health and log records, and
the liveliness tokens of presence. Every vehicle has them, whatever its mission; the AUV
topics are in `schemas.topics`.
"""

from __future__ import annotations

from schemas.clock import ClockTick
from schemas.compute import ComputeState
from schemas.health import Health
from schemas.log import LogRecord
from schemas.topic import Policy, Topic

# Not retained: a cached tick is old by the time it arrives, and would skew a new follower.
CLOCK = Topic(
    "clock", "auv/{vehicle}/clock", "mission time, from the clock's owner, 20 Hz wall",
    ClockTick, Policy.LATEST, capacity=1,
)
HEALTH = Topic(
    "health", "auv/{vehicle}/health/{service}", "each service's health, every second",
    Health, Policy.LATEST, capacity=256, retained=1,
)
LOG = Topic(
    "log", "auv/{vehicle}/log/{service}", "each service's log records",
    LogRecord, Policy.LOSSLESS, capacity=4096, retained=8,  # a late monitor sees the latest
)
# Not retained: a computation that ended long ago says nothing now.
COMPUTE = Topic(
    "compute", "auv/{vehicle}/compute/{service}",
    "each service's computations in progress, on change and renewed every half wall second",
    ComputeState, Policy.LATEST, capacity=64,
)

# Liveliness tokens, one per running service that is ready.
PRESENCE = "auv/{vehicle}/alive/{service}"

SYSTEM_TOPICS: tuple[Topic, ...] = (CLOCK, HEALTH, LOG, COMPUTE)
