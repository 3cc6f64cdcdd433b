"""laserrgbd's publication policy, pure: when a scan is due, which sources count, what the local map learns from
each input, and what the scan holds. No I/O and no clock: times come in as arguments (this host's monotonic
seconds for arrivals, this host's wall-clock ns for everything stamped), so the same rules run live, in lockstep and
in unit tests; the shell (``worker.py``) only calls them. The rules, one by one, are the docstrings of
``ScanPolicy``'s methods.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace

import numpy as np

from rclaser.components.lib.odometry import OdometryBuffer
from rclaser.components.lib.pose import Pose, relative
from rclaser.interfaces import messages as m

from .clocks import StreamClock
from .fusion import BeamPartial, ScanSpec, combine
from .localmap import LocalMap, MapSpec
from .sources import CameraSource, LaserSource, PointsSource, Source

#: the local map's tick (its fronts, its moving obstacles, its columns) runs at most this often, s (between ticks a
#: scan counts a column a front has reached since as not free: ``LocalMap.beams``)
TICK_EVERY_S = 0.1
#: an odometry step beyond what a base can drive (mm, rad, beyond MAX_BASE_SPEED (mm/s, rad/s) times the time between
#: poses) is a jump: the base restarted and reset its odometry
ODOMETRY_JUMP_MM, ODOMETRY_JUMP_RAD = 300.0, 0.5
MAX_BASE_SPEED = (3000.0, 6.0)


@dataclass(frozen=True, kw_only=True)
class Rules:
    """The keys the policy follows: MaxFrameAge (s here), PublishRate (scans/s, 0 = every message),
    MotionCompensation, StartFreeRadius (mm, the start-up assumption; 0: none), LocalMapRate (maps/s, 0: none),
    LocalMap (``mapping``: False, the map learns nothing and the scan is the sources' alone)."""

    max_frame_age_s: float = 0.2
    publish_rate: float = 0.0
    motion_compensation: bool = False
    start_free_radius: float = 0.0
    map_rate: float = 5.0
    mapping: bool = True


@dataclass
class OdometrySource:
    """The base's odometry stream: its poses by capture time (this host's clock), and its clock (by default one
    with this host's: offset 0)."""

    buffer: OdometryBuffer
    clock: StreamClock = field(default_factory=lambda: StreamClock(offset_ns=0))


class ScanPolicy:
    """Decides when laserrgbd publishes, feeds the local map, and builds each scan from its sources' cached
    partials and the map. ``epoch_ns``: the wall-clock ns the map's times (s) count from."""

    def __init__(self, *, spec: ScanSpec, base_id: str, rules: Rules, map_spec: MapSpec | None = None) -> None:
        self.spec, self.base_id = spec, base_id
        self.angles = spec.angles()
        self.odometry = OdometrySource(OdometryBuffer())
        self.rules = rules
        self.map = LocalMap(map_spec or MapSpec(min_height=spec.min_height, max_height=spec.max_height,
                                                min_height_neg=spec.min_height_neg, max_range=spec.max_range))
        self.epoch_ns: int | None = None
        self.ticked_s = -math.inf
        self.assumed: int | None = None  #: the columns the start-up assumption took as free (None: not yet)
        self.published_at = -np.inf
        self.map_published_at = -np.inf
        self.pending = False
        self._edge_key: tuple | None = None
        self._edge = np.zeros(0)
        #: what went wrong since the shell last looked: (drop reason, detail); the shell counts and logs them
        self.problems: list[tuple[str, str]] = []

    # ------------------------------------------------------------------ configuration
    def follow(self, rules: Rules) -> None:
        """Editable parameters changed."""
        self.rules = rules

    def follow_map(self, spec: MapSpec) -> None:
        """The map's editable rules changed (MaxObstacleSpeed, MemoryTime): from now on (its geometry stays)."""
        self.map.spec = replace(self.map.spec, max_obstacle_speed=spec.max_obstacle_speed, memory_s=spec.memory_s)

    def use_spec(self, spec: ScanSpec, *, band_changed: bool = False, map_spec: MapSpec | None = None) -> list[str]:
        """Build scans of a new geometry from now on (beam count, FOV, ranges mm, height band mm). With
        ``band_changed`` (what counts as an obstacle or as floor changed) the local map, learnt under the old band,
        starts afresh (``map_spec``: its new geometry). Returns what was reset, for the log."""
        self.spec, self.angles = spec, spec.angles()
        if band_changed:
            return self.reset_map(map_spec or replace(self.map.spec, min_height=spec.min_height,
                                                      max_height=spec.max_height, min_height_neg=spec.min_height_neg,
                                                      max_range=spec.max_range), "learnt under the old height band")
        return []

    def reset_map(self, spec: MapSpec, why: str) -> list[str]:
        """Start the local map afresh (its cameras kept), ``why`` for the log; returns what was reset."""
        known = int((self.map.state != 255).sum())
        cameras = self.map.cameras
        self.map = LocalMap(spec)
        for node, cam in cameras.items():
            self.map.add_camera(node, camera=cam.camera, robot_from_camera=cam.robot_from_camera,
                                min_depth=cam.min_depth, max_depth=cam.max_depth)
        return [f"local map cleared ({known} columns known, {why})"] if known else []

    def add_odometry(self, stamp_ns: int, pose: Pose, *, clock: StreamClock | None = None) -> list[str]:
        """A base pose at a stamp of this host's clock (x, z mm, alpha rad, odometry frame); ``clock``: the base's
        stream clock as measured (None: keep the one it has, by default this host's).

        The local map lives in the odometry frame: what it learnt before the first pose (taken at the origin) or
        before a jump no base can drive (a base restarted, its odometry reset: more than ODOMETRY_JUMP_MM or
        ODOMETRY_JUMP_RAD faster than MAX_BASE_SPEED allows) would stand in the wrong place, so it starts afresh.
        Returns what was reset, for the log."""
        buf = self.odometry.buffer
        last = buf.latest()
        reset: list[str] = []
        if last is None:
            if self.map.cameras and self.epoch_ns is not None:
                reset = self.reset_map(self.map.spec, "learnt before the base's first odometry")
                self.assumed = None  # the start-up assumption, around where the robot really is
        else:
            (t0, p0) = last
            dt = max((stamp_ns - t0) / 1e9, 0.0)
            moved = math.hypot(pose[0] - p0[0], pose[1] - p0[1])
            turned = abs(math.remainder(pose[2] - p0[2], 2 * math.pi))
            if moved > ODOMETRY_JUMP_MM + MAX_BASE_SPEED[0] * dt or turned > ODOMETRY_JUMP_RAD + MAX_BASE_SPEED[1] * dt:
                buf.clear()
                reset = self.reset_map(self.map.spec, f"the odometry jumped {moved:.0f} mm, {turned:.2f} rad in "
                                                      f"{dt * 1000:.0f} ms")
        buf.add(stamp_ns, pose)
        if clock is not None:
            self.odometry.clock = clock
        return reset

    def pose_at(self, stamp_ns: int) -> Pose:
        """The robot's odometry pose at a stamp of this host's clock (the origin without odometry)."""
        return self.odometry.buffer.pose_at(stamp_ns) or (0.0, 0.0, 0.0)

    def _t(self, stamp_ns: int) -> float:
        """A stamp (this host's wall clock, ns) as the map's time, s."""
        if self.epoch_ns is None:
            self.epoch_ns = int(stamp_ns)
        return (int(stamp_ns) - self.epoch_ns) / 1e9

    # ------------------------------------------------------------------ the map learns
    def observe(self, src: Source, *, arrival_ns: int | None = None) -> None:
        """Teach the local map the source's latest message, once, when it is accepted: a camera's frame (taken at
        the robot's pose at its capture), a laser's readings (only their slice), a point sensor's points. Its view
        counts as current from its arrival (``arrival_ns``, this host's wall clock; None: its capture), as the
        source's freshness does: a camera whose clock is off by a second is still seeing now. A failure is this
        source's problem, never the others'."""
        if not self.rules.mapping:
            return
        pose = self.pose_at(src.capture_ns)
        t = self._t(src.capture_ns if arrival_ns is None else arrival_ns)
        try:
            if isinstance(src, CameraSource) and src.last_depth is not None and src.projector is not None:
                known = self.map.cameras.get(src.node_id)
                if known is None or not np.array_equal(known.robot_from_camera, src.projector.base_from_camera) \
                        or known.camera != src.projector.camera:  # a new camera, pose (joints, reload) or size
                    self.map.add_camera(src.node_id, camera=src.projector.camera,
                                        robot_from_camera=src.projector.base_from_camera)
                self.map.camera_frame(src.node_id, src.last_depth.array(), depth_factor=src.last_depth.depthFactor,
                                      pose=pose, t_s=t, reach=_reach(src.partial))
            elif isinstance(src, LaserSource) and src.last_msg is not None and src.ray_origin is not None:
                msg = src.last_msg
                state = np.asarray(msg.state)
                seen = (state == m.BeamState.HIT) | (state == m.BeamState.FREE)
                self.map.laser_scan(origin=src.ray_origin, heading=src.heading, angle=np.asarray(msg.angle)[seen],
                                    near=np.asarray(msg.near)[seen], dist=np.asarray(msg.dist)[seen],
                                    hit=state[seen] == m.BeamState.HIT, pose=pose, node_id=src.node_id, t_s=t)
            elif isinstance(src, PointsSource) and src.last_points is not None:
                self.map.points(src.last_points, pose=pose)
        except Exception as exc:  # this source only
            self.problems.append((f"map/{src.node_id}", f"{type(exc).__name__}: {exc}"))

    # ------------------------------------------------------------------ when
    def due(self, now_s: float) -> bool:
        """May a scan go out now (the rate cap)? A scan held back becomes pending."""
        rate = self.rules.publish_rate
        if rate > 0 and now_s - self.published_at < 1.0 / rate:
            self.pending = True
            return False
        return True

    def stale_due(self, now_s: float, period_s: float) -> bool:
        """Must compute() publish now, no message having come (pending, or nothing sent for a while)?"""
        return self.pending or now_s - self.published_at >= max(period_s, self.rules.max_frame_age_s)

    def map_due(self, now_s: float) -> bool:
        """Is a local map due (LocalMapRate)? Marks it sent when it is."""
        rate = self.rules.map_rate
        if not self.rules.mapping or rate <= 0 or now_s - self.map_published_at < 1.0 / rate:
            return False
        self.map_published_at = now_s
        return True

    def fresh(self, sources: Iterable[Source], now_s: float) -> list[Source]:
        """The sources that count now."""
        return [s for s in sources if s.fresh(now_s, self.rules.max_frame_age_s)]

    # ------------------------------------------------------------------ the scan
    def _partials(self, fresh: list[Source]) -> tuple[list[BeamPartial], int | None]:
        """Each fresh source's partial, motion-compensated where allowed, and the scan's stamp.

        The stamp is the oldest contributing capture time, in this host's clock; with motion compensation the
        newest, every camera's points moved there with odometry -- but only cameras whose clock, and the
        odometry's, are within 10 ms of this host's (``Source.same_clock``); the others are fused as captured, and
        ``problems`` says so. A source whose recompute fails is left out and reported."""
        stamps = [s.capture_ns for s in fresh]
        if not stamps:
            return [], None
        odo = self.odometry
        if not (self.rules.motion_compensation and len(odo.buffer)):
            return [s.partial for s in fresh], min(stamps)
        if not odo.clock.same_clock:
            if odo.clock.settled:  # else not compensated yet, silently: a start-up backlog looks like an offset
                self.problems.append(("clock/odometry", f"the odometry's clock {odo.clock.why_not_same('messages')}: "
                                      "no motion compensation"))
            return [s.partial for s in fresh], min(stamps)
        scan_ns = max(stamps)
        to_pose = odo.buffer.pose_at(scan_ns)
        partials = []
        for s in fresh:
            moved = None
            if isinstance(s, CameraSource):
                if not s.same_clock:
                    if s.clock_settled:
                        self.problems.append((f"clock/{s.node_id}", f"camera {s.node_id}'s clock "
                                              f"{s.clock.why_not_same('frames')}: fused as captured, not "
                                              "motion-compensated"))
                else:
                    motion = relative(odo.buffer.pose_at(s.capture_ns), to_pose)
                    if any(motion):
                        try:
                            moved = s.recompute(motion)
                        except Exception as exc:  # this source only: never the others or the scan
                            self.problems.append((f"compensation/{s.node_id}", f"{type(exc).__name__}: {exc}"))
                            continue
            partials.append(moved or s.partial)
        return partials, scan_ns

    def tick(self, now_ns: int) -> None:
        """Bring the local map to ``now_ns`` (at most every TICK_EVERY_S): the start-up assumption once (the
        StartFreeRadius disc around the robot, logged by the shell from ``assumed``), then ``LocalMap.tick``."""
        t = self._t(now_ns)
        if not self.rules.mapping or t - self.ticked_s < TICK_EVERY_S - 1e-6:
            return
        self.ticked_s = t
        pose = self.pose_at(now_ns)
        if self.assumed is None:
            radius = self.rules.start_free_radius
            self.assumed = self.map.assume_free(pose, radius, t_s=t, grace_s=self.rules.max_frame_age_s) \
                if radius > 0 else 0
        self.map.tick(now_s=t, pose=pose, max_age_s=self.rules.max_frame_age_s)

    def scan(self, sources: Iterable[Source], *, now_s: float, now_ns: int) -> m.TLaserData:
        """The scan of the fresh ``sources`` at this host's time (``now_s`` monotonic, ``now_ns`` wall), merged
        with the local map (``merge_with_map``). Marks it published (``published_at``, no longer pending)."""
        partials, scan_ns = self._partials(self.fresh(sources, now_s))
        scan_ns = scan_ns or now_ns
        dist, state, near = combine(partials, spec=self.spec)
        self.tick(now_ns)
        if self.rules.mapping:
            self.merge_with_map(dist, state, near, pose=self.pose_at(scan_ns), now_s=self._t(now_ns))
        self.published_at, self.pending = now_s, False
        return m.TLaserData(header=m.THeader(stampNs=scan_ns, nodeId=self.base_id), angle=self.angles, dist=dist,
                            state=state, near=near)

    def merge_with_map(self, dist: np.ndarray, state: np.ndarray, near: np.ndarray, *, pose: Pose,
                       now_s: float = math.inf) -> None:
        """The current beams (``combine``'s: hits seen now, floor seen now) merged with the local map as of
        ``now_s`` (its time, s), in place (N,) each: remembered obstacles (the paper's laser memory), the map's
        hits a sensor marks now, what is known free from the robot out (``beams_kernel.merge_beams`` states each
        rule)."""
        key = (id(self.angles), self.map.spec.footprint)
        if self._edge_key != key:  # the footprint's edge along each beam, per geometry
            self._edge_key, self._edge = key, self.map.spec.footprint.edge_distance(self.angles.astype(np.float64))
        self.map.merge_scan(self.angles, dist, state, near, pose=pose, start=self._edge, now_s=now_s)

    def local_map(self, *, now_ns: int) -> m.TLocalMap:
        """The local map as a message, stamped ``now_ns`` (this host's wall clock), the robot's raw odometry pose at
        it, and the obstacles seen moving."""
        lm = self.map
        self.tick(now_ns)
        t = self._t(now_ns)
        x, z, a = self.pose_at(now_ns)
        if not self.rules.mapping:
            lm.recentre((x, z, a))  # an empty map (LocalMap = false), around the robot
        moving = lm.moving.moving()

        def column(values: list[float]) -> np.ndarray:
            return np.array(values, np.float32)

        return m.TLocalMap(header=m.THeader(stampNs=now_ns, nodeId=self.base_id), robotX=x, robotZ=z, robotAlpha=a,
                           originX=lm.x0, originZ=lm.z0, resolution=lm.res, width=lm.n, height=lm.n,
                           state=lm.state.reshape(-1).copy(), top=lm.top.reshape(-1).copy(),
                           freeFor=lm.free_for_ms(t).reshape(-1),
                           obstacleX=column([o.x for o in moving]), obstacleZ=column([o.z for o in moving]),
                           obstacleVx=column([o.vx for o in moving]), obstacleVz=column([o.vz for o in moving]),
                           obstacleRadius=column([o.radius for o in moving]))


def _reach(partial: BeamPartial | None) -> float:
    """How far from the robot a source's fused beams saw the floor or an obstacle at most, mm (inf: unknown)."""
    if partial is None:
        return math.inf
    seen = np.concatenate([partial.hit[np.isfinite(partial.hit)], partial.far[np.isfinite(partial.far)]])
    return float(seen.max()) if len(seen) else 0.0
