"""The mission map of `auv run --plot`, drawn as the paper's figures are.

Plan view: the survey area, the survey track, the area the soundings covered, the targets
and gaps found, the extended (planned) path and the trajectory flown after the handover.
Beside it the depth profile over time, with the seabed under the vehicle, the inspection
depths and the survey depth.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no screen on a vehicle, nor in CI

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon as PolygonPatch

from runtime.mission.coverage import CoverageGrid
from schemas.report import MissionReport
from schemas.scenario import Scenario


def _box(center, size, yaw_deg) -> np.ndarray:
    """Corners [n, e] of an oriented rectangle."""
    length, width = size[0], size[1]
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    along, across = np.array([c, s]), np.array([-s, c])
    return np.array([np.asarray(center) + sa * length / 2 * along + sc * width / 2 * across
                     for sa, sc in ((1, 1), (1, -1), (-1, -1), (-1, 1))])


def draw_map(report: MissionReport, scenario: Scenario, coverage: CoverageGrid,
             path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, (ax, prof) = plt.subplots(1, 2, figsize=(15, 7.5),
                                   gridspec_kw={"width_ratios": [1.25, 1]})
    _plan_view(ax, report, scenario, coverage)
    _depth_profile(prof, report, scenario)
    fig.tight_layout()
    # What the map marks, also in words in the file (PNG text), for readers and checks.
    marked = "; ".join(f"T{t.id} at [{t.center[0]:.1f}, {t.center[1]:.1f}] found in the "
                       f"{t.found_in or 'survey'} at t = {t.found_t or 0:.0f} s"
                       for t in report.targets)
    fig.savefig(path, dpi=110, metadata={"Title": f"{report.scenario}: {report.result}",
                                         "Description": f"targets: {marked or 'none'}"})
    plt.close(fig)
    return path


def _plan_view(ax, report: MissionReport, scenario: Scenario, coverage: CoverageGrid) -> None:
    """East to the right and north up (x = east, y = north): the coverage, the survey area
    and track, the planned path, the track flown after the handover, gaps and targets."""
    cov = np.where(coverage.inside, coverage.covered.astype(float), np.nan)
    ext = [coverage.origin[1], coverage.origin[1] + coverage.shape[1] * coverage.cell_m,
           coverage.origin[0], coverage.origin[0] + coverage.shape[0] * coverage.cell_m]
    ax.imshow(cov, origin="lower", extent=ext, cmap="Blues", vmin=-0.6, vmax=1.6,
              interpolation="nearest", alpha=0.55)
    area = np.asarray([*scenario.survey.area, scenario.survey.area[0]])
    ax.plot(area[:, 1], area[:, 0], "k-", lw=1.5, label="survey area")
    traj = np.array([r[:4] for r in report.trajectory], dtype=float) if report.trajectory \
        else np.zeros((0, 4))
    t_handover = report.handover.survey_end_t
    if len(traj):
        survey = traj[:, 0] <= (t_handover if t_handover is not None else np.inf)
        ax.plot(traj[survey, 2], traj[survey, 1], color="0.45", lw=0.8, label="survey track")
    for k, entry in enumerate(report.plan):
        pts = np.asarray(entry.path)
        if len(pts):
            ax.plot(pts[:, 1], pts[:, 0], color="tab:orange", lw=2.2, alpha=0.55,
                    label="extended path (planned)" if k == 0 else None)
    if len(traj) and t_handover is not None:
        after = traj[:, 0] >= t_handover
        ax.plot(traj[after, 2], traj[after, 1], color="tab:red", lw=1.0,
                label="flown after handover")
    _navigation(ax, report, traj)
    for k, g in enumerate(report.gaps):
        poly = np.asarray(g.polygon)
        ax.add_patch(PolygonPatch(poly[:, ::-1], closed=True, fill=False, ec="tab:purple",
                                  lw=1.5, ls="--", label="gaps found" if k == 0 else None))
    _targets(ax, report)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(f"{report.scenario}: {report.result}, coverage {report.coverage.survey_pct:.1f}%"
                 f" -> {report.coverage.final_pct:.1f}%")
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    ax.grid(alpha=0.3)


# The navigation's track is drawn when it strays from the truth by more than this: a line
# on top of the track says nothing.
NAVIGATION_DRAWN_M = 0.5


def _navigation(ax, report: MissionReport, traj: np.ndarray) -> None:
    """Where the vehicle believed it flew, beside where it flew (targets, gaps and plans are
    in its navigation frame), when the report has the truth and the two differ."""
    if report.trajectory_source != "truth" or len(report.navigation) != len(traj):
        return
    nav = np.asarray(report.navigation, dtype=float)
    if not len(nav) or np.hypot(*(nav[:, 1:3] - traj[:, 1:3]).T).max() < NAVIGATION_DRAWN_M:
        return
    ax.plot(nav[:, 2], nav[:, 1], color="tab:cyan", lw=0.8, ls=":",
            label="navigation (as the vehicle believed)")


def _targets(ax, report: MissionReport) -> None:
    labelled = set()
    for t in report.targets:
        # Targets the backseat's own passes found stand out from the survey's.
        late = t.found_in not in (None, "survey")
        face, edge = ("tab:orange", "saddlebrown") if late else ("tab:green", "darkgreen")
        label = (f"targets found during the {t.found_in}" if late else "targets found")
        corners = _box(t.center, t.size, t.yaw)
        ax.add_patch(PolygonPatch(corners[:, ::-1], closed=True, fc=face, ec=edge, alpha=0.8,
                                  label=None if label in labelled else label))
        labelled.add(label)
        when = f" ({t.found_in}, t = {t.found_t:.0f} s)" if late else ""
        ax.annotate(f"T{t.id}{when}", (t.center[1], t.center[0]), xytext=(6, 6),
                    textcoords="offset points", fontsize=9, color=edge)


def _depth_profile(prof, report: MissionReport, scenario: Scenario) -> None:
    """Depth over mission time, with the seabed under the vehicle, the inspection depths,
    the survey depth and the handover."""
    t_handover = report.handover.survey_end_t
    rows = [r for r in report.trajectory if r[4] is not None]
    if rows:
        tt = np.array([r[0] for r in rows])
        depth = np.array([r[3] for r in rows])
        seabed = depth + np.array([r[4] for r in rows])
        prof.fill_between(tt, seabed, seabed.max() + 5, color="tan", alpha=0.6, label="seabed")
        prof.plot(tt, depth, color="tab:blue", lw=1.0, label="vehicle depth")
        prof.axhline(scenario.survey.depth, color="0.5", ls=":", lw=1, label="survey depth")
        for k, t in enumerate(report.targets):
            prof.axhline(t.top_depth - scenario.inspection.target_clearance, color="tab:green",
                         ls="--", lw=0.8, label="inspection depths" if k == 0 else None)
        if t_handover is not None:
            prof.axvline(t_handover, color="tab:red", lw=0.8, label="handover")
        prof.invert_yaxis()
    prof.set_xlabel("mission time (s)")
    prof.set_ylabel("depth (m)")
    lim = report.limits
    prof.set_title("flown: no record from the frontseat" if lim is None else
                   f"flown: max |vertical speed| {lim.max_vertical_speed:.2f} m/s, "
                   f"min altitude {lim.min_altitude if lim.min_altitude is not None else 0:.1f} m")
    prof.legend(loc="lower left", fontsize=8)
    prof.grid(alpha=0.3)
