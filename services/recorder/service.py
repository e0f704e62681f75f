"""The recorder as a service: every sample on the keys of the vehicle's topics, raw (what was
said is kept, good or bad, in order), into an MCAP file, finished when it stops. With
`foxglove`, the scene drawn from them too (runtime/tools/scene.py), on channels of its own, so
that the recording opens in Foxglove's 3D and Map panels as the live bridge shows it."""

from __future__ import annotations

import asyncio
import time

from pydantic import Field

from runtime.codec import Rejected, decode
from runtime.service import Service
from runtime.tools.recording import McapRecorder, topic_of
from runtime.tools.scene import HANDLERS, Scene
from schemas.base import Model
from schemas.topics import TOPICS


class RecorderParams(Model):
    out: str = Field(description="the MCAP file to write")
    foxglove: bool = Field(False, description="also write the scene in Foxglove's schemas")


class Recorder(Service):
    name = "recorder"
    Params = RecorderParams
    reads = tuple(TOPICS.values())

    async def run(self) -> None:
        rec = McapRecorder(self.params.out)
        scene = Scene() if self.params.foxglove else None
        unknown = undrawn = 0
        samples = self.ctx.bus.subscribe_raw()
        self.ctx.ready()
        self.log.info("recording", path=self.params.out, foxglove=self.params.foxglove)
        try:
            async for sample in samples:
                topic = topic_of(sample.key, self.ctx.vehicle)
                if topic is None:
                    unknown += 1
                    continue
                t_ns = time.time_ns()
                rec.add(sample.key, topic, sample.payload, t_ns)
                if scene is not None and topic.type in HANDLERS:
                    try:  # a bad sample is kept raw above; it draws nothing
                        msg = decode(topic.type, sample.payload, sample.encoding)
                    except Rejected:
                        undrawn += 1
                    else:
                        for channel, fox in scene.feed(msg, t_ns):
                            rec.add_foxglove(channel, fox, t_ns)
                if rec.messages % 1000 == 0:
                    self.ctx.detail = f"{rec.messages} messages to {self.params.out}"
                    await asyncio.sleep(0)  # a flood must not starve the rest
        finally:
            rec.close()
            self.log.info("recording_closed", path=self.params.out, messages=rec.messages,
                          unknown_keys=unknown, undrawn=undrawn)
