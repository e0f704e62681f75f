"""The entry point: a mission report scored against its scenario's ground truth, and whether
it passed (design 5: every target found and inspected at its clearance, the area covered,
the limits kept, no fall-back to the idle circle) with the reasons when not.
"""

from __future__ import annotations

from schemas.report import MissionReport
from schemas.scenario import Scenario
from schemas.score import CoverageScore, Score, TargetScore
from scoring.coverage import truth_coverage
from scoring.inspection import closest_pass
from scoring.limits import limits, loiters
from scoring.targets import height_m, match, recall_by_height
from scoring.tracks import Track, drift
from sim_frontseat.payload.world import World

# Design 5 asks for the whole area; in truth, a cell at the area's edge that the drifted
# lanes graze may stay empty, so a campaign asks for this much unless told otherwise.
MIN_COVERAGE_PCT = 99.0


def score(report: MissionReport, scenario: Scenario, *,
          min_coverage_pct: float = MIN_COVERAGE_PCT, loiter_ok: bool = False,
          sample_spacing_m: float | None = None) -> Score:
    """Score `report` against `scenario`'s truth. `min_coverage_pct`: the coverage in truth
    it must reach to pass; `loiter_ok`: a LOITER (a fault test's) does not fail it;
    `sample_spacing_m`: how far apart the soundings cast for coverage may be (default a third
    of gap_cell, scoring/coverage.py)."""
    world = World(scenario)
    track = Track.of(report)
    matches, false = match(scenario.targets, report.targets, track)
    clearance = scenario.inspection.target_clearance
    targets = []
    for i, t in enumerate(scenario.targets):
        top = float(world.depth_below(t.center[0], t.center[1]))
        depth = top - clearance
        p = closest_pass(track, t.center[0], t.center[1], depth)
        m = matches.get(i)
        targets.append(TargetScore(
            index=i, kind=t.kind, center_m=t.center, height_m=height_m(t), found=m is not None,
            report_id=None if m is None else report.targets[m.report].id,
            report_distance_m=None if m is None else m.distance_m,
            match_radius_m=None if m is None else m.radius_m,
            nav_error_at_found_m=None if m is None else m.nav_error_m,
            clearance_depth_m=depth, inspected=p.inspected, pass_distance_m=p.distance_m,
            pass_depth_error_m=p.depth_error_m, pass_t_s=p.t_s))
    cov = truth_coverage(track, scenario, report.timeline, world, sample_spacing_m)
    coverage = CoverageScore(
        truth_pct=cov.percent(), reported_final_pct=report.coverage.final_pct, cells=cov.cells,
        covered_cells=int(cov.covered.sum()), pings_cast=cov.pings_cast, pings=cov.pings,
        beams_cast=cov.beams_cast, sample_spacing_m=cov.sample_spacing_m)
    flown = limits(report, scenario.vehicle)
    idle = loiters(report.timeline)
    found = [t.found for t in targets]

    reasons = []
    if report.result != "completed":
        reasons.append(f"result {report.result}: {report.reason}")
    reasons += [f"true target {t.index} at [{t.center_m[0]:.1f}, {t.center_m[1]:.1f}] not "
                "found" for t in targets if not t.found]
    for t in targets:
        if t.inspected:
            continue
        how = ("the track never came within the depth band of its clearance depth "
               f"{t.clearance_depth_m:.1f} m" if t.pass_distance_m is None else
               f"the closest pass at its clearance depth was {t.pass_distance_m:.1f} m off")
        reasons.append(f"true target {t.index} not inspected: {how}")
    reasons += [f"false detection: reported target {f.report_id} at [{f.center[0]:.1f}, "
                f"{f.center[1]:.1f}]" + ("" if f.duplicate_of is None else
                                          f" (a second report of true target {f.duplicate_of})")
                for f in false]
    if coverage.truth_pct < min_coverage_pct:
        reasons.append(f"coverage in truth {coverage.truth_pct:.1f} % < {min_coverage_pct} %")
    reasons += [f"{lim.name} flown {lim.flown} beyond the limit {lim.limit}"
                for lim in flown if not lim.kept]
    if idle and not loiter_ok:
        reasons.append(f"{len(idle)} LOITER(s), the first at t = {idle[0].t:.0f} s: "
                       f"{idle[0].reason}")
    return Score(
        scenario=report.scenario, result=report.result,
        trajectory_source=report.trajectory_source, passed=not reasons, reasons=reasons,
        targets=targets, recall=sum(found) / len(found) if found else None,
        recall_by_height=recall_by_height([t.height_m for t in targets], found),
        false_detections=false, inspected=sum(t.inspected for t in targets), coverage=coverage,
        limits=flown, loiters=idle, drift=drift(track))
