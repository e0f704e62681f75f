"""The Foxglove bridge: the live vehicle served to Foxglove or Lichtblick over the Foxglove
WebSocket protocol (the `foxglove-sdk` server), read-only, as the scene of
runtime/tools/scene.py.

It joins as the monitor's identity, so it can never publish on the vehicle's keys. A client
that subscribes late is sent the newest of everything at once. It never slows the bus: the
fast streams are read newest-first, each client has a bounded backlog whose oldest data the
server drops, and the vehicle's pose goes out at most `rate_hz` times a second (the newest
wins), however fast the mission clock runs.
"""

from __future__ import annotations

import asyncio
import json
import time
from pathlib import Path
from typing import Any

import foxglove
from foxglove.websocket import ChannelView, Client, ServerListener
from pydantic import Field

from runtime.service import Service
from runtime.tasks import run_with_daemons
from runtime.tools.scene import CHANNELS, STATE_CHANNELS, Scene
from schemas.base import Message, Model
from schemas.foxglove import FoxgloveMessage, FrameTransform, json_schema
from schemas.topic import Policy
from schemas.topics import (
    BATHYMETRY,
    DETECTION,
    FOLLOW_PATH,
    FRONTSEAT_EVENT,
    FRONTSEAT_STATUS,
    LOG,
    MISSION_STATUS,
    NAV,
    PATH_PROGRESS,
    SETPOINT,
    SURVEY_PLAN,
)

# Streams it only needs the newest of: reading them never holds up their publishers.
FAST = (NAV, SETPOINT, PATH_PROGRESS, FRONTSEAT_STATUS, MISSION_STATUS, LOG)
# Reports, each a piece of the picture: all of them, in order (a few a minute).
REPORTS = (SURVEY_PLAN, DETECTION, BATHYMETRY, FOLLOW_PATH, FRONTSEAT_EVENT)


class FoxgloveParams(Model):
    host: str = Field("127.0.0.1", description="where the WebSocket listens: loopback unless "
                      "the operator says otherwise (auv foxglove --host ... --expose)")
    port: int = Field(8765, ge=0, le=65535)
    rate_hz: float = Field(20.0, gt=0, le=200, description="most pose updates a wall second")
    backlog: int = Field(1024, ge=16, description="messages held for each slow client")
    tls_cert: str | None = Field(None, description="PEM: serve wss:// with it")
    tls_key: str | None = Field(None, description="PEM: its private key")


def _tls(p: FoxgloveParams) -> dict[str, Any]:
    """The server's certificate and key, when it serves wss://: two small files, read once."""
    if not (p.tls_cert and p.tls_key):
        return {}
    return {"tls_cert": Path(p.tls_cert).read_bytes(), "tls_key": Path(p.tls_key).read_bytes()}


class _Listener(ServerListener):
    """The server's callbacks come on its own thread: they only hand over to the loop."""

    def __init__(self, loop: asyncio.AbstractEventLoop, joined: asyncio.Queue[str]) -> None:
        self.loop = loop
        self.joined = joined

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.loop.call_soon_threadsafe(self.joined.put_nowait, channel.topic)


class FoxgloveBridge(Service):
    name = "foxglove"
    Params = FoxgloveParams
    observer = True
    reads = (*FAST, *REPORTS)

    async def run(self) -> None:
        p = self.params
        self.scene = Scene()
        # The newest of each fast channel (and of each frame on /tf), with when it was heard.
        self.pending: dict[tuple[str, str], tuple[FoxgloveMessage, int]] = {}
        self.sent = 0
        context = foxglove.Context()
        self.channels = {
            name: foxglove.Channel(name, message_encoding="json", context=context,
                                   schema=foxglove.Schema(
                                       name=kind.SCHEMA_NAME, encoding="jsonschema",
                                       data=json.dumps(json_schema(kind)).encode()))
            for name, kind in CHANNELS.items()}
        joined: asyncio.Queue[str] = asyncio.Queue()
        # Subscribed before it listens: a client that can connect is shown everything.
        subs = [self.ctx.subscribe(t, policy=Policy.LATEST, capacity=1)
                for t in FAST if t is not LOG]
        subs.append(self.ctx.subscribe(LOG, policy=Policy.LATEST, capacity=64))
        subs += [self.ctx.subscribe(t, policy=Policy.LOSSLESS, capacity=256) for t in REPORTS]
        try:
            server = foxglove.start_server(
                name=f"auv-backseat {self.ctx.vehicle}", host=p.host, port=p.port,
                context=context, server_listener=_Listener(asyncio.get_running_loop(), joined),
                supported_encodings=["json"], message_backlog_size=p.backlog, **_tls(p))
        except (RuntimeError, OSError) as exc:  # the SDK's bind and TLS errors
            raise RuntimeError(f"cannot serve on {p.host}:{p.port}: {exc}") from None
        feeds = [s.feed(self._on) for s in subs]
        try:
            self.ctx.ready()
            scheme = "wss" if p.tls_cert else "ws"
            self.log.info("foxglove_serving", url=f"{scheme}://{p.host}:{server.port}",
                          vehicle=self.ctx.vehicle)
            await run_with_daemons(self._flush(), self._joins(joined), *feeds)
        finally:
            server.stop()
            self.log.info("foxglove_stopped", sent=self.sent)

    def _on(self, msg: Message) -> None:
        # Everything drawn from one message goes out with one log time, the time it was
        # heard, so that a client can put the pose and the plots of one fix together.
        t_ns = time.time_ns()
        for channel, fox in self.scene.feed(msg, t_ns):
            if channel in STATE_CHANNELS:
                frame = fox.child_frame_id if isinstance(fox, FrameTransform) else ""
                self.pending[(channel, frame)] = (fox, t_ns)
            else:
                self._send(channel, fox, t_ns)

    def _send(self, channel: str, fox: FoxgloveMessage, t_ns: int | None = None) -> None:
        self.channels[channel].log(fox.model_dump_json().encode(),
                                   log_time=time.time_ns() if t_ns is None else t_ns)
        self.sent += 1

    async def _flush(self) -> None:
        period = 1.0 / self.params.rate_hz
        while True:
            pending, self.pending = self.pending, {}
            for (channel, _), (fox, t_ns) in pending.items():
                self._send(channel, fox, t_ns)
            self.ctx.detail = f"{self.sent} messages sent"
            await asyncio.sleep(period)

    async def _joins(self, joined: asyncio.Queue[str]) -> None:
        """A client's new subscription: the newest of the channel, to it (and, harmlessly, to
        the others: a scene entity sent twice is drawn once)."""
        while True:
            channel = await joined.get()
            for fox in self.scene.current(channel):
                self._send(channel, fox)
