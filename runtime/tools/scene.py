"""The vehicle's messages drawn as Foxglove sees a scene: the seabed, targets, gaps, the survey,
the paths, the flown track and the vehicle, with plots and events beside them.

`Scene` takes our messages one at a time and returns what each changes, as (channel, message)
pairs of Foxglove's well-known types (schemas/foxglove.py); `current(channel)` is everything a
client needs that joins late. It knows nothing of a bus or a file, so the live bridge and the
recorder draw the same scene. Frames: `ned` (north, east, down: the mission's own numbers,
drawn as they are), under `map` (east, north, up, for display), and `vehicle` under `ned`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from schemas.base import Message
from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectionReport
from schemas.foxglove import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    DeletionType,
    FoxgloveMessage,
    FrameTransform,
    KeyValuePair,
    LinePrimitive,
    LineType,
    LocationFix,
    Log,
    LogLevel,
    NavPlot,
    PoseInFrame,
    ProgressPlot,
    Quaternion,
    SceneEntity,
    SceneEntityDeletion,
    ScenePoint3,
    ScenePose,
    SceneUpdate,
    SetpointPlot,
    StatePlot,
    TextPrimitive,
    Time,
    TriangleListPrimitive,
    Vector3,
)
from schemas.frontseat import FrontseatEvent, FrontseatStatus, Mode, SurveyPlan
from schemas.geodesy import LocalFrame
from schemas.log import LogRecord
from schemas.mission import MissionStatus, Phase
from schemas.nav import NavState, Setpoint
from schemas.planning import FollowPath, PathProgress

MAP, NED, VEHICLE = "map", "ned", "vehicle"

TF = "/tf"
POSE = "/vehicle/pose"
FIX = "/vehicle/fix"
SEABED = "/scene/seabed"
DETECTION = "/scene/detection"
SURVEY = "/scene/survey"
PATHS = "/scene/paths"
TRACK = "/scene/track"
MARKER = "/scene/vehicle"
NAV_PLOT = "/plot/nav"
SETPOINT_PLOT = "/plot/setpoint"
PROGRESS_PLOT = "/plot/progress"
STATE_PLOT = "/plot/state"
EVENTS = "/events"

CHANNELS: dict[str, type[FoxgloveMessage]] = {
    TF: FrameTransform, POSE: PoseInFrame, FIX: LocationFix, SEABED: SceneUpdate,
    DETECTION: SceneUpdate, SURVEY: SceneUpdate, PATHS: SceneUpdate, TRACK: SceneUpdate,
    MARKER: SceneUpdate, NAV_PLOT: NavPlot, SETPOINT_PLOT: SetpointPlot,
    PROGRESS_PLOT: ProgressPlot, STATE_PLOT: StatePlot, EVENTS: Log,
}
# Channels where only the newest message matters: a reader that falls behind may skip to it.
# (Not the state plot: a LOITER of a second must show in the mode's history.)
STATE_CHANNELS = frozenset({TF, POSE, FIX, NAV_PLOT, SETPOINT_PLOT, PROGRESS_PLOT})

Out = tuple[str, FoxgloveMessage]

# x north, y east, z down drawn in x east, y north, z up: half a turn about (1, 1, 0)/sqrt 2.
NED_IN_MAP = Quaternion(x=math.sqrt(0.5), y=math.sqrt(0.5), z=0.0, w=0.0)
# A cylinder's axis is its z; a quarter turn about y lays it along x, nose forward.
ALONG_X = Quaternion(y=math.sqrt(0.5), w=math.sqrt(0.5))

TRACK_STEP_M = 1.0  # a flown-track point every metre moved
TRACK_SEGMENT = 500  # points in one track entity: a long mission's track is sent in pieces
TRACK_EVERY_MISSION_S = 2.0  # between updates of the piece being flown
NAV_EVERY_MISSION_S = 0.2  # between vehicle poses (5 Hz): the nav itself is 10 Hz
# The vehicle drawn: an AsterX-sized torpedo, hull and nose cone.
HULL_M, NOSE_M, DIAMETER_M = 3.6, 0.9, 0.5

# What draws what: the message types that change the scene, and the method of each.
HANDLERS: dict[type[Message], str] = {
    SurveyPlan: "_survey", NavState: "_nav", BathymetryModel: "_seabed",
    DetectionReport: "_detection", FollowPath: "_path", PathProgress: "_progress",
    Setpoint: "_setpoint", FrontseatStatus: "_frontseat", MissionStatus: "_mission",
    FrontseatEvent: "_event", LogRecord: "_log",
}

MODE_ORDER = list(Mode)
PHASE_ORDER = list(Phase)
LEVELS = {"debug": LogLevel.DEBUG, "info": LogLevel.INFO, "warning": LogLevel.WARNING,
          "error": LogLevel.ERROR, "critical": LogLevel.FATAL}


def rgba(r: float, g: float, b: float, a: float = 1.0) -> Color:
    return Color(r=r, g=g, b=b, a=a)


SURVEY_COLOUR = rgba(0.6, 0.6, 0.6, 0.8)
TARGET_COLOUR = rgba(1.0, 0.45, 0.1, 0.75)
GAP_COLOUR = rgba(1.0, 0.15, 0.15, 1.0)
TRACK_COLOUR = rgba(1.0, 1.0, 1.0, 1.0)
VEHICLE_COLOUR = rgba(1.0, 0.85, 0.0, 1.0)
PATH_COLOURS = {"hold": rgba(0.7, 0.7, 0.7), "transit": rgba(0.3, 0.6, 1.0),
                "inspect": rgba(1.0, 0.4, 0.1), "fill": rgba(0.2, 0.9, 0.4),
                "sight": rgba(0.9, 0.8, 0.2)}
# Shallow to deep: yellow, green, cyan, blue, navy.
DEPTH_RAMP = np.array([[1.0, 0.9, 0.3], [0.3, 0.8, 0.4], [0.2, 0.7, 0.8], [0.2, 0.35, 0.85],
                       [0.1, 0.1, 0.4]])


def p3(n: float, e: float, d: float) -> ScenePoint3:
    return ScenePoint3(x=round(float(n), 3), y=round(float(e), 3), z=round(float(d), 3))


def at(n: float, e: float, d: float, yaw_rad: float = 0.0) -> ScenePose:
    return ScenePose(position=Vector3(x=float(n), y=float(e), z=float(d)),
                orientation=Quaternion.about_z(yaw_rad))


def depth_colours(depth_m: np.ndarray) -> list[Color]:
    """Each depth's colour on the ramp, from the shallowest of them to the deepest."""
    lo, hi = float(depth_m.min()), float(depth_m.max())
    f = (depth_m - lo) / (hi - lo) if hi > lo else np.zeros_like(depth_m)
    x = f * (len(DEPTH_RAMP) - 1)
    k = np.minimum(np.floor(x).astype(int), len(DEPTH_RAMP) - 2)
    w = (x - k)[:, None]
    rgb = np.round(DEPTH_RAMP[k] * (1 - w) + DEPTH_RAMP[k + 1] * w, 3)
    return [rgba(*c) for c in rgb.tolist()]


def seabed_mesh(bathy: BathymetryModel) -> TriangleListPrimitive:
    """The grid of planes as one surface: each corner at the mean depth the planes of the cells
    around it give there, two triangles a cell, coloured by depth."""
    rows, cols = bathy.shape
    c = bathy.cell_m
    n = bathy.origin_m[0] + np.arange(rows + 1) * c
    e = bathy.origin_m[1] + np.arange(cols + 1) * c
    total = np.zeros((rows + 1, cols + 1))
    count = np.zeros((rows + 1, cols + 1))
    p = bathy.planes
    for di in (0, 1):  # each cell's plane at each of its four corners
        for dj in (0, 1):
            # The corner's offset from the cell's centre: half a cell either way.
            dn, de = (di - 0.5) * c, (dj - 0.5) * c
            total[di:di + rows, dj:dj + cols] += p[..., 0] + p[..., 1] * dn + p[..., 2] * de
            count[di:di + rows, dj:dj + cols] += 1
    depth = total / count
    nn, ee = np.meshgrid(n, e, indexing="ij")
    points = [p3(a, b, d) for a, b, d in zip(nn.ravel(), ee.ravel(), depth.ravel(), strict=True)]
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    corner = (i * (cols + 1) + j).ravel()
    a, b, cc, d = corner, corner + 1, corner + cols + 1, corner + cols + 2
    indices = np.column_stack([a, cc, b, b, cc, d]).ravel()
    return TriangleListPrimitive(points=points, color=rgba(0.5, 0.5, 0.5),
                                 colors=depth_colours(depth.ravel()),
                                 indices=[int(k) for k in indices])


def text(n: float, e: float, d: float, words: str, colour: Color, size: float = 14.0
         ) -> TextPrimitive:
    return TextPrimitive(pose=at(n, e, d), font_size=size, color=colour, text=words)


def line(kind: LineType, points: list[ScenePoint3], colour: Color, thickness: float = 2.0
         ) -> LinePrimitive:
    return LinePrimitive(type=kind, thickness=thickness, scale_invariant=True, points=points,
                         color=colour)


@dataclass
class _Track:
    """The flown track: points a metre apart, sent in pieces of TRACK_SEGMENT."""

    pieces: list[list[ScenePoint3]] = field(default_factory=lambda: [[]])
    last: tuple[float, float, float] | None = None
    sent_t_s: float = -math.inf
    unsent: set[int] = field(default_factory=set)  # pieces with points not yet sent

    def add(self, nav: NavState) -> None:
        """Take a fix, if it is a metre or more from the last point kept."""
        here = (nav.north_m, nav.east_m, nav.depth_m)
        if self.last is not None and math.dist(here, self.last) < TRACK_STEP_M:
            return
        if len(self.pieces[-1]) >= TRACK_SEGMENT:  # the next piece starts where this ended
            self.pieces.append([self.pieces[-1][-1]])
        self.pieces[-1].append(p3(*here))
        self.unsent.add(len(self.pieces) - 1)
        self.last = here


class Scene:
    """Our messages in, Foxglove's out (see the module's doc)."""

    def __init__(self) -> None:
        self.survey: SurveyPlan | None = None
        self.frame: LocalFrame | None = None
        self.track = _Track()
        self.paths: dict[str, SceneEntity] = {}  # by path id
        self.path_points: dict[str, tuple[FollowPath, list[ScenePoint3]]] = {}
        self.latest: dict[str, FoxgloveMessage] = {}
        self.mode: Mode | None = None  # the frontseat's, from its status and its events
        self.mission: MissionStatus | None = None
        self.flying: str | None = None  # the path the follower is on
        self.done_paths: set[str] = set()
        self._nav_t_s = -math.inf
        self._stamp = Time(sec=0, nsec=0)
        self._marker_sent = False
        self._handlers: dict[type[Message], Callable[[Message], list[Out]]] = {
            kind: getattr(self, method) for kind, method in HANDLERS.items()}

    def feed(self, msg: Message, t_ns: int) -> list[Out]:
        """What the message changes, stamped t_ns (ns since the epoch: when it was heard)."""
        handler = self._handlers.get(type(msg))
        if handler is None:
            return []
        self._stamp = Time.of_ns(t_ns)
        out = handler(msg)
        for channel, m in out:
            if channel not in (PATHS, TRACK, EVENTS):
                self.latest[channel] = m
        return out

    def current(self, channel: str) -> list[FoxgloveMessage]:
        """Everything a client that subscribes now needs to see on the channel."""
        if channel == PATHS:  # a late client never saw the dropped ones: it needs no deletions
            return [SceneUpdate(entities=list(self.paths.values()))] if self.paths else []
        if channel == TRACK:
            return [SceneUpdate(entities=[self._track_piece(k)
                                          for k in range(len(self.track.pieces))])]
        if channel == TF:
            return [self._ned_in_map(), *([self.latest[TF]] if TF in self.latest else [])]
        return [self.latest[channel]] if channel in self.latest else []

    # -- the frames and the vehicle -----------------------------------------------------

    def _ned_in_map(self) -> FrameTransform:
        return FrameTransform(timestamp=self._stamp, parent_frame_id=MAP, child_frame_id=NED,
                              translation=Vector3(), rotation=NED_IN_MAP)

    def _entity(self, frame: str, ident: str, **parts: object) -> SceneEntity:
        return SceneEntity(timestamp=self._stamp, frame_id=frame, id=ident, **parts)

    def _marker(self) -> SceneUpdate:
        hull = CylinderPrimitive(pose=ScenePose(orientation=ALONG_X),
                                 size=Vector3(x=DIAMETER_M, y=DIAMETER_M, z=HULL_M),
                                 color=VEHICLE_COLOUR)
        nose = CylinderPrimitive(
            pose=ScenePose(position=Vector3(x=0.5 * (HULL_M + NOSE_M)), orientation=ALONG_X),
            size=Vector3(x=DIAMETER_M, y=DIAMETER_M, z=NOSE_M), top_scale=0.0,
            color=VEHICLE_COLOUR)
        return SceneUpdate(entities=[self._entity(VEHICLE, "vehicle", frame_locked=True,
                                                  cylinders=[hull, nose])])

    def _nav(self, nav: NavState) -> list[Out]:
        out: list[Out] = []
        if not self._marker_sent:
            out += [(TF, self._ned_in_map()), (MARKER, self._marker())]
            self._marker_sent = True
        self.track.add(nav)
        if nav.t_s - self.track.sent_t_s >= TRACK_EVERY_MISSION_S:
            out += self._track_update(nav.t_s)
        if nav.t_s - self._nav_t_s < NAV_EVERY_MISSION_S:
            return out
        self._nav_t_s = nav.t_s
        pose = at(nav.north_m, nav.east_m, nav.depth_m, nav.heading_rad)
        out += [
            (TF, FrameTransform(timestamp=self._stamp, parent_frame_id=NED,
                                child_frame_id=VEHICLE, translation=pose.position,
                                rotation=pose.orientation)),
            (POSE, PoseInFrame(timestamp=self._stamp, frame_id=NED, pose=pose)),
            (NAV_PLOT, NavPlot(t_s=nav.t_s, depth_m=nav.depth_m, altitude_m=nav.altitude_m,
                               heading_deg=math.degrees(nav.heading_rad) % 360.0,
                               surge_mps=nav.surge_mps, depth_rate_mps=nav.depth_rate_mps)),
        ]
        if self.frame is not None:
            lat, lon = self.frame.to_geodetic(nav.north_m, nav.east_m)
            out.append((FIX, LocationFix(
                timestamp=self._stamp, frame_id=VEHICLE, latitude=math.degrees(lat),
                longitude=math.degrees(lon), altitude=-nav.depth_m,
                heading=nav.heading_rad % (2 * math.pi),
                velocity=Vector3(x=nav.surge_mps * math.sin(nav.heading_rad),
                                 y=nav.surge_mps * math.cos(nav.heading_rad),
                                 z=-nav.depth_rate_mps))))
        return out

    def _track_update(self, t_s: float) -> list[Out]:
        """The pieces of track with points not yet sent (a piece that just filled and the
        one after it), or nothing."""
        tr = self.track
        tr.sent_t_s = t_s
        if not tr.unsent:
            return []
        pieces, tr.unsent = sorted(tr.unsent), set()
        return [(TRACK, SceneUpdate(entities=[self._track_piece(k) for k in pieces]))]

    def _track_piece(self, k: int) -> SceneEntity:
        k %= len(self.track.pieces)
        pts = self.track.pieces[k]
        lines = [line(LineType.LINE_STRIP, pts, TRACK_COLOUR)] if len(pts) >= 2 else []
        return self._entity(NED, f"track:{k}", lines=lines)

    # -- what the vehicle knows of its world --------------------------------------------

    def _survey(self, plan: SurveyPlan) -> list[Out]:
        self.survey = plan
        self.frame = None if plan.origin_rad is None else LocalFrame(*plan.origin_rad)
        d = plan.depth_m
        area = line(LineType.LINE_LOOP, [p3(n, e, d) for n, e in plan.area_m], SURVEY_COLOUR)
        lanes = line(LineType.LINE_LIST, [p3(*p, d) for ln in plan.lanes
                                          for p in (ln.start_m, ln.end_m)], SURVEY_COLOUR, 1.0)
        start = text(*plan.start_m, 0.0, "start", SURVEY_COLOUR)
        return [(SURVEY, SceneUpdate(entities=[
            self._entity(NED, "survey:area", lines=[area], texts=[start]),
            self._entity(NED, "survey:lanes", lines=[lanes])]))]

    def _seabed(self, bathy: BathymetryModel) -> list[Out]:
        ent = self._entity(NED, "seabed", triangles=[seabed_mesh(bathy)])
        ent.metadata.append(KeyValuePair(key="cell_m", value=f"{bathy.cell_m:g}"))
        return [(SEABED, SceneUpdate(entities=[ent]))]

    def _detection(self, report: DetectionReport) -> list[Out]:
        ents = []
        for t in report.targets:
            length, width, height = t.size_m
            centre_d = t.top_depth_m + 0.5 * height
            cube = CubePrimitive(pose=at(*t.center_m, centre_d, t.yaw_rad),
                                 size=Vector3(x=length, y=width, z=height), color=TARGET_COLOUR)
            label = text(*t.center_m, t.top_depth_m - 1.0,
                         f"target {t.id}: top {t.top_depth_m:.1f} m", TARGET_COLOUR)
            ent = self._entity(NED, f"target:{t.id}", cubes=[cube], texts=[label])
            ent.metadata.extend([KeyValuePair(key="id", value=str(t.id)),
                                 KeyValuePair(key="top_depth_m", value=f"{t.top_depth_m:.2f}"),
                                 KeyValuePair(key="found_in", value=t.found_in)])
            ents.append(ent)
        d = self.survey.depth_m if self.survey is not None else 0.0
        for g in report.gaps:
            outline = line(LineType.LINE_LOOP, [p3(n, e, d) for n, e in g.polygon_m], GAP_COLOUR)
            cn, ce = np.mean(np.asarray(g.polygon_m), axis=0)
            label = text(cn, ce, d, f"gap {g.id}: {g.area_m2:.0f} m2", GAP_COLOUR, 12.0)
            ents.append(self._entity(NED, f"gap:{g.id}", lines=[outline], texts=[label]))
        # Each report is the whole picture: what it no longer has (a merged piece) goes.
        wipe = SceneEntityDeletion(timestamp=self._stamp, type=DeletionType.ALL)
        return [(DETECTION, SceneUpdate(deletions=[wipe], entities=ents))]

    def _path(self, fp: FollowPath) -> list[Out]:
        """A path given to the follower. One that replaces the others takes away those not
        flown to their end: the follower dropped them."""
        gone = []
        if fp.mode == "replace":
            gone = [pid for pid in self.paths if pid not in self.done_paths]
            for pid in gone:
                del self.paths[pid], self.path_points[pid]
        pid = fp.path.path_id
        self.path_points[pid] = (fp, [p3(*p) for p in np.asarray(fp.path.points)])
        self.paths[pid] = self._path_entity(pid)
        wipe = [SceneEntityDeletion(timestamp=self._stamp, type=DeletionType.MATCHING_ID,
                                    id=f"path:{g}") for g in gone]
        return [(PATHS, SceneUpdate(deletions=wipe, entities=[self.paths[pid]]))]

    def _path_entity(self, pid: str) -> SceneEntity:
        """Drawn by its kind's colour: bold while flown, faint once flown."""
        fp, pts = self.path_points[pid]
        colour = PATH_COLOURS[fp.kind]
        state = ("flown" if pid in self.done_paths else "flying" if pid == self.flying
                 else "queued")
        if state == "flown":
            colour = colour.model_copy(update={"a": 0.35})
        thickness = {"flying": 4.0, "queued": 2.0, "flown": 1.5}[state]
        ent = self._entity(NED, f"path:{pid}", lines=[line(LineType.LINE_STRIP, pts, colour,
                                                           thickness)])
        ent.metadata.extend([KeyValuePair(key="kind", value=fp.kind),
                             KeyValuePair(key="label", value=fp.label),
                             KeyValuePair(key="state", value=state)])
        return ent

    # -- plots and events ----------------------------------------------------------------

    def _progress(self, pr: PathProgress) -> list[Out]:
        out: list[Out] = [(PROGRESS_PLOT, ProgressPlot(
            t_s=pr.t_s, path_id=pr.path_id, cross_track_m=pr.cross_track_m,
            along_m=pr.along_m, length_m=pr.length_m))]
        done = set(pr.done) - self.done_paths
        if pr.path_id == self.flying and not done:
            return out
        changed = done | {self.flying, pr.path_id}
        self.done_paths |= done
        self.flying = pr.path_id
        redrawn = [pid for pid in changed if pid in self.paths]
        for pid in redrawn:
            self.paths[pid] = self._path_entity(pid)
        if redrawn:
            out.append((PATHS, SceneUpdate(entities=[self.paths[pid] for pid in sorted(redrawn)])))
        return out

    def _setpoint(self, sp: Setpoint) -> list[Out]:
        return [(SETPOINT_PLOT, SetpointPlot(t_s=sp.t_s,
                                             heading_deg=math.degrees(sp.heading_rad) % 360.0,
                                             depth_m=sp.depth_m, surge_mps=sp.surge_mps))]

    def _state(self, t_s: float) -> list[Out]:
        mode, ms = self.mode, self.mission
        return [(STATE_PLOT, StatePlot(
            t_s=t_s, mode=mode.value if mode else None,
            mode_code=MODE_ORDER.index(mode) if mode else None,
            phase=ms.phase.value if ms else None,
            phase_code=PHASE_ORDER.index(ms.phase) if ms else None,
            subareas_done=ms.subareas_done if ms else None,
            subareas_total=ms.subareas_total if ms else None))]

    def _frontseat(self, st: FrontseatStatus) -> list[Out]:
        changed = self.mode is not st.mode
        self.mode = st.mode
        # The status comes every second or so: the track's last metres go with it.
        due = st.t_s - self.track.sent_t_s >= TRACK_EVERY_MISSION_S
        out = self._track_update(st.t_s) if due else []
        return out + (self._state(st.t_s) if changed else [])

    def _mission(self, ms: MissionStatus) -> list[Out]:
        old = self.mission
        self.mission = ms
        same = old is not None and (old.phase, old.subareas_done, old.subareas_total) == (
            ms.phase, ms.subareas_done, ms.subareas_total)
        return [] if same else self._state(ms.t_s)

    def _event(self, ev: FrontseatEvent) -> list[Out]:
        """Events are never dropped: every mode change, however short, reaches the state
        plot through them (the status is read newest-first)."""
        words = f"t={ev.t_s:.1f} s {ev.kind}: {ev.previous_mode or '-'} -> {ev.mode}"
        level = LogLevel.WARNING if ev.mode is Mode.LOITER else LogLevel.INFO
        out: list[Out] = [(EVENTS, Log(timestamp=self._stamp, level=level,
                                       message=words + (f" ({ev.reason})" if ev.reason else ""),
                                       name="frontseat"))]
        if ev.mode is not self.mode:
            self.mode = ev.mode
            out += self._state(ev.t_s)
        return out

    def _log(self, rec: LogRecord) -> list[Out]:
        level = LEVELS.get(rec.level, LogLevel.UNKNOWN)
        if level < LogLevel.WARNING:  # the events panel is for what an operator must see
            return []
        fields = " ".join(f"{k}={v}" for k, v in rec.fields.items())
        when = "" if rec.t_s is None else f"t={rec.t_s:.1f} s "
        return [(EVENTS, Log(timestamp=self._stamp, level=level,
                             message=f"{when}{rec.event} {fields}".strip(), name=rec.service))]
