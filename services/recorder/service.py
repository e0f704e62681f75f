"""The recorder as a service: every sample on the keys of the vehicle's topics, raw (what was
said is kept, good or bad, in order), into an MCAP file, finished when it stops. With
`foxglove`, the scene drawn from them too (runtime/tools/scene.py), on channels of its own, so
that the recording opens in Foxglove's 3D and Map panels as the live bridge shows it."""

from __future__ import annotations

import asyncio
import time

from pydantic import Field

from runtime.bus import RawSubscription
from runtime.codec import Rejected, decode
from runtime.service import Service
from runtime.tasks import run_with_daemons
from runtime.tools.recording import McapRecorder, topic_of
from runtime.tools.scene import HANDLERS, Scene
from schemas.base import Message, Model
from schemas.topics import BATHYMETRY, DETECTION, SURVEY_PLAN, TOPICS

# What a recorder that starts mid-mission would otherwise lack until the next one comes (or
# for ever: the survey is announced once): the scene reads them from the publishers' caches.
KEPT = (SURVEY_PLAN, BATHYMETRY, DETECTION)


class RecorderParams(Model):
    out: str = Field(description="the MCAP file to write")
    foxglove: bool = Field(False, description="also write the scene in Foxglove's schemas")


class Recorder(Service):
    name = "recorder"
    Params = RecorderParams
    reads = tuple(TOPICS.values())

    async def run(self) -> None:
        self.rec = McapRecorder(self.params.out)
        self.scene = Scene() if self.params.foxglove else None
        self.unknown = self.undrawn = self.scene_errors = self.samples = 0
        samples = self.ctx.bus.subscribe_raw()
        kept = [self.ctx.subscribe(t) for t in KEPT] if self.scene is not None else []
        self.ctx.ready()
        self.log.info("recording", path=self.params.out, foxglove=self.params.foxglove)
        try:
            await run_with_daemons(self._record(samples),
                                   *(s.feed(lambda m: self._draw(m, time.time_ns()))
                                     for s in kept))
        finally:
            self.rec.close()
            self.log.info("recording_closed", path=self.params.out, samples=self.samples,
                          messages=self.rec.messages, unknown_keys=self.unknown,
                          undrawn=self.undrawn, scene_errors=self.scene_errors)

    async def _record(self, samples: RawSubscription) -> None:
        async for sample in samples:
            topic = topic_of(sample.key, self.ctx.vehicle)
            if topic is None:
                self.unknown += 1
                continue
            t_ns = time.time_ns()
            self.rec.add(sample.key, topic, sample.payload, t_ns)
            self.samples += 1
            if self.scene is not None and topic.type in HANDLERS and topic not in KEPT:
                try:  # a bad sample is kept raw above; it draws nothing
                    self._draw(decode(topic.type, sample.payload, sample.encoding), t_ns)
                except Rejected:
                    self.undrawn += 1
            if self.samples % 1000 == 0:
                self.ctx.detail = f"{self.samples} samples to {self.params.out}"
                await asyncio.sleep(0)  # a flood must not starve the rest

    def _draw(self, msg: Message, t_ns: int) -> None:
        assert self.scene is not None
        try:
            for channel, fox in self.scene.feed(msg, t_ns):
                self.rec.add_foxglove(channel, fox, t_ns)
        except Exception as exc:  # the scene is an extra: the raw record must go on
            if not self.scene_errors:  # once: the rest are counted, at the close
                self.log.error("scene_failed", topic=type(msg).__name__, error=repr(exc))
            self.scene_errors += 1
