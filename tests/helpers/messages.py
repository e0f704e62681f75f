"""Message types and topics used only by the tests' own services."""

from __future__ import annotations

from pydantic import Field

from schemas.base import Message
from schemas.nav import NavState
from schemas.topics import Policy, QueryTopic, Topic, message_types


class Probe(Message):
    """What the test services report: a sequence number, times and their memory use."""

    seq: int
    t_s: float | None = None
    wall: float = 0.0
    rss_kb: int = 0
    note: str = ""
    values: list[float] = Field(default_factory=list)


def _echo(direction: str, msg: type[Message]) -> Topic:
    return Topic(
        f"echo_{direction}_{msg.__name__}", f"auv/{{vehicle}}/echo/{direction}/{msg.__name__}",
        "echo test", msg, Policy.LOSSLESS, capacity=256,
    )


ECHO_IN = {m.__name__: _echo("in", m) for m in [*message_types(), Probe]}
ECHO_OUT = {m.__name__: _echo("out", m) for m in [*message_types(), Probe]}

REPORT = Topic("test_report", "auv/{vehicle}/test/report/{service}", "test services' reports",
               Probe, Policy.LOSSLESS, capacity=100_000)
STATE = Topic("test_state", "auv/{vehicle}/test/state", "a latest-only state stream",
              NavState, Policy.LATEST, capacity=1)
RETAINED = Topic("test_retained", "auv/{vehicle}/test/retained", "a retained state stream",
                 Probe, Policy.LATEST, capacity=1, retained=1)
ADD = QueryTopic("test_add", "auv/{vehicle}/test/add", "adds one to seq", Probe, Probe,
                 capacity=16)
FLOOD = Topic("test_flood", "auv/{vehicle}/test/flood", "a lossless stream with little room",
              Probe, Policy.LOSSLESS, capacity=4)
