"""IMC, the messages DUNE speaks, made and read with imcpy (the `dune` extra): the survey plan,
the handover maneuver, references, and the fields of DUNE's navigation we use.

The vehicle takes a command only when it is addressed to it (`dst`); FollowReference takes
references only from the source its maneuver names (`control_src`): this bridge's own id.
"""

from __future__ import annotations

import itertools

import imcpy

from dune_frontseat.survey_plan import HANDOVER_ID, Waypoint
from dune_frontseat.translate import Fix, ReferencePoint

BRIDGE_ID = 0x4A01  # this bridge's IMC address: any id DUNE's configuration does not use
ANY_ENTITY = 0xFF
SURVEY_PLAN_ID = "auv-survey"
BACKSEAT_PLAN_ID = "auv-backseat"  # FollowReference alone: control asked for again


def addressed(msg: imcpy.Message, vehicle_id: int) -> imcpy.Message:
    msg.src, msg.src_ent = BRIDGE_ID, ANY_ENTITY
    msg.dst, msg.dst_ent = vehicle_id, ANY_ENTITY
    msg.set_timestamp_now()
    return msg


def follow_reference(timeout_s: float, loiter_radius_m: float) -> imcpy.FollowReference:
    fr = imcpy.FollowReference()
    fr.control_src, fr.control_ent = BRIDGE_ID, ANY_ENTITY
    fr.timeout = float(timeout_s)
    fr.loiter_radius = float(loiter_radius_m)
    fr.altitude_interval = 0.0
    return fr


def _goto(w: Waypoint) -> imcpy.Goto:
    g = imcpy.Goto()
    g.lat, g.lon = w.lat_rad, w.lon_rad
    g.z, g.z_units = w.depth_m, imcpy.ZUnits.DEPTH
    g.speed, g.speed_units = w.speed_mps, imcpy.SpeedUnits.METERS_PS
    g.timeout = 0  # none: the mission timer is ours
    return g


def survey_plan(points: list[Waypoint], handover_timeout_s: float,
                loiter_radius_m: float) -> imcpy.PlanSpecification:
    """Waypoints in order, then FollowReference: reaching it is the survey's end, and DUNE's
    own timeout on it is the handover deadline."""
    spec = imcpy.PlanSpecification()
    spec.plan_id = SURVEY_PLAN_ID
    spec.description = "auv-backseat: programmed survey, then the backseat"
    spec.start_man_id = points[0].maneuver_id
    steps: list[tuple[str, imcpy.Message]] = [(w.maneuver_id, _goto(w)) for w in points]
    steps.append((HANDOVER_ID, follow_reference(handover_timeout_s, loiter_radius_m)))
    for mid, data in steps:
        pm = imcpy.PlanManeuver()
        pm.maneuver_id, pm.data = mid, data
        spec.maneuvers.append(pm)
    for (a, _), (b, _) in itertools.pairwise(steps):
        tr = imcpy.PlanTransition()
        tr.source_man, tr.dest_man, tr.conditions = a, b, "ManeuverIsDone"
        spec.transitions.append(tr)
    return spec


def backseat_plan(timeout_s: float, loiter_radius_m: float) -> imcpy.PlanSpecification:
    """The backseat's maneuver alone, under the same id as in the survey plan."""
    spec = imcpy.PlanSpecification()
    spec.plan_id = BACKSEAT_PLAN_ID
    spec.description = "auv-backseat: the backseat again"
    spec.start_man_id = HANDOVER_ID
    pm = imcpy.PlanManeuver()
    pm.maneuver_id, pm.data = HANDOVER_ID, follow_reference(timeout_s, loiter_radius_m)
    spec.maneuvers.append(pm)
    return spec


def start_plan(plan_id: str, arg: imcpy.Message, request_id: int) -> imcpy.PlanControl:
    pc = imcpy.PlanControl()
    pc.type = imcpy.PlanControl.TypeEnum.REQUEST
    pc.op = imcpy.PlanControl.OperationEnum.START
    pc.request_id, pc.plan_id, pc.flags, pc.arg = request_id, plan_id, 0, arg
    return pc


def stop_plan(request_id: int) -> imcpy.PlanControl:
    pc = imcpy.PlanControl()
    pc.type = imcpy.PlanControl.TypeEnum.REQUEST
    pc.op = imcpy.PlanControl.OperationEnum.STOP
    pc.request_id, pc.plan_id, pc.flags = request_id, "", 0
    return pc


def reference_message(p: ReferencePoint, done: bool = False) -> imcpy.Reference:
    """A point with depth and speed; `done` sets MANDONE, which ends the maneuver."""
    bits = imcpy.Reference.FlagsBits
    ref = imcpy.Reference()
    flags = bits.LOCATION | bits.Z | bits.SPEED
    if done:
        flags |= bits.MANDONE
    ref.flags = int(flags)
    ref.lat, ref.lon = p.lat_rad, p.lon_rad
    z = imcpy.DesiredZ()
    z.value, z.z_units = p.depth_m, imcpy.ZUnits.DEPTH
    ref.z = z
    speed = imcpy.DesiredSpeed()
    speed.value, speed.speed_units = p.speed_mps, imcpy.SpeedUnits.METERS_PS
    ref.speed = speed
    ref.radius = 0.0
    return ref


def fix_of(es: imcpy.EstimatedState) -> Fix:
    return Fix(lat_rad=es.lat, lon_rad=es.lon, x_m=es.x, y_m=es.y, depth_m=es.depth,
               psi_rad=es.psi, u_mps=es.u, vz_mps=es.vz, r_rps=es.r)
