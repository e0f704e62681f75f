"""The recorder as a service: every sample on the keys of the vehicle's topics, raw (what was
said is kept, good or bad, in order), into an MCAP file, finished when it stops."""

from __future__ import annotations

import asyncio

from pydantic import Field

from runtime.service import Service
from runtime.tools.recording import McapRecorder, topic_of
from schemas.base import Model
from schemas.topics import TOPICS


class RecorderParams(Model):
    out: str = Field(description="the MCAP file to write")


class Recorder(Service):
    name = "recorder"
    Params = RecorderParams
    reads = tuple(TOPICS.values())

    async def run(self) -> None:
        rec = McapRecorder(self.params.out)
        unknown = 0
        samples = self.ctx.bus.subscribe_raw()
        self.ctx.ready()
        self.log.info("recording", path=self.params.out)
        try:
            async for sample in samples:
                topic = topic_of(sample.key, self.ctx.vehicle)
                if topic is None:
                    unknown += 1
                    continue
                rec.add(sample.key, topic, sample.payload)
                if rec.messages % 1000 == 0:
                    self.ctx.detail = f"{rec.messages} messages to {self.params.out}"
                    await asyncio.sleep(0)  # a flood must not starve the rest
        finally:
            rec.close()
            self.log.info("recording_closed", path=self.params.out, messages=rec.messages,
                          unknown_keys=unknown)
