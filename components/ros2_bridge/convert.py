"""This project's messages as ROS 2 Jazzy's (rosbags' typestore: its message classes, CDR and RIHS01 hashes),
and back. Pure: no Zenoh here.

Frames: RoboComp's InnerModel is X right, Y up, Z forward, mm; a heading ``alpha`` (rad) and a scan's beam
angles turn clockwise seen from above (0 = forward, +Z). ROS (REP-103) is x forward, y left, z up, m, angles
counter-clockwise. So a point (x, y, z) mm is (z, -x, y) / 1000 m, a heading or beam angle a is -a, and a
rotation speed rot (rad/s, clockwise) is -rot. Beam states (REP-117): ``scan_ranges``; the local map as an
OccupancyGrid: ``occupancy_grid``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
from rosbags.typesys import Stores, get_typestore

from rclaser.interfaces import messages as m
from rclaser.interfaces.messages import localmap

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/Twist"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"


@functools.cache
def typestore():  # noqa: ANN201 - rosbags Typestore
    """ROS 2 Jazzy's message types (rosbags)."""
    return get_typestore(Stores.ROS2_JAZZY)


def type_hash(ros_type: str) -> str:
    """A type's REP-2011 hash (``RIHS01_<64 hex>``), as ROS 2 Jazzy computes it."""
    return typestore().hash_rihs01(ros_type)


def cdr(msg: object, ros_type: str) -> bytes:
    """A message as CDR (little-endian, with its 4-byte encapsulation header ``00 01 00 00``, as rosbags
    writes it): an rmw_zenoh sample's payload."""
    return bytes(typestore().serialize_cdr(msg, ros_type))


def from_cdr(data: bytes, ros_type: str) -> object:
    """CDR bytes as a message of ``ros_type`` (rosbags raises on malformed bytes)."""
    return typestore().deserialize_cdr(data, ros_type)


def _t(name: str):  # noqa: ANN202 - a rosbags message class
    return typestore().types[name]


def stamp(ns: int) -> object:
    """builtin_interfaces/Time of ``ns`` since the Unix epoch."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return _t("builtin_interfaces/msg/Time")(sec=sec, nanosec=nsec)


def header(ns: int, frame_id: str) -> object:
    """std_msgs/Header."""
    return _t("std_msgs/msg/Header")(stamp=stamp(ns), frame_id=frame_id)


def quaternion_yaw(yaw: float) -> object:
    """geometry_msgs/Quaternion of a rotation ``yaw`` rad about z."""
    return _t("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def scan_angles(angle: np.ndarray, *, tolerance: float = 1e-4) -> tuple[float, float]:
    """ROS's (angle_min, angle_increment) of a scan whose beams are ``angle`` (RoboComp's, increasing): the
    beams in reverse order; ValueError if they are not evenly spaced (a LaserScan cannot carry them)."""
    n = len(angle)
    if n == 0:
        raise ValueError("an empty scan")
    if n == 1:
        return -float(angle[0]), 0.0
    step = (float(angle[-1]) - float(angle[0])) / (n - 1)
    if step <= 0 or np.abs(angle - (float(angle[0]) + step * np.arange(n))).max() > tolerance:
        raise ValueError("the scan's angles are not evenly spaced and increasing")
    return -float(angle[-1]), step


def scan_ranges(scan: m.TLaserData, *, range_min_mm: float, range_max_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """(ranges, near) (N,) float32 m, in ROS's beam order (reversed), per REP-117, from what each beam promises
    (``TLaserData.obstacle_range`` and ``known_free``); near: where each beam's known-free stretch begins
    (nearer than it the beam was not observed: a blind zone), NaN where nothing is known free (an unknown beam,
    a remembered one with near >= dist).

    A beam with an obstacle (*hit* or *remembered*) is its range (``-inf`` if nearer than range_min: an obstacle
    too close to range); a beam without one known free out to range_max (*free*) is ``+inf``; a free beam
    observed only to a shorter extent, an *unknown* beam and a malformed one are ``NaN`` -- never a false
    obstacle, never a false free."""
    obstacle = scan.obstacle_range()                 # mm, inf where the beam holds no obstacle
    lo, hi = scan.known_free()                       # mm, (inf, -inf) where nothing is known free
    has = np.isfinite(obstacle)
    out = np.full(len(obstacle), np.nan)
    out[has] = obstacle[has] / 1000.0
    out[has & (obstacle < range_min_mm)] = -np.inf
    out[~has & (hi >= range_max_mm - 0.5)] = np.inf  # no obstacle, known free out to range_max: a free beam
    near = np.where(np.isfinite(lo), lo / 1000.0, np.nan)
    return out[::-1].astype(np.float32), near[::-1].astype(np.float32)


def laser_scans(scan: m.TLaserData, *, frame_id: str, range_min_mm: float,
                range_max_mm: float) -> tuple[object, object]:
    """(sensor_msgs/LaserScan of the scan, LaserScan of its near limits), stamped with its capture time."""
    angle_min, inc = scan_angles(scan.angle)
    ranges, near = scan_ranges(scan, range_min_mm=range_min_mm, range_max_mm=range_max_mm)
    n = len(ranges)
    hdr = header(scan.header.stampNs, frame_id)
    common = dict(header=hdr, angle_min=angle_min, angle_max=angle_min + inc * (n - 1), angle_increment=inc,
                  time_increment=0.0, scan_time=0.0, range_min=range_min_mm / 1000.0,
                  range_max=range_max_mm / 1000.0, intensities=np.zeros(0, np.float32))
    cls = _t(LASER_SCAN)
    return cls(ranges=ranges, **common), cls(ranges=near, **common)


#: TLocalMap.state -> OccupancyGrid.data: free 0, occupied and hole 100 (neither can be driven over), unknown
#: and any state TLocalMap does not define -1
_GRID_VALUE = np.full(256, -1, np.int8)
_GRID_VALUE[[localmap.FREE, localmap.OCCUPIED, localmap.HOLE]] = (0, 100, 100)


def occupancy_grid(local_map: m.TLocalMap, *, frame_id: str) -> object:
    """nav_msgs/OccupancyGrid of laserrgbd's local map, in ``frame_id`` (the odometry's frame), stamped with the
    map's time (``header.stampNs``; ``info.map_load_time`` too).

    Axes (the bridge's odometry's, REP-103): the map lies in the raw odometry frame, X right, Z forward, mm; ROS's
    odom frame is x forward, y left, m: a point (X, Z) mm is (x, y) = (Z, -X) / 1000 m. TLocalMap's (height,
    width) grid has rows along Z, cells along X, its cell (jz, ix) covering X in [originX + ix res,
    originX + (ix + 1) res) and Z in [originZ + jz res, ...). The OccupancyGrid is row-major with rows along ROS
    y, cells along ROS x, so it is TLocalMap's grid transposed and its rows reversed: ``info.width`` = TLocalMap's
    height (cells along x), ``info.height`` = its width (rows along y), data[r, c] = state[jz = c,
    ix = width - 1 - r]; ``info.origin``, the corner of cell (0, 0), is (originZ, -(originX + width res)) / 1000 m,
    z 0, unrotated; ``info.resolution`` res / 1000 m. (A cell's X edges swap their open ends: X in [a, b) is
    y in (-b / 1000, -a / 1000].)

    Values: free 0, occupied 100, hole 100 (a floor too low to drive on), unknown -1 (and any other state);
    ``data`` (info.height * info.width,) int8, row-major."""
    lm = local_map
    res = float(lm.resolution)
    grid = _GRID_VALUE[np.asarray(lm.state, np.uint8)].reshape(lm.height, lm.width)   # (jz, ix)
    data = np.ascontiguousarray(grid.T[::-1]).reshape(-1)                              # (r = width - 1 - ix, c = jz)
    corner = _t("geometry_msgs/msg/Point")(x=float(lm.originZ) / 1000.0, y=-(float(lm.originX) + lm.width * res)
                                           / 1000.0, z=0.0)
    info = _t("nav_msgs/msg/MapMetaData")(
        map_load_time=stamp(lm.header.stampNs), resolution=res / 1000.0, width=int(lm.height), height=int(lm.width),
        origin=_t("geometry_msgs/msg/Pose")(position=corner, orientation=quaternion_yaw(0.0)))
    return _t(OCCUPANCY_GRID)(header=header(lm.header.stampNs, frame_id), info=info, data=data)


def odometry(state: m.TBaseState, *, odom_frame: str, base_frame: str) -> tuple[object, object]:
    """(nav_msgs/Odometry, the odom -> base TransformStamped) of a base state's wheel odometry."""
    x, y, yaw = state.z / 1000.0, -state.x / 1000.0, -state.alpha
    hdr = header(state.header.stampNs, odom_frame)
    q = quaternion_yaw(yaw)
    vec, point = _t("geometry_msgs/msg/Vector3"), _t("geometry_msgs/msg/Point")
    pose = _t("geometry_msgs/msg/PoseWithCovariance")(pose=_t("geometry_msgs/msg/Pose")(
        position=point(x=x, y=y, z=0.0), orientation=q), covariance=np.zeros(36))
    twist = _t("geometry_msgs/msg/TwistWithCovariance")(twist=_t(TWIST)(
        linear=vec(x=state.advVz / 1000.0, y=-state.advVx / 1000.0, z=0.0), angular=vec(x=0.0, y=0.0, z=-state.rotV)),
        covariance=np.zeros(36))
    odom = _t(ODOMETRY)(header=hdr, child_frame_id=base_frame, pose=pose, twist=twist)
    tf = _t("geometry_msgs/msg/TransformStamped")(header=hdr, child_frame_id=base_frame, transform=_t(
        "geometry_msgs/msg/Transform")(translation=vec(x=x, y=y, z=0.0), rotation=q))
    return odom, tf


def tf_message(transforms: Sequence[object]) -> object:
    """tf2_msgs/TFMessage."""
    return _t(TF_MESSAGE)(transforms=list(transforms))


#: RoboComp (x right, y up, z forward) to REP-103 (x forward, y left, z up) axes
_AXES = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def matrix_quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a 3x3 rotation matrix (Shepperd's method: the largest of w, x, y, z first)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        k = 2.0 * math.sqrt(1.0 + tr)
        return (r[2, 1] - r[1, 2]) / k, (r[0, 2] - r[2, 0]) / k, (r[1, 0] - r[0, 1]) / k, k / 4
    if r[0, 0] >= r[1, 1] and r[0, 0] >= r[2, 2]:
        k = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        return k / 4, (r[0, 1] + r[1, 0]) / k, (r[0, 2] + r[2, 0]) / k, (r[2, 1] - r[1, 2]) / k
    if r[1, 1] >= r[2, 2]:
        k = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        return (r[0, 1] + r[1, 0]) / k, k / 4, (r[1, 2] + r[2, 1]) / k, (r[0, 2] - r[2, 0]) / k
    k = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
    return (r[0, 2] + r[2, 0]) / k, (r[1, 2] + r[2, 1]) / k, k / 4, (r[1, 0] - r[0, 1]) / k


def static_transform(parent_from_child: np.ndarray, *, ns: int, parent: str, child: str) -> object:
    """The TransformStamped of an InnerModel transform (4x4, mm, RoboComp axes) between two ROS frames."""
    rot = _AXES @ parent_from_child[:3, :3] @ _AXES.T
    t = _AXES @ parent_from_child[:3, 3] / 1000.0
    qx, qy, qz, w = matrix_quaternion(rot)
    vec = _t("geometry_msgs/msg/Vector3")
    q = _t("geometry_msgs/msg/Quaternion")(x=float(qx), y=float(qy), z=float(qz), w=float(w))
    return _t("geometry_msgs/msg/TransformStamped")(header=header(ns, parent), child_frame_id=child, transform=_t(
        "geometry_msgs/msg/Transform")(translation=vec(x=float(t[0]), y=float(t[1]), z=float(t[2])), rotation=q))


def twist_command(twist: object) -> tuple[float, float]:
    """A geometry_msgs/Twist as setSpeedBase's (adv mm/s, rot rad/s clockwise); ValueError if not finite."""
    adv, rot = float(twist.linear.x) * 1000.0, -float(twist.angular.z)
    if not (math.isfinite(adv) and math.isfinite(rot)):
        raise ValueError(f"a Twist with non-finite speeds (linear.x {twist.linear.x}, angular.z {twist.angular.z})")
    return adv, rot
