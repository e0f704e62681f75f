"""What a mission must fly the same after a change that adds no behaviour: its timeline (the
frontseat's modes and their times), the targets found and the subareas flown, kept from a
report of before the change and compared with a report of after.

Regenerate the kept files only when behaviour is meant to change, with the reports of the
new code: `python -m tests.helpers.timelines OUT_DIR REPORT.json...`.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

from schemas.report import MissionReport

KEPT = Path(__file__).resolve().parents[1] / "integration" / "runtime" / "mission" / "kept"
MODE_TIME_S = 0.5  # mission s: a mode may change this much earlier or later
CENTER_M = 0.5  # a target's centre may move this much


def kept(report: MissionReport) -> dict[str, Any]:
    return {
        "scenario": report.scenario,
        "result": report.result,
        "timeline": [{"t": e.t, "mode": e.mode.value} for e in report.timeline],
        "targets": [{"id": t.id, "center": list(t.center), "found_in": t.found_in}
                    for t in report.targets],
        "subareas": [[p.kind, p.target_or_gap_id] for p in report.plan if p.kind != "transit"],
    }


def differences(before: dict[str, Any], report: MissionReport) -> list[str]:
    """How `report` differs from the kept `before`; empty when it flew the same."""
    now = kept(report)
    out = []
    if now["result"] != before["result"]:
        out.append(f"result {now['result']} (was {before['result']})")
    modes = [e["mode"] for e in now["timeline"]]
    if modes != [e["mode"] for e in before["timeline"]]:
        out.append(f"modes {modes} (were {[e['mode'] for e in before['timeline']]})")
    else:
        out += [f"{a['mode']} at {a['t']:.2f} s (was {b['t']:.2f} s)"
                for a, b in zip(now["timeline"], before["timeline"], strict=True)
                if abs(a["t"] - b["t"]) > MODE_TIME_S]
    ids = [(t["id"], t["found_in"]) for t in now["targets"]]
    if ids != [(t["id"], t["found_in"]) for t in before["targets"]]:
        out.append(f"targets {ids} (were {[(t['id'], t['found_in']) for t in before['targets']]})")
    else:
        out += [f"target {a['id']} at {a['center']} (was {b['center']})"
                for a, b in zip(now["targets"], before["targets"], strict=True)
                if math.dist(a["center"], b["center"]) > CENTER_M]
    if now["subareas"] != before["subareas"]:
        out.append(f"subareas {now['subareas']} (were {before['subareas']})")
    return out


def kept_for(scenario: str) -> dict[str, Any]:
    return json.loads((KEPT / f"{scenario}.json").read_text())


if __name__ == "__main__":
    out_dir = Path(sys.argv[1])
    for name in sys.argv[2:]:
        report = MissionReport.model_validate_json(Path(name).read_text())
        (out_dir / f"{report.scenario}.json").write_text(json.dumps(kept(report), indent=1) + "\n")
