"""Structured logging: structlog, one JSON object a line on stderr, and a copy for the bus.

Every record carries the service, the vehicle and the mission time (`t_s`, once the clock
runs). The runtime forwards the copies as LogRecord messages so a remote monitor sees them.
"""

from __future__ import annotations

import json
import logging
import math
import sys
import time
from collections import deque
from collections.abc import Callable
from typing import IO, Any

import structlog

LEVELS = {"debug": logging.DEBUG, "info": logging.INFO, "warning": logging.WARNING,
          "error": logging.ERROR}


class LogTap:
    """A bounded copy of recent records, emptied by the bus forwarder; oldest dropped first."""

    def __init__(self, maxlen: int = 2000) -> None:
        self.records: deque[dict[str, Any]] = deque(maxlen=maxlen)
        self.dropped = 0

    def __call__(self, _logger: Any, _method: str, event: dict[str, Any]) -> dict[str, Any]:
        if len(self.records) == self.records.maxlen:
            self.dropped += 1
        self.records.append(dict(event))
        return event


class _MissionTime:
    """Adds `t_s` from whichever clock the process has, once it has one."""

    def __init__(self) -> None:
        self.now: Callable[[], float | None] = lambda: None

    def __call__(self, _logger: Any, _method: str, event: dict[str, Any]) -> dict[str, Any]:
        t = self.now()
        if t is not None:
            event.setdefault("t_s", round(t, 3))
        return event


_mission_time = _MissionTime()


def json_safe(value: Any) -> Any:
    """A value that JSON (and a strict model) accepts: non-finite floats become strings."""
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if isinstance(value, (str, int, bool)) or value is None:
        return value
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return str(value)


def _dumps(event: dict[str, Any], **_kw: Any) -> str:
    return json.dumps(json_safe(event), separators=(",", ":"))


def configure(
    *,
    service: str,
    vehicle: str,
    level: str = "info",
    stream: IO[str] | None = None,
    tap: LogTap | None = None,
) -> None:
    """Set up structlog for this process (one service per process)."""
    processors: list[Any] = [
        structlog.contextvars.merge_contextvars,
        structlog.processors.add_log_level,
        structlog.processors.TimeStamper(fmt="iso", utc=True, key="wall"),
        _mission_time,
        structlog.processors.format_exc_info,
    ]
    if tap is not None:
        processors.append(tap)
    processors.append(structlog.processors.JSONRenderer(serializer=_dumps))
    structlog.configure(
        processors=processors,
        wrapper_class=structlog.make_filtering_bound_logger(LEVELS[level]),
        logger_factory=structlog.WriteLoggerFactory(file=stream or sys.stderr),
        cache_logger_on_first_use=False,
    )
    structlog.contextvars.clear_contextvars()
    structlog.contextvars.bind_contextvars(service=service, vehicle=vehicle)


def set_mission_time(now: Callable[[], float | None]) -> None:
    _mission_time.now = now


class RateLimitedLog:
    """Logs the first of each (event, key, reason) at once, then at most once per period,
    with the number of records suppressed in between; so a flood of bad input cannot
    flood the log, and none of it goes unmentioned."""

    def __init__(self, log: Any, period_s: float = 5.0) -> None:
        self._log = log
        self._period_s = period_s
        self._last: dict[tuple[str, str, str], tuple[float, int]] = {}

    def _emit(self, method: str, event: str, **kw: Any) -> None:
        k = (event, str(kw.get("key", "")), str(kw.get("reason", "")))
        now = time.monotonic()
        last, suppressed = self._last.get(k, (-math.inf, 0))
        if now - last < self._period_s:
            self._last[k] = (last, suppressed + 1)
            return
        self._last[k] = (now, 0)
        if suppressed:
            kw["suppressed"] = suppressed
        getattr(self._log, method)(event, **kw)

    def warning(self, event: str, **kw: Any) -> None:
        self._emit("warning", event, **kw)

    def error(self, event: str, **kw: Any) -> None:
        self._emit("error", event, **kw)
