"""The subareas to fly, in order, with where each stands (pending, planned, done, skipped):
made from the survey's detection, added to when a later detection shows a new target,
marked done as the follower finishes their last path."""

from __future__ import annotations

from collections.abc import Set
from typing import Any

from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectionReport
from schemas.mission import MissionCheckpoint, MissionSpec, MissionStatus, Phase, SubareaState
from services.mission_handler.ordering import order
from services.mission_handler.subareas import (
    Point3,
    inspection,
    pass_again,
    pass_offset_m,
    subareas,
)

# A pass farther than this from its target's centre, as later reported, did not inspect it:
# half the 2 m within which the pass must land in truth, the rest left to the navigation.
PASS_OFF_M = 1.0
PASSES_MAX = 2  # passes of one target at most: a second is made over what the first showed


class Tour:
    def __init__(self, state: MissionCheckpoint, spec: MissionSpec, log: Any,
                 follow_moves: bool = True) -> None:
        self.state = state  # the subareas live in the checkpoint
        self.spec = spec
        self.log = log
        # Whether a target whose box moved off its pass gets another (what a drifting frame
        # does to a box seen again): off with the relocation (params.relocate). A whole made
        # of pieces gets one either way: that is the detection's, not the drift's.
        self.follow_moves = follow_moves

    @property
    def subareas(self) -> list[SubareaState]:
        return self.state.subareas

    def make(self, report: DetectionReport, bathymetry: BathymetryModel | None,
             here: Point3 | None, climb_slope: float) -> None:
        """The survey's detection: a subarea for each target and gap, ordered from `here`
        (where the path ahead ends)."""
        self.state.detection = report
        found = subareas(report.targets, report.gaps, self.spec, bathymetry)
        start = here if here else found[0].entry if found else (0.0, 0.0, 0.0)
        tour = order(start, found, climb_slope=climb_slope)
        self.state.subareas = [s.as_state() for s in tour]
        self.log.info("subareas", order=[s.label for s in tour])

    def pending(self) -> SubareaState | None:
        return next((s for s in self.subareas if s.status == "pending"), None)

    def any_planned(self) -> bool:
        return any(s.status == "planned" for s in self.subareas)

    def all_planned(self) -> bool:
        return all(s.status != "pending" for s in self.subareas)

    def flown(self, s: SubareaState, done: Set[str]) -> bool:
        return bool(s.path_ids) and s.path_ids[-1] in done

    def mark_done(self, done: Set[str]) -> list[SubareaState]:
        """Planned subareas whose last path is flown become done; returns them."""
        finished = [s for s in self.subareas if s.status == "planned" and self.flown(s, done)]
        for s in finished:
            s.status = "done"
            self.log.info("subarea_done", label=s.label)
        return finished

    def replan_unflown(self, done: Set[str]) -> None:
        """After a take-back: what was planned and not flown is planned again, as its paths
        are about to be replaced."""
        for s in self.subareas:
            if s.status == "planned" and not self.flown(s, done):
                s.status = "pending"

    def planned(self, sub: SubareaState, path_ids: list[str]) -> None:
        sub.status = "planned"
        sub.path_ids = path_ids

    def skip(self, sub: SubareaState, reason: str, lines_sent: int) -> None:
        # Lines already sent stay queued: they are flyable, and the tail is theirs.
        sub.status, sub.reason = "skipped", reason
        self.log.warning("subarea_skipped", label=sub.label, reason=sub.reason,
                         lines_sent=lines_sent)

    def update(self, report: DetectionReport,
               begun: SubareaState | None) -> list[SubareaState]:
        """A detection after the subareas were made; returns the passes it made over a whole
        target in place of its pieces' (see add_inspections)."""
        before = self.state.detection.merged if self.state.detection is not None else {}
        self.state.detection = report
        return self.add_inspections(report, begun, before)

    def add_inspections(self, report: DetectionReport, begun: SubareaState | None,
                        before: dict[int, int] | None = None) -> list[SubareaState]:
        """An inspection pass for each target no subarea has inspected or will, flown next:
        the vehicle is near where it was found. `begun`: the subarea being planned now.

        Pieces of one object, newly merged (not in `before`, the last report's merges): the
        passes and sightings not begun, each made from a piece's box, give way to one made
        from the whole target's. A pass begun (planned, flown or done) inspects its target
        only if it runs over the target's centre as now reported; if none did, the target
        gets another (unless `follow_moves` is off and the target is no whole of pieces).
        Returns the passes made from a merged whole or again, which a drifting navigation
        sights first."""
        subs = self.subareas
        joined = report.merged

        def group(ref_id: int) -> int:
            return joined.get(ref_id, ref_id)

        new = {k: v for k, v in joined.items() if (before or {}).get(k) != v}
        merged = set(new) | set(new.values())
        begun_passes: dict[int, list[SubareaState]] = {}
        for s in subs:
            if s.kind == "inspect" and (s is begun or s.status != "pending"):
                begun_passes.setdefault(group(s.ref_id), []).append(s)
        for k in [k for k, s in enumerate(subs) if s.kind in ("inspect", "sight")
                  and s is not begun and s.status == "pending" and s.ref_id in merged][::-1]:
            if subs[k].kind == "inspect":
                self.log.info("target_merged", id=subs[k].ref_id, into=group(subs[k].ref_id),
                              pass_begun=group(subs[k].ref_id) in begun_passes)
            del subs[k]
        known = {group(s.ref_id) for s in subs if s.kind == "inspect"}
        to_come = {group(s.ref_id) for s in subs if s.kind == "inspect"
                   and s.status == "pending" and s is not begun}
        made: list[tuple[SubareaState, bool]] = []  # each pass, and whether it is sighted
        for t in report.targets:
            if t.id not in known:
                made.append((inspection(t, self.spec).as_state(), t.id in merged))
                self.log.info("target_new", id=t.id, found_in=t.found_in, t_s=t.found_t_s,
                              center_m=[round(c, 1) for c in t.center_m])
            elif t.id in begun_passes and t.id not in to_come \
                    and (self.follow_moves or t.id in joined.values()):
                passes = begun_passes[t.id]
                off_m = min(pass_offset_m(s, t) for s in passes)
                if off_m <= PASS_OFF_M:
                    continue
                if len(passes) >= PASSES_MAX:
                    self._unfinished(f"target {t.id}:", f"its last pass ran {off_m:.1f} m from "
                                     "its centre as last seen")
                    continue
                again = pass_again(inspection(t, self.spec), len(passes) + 1)
                made.append((again.as_state(), True))
                self.log.warning("target_passed_off", id=t.id, off_m=round(off_m, 2),
                                 passes=len(passes), again=again.label)
        at = next((k for k, s in enumerate(subs) if s.status == "pending"), len(subs))
        subs[at:at] = [state for state, _ in made]
        return [state for state, sighted in made if sighted]

    def _unfinished(self, what: str, why: str) -> None:
        """Said once in the mission's outcome, which is then partial."""
        if not any(u.startswith(what) for u in self.state.unfinished):
            self.state.unfinished.append(f"{what} {why}")
            self.log.warning("unfinished", what=what, why=why)

    def flying(self, path_id: str | None) -> SubareaState | None:
        """The subarea a path belongs to (None: a hold path, or none)."""
        if path_id is None:
            return None
        label = path_id.partition("/")[0]  # path ids are label/what/seq
        return next((s for s in self.subareas if s.label == label), None)

    def summary(self) -> str:
        subs = self.subareas
        done = sum(s.status == "done" for s in subs)
        skipped = [f"{s.label} ({s.reason})" for s in subs if s.status == "skipped"]
        text = f"{done} of {len(subs)} subareas done"
        text += f"; skipped: {', '.join(skipped)}" if skipped else ""
        return text + "".join(f"; {u}" for u in self.state.unfinished)

    def status(self, t_s: float, phase: Phase, path_id: str | None, planning: str | None,
               detail: str) -> MissionStatus:
        """Where the subareas stand, with the one flown (that of `path_id`) and the one being
        planned."""
        subs = self.subareas
        flying = self.flying(path_id)
        return MissionStatus(
            t_s=t_s, phase=phase, subareas_total=len(subs),
            subareas_done=sum(s.status == "done" for s in subs),
            subareas_skipped=sum(s.status == "skipped" for s in subs),
            current=flying.label if flying else None, planning=planning,
            detail=detail[:500], unfinished=list(self.state.unfinished))
