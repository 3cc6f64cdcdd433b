"""The small robot interface a navigation core is written against (MRPT's CRobot2NavInterface,
reduced): pose and speeds in, a scan in, speed commands out. A core takes a ``Robot`` and
never knows whether it drives the bus (``BusRobot``, the components' shell), or a fake in a
unit test (``KinematicRobot``: a unicycle in a world, scanned by ray casting).

Frames and units: the odometry frame of the base (x, z mm; alpha rad, positive clockwise
from above); a scan in the base frame, RoboComp's laser convention (``lib/scan.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from rclaser.components.runtime import Arrival, DifferentialRobotPrx, ProxyUnavailable, RemoteError, Runtime
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import GENERIC_BASE, LASER, LOCAL_MAP

from .pose import Pose, arc
from .scan import bin_centre_angles


@dataclass(frozen=True, kw_only=True)
class RobotState:
    """The base at time ``t_s`` (the robot's clock, s): pose in the odometry frame, speeds adv mm/s, rot rad/s."""

    t_s: float
    pose: Pose
    adv: float = 0.0
    rot: float = 0.0


@dataclass(frozen=True, kw_only=True)
class Scan:
    """A scan in the base frame: angle (N,) rad, dist (N,) mm, state (N,) BeamState, near (N,) mm (what each
    promises: ``messages.BeamState``); t_s its time (s)."""

    t_s: float
    angle: np.ndarray
    dist: np.ndarray
    state: np.ndarray
    near: np.ndarray


@dataclass(frozen=True, kw_only=True)
class LocalMapSnapshot:
    """A local map as a navigator reads it (``TLocalMap``'s content): ``t_s`` when it was stated (the robot's clock,
    s); ``pose`` the robot's raw odometry pose then (mm, rad: where the robot stood in the map); ``origin`` the
    odometry-frame corner (x, z mm) of cell (0, 0) and ``resolution`` mm a cell's side; ``state`` (H, W) uint8
    column states (``messages.localmap``: 0 free, 100 occupied, 101 hole, 255 unknown); ``free_for_ms`` (H, W)
    for how long after ``t_s`` each column stays free at least (65535: as long as anyone can tell); the obstacles
    seen to move: ``movers`` (K, 5) float (x, z mm, vx, vz mm/s, radius mm) in the odometry frame."""

    t_s: float
    pose: Pose
    origin: tuple[float, float]
    resolution: float
    state: np.ndarray
    free_for_ms: np.ndarray
    movers: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))


def snapshot_of(msg: m.TLocalMap, *, t_s: float) -> LocalMapSnapshot:
    """A ``TLocalMap`` (validated) as a snapshot stated at ``t_s`` (the robot's clock)."""
    msg.validate()
    shape = (int(msg.height), int(msg.width))
    movers = np.stack([np.asarray(c, np.float64) for c in (msg.obstacleX, msg.obstacleZ, msg.obstacleVx,
                                                             msg.obstacleVz, msg.obstacleRadius)], axis=1) \
        if len(msg.obstacleX) else np.zeros((0, 5))
    return LocalMapSnapshot(t_s=t_s, pose=(float(msg.robotX), float(msg.robotZ), float(msg.robotAlpha)),
                            origin=(float(msg.originX), float(msg.originZ)), resolution=float(msg.resolution),
                            state=np.asarray(msg.state).reshape(shape),
                            free_for_ms=np.asarray(msg.freeFor).reshape(shape), movers=movers)


class Robot(Protocol):
    """What a navigation core may ask of a robot."""

    def now_s(self) -> float:
        """The robot's clock, s."""

    def state(self) -> RobotState | None:
        """The newest pose and speeds (None: no odometry yet)."""

    def scan(self) -> Scan | None:
        """The newest scan that is still fresh (None: none, or too old to drive on)."""

    def local_map(self) -> LocalMapSnapshot | None:
        """The newest local map that is still fresh (None: none, too old, or a robot without one)."""

    def change_speeds(self, adv: float, rot: float) -> bool:
        """Command speeds (mm/s, rad/s); False if the base did not take them."""

    def stop(self) -> bool:
        """Stop the base; False if it could not be told."""


class BusRobot:
    """A ``Robot`` over the bus, for a worker: the scan from a Laser's ``pushLaserData``, the odometry
    from a base's ``GenericBase/pushBaseState`` (with ``odometry``), commands to its DifferentialRobot.
    A scan older than ``max_scan_age_s`` (on this host's clock at arrival) is not given out. With
    ``corrected`` the pose is the base's corrected one (``correctedX/Z/Alpha``: the odometry moved by
    a localiser's ``correctOdometer``; the odometry itself until corrected). With ``local_map`` (a component's
    name) its ``LocalMap/pushLocalMap`` too, given out while younger than ``max_map_age_s``."""

    def __init__(self, rt: Runtime, *, laser: str, base: str, max_scan_age_s: float, odometry: bool = True,
                 corrected: bool = False, local_map: str = "", max_map_age_s: float = 1.0) -> None:
        self.rt, self.max_scan_age_s, self.corrected = rt, max_scan_age_s, corrected
        self.max_map_age_s = max_map_age_s
        self.base = rt.proxy(DifferentialRobotPrx, base)
        self._scan: m.TLaserData | None = None
        self._scan_s = -math.inf
        self._state: RobotState | None = None
        self._map: LocalMapSnapshot | None = None
        rt.subscribe(laser, LASER, "pushLaserData", self._on_scan)
        if local_map:
            rt.subscribe(local_map, LOCAL_MAP, "pushLocalMap", self._on_map)
        if odometry:
            rt.subscribe(base, GENERIC_BASE, "pushBaseState", self._on_base)

    def _on_scan(self, msg: m.TLaserData, arrival: Arrival) -> None:
        self._scan, self._scan_s = msg, arrival.monotonic_s

    def _on_map(self, msg: m.TLocalMap, arrival: Arrival) -> None:
        try:
            self._map = snapshot_of(msg, t_s=arrival.monotonic_s)
        except ValueError as exc:
            self.rt.drop("local-map", f"a malformed local map: {exc}")

    def _on_base(self, msg: m.TBaseState, arrival: Arrival) -> None:
        pose = (float(msg.correctedX), float(msg.correctedZ), float(msg.correctedAlpha)) if self.corrected else \
            (float(msg.x), float(msg.z), float(msg.alpha))
        if not all(math.isfinite(v) for v in (*pose, msg.advVz, msg.rotV)):
            self.rt.drop("odometry", f"a base state that is not finite: {pose}")
            return
        self._state = RobotState(t_s=arrival.monotonic_s, pose=pose, adv=float(msg.advVz), rot=float(msg.rotV))

    def now_s(self) -> float:
        """The runtime's monotonic clock."""
        return self.rt.clock.monotonic()

    def state(self) -> RobotState | None:
        """The newest odometry."""
        return self._state

    def scan(self) -> Scan | None:
        """The newest scan, None once older than max_scan_age_s."""
        if self._scan is None or self.now_s() - self._scan_s > self.max_scan_age_s:
            return None
        s = self._scan
        return Scan(t_s=self._scan_s, angle=np.asarray(s.angle), dist=np.asarray(s.dist), state=np.asarray(s.state),
                    near=np.asarray(s.near))

    def local_map(self) -> LocalMapSnapshot | None:
        """The newest local map, None once older than max_map_age_s."""
        if self._map is None or self.now_s() - self._map.t_s > self.max_map_age_s:
            return None
        return self._map

    def change_speeds(self, adv: float, rot: float) -> bool:
        """setSpeedBase; False (dropped and counted) when the base does not answer."""
        try:
            self.base.setSpeedBase(adv=adv, rot=rot)
            return True
        except (ProxyUnavailable, RemoteError) as exc:
            self.rt.drop("base-unavailable", exc)
            return False

    def stop(self) -> bool:
        """stopBase; False when the base does not answer."""
        try:
            self.base.stopBase()
            return True
        except (ProxyUnavailable, RemoteError) as exc:
            self.rt.drop("base-unavailable", exc)
            return False


@dataclass
class KinematicRobot:
    """A fake robot for navigation-core tests: a unicycle that takes commands at once (clamped to
    max_adv, max_rot), moved by ``step(dt)``; its scan is the world cast in the plane ``scan_height`` mm
    up from the base's centre (``beams`` over 2 pi, hits within ``max_range`` else free at max_range).
    ``world`` is a ``lib.world.World`` (None: an empty plane, every beam free)."""

    world: object | None = None
    pose: Pose = (0.0, 0.0, 0.0)
    max_adv: float = 600.0
    max_rot: float = 1.2
    beams: int = 360
    max_range: float = 4000.0
    scan_height: float = 300.0
    t_s: float = 0.0
    adv: float = 0.0
    rot: float = 0.0
    commands: list[tuple[float, float, float]] = field(default_factory=list)  # (t_s, adv, rot) as received

    def __post_init__(self) -> None:
        self.angles = bin_centre_angles(self.beams, 2 * math.pi)
        self._scene = None
        if self.world is not None:
            from .world.caster import Scene

            self._scene = Scene(self.world)

    def now_s(self) -> float:
        """Simulated time, s."""
        return self.t_s

    def state(self) -> RobotState:
        """The true pose (the fake's odometry is exact) and speeds."""
        return RobotState(t_s=self.t_s, pose=self.pose, adv=self.adv, rot=self.rot)

    def scan(self) -> Scan:
        """The world cast from the current pose."""
        a = self.angles.astype(np.float64)
        dist = np.full(self.beams, np.inf)
        if self._scene is not None:
            from .world.caster import cast_rays

            x, z, al = self.pose
            world_a = a + al
            dirs = np.stack([np.sin(world_a), np.zeros_like(a), np.cos(world_a)], axis=1)
            dist = cast_rays(self._scene, np.array([x, self.scan_height, z]), dirs).astype(np.float64)
        hit = dist <= self.max_range
        state = np.where(hit, m.BeamState.HIT, m.BeamState.FREE).astype(np.uint8)
        return Scan(t_s=self.t_s, angle=self.angles, dist=np.where(hit, dist, self.max_range).astype(np.float32),
                    state=state, near=np.zeros(self.beams, np.float32))  # a laser at the centre: no blind zone

    def local_map(self) -> None:
        """None: the fake has no local map (the navigator reads its scan)."""
        return None

    def change_speeds(self, adv: float, rot: float) -> bool:
        """Take the command (clamped)."""
        self.adv = float(np.clip(adv, -self.max_adv, self.max_adv))
        self.rot = float(np.clip(rot, -self.max_rot, self.max_rot))
        self.commands.append((self.t_s, self.adv, self.rot))
        return True

    def stop(self) -> bool:
        """Speeds zero."""
        return self.change_speeds(0.0, 0.0)

    def step(self, dt: float) -> None:
        """Move dt s along the commanded arc."""
        self.pose = arc(self.pose, self.adv, self.rot, dt)
        self.t_s += dt
