"""Recordings of a vehicle's bus in MCAP, with the JSON Schema of every message type.

A recording keeps every sample on the vehicle's topic keys as it came: its key (the MCAP
topic), its payload bytes (JSON), its schema (`auv.<Type>/<version>`, registered once with
its JSON Schema) and the time it was heard, so Foxglove opens it and a replay sends exactly
the same bytes in the same order.
"""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Channel, Message, Schema
from mcap.writer import CompressionType, Writer

from runtime.codec import encoding_of
from schemas.files import FileError
from schemas.foxglove import FoxgloveMessage, json_schema
from schemas.topics import TOPICS, Topic

PROFILE = "auv-backseat"


@functools.lru_cache(maxsize=4096)  # a vehicle has tens of keys; this runs per sample
def topic_of(key: str, vehicle: str) -> Topic | None:
    """The topic whose key expression this concrete key belongs to."""
    parts = key.split("/")
    for t in TOPICS.values():
        pattern = t.pattern.format(vehicle=vehicle, **{p: "*" for p in t.parts}).split("/")
        if len(pattern) == len(parts) and all(a in ("*", b) for a, b in zip(pattern, parts,
                                                                              strict=True)):
            return t
    return None


@dataclass(frozen=True, slots=True)
class Recorded:
    key: str
    payload: bytes
    schema: str  # e.g. auv.NavState/1
    log_time_ns: int


class McapRecorder:
    """Writes samples as they come; close() finishes the file (its index and summary)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[bytes] = self.path.open("wb")
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="auv-backseat")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self.messages = 0

    def _channel(self, key: str, topic: Topic) -> int:
        cid = self._channels.get(key)
        if cid is None:
            schema = topic.type.SCHEMA
            sid = self._schemas.get(schema)
            if sid is None:
                sid = self._schemas[schema] = self._writer.register_schema(
                    name=schema, encoding="jsonschema",
                    data=json.dumps(topic.type.model_json_schema()).encode())
            cid = self._channels[key] = self._writer.register_channel(
                topic=key, message_encoding="json", schema_id=sid,
                metadata={"encoding": encoding_of(topic.type), "topic": topic.name})
        return cid

    def add(self, key: str, topic: Topic, payload: bytes, log_time_ns: int | None = None) -> None:
        t = time.time_ns() if log_time_ns is None else log_time_ns
        self._write(self._channel(key, topic), key, payload, t)

    def _write(self, cid: int, channel: str, payload: bytes, t_ns: int) -> None:
        seq = self._seq.get(channel, 0)
        self._seq[channel] = seq + 1
        self._writer.add_message(channel_id=cid, log_time=t_ns, data=payload, publish_time=t_ns,
                                 sequence=seq)
        self.messages += 1

    def add_foxglove(self, channel: str, msg: FoxgloveMessage, log_time_ns: int) -> None:
        """A message of the drawn scene (runtime/tools/scene.py), on a channel of its own
        beside the vehicle's keys, in Foxglove's JSON encoding."""
        cid = self._channels.get(channel)
        if cid is None:
            kind = type(msg)
            sid = self._schemas.get(kind.SCHEMA_NAME)
            if sid is None:
                sid = self._schemas[kind.SCHEMA_NAME] = self._writer.register_schema(
                    name=kind.SCHEMA_NAME, encoding="jsonschema",
                    data=json.dumps(json_schema(kind)).encode())
            cid = self._channels[channel] = self._writer.register_channel(
                topic=channel, message_encoding="json", schema_id=sid)
        self._write(cid, channel, msg.model_dump_json().encode(), log_time_ns)

    def close(self) -> None:
        self._writer.finish()
        self._file.close()


def read(path: str | Path) -> Iterator[Recorded]:
    """Every message of a recording, in the order it was heard. A recording that was never
    finished (its recorder killed) is read as a stream, up to its last whole chunk."""
    path = Path(path)
    try:
        f = path.open("rb")
    except OSError as exc:
        raise FileError(f"{path}: cannot read: {exc.strerror}") from None
    with f:
        given = 0
        try:
            for rec in _recorded(make_reader(f).iter_messages(log_time_order=True)):
                given += 1
                yield rec
            return
        except Exception as exc:  # whatever the library meets, the file is bad
            if given:
                raise FileError(f"{path}: damaged after {given} messages: {exc}") from None
        f.seek(0)  # no summary at the end: read it from the start
        try:
            for rec in _recorded(NonSeekingReader(f).iter_messages(log_time_order=False)):
                given += 1
                yield rec
        except EndOfFile:
            if not given:
                raise FileError(f"{path}: empty, or cut before its first whole chunk") from None
        except Exception as exc:
            if not given:
                raise FileError(f"{path}: not an MCAP recording ({exc})") from None
            raise FileError(f"{path}: damaged after {given} messages: {exc}") from None


def _recorded(messages: Iterator[tuple[Schema | None, Channel, Message]]) -> Iterator[Recorded]:
    for schema, channel, message in messages:
        yield Recorded(key=channel.topic, payload=message.data,
                       schema=schema.name if schema else "", log_time_ns=message.log_time)
