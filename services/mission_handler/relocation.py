"""Targets found again, and the drift they show: when the navigation states an uncertainty, each
inspection pass gets a sighting line beside it first. Once the sighting is flown the detector
is asked where the target is now (in today's navigation frame); the pass goes there, and the
shift from where the survey saw it updates the drift estimate (drift.py). Everything not yet
flown is aimed with that estimate: passes at where their targets should be now, fill lanes
where their gaps really are, widened by what the estimate may still be off by.
"""

from __future__ import annotations

import math
from typing import Any

from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectedTarget, DetectRequest, RelocateRequest, Relocation
from schemas.mission import MissionCheckpoint, SubareaState
from schemas.nav import DriftEstimate, NavState, RelocationOutcome
from services.mission_handler import drift
from services.mission_handler.actions import AskRelocate, Now, Outbox, PublishDrift
from services.mission_handler.params import HandlerParams
from services.mission_handler.subareas import (
    Subarea,
    aimed_gap,
    fill_lanes,
    inspection,
    sight_label,
    sighting,
)

# Below this stated uncertainty (1-sigma, m) at the survey's end, a target is where the survey
# saw it, to well within the 2 m a pass must land: no sighting is worth its detour.
SIGHT_ABOVE_SIGMA_M = 0.5
SEARCH_SIGMAS = 3.0  # the target is looked for this many sigmas of the drift round
SEARCH_MARGIN_M = 4.0  # and this much more: the boxes' own jitter
WIDEN_SIGMAS = 2.0  # fill lanes reach this many sigmas of the drift past their gap
SOUNDINGS_BEFORE_MISSION_S = 60.0  # a sighting uses the pings of its line and of this before it
# A box seen again says where the object is along its axis only when it is as long as the
# survey's within this much: its centre is then off by at most half of it.
ALONG_LENGTH_SLACK_M = 2.0
WHOLE_RATIO = 3.0  # a box seen this many times the survey's footprint is a whole of a part


def _along(made: Subarea, was: SubareaState) -> Subarea:
    """A pass made again, flown the way the tour had it."""
    (a, b), = made.lines
    (p, q), = was.lines
    same = (b[0] - a[0]) * (q[0] - p[0]) + (b[1] - a[1]) * (q[1] - p[1]) >= 0
    return made if same else made.reversed()


def _top(target: DetectedTarget, found: Relocation) -> float:
    """The shallowest top either view saw: a part seen by the survey may lack the top, and a
    pass set from too deep a top would come closer than the clearance."""
    return min(target.top_depth_m, found.top_depth_m if found.top_depth_m is not None
               else target.top_depth_m)


def _as_found(target: DetectedTarget, found: Relocation) -> bool:
    """Whether the box seen is the one the survey found, not a larger whole of a part."""
    if found.size_m is None:
        return True
    ratio = (found.size_m[0] * found.size_m[1]) / max(target.size_m[0] * target.size_m[1], 1e-6)
    return ratio <= WHOLE_RATIO


def _measured(target: DetectedTarget, found: Relocation,
              predicted_m: tuple[float, float]) -> tuple[float, float]:
    """The shift a sighting measured. Across the target's long axis it is the box's; along it
    only when the box seen is as long as the one the survey found: one line beside a long
    object whose top fills whole cells may see a shorter box, whose centre then says nothing
    of where the object is along its axis (there the drift estimate stands)."""
    assert found.center_m is not None
    u = (math.cos(target.yaw_rad), math.sin(target.yaw_rad))
    v = (-u[1], u[0])
    dn, de = found.center_m[0] - target.center_m[0], found.center_m[1] - target.center_m[1]
    across = dn * v[0] + de * v[1]
    along = dn * u[0] + de * u[1]
    if found.size_m is not None and abs(found.size_m[0] - target.size_m[0]) \
            > ALONG_LENGTH_SLACK_M:
        along = predicted_m[0] * u[0] + predicted_m[1] * u[1]
    return (along * u[0] + across * v[0], along * u[1] + across * v[1])


class Relocations:
    def __init__(self, params: HandlerParams, state: MissionCheckpoint, out: Outbox,
                 log: Any) -> None:
        self.params = params
        self.spec = params.mission
        self.state = state
        self.out = out
        self.log = log
        self.asked: str | None = None  # the label of the sighting whose answer is awaited
        self.asked_t_s = 0.0

    @property
    def on(self) -> bool:
        return self.state.drift is not None

    def begin(self, nav: NavState | None) -> None:
        """At the survey's end: estimate the drift from here on, if the navigation says it may
        matter (and the mission is let to)."""
        sigma = nav.position_sigma_m if nav is not None else None
        if not self.params.relocate or sigma is None or sigma <= SIGHT_ABOVE_SIGMA_M:
            return
        self.state.drift = drift.start(sigma)
        report = self.state.detection
        self.state.drift.survey_targets = list(report.targets) if report is not None else []
        self.log.info("drift_estimate_on", nav_sigma_m=round(sigma, 2))

    def add_sightings(self, here: tuple[float, float], labels: set[str] | None = None) -> None:
        """A sighting line before each inspection pass of the tour still to fly (or only those
        `labels`), on the side the vehicle comes from; the pass waits for its answer. The
        lines are in the survey's frame, aimed with the drift when they are planned."""
        if not self.on:
            return
        targets = self._targets()
        out: list[SubareaState] = []
        for s in self.state.subareas:
            target = targets.get(s.ref_id)
            if s.kind == "inspect" and s.status == "pending" and target is not None \
                    and (labels is None or s.label in labels):
                sight = sighting(Subarea.of(s), target, self.spec, toward=here)
                out.append(sight.as_state())
                s.awaits_sighting = True
            out.append(s)
            here = s.lines[-1][1][:2]
        self.state.subareas = out

    def again(self, passes: list[SubareaState], here: tuple[float, float]) -> None:
        """Passes made over a whole target (its pieces merged, or after a pass that ran off
        it), each sighted first. The target is looked for as now reported, a box that mixes
        in soundings the drift estimate filed: what the sighting sees of it moves the pass
        but measures no drift."""
        if not self.on or not passes:
            return
        assert self.state.drift is not None
        ids = {s.ref_id for s in passes}
        d = self.state.drift
        d.survey_targets = [t for t in d.survey_targets if t.id not in ids]
        self.add_sightings(here, {s.label for s in passes})

    def predict(self, nav: NavState | None) -> None:
        if self.on and nav is not None and nav.position_sigma_m is not None:
            assert self.state.drift is not None
            drift.predict(self.state.drift, nav.position_sigma_m)

    def detect_request(self, request: DetectRequest) -> DetectRequest:
        """A detection files its new soundings back into the survey's frame."""
        if not self.on:
            return request
        assert self.state.drift is not None
        return request.model_copy(update={"drift_shift_m": self.state.drift.shift_m})

    # -- aiming what is still to fly ------------------------------------------------------

    def aim(self, sub: SubareaState, bathymetry: BathymetryModel | None) -> None:
        """Just before a subarea is planned: its lines where the drift estimate puts what it
        is for (a sighted pass is already where its target was seen)."""
        if not self.on or (sub.kind == "inspect" and self._sighted(sub.ref_id)):
            return
        d = self.state.drift
        assert d is not None
        report = self.state.detection
        gap = next((g for g in report.gaps if g.id == sub.ref_id), None) \
            if report is not None and sub.kind == "fill" else None
        if gap is not None:
            widen = WIDEN_SIGMAS * drift.sigma_m(d)
            lines = fill_lanes(aimed_gap(gap, d.shift_m, widen), self.spec, bathymetry).lines
            sub.lines = [tuple(line) for line in lines]  # type: ignore[misc]
            self.log.info("subarea_aimed", label=sub.label, shift_m=list(d.shift_m),
                          widen_m=round(widen, 2), lanes=len(lines))
        else:
            dn, de = d.shift_m[0] - sub.shift_m[0], d.shift_m[1] - sub.shift_m[1]
            sub.lines = [tuple((p[0] + dn, p[1] + de, p[2]) for p in line)  # type: ignore
                         for line in sub.lines]
            self.log.info("subarea_aimed", label=sub.label, shift_m=list(d.shift_m))
        sub.shift_m = d.shift_m

    # -- the sighting's answer ------------------------------------------------------------

    def waiting(self, sub: SubareaState, now: Now) -> bool:
        """Whether this pass still waits for its sighting: asked for once the sighting is
        flown (again after a restart, whose question was lost), released at once if the
        sighting was skipped."""
        if not sub.awaits_sighting:
            return False
        sight = next((s for s in self.state.subareas if s.label == sight_label(sub.label)),
                     None)
        if sight is None or sight.status == "skipped":
            self._release(sub.ref_id, None, now, "its sighting was not flown"
                          + (f" ({sight.reason})" if sight is not None else ""))
            return False
        if sight.status == "done" and self.asked is None:
            self.sighted(sight, now)
        return sub.awaits_sighting

    def sighted(self, sight: SubareaState, now: Now) -> None:
        """A sighting line is flown: ask the detector where its target is now."""
        target = self._targets().get(sight.ref_id)
        if not self.on or target is None:
            self._release(sight.ref_id, None, now, "its target is no longer reported")
            return
        d = self.state.drift
        assert d is not None
        length = math.dist(sight.lines[0][0][:2], sight.lines[0][1][:2])
        expected = self._moved(target).center_m
        request = RelocateRequest(
            t_s=now.t_s, target_id=target.id, expected_m=expected,
            search_radius_m=SEARCH_SIGMAS * drift.sigma_m(d) + SEARCH_MARGIN_M,
            size_m=target.size_m, yaw_rad=target.yaw_rad,
            since_t_s=max(now.t_s - length / self.spec.vehicle.speed
                          - SOUNDINGS_BEFORE_MISSION_S, 0.0))
        self.asked, self.asked_t_s = sight.label, now.t_s
        self.out.put(AskRelocate(request))
        self.log.info("relocate_asked", target=target.id, expected_m=[round(v, 1) for v in
                      expected], radius_m=round(request.search_radius_m, 1))

    def answered(self, target_id: int, found: Relocation | None, reason: str,
                 now: Now) -> None:
        self.asked = None
        if found is not None and found.seen and found.center_m is not None:
            self._release(target_id, found, now, "")
        else:
            self._release(target_id, None, now, reason or (found.reason if found else ""))

    def _release(self, target_id: int, found: Relocation | None, now: Now, why: str) -> None:
        """The pass of this target, made where it is now, and let be planned."""
        sub = next((s for s in self.state.subareas if s.kind == "inspect"
                    and s.ref_id == target_id and s.awaits_sighting), None)
        target = self._targets().get(target_id)
        d = self.state.drift
        if sub is None:
            return
        sub.awaits_sighting = False
        if target is None or d is None:
            self.out.save()
            return
        surveyed = any(t.id == target_id for t in d.survey_targets)
        if found is not None and found.center_m is not None \
                and not (surveyed and _as_found(target, found)):
            # Seen whole where the survey saw a part, or a box not the survey's own: the pass
            # goes over what is seen, but the two centres measure no drift.
            measured = None
            why = why or ("seen whole where the survey saw a part of it" if surveyed else
                          "looked for as a whole, after its pieces' passes") \
                + ": no measure of the drift"
            seen = target.model_copy(update={"center_m": found.center_m,
                                             "size_m": found.size_m or target.size_m,
                                             "top_depth_m": _top(target, found)})
            self.log.info("target_relocated", id=target_id, whole=True,
                          pass_center_m=[round(v, 2) for v in found.center_m],
                          points=found.points)
        elif found is not None and found.center_m is not None:
            measured = _measured(target, found, d.shift_m)
            innovation = drift.update(d, measured)
            seen = target.model_copy(update={"center_m": (target.center_m[0] + measured[0],
                                                          target.center_m[1] + measured[1]),
                                             "top_depth_m": _top(target, found)})
            self.log.info("target_relocated", id=target_id,
                          shift_m=round(math.hypot(*measured), 2),
                          shift_ne_m=[round(v, 2) for v in measured],
                          innovation_m=round(math.hypot(*innovation), 2),
                          drift_m=[round(v, 2) for v in d.shift_m],
                          drift_sigma_m=round(drift.sigma_m(d), 2), points=found.points)
        else:
            measured = None
            seen = self._moved(target)
            self.log.warning("target_not_seen", id=target_id, reason=why[:200],
                             pass_center_m=[round(v, 1) for v in seen.center_m])
        sub.lines = [tuple(line) for line in _along(inspection(seen, self.spec), sub).lines]
        # The frame the pass is in, from the survey's: what a later report is measured from.
        sub.shift_m = measured if measured is not None else d.shift_m
        d.relocations.append(RelocationOutcome(
            target_id=target_id, t_s=now.t_s, seen=found is not None and found.seen,
            shift_m=measured,
            pass_center_m=seen.center_m, reason=why[:300]))
        self.out.put(PublishDrift(self.estimate(now.t_s)))
        self.out.save()

    def estimate(self, t_s: float) -> DriftEstimate:
        d = self.state.drift
        assert d is not None
        return DriftEstimate(t_s=t_s, shift_m=d.shift_m, sigma_m=drift.sigma_m(d),
                             updates=d.updates, relocations=list(d.relocations))

    # -- what it knows --------------------------------------------------------------------

    def _targets(self) -> dict[int, DetectedTarget]:
        """The targets reported, each the survey saw as the survey saw it: later reports mix
        in soundings of other moments (a sighting begun, say), which may move or split a box;
        the survey's is what a shift is measured from."""
        report, d = self.state.detection, self.state.drift
        latest = {t.id: t for t in report.targets} if report is not None else {}
        surveyed = {t.id: t for t in d.survey_targets} if d is not None else {}
        return {**latest, **{k: t for k, t in surveyed.items() if k in latest}}

    def _sighted(self, target_id: int) -> bool:
        d = self.state.drift
        return d is not None and any(r.target_id == target_id for r in d.relocations)

    def _moved(self, target: DetectedTarget) -> DetectedTarget:
        """Where a target the survey saw should be now, by the drift estimate."""
        d = self.state.drift
        if d is None:
            return target
        n, e = target.center_m
        return target.model_copy(update={"center_m": (n + d.shift_m[0], e + d.shift_m[1])})
