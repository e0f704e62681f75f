"""A campaign's results on disk: each mission's folder (written whole, then its row), the
table of every row (campaign.csv) and the summary a reader opens first (summary.md, with its
plots)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from runtime.files import write_atomically
from schemas.campaign import CampaignMission, CampaignRow, MissionOutcome

ROW_FILE = "row.json"  # in a mission's folder, written last: the mission is done
COLUMNS = list(CampaignRow.model_fields)


def row(mission: CampaignMission, outcome: MissionOutcome, attempts: int = 1) -> CampaignRow:
    sc = outcome.score
    rtf = outcome.mission_s / outcome.wall_s if outcome.mission_s and outcome.wall_s > 0 \
        else None
    return CampaignRow(
        name=mission.name, seed=mission.seed, result=outcome.result, reason=outcome.reason,
        targets_true=len(sc.targets) if sc else None,
        targets_found=sum(t.found for t in sc.targets) if sc else None,
        targets_inspected=sc.inspected if sc else None,
        false_detections=len(sc.false_detections) if sc else None,
        coverage_pct=round(sc.coverage.truth_pct, 3) if sc else None,
        loiter_entries=len(sc.loiters) if sc else None,
        wall_s=round(outcome.wall_s, 2), real_time_factor=round(rtf, 2) if rtf else None,
        worker=outcome.worker, passed=bool(sc and sc.passed), attempts=attempts,
        plan_worst_s=None if outcome.plan_worst_s is None else round(outcome.plan_worst_s, 4),
        drift_max_m=round(sc.drift.max_m, 3) if sc and sc.drift else None,
        drift_final_pct=None if not (sc and sc.drift and sc.drift.final_pct_of_distance
                                     is not None) else round(sc.drift.final_pct_of_distance, 4))


def save(out: Path, outcome: MissionOutcome, r: CampaignRow) -> None:
    """The mission's folder: its files, its score, then its row (a folder without a row is a
    mission to fly again)."""
    folder = out / r.name
    for rel, data in outcome.files.items():
        write_atomically(folder / rel, data)
    if outcome.score is not None:
        write_atomically(folder / "score.json", outcome.score.model_dump_json(indent=1))
    write_atomically(folder / ROW_FILE, r.model_dump_json(indent=1))


def done(out: Path) -> dict[str, CampaignRow]:
    """The missions already reported in `out`, by name."""
    rows = {}
    for f in sorted(out.glob(f"*/{ROW_FILE}")):
        try:
            r = CampaignRow.model_validate_json(f.read_bytes())
        except (OSError, ValueError):
            continue  # torn or foreign: flown again
        rows[r.name] = r
    return rows


def write_csv(out: Path, rows: list[CampaignRow]) -> Path:
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=COLUMNS)
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.model_dump().items()})
    return write_atomically(out / "campaign.csv", text.getvalue())


def scores(out: Path, rows: list[CampaignRow]) -> dict[str, dict]:
    """Each scored mission's score.json, by name (the plots' raw figures)."""
    found = {}
    for r in rows:
        try:
            found[r.name] = json.loads((out / r.name / "score.json").read_text())
        except (OSError, ValueError):
            continue
    return found
