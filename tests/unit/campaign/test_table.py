"""A campaign's results on disk (campaign/table.py, summary.py): a mission's folder written
whole with its row last, the rows read back for a rerun, the table, the summary and its plots."""

from __future__ import annotations

import csv
import functools
from pathlib import Path

from campaign import summary, table
from schemas.campaign import CampaignMission, CampaignRow, MissionOutcome
from scoring import score
from tests.helpers.reports import flat_world, lawnmower, report, rows_along

CYLINDER = {"kind": "cylinder", "center": [60.0, 80.0], "radius": 3.0, "height": 2.0}


@functools.cache
def flown() -> tuple[CampaignMission, MissionOutcome]:
    """A scored mission: the survey, then a pass over its cylinder at the clearance depth."""
    world = flat_world(targets=[CYLINDER])
    rows = rows_along([*lawnmower(world), (-30.0, 80.0, 8.0), (30.0, 80.0, 18.0),
                       (90.0, 80.0, 18.0)])
    r = report(world, rows, targets=[{"id": 1, "center": (60.5, 80.0), "found_t": 9}])
    sc = score(r, world)
    mission = CampaignMission(name="flat", source="flat.yaml", scenario=world)
    return mission, MissionOutcome(
        name="flat", result=r.result, worker="w0", wall_s=20.0, mission_s=float(rows[-1, 0]),
        score=sc, plan_worst_s=0.4,
        files={"report.json": r.model_dump_json().encode(), "logs/flat.log": b"{}\n"})


def failed(name: str, result: str = "timeout") -> tuple[CampaignMission, MissionOutcome]:
    return (CampaignMission(name=name, source=f"{name}.yaml", scenario=flat_world()),
            MissionOutcome(name=name, result=result, reason="no end within its limit",
                           worker="w1", wall_s=900.0, files={"auv-run.txt": b"..."}))


def test_a_scored_mission_makes_its_row_from_the_score_in_truth():
    mission, outcome = flown()
    r = table.row(mission, outcome)
    sc = outcome.score
    assert r.passed == sc.passed and r.result == "completed"
    assert (r.targets_true, r.targets_found, r.targets_inspected) == (1, 1, sc.inspected)
    assert r.coverage_pct == round(sc.coverage.truth_pct, 3)
    assert r.real_time_factor == round(outcome.mission_s / outcome.wall_s, 2)
    assert r.worker == "w0" and r.attempts == 1


def test_a_mission_without_a_report_is_a_row_with_its_reason_and_never_passes():
    r = table.row(*failed("hung"))
    assert not r.passed and r.result == "timeout" and r.reason
    assert r.targets_true is None and r.real_time_factor is None


def test_saved_missions_are_read_back_and_a_torn_row_is_flown_again(tmp_path: Path):
    for m, o in (flown(), failed("hung")):
        table.save(tmp_path, o, table.row(m, o, attempts=2 if m.name == "hung" else 1))
    assert (tmp_path / "flat" / "report.json").exists()
    assert (tmp_path / "flat" / "logs" / "flat.log").read_bytes() == b"{}\n"
    assert (tmp_path / "flat" / "score.json").exists()
    (tmp_path / "torn").mkdir()
    (tmp_path / "torn" / table.ROW_FILE).write_text('{"name": "torn", "se')
    have = table.done(tmp_path)
    assert sorted(have) == ["flat", "hung"] and have["hung"].attempts == 2
    assert not list(tmp_path.rglob("*.tmp"))


def test_the_table_has_every_column_and_a_row_a_mission(tmp_path: Path):
    rows = [table.row(*flown()), table.row(*failed("hung"))]
    path = table.write_csv(tmp_path, rows)
    with path.open() as f:
        got = list(csv.DictReader(f))
    assert list(got[0]) == list(CampaignRow.model_fields)
    assert [g["name"] for g in got] == ["flat", "hung"]
    assert got[1]["targets_true"] == "" and got[1]["result"] == "timeout"
    back = {k: (v or None) for k, v in got[0].items()} | {"reason": got[0]["reason"]}
    assert CampaignRow.model_validate(back) == rows[0]


def test_the_summary_gives_the_pass_rate_the_failures_and_its_plots(tmp_path: Path):
    m, o = flown()
    for mm, oo in ((m, o), failed("hung"), failed("bad", "invalid")):
        table.save(tmp_path, oo, table.row(mm, oo))
    rows = list(table.done(tmp_path).values())
    path = summary.write(tmp_path, rows, table.scores(tmp_path, rows), wall_s=123.0)
    text = path.read_text()
    passed = sum(r.passed for r in rows)
    assert text.startswith(f"# Campaign: {passed} of 3 missions passed")
    assert "| hung |" in text and "| bad |" in text
    for name, _, _ in summary.PLOTS:
        png = tmp_path / "plots" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"(plots/{name}.png)" in text
