"""An independent client of the Foxglove WebSocket protocol, written from its published spec
(github.com/foxglove/ws-protocol, docs/spec.md) with `websockets`, for tests of the bridge.

The SDK's server speaks it under the subprotocol name `foxglove.sdk.v1`, the same messages as
`foxglove.websocket.v1`: JSON text frames for control (serverInfo, advertise, subscribe), and
binary frames for data: opcode 0x01, then the subscription id (uint32, little-endian), the log
time (uint64 ns), and the message, here JSON.
"""

from __future__ import annotations

import asyncio
import json
import struct
import time
from dataclasses import dataclass
from typing import Any

import websockets

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01


@dataclass(frozen=True)
class Received:
    topic: str
    log_time_ns: int
    message: dict[str, Any]


class FoxgloveClient:
    def __init__(self, ws: websockets.ClientConnection) -> None:
        self.ws = ws
        self.server_info: dict[str, Any] = {}
        self.channels: dict[str, dict[str, Any]] = {}  # by topic, as advertised
        self._subscribed: dict[int, str] = {}  # subscription id -> topic
        self.received: list[Received] = []  # every message, in the order it came
        self._arrived = asyncio.Event()
        self.status: list[dict[str, Any]] = []

    @classmethod
    async def connect(cls, url: str, *, within_s: float = 30.0) -> FoxgloveClient:
        """Connect once the server listens (it may still be starting)."""
        deadline = time.monotonic() + within_s
        while True:
            try:
                ws = await websockets.connect(url, subprotocols=[SUBPROTOCOL],
                                              max_size=64 * 2**20, open_timeout=5)
                break
            except (OSError, websockets.InvalidHandshake):
                if time.monotonic() > deadline:
                    raise
                await asyncio.sleep(0.2)
        return cls(ws)

    async def handle(self) -> None:
        """Read frames until the connection closes: run it as a task."""
        async for frame in self.ws:
            if isinstance(frame, bytes):
                if frame[0] != MESSAGE_DATA:
                    continue
                sub, log_time = struct.unpack_from("<IQ", frame, 1)
                topic = self._subscribed.get(sub)
                if topic is not None:
                    self.received.append(Received(topic, log_time, json.loads(frame[13:])))
                    self._arrived.set()
                continue
            op = json.loads(frame)
            if op["op"] == "serverInfo":
                self.server_info = op
            elif op["op"] == "advertise":
                for ch in op["channels"]:
                    self.channels[ch["topic"]] = ch
            elif op["op"] == "unadvertise":
                gone = set(op["channelIds"])
                self.channels = {t: c for t, c in self.channels.items() if c["id"] not in gone}
            elif op["op"] == "status":
                self.status.append(op)

    async def wait_for_channels(self, *topics: str, within_s: float = 30.0) -> None:
        deadline = time.monotonic() + within_s
        while not set(topics) <= set(self.channels):
            if time.monotonic() > deadline:
                raise AssertionError(f"not advertised: {set(topics) - set(self.channels)}")
            await asyncio.sleep(0.05)

    async def subscribe(self, *topics: str) -> None:
        await self.wait_for_channels(*topics)
        subs = []
        for topic in topics:
            sid = len(self._subscribed) + 1
            self._subscribed[sid] = topic
            subs.append({"id": sid, "channelId": self.channels[topic]["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def on(self, topic: str) -> list[Received]:
        return [r for r in self.received if r.topic == topic]

    async def first(self, topic: str, *, after: int = 0, within_s: float = 30.0
                    ) -> tuple[int, Received]:
        """The first message on `topic` at or after position `after` of `received`, and its
        position, waiting for it if need be."""
        deadline = time.monotonic() + within_s
        k = after
        while True:
            while k < len(self.received):
                if self.received[k].topic == topic:
                    return k, self.received[k]
                k += 1
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"nothing on {topic} within {within_s:g} s")
            self._arrived.clear()
            try:
                await asyncio.wait_for(self._arrived.wait(), left)
            except TimeoutError:
                pass

    async def close(self) -> None:
        await self.ws.close()
