"""Foxglove's well-known message types that the bridge and the recorder speak, and the small
plot messages beside them.

The well-known ones follow the JSON encoding of Foxglove's published schemas
(`@foxglove/schemas`): every field present, times as {sec, nsec}, colours 0..1, enums as
numbers. Names and meanings carry over from that spec; a test validates what we write against
the published schemas themselves. Lengths are metres, angles in quaternions.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Any, ClassVar

from pydantic import Field

from schemas.base import Model

# -- the building blocks -----------------------------------------------------------------


class Time(Model):
    sec: int = Field(ge=0)
    nsec: int = Field(ge=0, le=999_999_999)

    @classmethod
    def of_ns(cls, t_ns: int) -> Time:
        return cls(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000)


class Duration(Model):
    sec: int = 0
    nsec: int = Field(0, ge=0, le=999_999_999)


class Vector3(Model):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


class ScenePoint3(Model):
    """Foxglove's Point3 (named apart from our own, a north-east-depth tuple)."""

    x: float
    y: float
    z: float


class Quaternion(Model):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0

    @classmethod
    def about_z(cls, angle_rad: float) -> Quaternion:
        """A turn about the frame's z axis: in north-east-down, a heading (clockwise from
        north seen from above)."""
        return cls(z=math.sin(0.5 * angle_rad), w=math.cos(0.5 * angle_rad))


class ScenePose(Model):
    """Foxglove's Pose (named apart from the planner's)."""

    position: Vector3 = Field(default_factory=Vector3)
    orientation: Quaternion = Field(default_factory=Quaternion)


class Color(Model):
    r: float = Field(ge=0, le=1)
    g: float = Field(ge=0, le=1)
    b: float = Field(ge=0, le=1)
    a: float = Field(1.0, ge=0, le=1)


class KeyValuePair(Model):
    key: str
    value: str


# -- the scene ---------------------------------------------------------------------------


class LineType(IntEnum):
    LINE_STRIP = 0
    LINE_LOOP = 1
    LINE_LIST = 2


class CubePrimitive(Model):
    pose: ScenePose
    size: Vector3
    color: Color


class CylinderPrimitive(Model):
    """Along its z axis; bottom_scale and top_scale shrink either end (0: a cone's tip)."""

    pose: ScenePose
    size: Vector3
    bottom_scale: float = Field(1.0, ge=0)
    top_scale: float = Field(1.0, ge=0)
    color: Color


class LinePrimitive(Model):
    type: LineType
    pose: ScenePose = Field(default_factory=ScenePose)
    thickness: float = Field(gt=0)
    scale_invariant: bool = Field(description="thickness in pixels, not metres")
    points: list[ScenePoint3]
    color: Color
    colors: list[Color] = Field(default_factory=list)
    indices: list[int] = Field(default_factory=list)


class TriangleListPrimitive(Model):
    pose: ScenePose = Field(default_factory=ScenePose)
    points: list[ScenePoint3] = Field(description="three per triangle, or shared through indices")
    color: Color
    colors: list[Color] = Field(default_factory=list, description="one per point, or none")
    indices: list[int] = Field(default_factory=list)


class TextPrimitive(Model):
    pose: ScenePose
    billboard: bool = True
    font_size: float = Field(gt=0)
    scale_invariant: bool = True
    color: Color
    text: str


class SceneEntity(Model):
    timestamp: Time
    frame_id: str
    id: str
    lifetime: Duration = Field(default_factory=Duration, description="0: until replaced")
    frame_locked: bool = False
    metadata: list[KeyValuePair] = Field(default_factory=list)
    # Kinds of primitive the bridge never draws: always empty, there for the schema.
    arrows: tuple[()] = ()
    cubes: list[CubePrimitive] = Field(default_factory=list)
    spheres: tuple[()] = ()
    cylinders: list[CylinderPrimitive] = Field(default_factory=list)
    lines: list[LinePrimitive] = Field(default_factory=list)
    triangles: list[TriangleListPrimitive] = Field(default_factory=list)
    texts: list[TextPrimitive] = Field(default_factory=list)
    models: tuple[()] = ()


class DeletionType(IntEnum):
    MATCHING_ID = 0
    ALL = 1


class SceneEntityDeletion(Model):
    timestamp: Time
    type: DeletionType
    id: str = ""


class Wellknown(Model):
    """A message of one of Foxglove's published schemas, named as Foxglove names it."""

    SCHEMA_NAME: ClassVar[str] = ""


class SceneUpdate(Wellknown):
    SCHEMA_NAME: ClassVar[str] = "foxglove.SceneUpdate"

    deletions: list[SceneEntityDeletion] = Field(default_factory=list)
    entities: list[SceneEntity] = Field(default_factory=list)


# -- where the vehicle is ----------------------------------------------------------------


class FrameTransform(Wellknown):
    """Where `child_frame_id` sits in `parent_frame_id`: a point p in the child is
    rotation * p + translation in the parent."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.FrameTransform"

    timestamp: Time
    parent_frame_id: str
    child_frame_id: str
    translation: Vector3
    rotation: Quaternion


class PoseInFrame(Wellknown):
    SCHEMA_NAME: ClassVar[str] = "foxglove.PoseInFrame"

    timestamp: Time
    frame_id: str
    pose: ScenePose


class CovarianceType(IntEnum):
    UNKNOWN = 0
    APPROXIMATED = 1
    DIAGONAL_KNOWN = 2
    KNOWN = 3


class LocationFix(Wellknown):
    SCHEMA_NAME: ClassVar[str] = "foxglove.LocationFix"

    timestamp: Time
    frame_id: str
    latitude: float = Field(ge=-90, le=90, description="degrees, WGS84")
    longitude: float = Field(ge=-180, le=180, description="degrees, WGS84")
    altitude: float = Field(description="m above the ellipsoid: minus the depth here")
    position_covariance: list[float] = Field(default_factory=lambda: [0.0] * 9,
                                             min_length=9, max_length=9)
    position_covariance_type: CovarianceType = CovarianceType.UNKNOWN
    heading: float = Field(0.0, description="yaw, radians clockwise from north")
    velocity: Vector3 = Field(default_factory=Vector3, description="east, north, up, m/s")
    color: Color = Field(default_factory=lambda: Color(r=1.0, g=0.5, b=0.0))
    metadata: list[KeyValuePair] = Field(default_factory=list)


class LogLevel(IntEnum):
    UNKNOWN = 0
    DEBUG = 1
    INFO = 2
    WARNING = 3
    ERROR = 4
    FATAL = 5


class Log(Wellknown):
    SCHEMA_NAME: ClassVar[str] = "foxglove.Log"

    timestamp: Time
    level: LogLevel
    message: str
    name: str = Field(description="who said it")
    file: str = ""
    line: int = Field(0, ge=0)


# -- our own, for Plot and Table panels ---------------------------------------------------


class Plot(Model):
    """A small JSON message of ours: what a Plot or Table panel shows, with mission time."""

    SCHEMA_NAME: ClassVar[str] = ""

    t_s: float = Field(ge=0, description="mission time, s")


class NavPlot(Plot):
    SCHEMA_NAME: ClassVar[str] = "auv.plot.Nav"

    depth_m: float
    altitude_m: float | None
    heading_deg: float
    surge_mps: float
    depth_rate_mps: float


class SetpointPlot(Plot):
    SCHEMA_NAME: ClassVar[str] = "auv.plot.Setpoint"

    heading_deg: float
    depth_m: float
    surge_mps: float


class ProgressPlot(Plot):
    SCHEMA_NAME: ClassVar[str] = "auv.plot.Progress"

    path_id: str | None
    cross_track_m: float = Field(description="+ to starboard")
    along_m: float
    length_m: float


class StatePlot(Plot):
    """Modes and phases as text for tables, and as numbers (their order) for plots."""

    SCHEMA_NAME: ClassVar[str] = "auv.plot.State"

    mode: str | None
    mode_code: int | None
    phase: str | None
    phase_code: int | None
    subareas_done: int | None
    subareas_total: int | None


FoxgloveMessage = Wellknown | Plot


def json_schema(kind: type[Wellknown] | type[Plot]) -> dict[str, Any]:
    """The JSON Schema of a message type, titled with its schema name and with every
    reference written out in place (Foxglove reads a schema without `$ref`)."""
    schema = kind.model_json_schema()
    defs = schema.pop("$defs", {})

    def inline(node: Any) -> Any:
        if isinstance(node, dict):
            if "$ref" in node:
                return inline(defs[node["$ref"].rsplit("/", 1)[-1]])
            return {k: inline(v) for k, v in node.items()}
        if isinstance(node, list):
            return [inline(v) for v in node]
        return node

    return {**inline(schema), "title": kind.SCHEMA_NAME}
