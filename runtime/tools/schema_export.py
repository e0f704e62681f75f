"""`auv schemas --out DIR`: a JSON Schema per message and file, and the topic table, for
clients written in other languages."""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import BaseModel

from runtime.codec import encoding_of
from schemas.launch import LaunchFile
from schemas.monitor import MonitorSnapshot
from schemas.report import MissionReport
from schemas.scenario import Scenario
from schemas.timeline import Timeline
from schemas.topics import QUERIES, TOPICS, message_types

FILE_MODELS: dict[str, type[BaseModel]] = {
    "scenario": Scenario,
    "report": MissionReport,
    "timeline": Timeline,
    "launch": LaunchFile,
    "monitor-snapshot": MonitorSnapshot,
}


def write_schemas(out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for msg in message_types():
        schema = msg.model_json_schema()
        schema["$comment"] = f"Zenoh encoding: {encoding_of(msg)}"
        path = out / f"{msg.__name__}.schema.json"
        path.write_text(json.dumps(schema, indent=2) + "\n")
        written.append(path)
    for name, model in FILE_MODELS.items():
        path = out / f"{name}.file.schema.json"
        path.write_text(json.dumps(model.model_json_schema(), indent=2) + "\n")
        written.append(path)
    index = {
        "topics": [
            {"name": t.name, "key": t.pattern, "schema": t.type.__name__,
             "encoding": encoding_of(t.type), "policy": t.policy.value,
             "retained": t.retained, "doc": t.doc}
            for t in TOPICS.values()
        ],
        "queries": [
            {"name": q.name, "key": q.pattern, "request": q.request.__name__,
             "reply": q.reply.__name__, "error": "QueryError", "doc": q.doc}
            for q in QUERIES.values()
        ],
    }
    path = out / "topics.json"
    path.write_text(json.dumps(index, indent=2) + "\n")
    written.append(path)
    return written
