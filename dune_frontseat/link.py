"""The IMC link to DUNE's backseat server: one TCP connection on loopback, messages in as they
are parsed, messages out addressed to the vehicle. asyncio streams: no thread of its own.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator

import imcpy

from dune_frontseat.imc import addressed

CONNECT_RETRY_WALL_S = 0.3
READ_BYTES = 65536


class LinkError(Exception):
    pass


class ImcLink:
    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter,
                 vehicle_id: int) -> None:
        self._reader, self._writer = reader, writer
        self.vehicle_id = vehicle_id
        self.sent = 0
        self.received = 0
        self.unparsed_bytes = 0  # dropped as not IMC

    @classmethod
    async def connect(cls, host: str, port: int, vehicle_id: int,
                      timeout_s: float) -> ImcLink:
        """Connect, retrying while DUNE starts (it listens a few seconds after launch)."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                reader, writer = await asyncio.open_connection(host, port)
                return cls(reader, writer, vehicle_id)
            except OSError as exc:
                if time.monotonic() > deadline:
                    raise LinkError(f"DUNE's backseat server at {host}:{port} did not answer "
                                    f"within {timeout_s:g} s ({exc})") from None
                await asyncio.sleep(CONNECT_RETRY_WALL_S)

    def send(self, msg: imcpy.Message) -> None:
        self._writer.write(imcpy.Packet.serialize(addressed(msg, self.vehicle_id)))
        self.sent += 1

    async def drain(self) -> None:
        await self._writer.drain()

    async def messages(self) -> AsyncIterator[imcpy.Message]:
        """Every message DUNE sends, until it closes the connection."""
        parser = imcpy.Parser()
        buf = b""
        while True:
            chunk = await self._reader.read(READ_BYTES)
            if not chunk:
                return
            buf += chunk
            while buf:
                msg, used = parser.parse(buf)
                if not used:
                    break
                buf = buf[used:]
                if msg is None:
                    self.unparsed_bytes += used
                    continue
                self.received += 1
                yield msg

    async def close(self) -> None:
        self._writer.close()
        try:
            await self._writer.wait_closed()
        except OSError:
            pass
