"""Every wire message, declared once, as a dataclass (RoboComp IDSL names and units).

Units are RoboComp's: millimetres, radians, milliseconds unless a field says otherwise.
Frames are InnerModel's: X right, Y up, Z forward. Each class is registered under a
wire name ``<Module>/<Type>`` and a version; the codec (``codec.py``) derives the CDR
layout from the field annotations, so nothing else restates a message's shape.

Streamed messages carry a ``THeader`` (capture time, sequence number, InnerModel node id)
-- what RoboComp's IDSL lacks and a real system needs.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from .fields import (
    Bool,
    BoolArray,
    Float32,
    Float32Array,
    Float64Array,
    Int32,
    Int64,
    String,
    StringList,
    UInt8Array,
    UInt16Array,
    UInt32,
    UInt64Array,
)

#: wire name -> message class, filled by @message.
REGISTRY: dict[str, type] = {}


def message(module: str, *, version: int = 1):  # noqa: ANN201 - class decorator
    """Register a dataclass as the wire message ``<module>/<ClassName>`` at ``version``."""

    def register(cls: type) -> type:
        cls.WIRE_NAME = f"{module}/{cls.__name__}"
        cls.WIRE_VERSION = version
        if cls.WIRE_NAME in REGISTRY:
            raise TypeError(f"message {cls.WIRE_NAME} declared twice")
        REGISTRY[cls.WIRE_NAME] = cls
        return cls

    return register


#: the most pixels a depth frame may state (its decoded size bounded before decoding): 4096 x 4096
MAX_DEPTH_PIXELS = 4096 * 4096


def _f32(n: int = 0) -> np.ndarray:
    return np.zeros(n, np.float32)


def _u8(n: int = 0) -> np.ndarray:
    return np.zeros(n, np.uint8)


class BeamState(enum.IntEnum):
    """Per-beam state of a TLaserData (uint8 on the wire)."""

    HIT = 0  #: obstacle at dist
    FREE = 1  #: observed free up to dist, unknown beyond
    UNKNOWN = 2  #: no fresh sensor sees this direction; dist = maxRange
    REMEMBERED = 3  #: obstacle at dist from the laser memory


# --------------------------------------------------------------------------- common


@message("RoboCompCommon")
@dataclass(kw_only=True)
class THeader:
    """Stamp of every streamed message.

    stampNs: capture time, ns since the Unix epoch, on the capturing host's clock.
    seq: per-stream sequence number, +1 per message (gaps = losses).
    nodeId: InnerModel node id of the sensor (frame of the data), '' if none.
    """

    stampNs: Int64 = 0
    seq: UInt32 = 0
    nodeId: String = ""


@message("RoboCompCommon")
@dataclass(kw_only=True)
class Empty:
    """No arguments / no result (IDSL ``void``)."""


# --------------------------------------------------------------------------- Laser


@message("RoboCompLaser", version=3)
@dataclass(kw_only=True)
class TLaserData:
    """A scan: RoboComp's ``sequence<TData{angle, dist}>`` as parallel columns, plus each beam's
    state, near limit and known-free reach.

    angle: (N,) float32 rad, 0 = forward (+Z), positive towards +X (clockwise from above).
    dist: (N,) float32 mm. state: (N,) uint8 BeamState. Beam i is (angle[i], dist[i]).
    near: (N,) float32 mm, the nearest range the beam was observed at: nearer than it the beam is
    unobserved (a blind zone; hit: free from near to dist; free: free from near to dist; unknown:
    near = dist; remembered: near = dist, or nearer where the floor up to the remembered obstacle
    is known free, then free from near to dist). A 2D laser's near is its minimum range.
    freeNear: (N,) float32 mm, or empty (nothing known): how far the floor is known free along the
    beam from the scan's minimum range out, by memory rather than by this scan (laserrgbd's
    free-space grid: floor seen lately, or assumed at start-up), so a blind zone known free only in
    part is not lost; 0 where nothing is known.
    """

    header: THeader = field(default_factory=THeader)
    angle: Float32Array = field(default_factory=_f32)
    dist: Float32Array = field(default_factory=_f32)
    state: UInt8Array = field(default_factory=_u8)
    near: Float32Array = field(default_factory=_f32)
    freeNear: Float32Array = field(default_factory=_f32)

    def validate(self) -> None:
        """Raise ValueError unless the four columns have one length (and freeNear it too, or none)."""
        if not (len(self.angle) == len(self.dist) == len(self.state) == len(self.near)):
            raise ValueError(f"angle/dist/state/near lengths differ: {len(self.angle)}/{len(self.dist)}/"
                             f"{len(self.state)}/{len(self.near)}")
        if len(self.freeNear) not in (0, len(self.angle)):
            raise ValueError(f"{len(self.freeNear)} freeNear for {len(self.angle)} beams")

    @classmethod
    def laser(cls, *, angle: np.ndarray, dist: np.ndarray, state: np.ndarray, min_range: float = 0.0,
              header: THeader | None = None) -> TLaserData:
        """A 2D laser's scan: each hit or free beam observed from ``min_range`` mm (the laser's own
        minimum range) out to dist, the others (near = dist) not at all."""
        dist = np.asarray(dist, np.float32)
        state = np.asarray(state, np.uint8)
        seen = (state == BeamState.HIT) | (state == BeamState.FREE)
        near = np.where(seen, np.minimum(np.float32(min_range), dist), dist).astype(np.float32)
        return cls(header=header or THeader(), angle=np.asarray(angle, np.float32), dist=dist, state=state,
                   near=near)

    def tdata(self) -> np.ndarray:
        """The scan as RoboComp's TLaserData: a structured (N,) array with fields angle, dist."""
        out = np.empty(len(self.angle), dtype=[("angle", "<f4"), ("dist", "<f4")])
        out["angle"], out["dist"] = self.angle, self.dist
        return out


#: the largest range a compact scan carries, mm (uint16); farther is clipped to it
COMPACT_MAX_MM = 65535


@message("RoboCompLaser")
@dataclass(kw_only=True)
class TLaserDataCompact:
    """A TLaserData for another host (``pushLaserDataRemote``, hierarchical fusion between hosts): the
    constant angle column sent as ``angleMin`` + i * ``angleIncrement`` (rad, RoboComp's convention), and
    dist, near and freeNear rounded to whole mm as uint16 (at most 0.5 mm off; beyond COMPACT_MAX_MM
    clipped). 7 bytes a beam instead of 17: a 360-beam scan is ~2.6 kB, 30 of them ~80 kB/s.

    dist, near, freeNear: (N,) uint16 mm (freeNear empty: nothing known). state: (N,) uint8 BeamState.
    """

    header: THeader = field(default_factory=THeader)
    angleMin: Float32 = 0.0
    angleIncrement: Float32 = 0.0
    dist: UInt16Array = field(default_factory=lambda: np.zeros(0, np.uint16))
    state: UInt8Array = field(default_factory=_u8)
    near: UInt16Array = field(default_factory=lambda: np.zeros(0, np.uint16))
    freeNear: UInt16Array = field(default_factory=lambda: np.zeros(0, np.uint16))

    def validate(self) -> None:
        """Raise ValueError unless the columns have one length (freeNear it too, or none) and the angles are
        finite."""
        if not (len(self.dist) == len(self.state) == len(self.near)):
            raise ValueError(f"dist/state/near lengths differ: {len(self.dist)}/{len(self.state)}/{len(self.near)}")
        if len(self.freeNear) not in (0, len(self.dist)):
            raise ValueError(f"{len(self.freeNear)} freeNear for {len(self.dist)} beams")
        if not (np.isfinite(self.angleMin) and np.isfinite(self.angleIncrement)):
            raise ValueError("angleMin/angleIncrement must be finite")

    @classmethod
    def of(cls, scan: TLaserData, *, tolerance: float = 1e-5) -> TLaserDataCompact:
        """The compact form of ``scan``; ValueError if its angles are not evenly spaced (within ``tolerance``
        rad: such a scan cannot be sent compact)."""
        n = len(scan.angle)
        a0 = float(scan.angle[0]) if n else 0.0
        step = (float(scan.angle[-1]) - a0) / (n - 1) if n > 1 else 0.0
        if n > 1 and np.abs(scan.angle - (a0 + step * np.arange(n))).max() > tolerance:
            raise ValueError("the scan's angles are not evenly spaced")

        def mm(v: np.ndarray) -> np.ndarray:
            return np.clip(np.rint(v), 0, COMPACT_MAX_MM).astype(np.uint16)

        return cls(header=scan.header, angleMin=a0, angleIncrement=step, dist=mm(scan.dist), state=scan.state,
                   near=mm(scan.near), freeNear=mm(scan.freeNear))

    def laser_data(self) -> TLaserData:
        """Back to a TLaserData (float32 columns, the angles recomputed)."""
        n = len(self.dist)
        angle = (np.float64(self.angleMin) + np.float64(self.angleIncrement) * np.arange(n)).astype(np.float32)
        return TLaserData(header=self.header, angle=angle, dist=self.dist.astype(np.float32), state=self.state,
                          near=self.near.astype(np.float32), freeNear=self.freeNear.astype(np.float32))


@message("RoboCompLaser")
@dataclass(kw_only=True)
class LaserConfData:
    """RoboComp's LaserConfData, with the unit of every field fixed.

    maxMeasures: beams per scan. maxDegrees: field of view, degrees. maxRange, minRange: mm.
    iniRange, endRange: first and last beam index (0, maxMeasures-1). cluster: readings
    merged per beam (1). sampleRate: scans per second (Hz). angleRes: rad between beams.
    angleIni: rad, angle of beam 0 (its centre).
    """

    driver: String = ""
    device: String = ""
    staticConf: Int32 = 1
    maxMeasures: Int32 = 0
    maxDegrees: Int32 = 0
    maxRange: Int32 = 0
    minRange: Int32 = 0
    iniRange: Int32 = 0
    endRange: Int32 = 0
    cluster: Int32 = 1
    sampleRate: Int32 = 0
    angleRes: Float32 = 0.0
    angleIni: Float32 = 0.0


# --------------------------------------------------------------------------- GenericBase


@message("RoboCompGenericBase", version=2)
@dataclass(kw_only=True)
class TBaseState:
    """Odometry of a base, in the odometry (world) frame: x, z mm; alpha rad.

    correctedX/Z/Alpha: pose after external correction (correctOdometer).
    advVx, advVz: mm/s in the base frame; rotV: rad/s (positive clockwise from above).
    mode, flags: a real base's own state (see below).
    """

    header: THeader = field(default_factory=THeader)
    x: Float32 = 0.0
    correctedX: Float32 = 0.0
    z: Float32 = 0.0
    correctedZ: Float32 = 0.0
    alpha: Float32 = 0.0
    correctedAlpha: Float32 = 0.0
    advVx: Float32 = 0.0
    advVz: Float32 = 0.0
    rotV: Float32 = 0.0
    isMoving: Bool = False
    #: a real base's own state: its mode ('safe', 'passive' on a Create 2; 'running', 'watchdog', 'estop' on
    #: the line protocol; 'disconnected'; '' for a simulated base) and what it reports (wheel drops, cliffs,
    #: bumps, the driver's 'emergency-stop' and 'watchdog')
    mode: String = ""
    flags: StringList = field(default_factory=list)


@message("RoboCompEmergencyStop")
@dataclass(kw_only=True)
class TEmergencyStop:
    """A software emergency stop: ``engaged`` stops every base that hears it (latched until a message
    with engaged false); ``reason`` says who and why."""

    header: THeader = field(default_factory=THeader)
    engaged: Bool = False
    reason: String = ""


@message("RoboCompGenericBase")
@dataclass(kw_only=True)
class TBasePose:
    """getBasePose / setOdometerPose: x, z mm and alpha rad in the odometry frame."""

    x: Float32 = 0.0
    z: Float32 = 0.0
    alpha: Float32 = 0.0


@message("RoboCompLaser")
@dataclass(kw_only=True)
class TLaserAndBState:
    """getLaserAndBStateData: the latest scan with the base state at its time."""

    laserData: TLaserData = field(default_factory=TLaserData)
    bState: TBaseState = field(default_factory=TBaseState)

    def validate(self) -> None:
        """Validate the scan."""
        self.laserData.validate()


@message("RoboCompDifferentialRobot")
@dataclass(kw_only=True)
class TSpeedBase:
    """setSpeedBase: adv mm/s forward (+Z), rot rad/s (positive clockwise from above)."""

    adv: Float32 = 0.0
    rot: Float32 = 0.0


# --------------------------------------------------------------------------- CameraRGBDSimple


@message("RoboCompCameraRGBDSimple")
@dataclass(kw_only=True)
class TCameraRequest:
    """getImage/getDepth/getPoints/getAll argument: the camera name ('' = the only one)."""

    camera: String = ""


@message("RoboCompCameraRGBDSimple")
@dataclass(kw_only=True)
class TImage:
    """A colour image. depth: bytes per pixel (3 = BGR8). image: H*W*depth bytes, row-major,
    or a JPEG when compressed. focalx/focaly/cx/cy: pixels. alivetime: ms since epoch.
    period: ms between frames."""

    header: THeader = field(default_factory=THeader)
    compressed: Bool = False
    cameraID: Int32 = 0
    width: Int32 = 0
    height: Int32 = 0
    depth: Int32 = 3
    focalx: Float32 = 0.0
    focaly: Float32 = 0.0
    cx: Float32 = 0.0
    cy: Float32 = 0.0
    alivetime: Int64 = 0
    period: Int32 = 0
    image: UInt8Array = field(default_factory=_u8)

    def validate(self) -> None:
        """Raise ValueError if an uncompressed image's size is not width*height*depth."""
        if self.width < 0 or self.height < 0:
            raise ValueError(f"negative size {self.width}x{self.height}")
        if not self.compressed and len(self.image) != self.width * self.height * self.depth:
            raise ValueError(
                f"image has {len(self.image)} bytes, {self.width}x{self.height}x{self.depth} needs "
                f"{self.width * self.height * self.depth}"
            )

    def array(self) -> np.ndarray:
        """The uncompressed image as an (H, W, depth) uint8 view."""
        return np.asarray(self.image).reshape(self.height, self.width, self.depth)


@message("RoboCompCameraRGBDSimple", version=2)
@dataclass(kw_only=True)
class TDepth:
    """A z-depth image: uint16 little-endian, row-major, depthFactor mm per unit, 0 = no data.

    focalx/focaly: px; cx/cy: principal point, px (pixel centres at integers), of this image (a driver
    that decimates scales them). alivetime: ms since epoch; period: ms between frames. depth: the H*W*2
    raw bytes, or with ``codec`` ("rvl", "zstd", "lz4", "png": ``interfaces/depthcodec.py``; "" raw)
    those bytes compressed losslessly (``compressed`` is then true). The decoded size, width x height,
    is bounded (MAX_DEPTH_PIXELS) before anything is decoded.
    """

    header: THeader = field(default_factory=THeader)
    compressed: Bool = False
    cameraID: Int32 = 0
    width: Int32 = 0
    height: Int32 = 0
    focalx: Float32 = 0.0
    focaly: Float32 = 0.0
    cx: Float32 = 0.0
    cy: Float32 = 0.0
    alivetime: Int64 = 0
    period: Int32 = 0
    depthFactor: Float32 = 1.0
    codec: String = ""
    depth: UInt8Array = field(default_factory=_u8)

    def validate(self) -> None:
        """Raise ValueError if the size is impossible, the codec unknown, the raw depth bytes do not match
        width*height*2 (a compressed payload: at most 4 bytes a pixel), or the factor is bad."""
        from .depthcodec import CODECS

        if self.width < 0 or self.height < 0:
            raise ValueError(f"negative size {self.width}x{self.height}")
        if self.width * self.height > MAX_DEPTH_PIXELS:
            raise ValueError(f"{self.width}x{self.height} is more than {MAX_DEPTH_PIXELS} pixels")
        if self.codec not in CODECS:
            raise ValueError(f"unknown depth codec {self.codec!r}")
        if bool(self.compressed) != bool(self.codec):
            raise ValueError(f"compressed is {bool(self.compressed)} but the codec is {self.codec or 'none'!r}")
        n = self.width * self.height
        if not self.codec and len(self.depth) != n * 2:
            raise ValueError(f"depth has {len(self.depth)} bytes, {self.width}x{self.height} uint16 needs {n * 2}")
        if self.codec and len(self.depth) > 4 * n + 1024:
            raise ValueError(f"a {self.codec} payload of {len(self.depth)} bytes for {self.width}x{self.height}")
        if not np.isfinite(self.depthFactor) or self.depthFactor <= 0:
            raise ValueError(f"depthFactor must be > 0, got {self.depthFactor}")

    def array(self) -> np.ndarray:
        """The depth image as an (H, W) uint16 array, in depth units (× depthFactor = mm): a view of the raw
        bytes, or decoded once from the codec (``depthcodec.DepthCodecError`` for a corrupt payload)."""
        if not self.codec:
            return np.frombuffer(np.asarray(self.depth), dtype="<u2").reshape(self.height, self.width)
        cached = self.__dict__.get("_decoded")
        if cached is None:
            from .depthcodec import decode

            cached = decode(self.depth, self.codec, width=self.width, height=self.height)
            cached.setflags(write=False)
            self.__dict__["_decoded"] = cached
        return cached

    @classmethod
    def from_array(cls, depth: np.ndarray, *, depth_factor: float = 1.0, **fields: object) -> TDepth:
        """Build a TDepth from an (H, W) image: uint16 in units of ``depth_factor`` mm, or
        float32/float64 in mm (converted to uint16 mm; non-finite, <= 0 or > 65535 -> 0)."""
        depth = np.asarray(depth)
        if depth.ndim != 2:
            raise ValueError(f"depth image must be 2-D, got shape {depth.shape}")
        if depth.dtype.kind == "f":
            mm = np.nan_to_num(depth, nan=0.0, posinf=0.0, neginf=0.0)
            mm = np.where((mm > 0) & (mm <= 65535), np.rint(mm), 0)
            depth, depth_factor = mm.astype("<u2"), 1.0
        elif depth.dtype != np.dtype("<u2"):
            depth = depth.astype("<u2")
        h, w = depth.shape
        codec = str(fields.pop("codec", ""))
        if codec:
            from .depthcodec import encode

            data = np.frombuffer(encode(depth, codec), np.uint8)
            return cls(width=w, height=h, depthFactor=float(depth_factor), depth=data, codec=codec, compressed=True,
                       **fields)
        raw = np.ascontiguousarray(depth).reshape(-1).view(np.uint8)
        return cls(width=w, height=h, depthFactor=float(depth_factor), depth=raw, **fields)


@message("RoboCompCameraRGBDSimple")
@dataclass(kw_only=True)
class TPoints:
    """A point cloud in the camera frame: points (3N,) float32 mm as x0,y0,z0,x1,... —
    RoboComp's sequence<Point3D{x,y,z}> as one flat column."""

    header: THeader = field(default_factory=THeader)
    cameraID: Int32 = 0
    alivetime: Int64 = 0
    period: Int32 = 0
    points: Float32Array = field(default_factory=_f32)

    def validate(self) -> None:
        """Raise ValueError unless the flat point column is a multiple of 3."""
        if len(self.points) % 3:
            raise ValueError(f"points has {len(self.points)} floats, not a multiple of 3")

    def array(self) -> np.ndarray:
        """The points as an (N, 3) float32 view."""
        return np.asarray(self.points).reshape(-1, 3)


@message("RoboCompCameraRGBDSimple")
@dataclass(kw_only=True)
class TRGBD:
    """getAll: image, depth and points of one instant."""

    image: TImage = field(default_factory=TImage)
    depth: TDepth = field(default_factory=TDepth)
    points: TPoints = field(default_factory=TPoints)

    def validate(self) -> None:
        """Validate the three parts."""
        self.image.validate()
        self.depth.validate()
        self.points.validate()


# --------------------------------------------------------------------------- JointMotor


@message("RoboCompJointMotor")
@dataclass(kw_only=True)
class TMotorStateMap:
    """The state of a component's motors at header.stampNs: per motor (InnerModel joint id in
    ``names``) its position (rad for a revolute joint, mm for a prismatic one), its speed
    (rad/s or mm/s) and whether it is moving; (M,) arrays in the order of ``names``."""

    header: THeader = field(default_factory=THeader)
    names: StringList = field(default_factory=list)
    pos: Float32Array = field(default_factory=_f32)
    vel: Float32Array = field(default_factory=_f32)
    isMoving: BoolArray = field(default_factory=lambda: np.zeros(0, np.bool_))

    def validate(self) -> None:
        """One position, speed and moving flag per name."""
        n = len(self.names)
        if not (len(self.pos) == len(self.vel) == len(self.isMoving) == n):
            raise ValueError(f"{n} names but {len(self.pos)} pos, {len(self.vel)} vel, {len(self.isMoving)} isMoving")


@message("RoboCompJointMotor")
@dataclass(kw_only=True)
class TMotorGoalPosition:
    """setPosition: move motor ``name`` to ``position`` (rad or mm) at most ``maxSpeed`` (rad/s or
    mm/s; 0: the motor's own maximum)."""

    name: String = ""
    position: Float32 = 0.0
    maxSpeed: Float32 = 0.0


# --------------------------------------------------------------------------- Simulator


@message("RoboCompSimulator")
@dataclass(kw_only=True)
class TGroundTruth:
    """The simulated world's true state at header.stampNs (simulated time): the robot's pose
    (x, z mm, alpha rad, world frame) and speeds, every person's centre (peopleX/peopleZ,
    mm, (P,) float32) and radius, the current goal, and the counts so far: collisions that
    count against the navigator (the robot moving into an obstacle or a person), people
    walking into the stopped robot, goals reached and failed. simTime: s since the start."""

    header: THeader = field(default_factory=THeader)
    simTime: Float32 = 0.0
    robotX: Float32 = 0.0
    robotZ: Float32 = 0.0
    robotAlpha: Float32 = 0.0
    adv: Float32 = 0.0
    rot: Float32 = 0.0
    peopleX: Float32Array = field(default_factory=_f32)
    peopleZ: Float32Array = field(default_factory=_f32)
    peopleRadius: Float32 = 0.0
    peopleHeight: Float32 = 0.0
    goalX: Float32 = 0.0
    goalZ: Float32 = 0.0
    goalIndex: Int32 = -1
    collisions: Int32 = 0
    personContacts: Int32 = 0
    goalsReached: Int32 = 0
    goalsFailed: Int32 = 0

    def validate(self) -> None:
        """peopleX and peopleZ have one entry per person."""
        if len(self.peopleX) != len(self.peopleZ):
            raise ValueError(f"{len(self.peopleX)} peopleX but {len(self.peopleZ)} peopleZ")


@message("RoboCompSimulator")
@dataclass(kw_only=True)
class TCollision:
    """A contact event at header.stampNs: kind 'obstacle' (the footprint touched a static obstacle
    or a wall), 'person' (the moving robot touched a person) or 'person-into-stopped-robot' (a
    person walked into the robot standing still: not the navigator's fault); the robot's pose
    (mm, rad) and whether it was moving; what it touched (shape kind or 'person N')."""

    header: THeader = field(default_factory=THeader)
    kind: String = ""
    what: String = ""
    x: Float32 = 0.0
    z: Float32 = 0.0
    alpha: Float32 = 0.0
    moving: Bool = False


# --------------------------------------------------------------------------- TrajectoryRobot2D


@message("RoboCompTrajectoryRobot2D")
@dataclass(kw_only=True)
class TargetPose:
    """RoboComp's TargetPose, verbatim: a target in the odometry frame (x, y, z mm; rx, ry, rz rad).
    A ground robot uses x, z (and ry, the final heading, when doRotation)."""

    doRotation: Bool = False
    x: Float32 = 0.0
    y: Float32 = 0.0
    z: Float32 = 0.0
    rx: Float32 = 0.0
    ry: Float32 = 0.0
    rz: Float32 = 0.0


@message("RoboCompTrajectoryRobot2D")
@dataclass(kw_only=True)
class NavState:
    """RoboComp's NavState, verbatim: the robot's pose (x, z mm, ang rad, odometry frame), its
    commanded speeds (advV mm/s, rotV rad/s), distanceToTarget mm, elapsedTime, estimatedTime and
    planningTime ms, and state (IDLE, EXECUTING, BLOCKED, REACHED, FAILED, STOPPED)."""

    x: Float32 = 0.0
    z: Float32 = 0.0
    ang: Float32 = 0.0
    advV: Float32 = 0.0
    rotV: Float32 = 0.0
    distanceToTarget: Float32 = 0.0
    elapsedTime: Int64 = 0
    estimatedTime: Int64 = 0
    planningTime: Int64 = 0
    state: String = "IDLE"


@message("RoboCompTrajectoryRobot2D")
@dataclass(kw_only=True)
class TGoReferenced:
    """goReferenced's arguments (target, xRef, zRef mm: a point of the robot, threshold mm)."""

    target: TargetPose = field(default_factory=TargetPose)
    xRef: Float32 = 0.0
    zRef: Float32 = 0.0
    threshold: Float32 = 0.0


@message("RoboCompTrajectoryRobot2D")
@dataclass(kw_only=True)
class TFloatResult:
    """A method's float result (go, changeTarget: the distance to the target, mm)."""

    value: Float32 = 0.0


@message("RoboCompTrajectoryRobot2D")
@dataclass(kw_only=True)
class NavigationParameterMap:
    """RoboComp's NavigationParameterMap (dictionary<string, string>) as parallel columns."""

    names: StringList = field(default_factory=list)
    values: StringList = field(default_factory=list)

    def validate(self) -> None:
        """Raise ValueError unless names and values have one length."""
        if len(self.names) != len(self.values):
            raise ValueError("names/values lengths differ")


@message("RclaserNavigation")
@dataclass(kw_only=True)
class TMaxSpeed:
    """setMaxSpeed: the navigator's speed limits from now on, adv mm/s and rot rad/s (0: its .conf's)."""

    adv: Float32 = 0.0
    rot: Float32 = 0.0


@message("RclaserNavigation")
@dataclass(kw_only=True)
class TNavStatus:
    """pushNavState, once per navigator cycle: the RoboComp NavState, the algorithm, the target
    (targetX/Z mm, odometry frame; hasTarget), the sub-goal it steers to (subgoalX/Z mm, odometry
    frame; hasSubgoal), the chosen direction (rad, base frame, 0 ahead, + towards +X), the speeds it
    wanted (wantedAdv mm/s, wantedRot rad/s) and the speed the safety rule allowed (allowedAdv
    mm/s), and why it did what it did (reason: e.g. 'goal-reachable', 'subgoal', 'patience-spin',
    'no-scan', 'blocked')."""

    header: THeader = field(default_factory=THeader)
    nav: NavState = field(default_factory=NavState)
    algorithm: String = ""
    hasTarget: Bool = False
    targetX: Float32 = 0.0
    targetZ: Float32 = 0.0
    hasSubgoal: Bool = False
    subgoalX: Float32 = 0.0
    subgoalZ: Float32 = 0.0
    direction: Float32 = 0.0
    wantedAdv: Float32 = 0.0
    wantedRot: Float32 = 0.0
    allowedAdv: Float32 = 0.0
    reason: String = ""


# --------------------------------------------------------------------------- CommonBehavior


@message("RoboCompCommonBehavior")
@dataclass(kw_only=True)
class TPeriod:
    """getPeriod / setPeriod: compute period, ms."""

    period: Int32 = 0


@message("RoboCompCommonBehavior")
@dataclass(kw_only=True)
class TTimeAwake:
    """timeAwake: seconds since the component started."""

    seconds: Int32 = 0


@message("RoboCompCommonBehavior")
@dataclass(kw_only=True)
class TParameterList:
    """RoboComp's ParameterList (dictionary<string, Parameter{editable, value, type}>) as
    parallel columns: names[i] has values[i], types[i], editable[i]."""

    names: StringList = field(default_factory=list)
    values: StringList = field(default_factory=list)
    types: StringList = field(default_factory=list)
    editable: BoolArray = field(default_factory=lambda: np.zeros(0, bool))

    def validate(self) -> None:
        """Raise ValueError unless the four columns have one length."""
        n = {len(self.names), len(self.values), len(self.types), len(self.editable)}
        if len(n) != 1:
            raise ValueError("names/values/types/editable lengths differ")

    def as_dict(self) -> dict[str, str]:
        """name -> value."""
        return dict(zip(self.names, self.values, strict=True))


@message("RoboCompCommonBehavior", version=2)
@dataclass(kw_only=True)
class TComponentState:
    """getState: RoboComp's State (Starting, Running, Stopping) plus the component's counters.

    host: the host it runs on (its ``HostName`` key, else the hostname); pid: its process id; wallNs: its
    host's wall clock when it answered, ns since the Unix epoch (rc-deploy status measures each host's
    clock offset from it and the call's round trip).

    counters[i] named names[i] (e.g. 'received/rgbd1/CameraRGBDSimple/pushDepth',
    'dropped/decode', 'published/Laser/pushLaserData'), counts[i] events since start,
    rates[i] events/s over the last few seconds; gauges[i] is a current value
    gaugeValues[i] (e.g. 'camera/rgbd1/age_ms', 'scan/latency_ms_p99').
    """

    component: String = ""
    state: String = "Starting"
    host: String = ""
    pid: Int32 = 0
    wallNs: Int64 = 0
    uptimeS: Float32 = 0.0
    period: Int32 = 0
    names: StringList = field(default_factory=list)
    counts: UInt64Array = field(default_factory=lambda: np.zeros(0, np.uint64))
    rates: Float64Array = field(default_factory=lambda: np.zeros(0, np.float64))
    gauges: StringList = field(default_factory=list)
    gaugeValues: Float64Array = field(default_factory=lambda: np.zeros(0, np.float64))

    def validate(self) -> None:
        """Raise ValueError unless the counter and gauge columns have one length each."""
        if not (len(self.names) == len(self.counts) == len(self.rates)):
            raise ValueError("names/counts/rates lengths differ")
        if len(self.gauges) != len(self.gaugeValues):
            raise ValueError("gauges/gaugeValues lengths differ")

    def gauge_values(self) -> dict[str, float]:
        """gauge name -> value."""
        return {n: float(v) for n, v in zip(self.gauges, self.gaugeValues, strict=True)}

    def counters(self) -> dict[str, tuple[int, float]]:
        """name -> (count, rate per second)."""
        return {n: (int(c), float(r)) for n, c, r in zip(self.names, self.counts, self.rates, strict=True)}


#: every message class, in declaration order.
ALL_MESSAGES: tuple[type, ...] = tuple(REGISTRY.values())
