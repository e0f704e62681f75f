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
from services.mission_handler.subareas import Point3, inspection, subareas


class Tour:
    def __init__(self, state: MissionCheckpoint, spec: MissionSpec, log: Any) -> None:
        self.state = state  # the subareas live in the checkpoint
        self.spec = spec
        self.log = log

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

    def update(self, report: DetectionReport, begun: SubareaState | None) -> None:
        """A detection after the subareas were made."""
        self.state.detection = report
        self.add_inspections(report, begun)

    def add_inspections(self, report: DetectionReport, begun: SubareaState | None) -> None:
        """An inspection pass for each target no subarea has inspected or will (never one
        twice), flown next: the vehicle is near where it was found. `begun`: the subarea
        being planned now."""
        subs = self.subareas
        # Pieces of one object, merged: its target is inspected if a pass of any of them has
        # begun (being planned, flown or done); else every pass not begun, each made from a
        # piece's box, gives way to one made from the whole target's.
        joined = report.merged

        def group(ref_id: int) -> int:
            return joined.get(ref_id, ref_id)

        merged = set(joined) | set(joined.values())
        covered = {group(s.ref_id) for s in subs if s.kind == "inspect" and s.ref_id in merged
                   and (s is begun or s.status != "pending")}
        for k in [k for k, s in enumerate(subs) if s.kind == "inspect" and s is not begun
                  and s.status == "pending" and s.ref_id in merged][::-1]:
            self.log.info("target_merged", id=subs[k].ref_id, into=group(subs[k].ref_id),
                          inspected=group(subs[k].ref_id) in covered)
            del subs[k]
        known = {group(s.ref_id) for s in subs if s.kind == "inspect"}
        fresh = [t for t in report.targets if t.id not in known]
        at = next((k for k, s in enumerate(subs) if s.status == "pending"), len(subs))
        for t in fresh:
            subs.insert(at, inspection(t, self.spec).as_state())
            at += 1
            self.log.info("target_new", id=t.id, found_in=t.found_in, t_s=t.found_t_s,
                          center_m=[round(c, 1) for c in t.center_m])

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
