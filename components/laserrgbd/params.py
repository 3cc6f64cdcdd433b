"""laserRGBD's ``.conf`` keys (the paper's Table I, same names and units) and their checks.

Shared by the component and the offline tool ``laserrgbd-fuse``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from innermodel import InnerModel, InnerModelError
from rclaser.components.lib.robot_body import RobotBody, robot_body
from rclaser.components.lib.servants import REMOTE_SCAN_PARAM
from rclaser.components.runtime.conf import Config, Param

from .fusion import TWO_PI, Body, ScanSpec
from .localmap import MapSpec

#: keys this component no longer has, and what replaced them (a .conf naming one is told so)
REMOVED_KEYS: dict[str, str] = {
    "FreeSpaceTime": "the local map replaced the free-space grid: free knowledge no longer expires with time, it is "
                     "invaded from where something could come unseen (MaxObstacleSpeed)",
}

PARAMS: tuple[Param, ...] = (
    Param("InnerModelPath", "path", required=True, help="RoboComp InnerModel XML (relative to this .conf)"),
    Param("LaserBaseID", "str", "robot", "InnerModel node whose frame the scan is in"),
    Param("LaserSize", "int", 360, "number of beams N", min=1, max=100000, editable=True),
    Param("FOV", "float", TWO_PI, "field of view, rad (within 1e-3 of 2*pi: the full circle)", editable=True),
    Param("MinHeight", "float", 100.0, "lowest obstacle height, mm (base frame y)", editable=True),
    Param("MaxHeight", "float", 1800.0, "highest obstacle height, mm", editable=True),
    Param("MinHeightNeg", "float", -100.0, "below this height a point is a hole (negative obstacle), mm",
          editable=True),
    Param("MinRange", "float", 100.0, "nearer points count nothing, mm (the robot's own body is removed by its "
          "footprint: BodyMargin)", min=0, editable=True),
    Param("MaxRange", "float", 4000.0, "farther points are not obstacles; empty beams report it, mm", min=0,
          editable=True),
    Param("DepthStream", "str", "pushDepth", "the cameras' stream fused: pushDepth (full frames: on their host, "
          "through shared memory) or pushDepthRemote (their RemoteCodec / RemoteDecimation copy, for a laserrgbd on "
          "another host)", choices=("pushDepth", "pushDepthRemote")),
    Param("DecimationLevel", "int", 1, "use every n-th row and column (0 and 1: every pixel)", min=0, max=64),
    Param("RGBDNumber", "int", 0, "number of RGBDProxyN/RGBDIDN pairs", min=0),
    Param("RGBDProxy{n}", "proxy", help="camera component n (CameraRGBDSimple)"),
    Param("RGBDID{n}", "str", help="InnerModel rgbd node of camera n"),
    Param("RGBDProxies", "str", "", "'auto' (or a glob of component names): fuse every camera that appears "
          "whose node is an rgbd node of the InnerModel"),
    Param("LaserProxy{n}", "proxy", help="laser component n (Laser): its scans are fused too"),
    Param("LaserStream", "str", "pushLaserData", "the lasers' stream fused: pushLaserData (full scans) or "
          "pushLaserDataRemote (their RemoteScan copy, ~7 bytes a beam, for a laser on another host)",
          choices=("pushLaserData", "pushLaserDataRemote")),
    REMOTE_SCAN_PARAM,
    Param("LaserID{n}", "str", help="InnerModel node of laser n"),
    Param("LaserProxy", "proxy", "", "a laser component (RoboComp's single-laser key; the first laser input)"),
    Param("ActualLaserID", "str", "", "InnerModel node of LaserProxy's laser"),
    Param("PointsProxy{n}", "proxy", help="point sensor component n (PointCloud pushPoints, in its node frame)"),
    Param("PointsID{n}", "str", help="InnerModel node of point sensor n"),
    Param("DifferentialRobotProxy", "proxy", "", "base component for odometry (GenericBase pushBaseState)"),
    Param("OmniRobotProxy", "proxy", "", "an omni base for odometry (used like DifferentialRobotProxy)"),
    Param("JointMotorProxy", "proxy", "", "JointMotor component whose pushMotorStates move the InnerModel's joints"),
    Param("UpdateJoint", "bool", False, "update InnerModel joints (and so the cameras' poses) from JointMotorProxy"),
    Param("MaxFrameAge", "int", 200, "a camera whose newest frame is older stops contributing, ms (host clock)",
          min=1, max=2000, editable=True),
    Param("PublishRate", "float", 0.0, "most scans per second (0: one per new frame)", min=0, max=1000,
          editable=True),
    Param("MotionCompensation", "bool", False, "move each camera's points to the scan's time with odometry "
          "(only sources whose clock is within 10 ms of this host's)"),
    Param("MemoryTime", "int", 3000, "the local map keeps the marks of an obstacle seen to move where no camera sees "
          "them for this long, ms, then they are unknown (not free); static obstacles stay", min=0, max=600000,
          editable=True),
    Param("StartFreeRadius", "float", 0.0, "a start-up assumption, logged: the disc of this radius (mm) around the "
          "robot taken as free until seen otherwise (the robot was put down in open space; its body hides the floor "
          "right beside it); 0: assume nothing", min=0, max=10000),
    Param("BodyMargin", "float", 30.0, "the robot's body (its InnerModel's collide planes under LaserBaseID) grown by "
          "this, mm: its own points count nothing", min=0, max=500),
    Param("LocalMap", "bool", True, "keep the local map (false: the scan holds only what the sensors see now, the "
          "paper's virtual laser without its memory -- e.g. a sub-fuser feeding another laserrgbd; no map is "
          "published and getLocalMap answers an empty one)"),
    Param("LocalMapSize", "float", 8000.0, "side of the square local map around the robot, mm", min=1000,
          max=40000),
    Param("LocalMapResolution", "float", 50.0, "cell side of the local map, mm", min=10, max=500),
    Param("LocalMapRate", "float", 5.0, "pushLocalMap per second (0: not published; getLocalMap still answers)",
          min=0, max=50, editable=True),
    Param("MaxObstacleSpeed", "float", 2000.0, "how fast something unseen may come, mm/s: known-free space is "
          "invaded at this speed from unknown space and from obstacles seen to move, through cells no camera sees",
          min=0, max=20000, editable=True),
    Param("OverlayRate", "float", 0.0, "per-camera debugging overlay images per second (0: off)", min=0, max=30,
          editable=True),
)


@dataclass
class InputSpec:
    """One configured input: the component name and its InnerModel node."""

    component: str
    node_id: str


@dataclass
class LaserRGBDSettings:
    """Checked settings of a laserRGBD instance."""

    spec: ScanSpec
    innermodel: InnerModel
    base_id: str
    decimation: int
    body: RobotBody
    map_spec: MapSpec
    cameras: list[InputSpec] = field(default_factory=list)
    lasers: list[InputSpec] = field(default_factory=list)
    point_sensors: list[InputSpec] = field(default_factory=list)
    auto_pattern: str = ""
    odometry: str = ""


#: the keys that make the scan's geometry (its ScanSpec); all editable at run time
SPEC_KEYS: tuple[str, ...] = ("LaserSize", "FOV", "MinHeight", "MaxHeight", "MinHeightNeg", "MinRange", "MaxRange")


def scan_spec_problem(values: Mapping[str, Any]) -> tuple[str, str] | None:
    """What makes SPEC_KEYS values (LaserSize beams, FOV rad, heights and ranges mm) impossible, as
    (the key to blame, a message); None when they make a valid ScanSpec."""
    if values["MinHeight"] > values["MaxHeight"]:
        return "MinHeight", f"MinHeight {values['MinHeight']} > MaxHeight {values['MaxHeight']}"
    if values["MinRange"] >= values["MaxRange"]:
        return "MinRange", f"MinRange {values['MinRange']} >= MaxRange {values['MaxRange']}"
    if not 0 < values["FOV"] <= TWO_PI + 1e-3:
        return "FOV", f"FOV must be in (0, 2*pi = {TWO_PI:.6f}] rad, got {values['FOV']}"
    return None


def spec_of(values: Mapping[str, Any], *, body: Body | None = None) -> ScanSpec:
    """The ScanSpec of SPEC_KEYS values (LaserSize beams, FOV rad, heights and ranges mm) and the robot's ``body``;
    ValueError naming the key when they are impossible (MinHeight > MaxHeight, MinRange >= MaxRange, a FOV
    outside (0, 2*pi])."""
    problem = scan_spec_problem(values)
    if problem is not None:
        raise ValueError(problem[1])
    return ScanSpec(laser_size=values["LaserSize"], fov=values["FOV"], min_range=values["MinRange"],
                    max_range=values["MaxRange"], min_height=values["MinHeight"], max_height=values["MaxHeight"],
                    min_height_neg=values["MinHeightNeg"], body=body)


def body_box(body: RobotBody, margin: float) -> Body:
    """The box the fusion removes as the robot itself: the footprint grown by ``margin`` mm, up to the body's top
    plus it."""
    fp = body.footprint
    return (fp.width / 2 + margin, fp.depth / 2 + margin, body.height + margin)


def map_spec(values: Mapping[str, Any], body: RobotBody) -> MapSpec:
    """The local map's spec from the keys (LocalMap*, heights, MaxRange, MaxObstacleSpeed, MemoryTime, BodyMargin)
    and the robot's body."""
    return MapSpec(size=values["LocalMapSize"], resolution=values["LocalMapResolution"],
                   min_height=values["MinHeight"], max_height=values["MaxHeight"],
                   min_height_neg=values["MinHeightNeg"], max_range=values["MaxRange"], robot_height=body.height,
                   footprint=body.footprint, body_margin=values["BodyMargin"],
                   max_obstacle_speed=values["MaxObstacleSpeed"], memory_s=values["MemoryTime"] / 1000.0)


def scan_spec(cfg: Config, *, body: Body | None = None) -> ScanSpec:
    """The ScanSpec of a checked config; ConfigError at the offending key."""
    problem = scan_spec_problem(cfg.values)
    if problem is not None:
        raise cfg.error(*problem)
    return spec_of(cfg.values, body=body)


def _pairs(cfg: Config, proxy: str, node: str) -> list[InputSpec]:
    proxies, nodes = cfg.family(f"{proxy}{{n}}"), cfg.family(f"{node}{{n}}")
    for n in proxies.keys() - nodes.keys():
        raise cfg.error(f"{proxy}{n}", f"{proxy}{n} has no {node}{n}")
    for n in nodes.keys() - proxies.keys():
        raise cfg.error(f"{node}{n}", f"{node}{n} has no {proxy}{n}")
    return [InputSpec(proxies[n], nodes[n]) for n in sorted(proxies)]


def load_settings(cfg: Config) -> LaserRGBDSettings:
    """Cross-check the keys and load the InnerModel (with the robot's body: its collide planes under LaserBaseID);
    ConfigError naming the key."""
    scan_spec(cfg)  # the geometry's own checks first
    path = cfg["InnerModelPath"]
    if not Path(path).is_file():
        raise cfg.error("InnerModelPath", f"no such InnerModel file {path}")
    try:
        im = InnerModel.load(path)
    except InnerModelError as exc:
        raise cfg.error("InnerModelPath", str(exc)) from None
    base = cfg["LaserBaseID"]
    if base not in im:
        raise cfg.error("LaserBaseID", f"{base!r} is not a node of {path}")
    try:
        body = robot_body(im, base)
    except InnerModelError as exc:
        raise cfg.error("InnerModelPath", str(exc)) from None
    spec = scan_spec(cfg, body=body_box(body, cfg["BodyMargin"]))
    cameras = _pairs(cfg, "RGBDProxy", "RGBDID")
    if cfg["RGBDNumber"] and cfg["RGBDNumber"] != len(cameras):
        raise cfg.error("RGBDNumber", f"RGBDNumber = {cfg['RGBDNumber']} but {len(cameras)} RGBDProxyN are given")
    rgbd_ids = {node.id for node in im.nodes_of_type("rgbd")}
    for n, cam in zip(sorted(cfg.family("RGBDProxy{n}")), cameras, strict=True):
        if cam.node_id not in rgbd_ids:
            raise cfg.error(f"RGBDID{n}", f"{cam.node_id!r} is not an rgbd node of {path} "
                            f"(rgbd nodes: {', '.join(sorted(rgbd_ids)) or 'none'})")
    lasers = _pairs(cfg, "LaserProxy", "LaserID")
    laser_keys = [f"LaserID{n}" for n in sorted(cfg.family("LaserProxy{n}"))]
    if cfg["LaserProxy"]:
        lasers.insert(0, InputSpec(cfg["LaserProxy"], cfg["ActualLaserID"] or "laser"))
        laser_keys.insert(0, "ActualLaserID")
    points = _pairs(cfg, "PointsProxy", "PointsID")
    point_keys = [f"PointsID{n}" for n in sorted(cfg.family("PointsProxy{n}"))]
    for item, key in (*zip(lasers, laser_keys, strict=True), *zip(points, point_keys, strict=True)):
        if item.node_id not in im:
            raise cfg.error(key, f"{item.node_id!r} is not a node of {path}")
    return LaserRGBDSettings(spec=spec, innermodel=im, base_id=base, decimation=cfg["DecimationLevel"],
                             body=body, map_spec=map_spec(cfg.values, body),
                             cameras=cameras, lasers=lasers, point_sensors=points,
                             auto_pattern=cfg["RGBDProxies"], odometry=cfg["DifferentialRobotProxy"] or
                             cfg["OmniRobotProxy"])


def fov_degrees(spec: ScanSpec) -> int:
    """The field of view in whole degrees (LaserConfData.maxDegrees)."""
    return round(math.degrees(spec.fov))
