"""laserrgbd's publication policy, pure: when a scan is due, which sources count, and what the scan
holds -- freshness, the rate cap, motion compensation, the laser memory, the free-space grid. No
I/O and no clock: times come in as arguments (this host's monotonic seconds for arrivals, this
host's wall-clock ns for everything stamped), so the same rules run live, in lockstep and in unit
tests, and the shell (``worker.py``) only calls them.

- **Freshness.** A source counts while its newest accepted message arrived within
  ``max_frame_age_s`` (this host's clock, so laptops whose clocks differ still work).
- **Rate.** At most ``publish_rate`` scans a second (0: one per new message); a scan held back is
  ``pending`` and goes out at the next chance. ``stale_due`` says when compute() must publish
  without a new message (stale sources must turn unknown).
- **Stamp.** The oldest contributing capture time, in this host's clock (each source's stamps are
  corrected by its measured clock offset; a stamp that cannot be true never got this far); with
  motion compensation the newest, every camera's points moved there with odometry -- but only
  cameras whose clock, and the odometry's, are within 10 ms of this host's (``Source.same_clock``);
  the others are fused as captured, and ``problems`` says so.
- **Blind zones.** Each beam says from where it was observed (``near``). The memory reports an
  obstacle nearer than that (or in a beam observed not at all); the free-space grid shows a blind
  zone free when the floor there was seen free lately and nothing since.
- **Memory and grid** learn from one scan per 100 ms at most (the memory's hits from one scan with
  hits per 100 ms, so an empty scan never blocks the only sighting), on this host's clock.
- **Isolation.** A source whose recompute fails is left out of this scan and reported in
  ``problems``; no source's failure stops the others or the publication.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from rclaser.components.lib.odometry import OdometryBuffer
from rclaser.components.lib.pose import Pose, relative
from rclaser.interfaces import messages as m

from .clocks import StreamClock
from .freespace import FreeSpaceGrid
from .fusion import BeamPartial, ScanSpec, combine
from .memory import LaserMemory
from .sources import CameraSource, Source

#: a remembered obstacle is reported in an observed beam only when nearer than its near limit by this, mm (the
#: very obstacle seen now, remembered a scan ago, is not "in the blind zone")
BLIND_MARGIN = 50.0
#: the laser memory and the free-space grid learn from one scan per this many ns at most
MEMORY_LEARN_NS = 100_000_000


@dataclass(frozen=True, kw_only=True)
class Rules:
    """The keys the policy follows: MaxFrameAge (s here), PublishRate (scans/s, 0 = every message),
    MotionCompensation, MemoryTime (ms, 0 = off), FreeSpaceTime (ms, 0 = off), StartFreeRadius (mm)."""

    max_frame_age_s: float = 0.2
    publish_rate: float = 0.0
    motion_compensation: bool = False
    memory_ms: int = 0
    free_space_ms: int = 0
    start_free_radius: float = 0.0


@dataclass
class OdometrySource:
    """The base's odometry stream: its poses by capture time (this host's clock), and its clock (by default one
    with this host's: offset 0)."""

    buffer: OdometryBuffer
    clock: StreamClock = field(default_factory=lambda: StreamClock(offset_ns=0))


class ScanPolicy:
    """Decides when laserrgbd publishes and builds each scan from its sources' cached partials."""

    def __init__(self, *, spec: ScanSpec, base_id: str, rules: Rules) -> None:
        self.spec, self.base_id = spec, base_id
        self.angles = spec.angles()
        self.odometry = OdometrySource(OdometryBuffer())
        self.memory = LaserMemory(spec=spec, memory_ms=rules.memory_ms)
        self.grid: FreeSpaceGrid | None = None
        self.rules = rules
        self.follow(rules)
        self._assumed = False
        self.memory_learned_ns = self.memory_forgot_ns = self.grid_learned_ns = -MEMORY_LEARN_NS
        self.published_at = -np.inf
        self.pending = False
        #: what went wrong since the shell last looked: (drop reason, detail); the shell counts and logs them
        self.problems: list[tuple[str, str]] = []

    def follow(self, rules: Rules) -> None:
        """Editable parameters changed."""
        self.rules = rules
        self.memory.memory_ns = rules.memory_ms * 1_000_000
        if rules.free_space_ms or rules.start_free_radius:
            if self.grid is None:
                self.grid = FreeSpaceGrid(keep_ms=rules.free_space_ms)
            self.grid.keep_ns = rules.free_space_ms * 1_000_000
        else:
            self.grid = None

    def use_spec(self, spec: ScanSpec, *, band_changed: bool = False) -> list[str]:
        """Build scans of a new geometry from now on (beam count, FOV, ranges mm, height band mm). The laser
        memory keeps its points (odometry frame) and bins them into the new beams; with ``band_changed``
        (what counts as an obstacle or as floor changed) the memory and the grid's floor seen free, learnt
        under the old band, are forgotten. Returns what was reset, for the log."""
        self.spec, self.angles = spec, spec.angles()
        self.memory.use_spec(spec)
        reset = []
        if band_changed:
            if len(self.memory):
                reset.append(f"laser memory cleared ({len(self.memory)} points learnt under the old height band)")
            self.memory.clear()
            reset += self.forget_observed_free("learnt under the old height band")
        return reset

    def forget_observed_free(self, why: str) -> list[str]:
        """Forget the free-space grid's floor seen free (``why``: for the log); its start-up disc and its
        obstacle marks stay. Returns what was reset, for the log."""
        if self.grid is None:
            return []
        cells = self.grid.forget_observed()
        return [f"free-space grid: {cells} cells of floor seen free forgotten ({why})"] if cells else []

    def add_odometry(self, stamp_ns: int, pose: Pose, *, clock: StreamClock | None = None) -> None:
        """A base pose at a stamp of this host's clock (x, z mm, alpha rad, odometry frame); ``clock``: the base's
        stream clock as measured (None: keep the one it has, by default this host's)."""
        first = not len(self.odometry.buffer)
        self.odometry.buffer.add(stamp_ns, pose)
        if clock is not None:
            self.odometry.clock = clock
        if first:
            self.assume_start(pose)  # the robot's start, in the odometry frame

    def assume_start(self, pose: Pose = (0.0, 0.0, 0.0)) -> None:
        """Take the StartFreeRadius disc around the robot's start ``pose`` as free (once: at the first
        odometry, or at start-up for a laserrgbd with no odometry, whose robot stands at the origin)."""
        if self.grid is not None and self.rules.start_free_radius and not self._assumed:
            self.grid.assume_free(pose, self.rules.start_free_radius)
            self._assumed = True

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

    def fresh(self, sources: Iterable[Source], now_s: float) -> list[Source]:
        """The sources that count now."""
        return [s for s in sources if s.fresh(now_s, self.rules.max_frame_age_s)]

    def _partials(self, fresh: list[Source]) -> tuple[list[BeamPartial], int | None]:
        """Each fresh source's partial, motion-compensated where allowed, and the scan's stamp."""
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

    def scan(self, sources: Iterable[Source], *, now_s: float, now_ns: int) -> m.TLaserData:
        """The scan of the fresh ``sources`` at this host's time (``now_s`` monotonic, ``now_ns`` wall).
        Marks it published (``published_at``, no longer pending) and teaches the memory and the grid."""
        rules = self.rules
        partials, scan_ns = self._partials(self.fresh(sources, now_s))
        scan_ns = scan_ns or now_ns
        dist, state, near = combine(partials, spec=self.spec)
        pose = self.odometry.buffer.pose_at(scan_ns) or (0.0, 0.0, 0.0)  # the base at the scan's time
        # each learns from one scan per 100 ms at most (the memory from scans with hits only: an empty
        # scan between frames must not block the only sighting); at 90 scans/s they would otherwise
        # hold ~9x the points for the same picture of the world
        learn = bool(np.any(state == m.BeamState.HIT)) and now_ns - self.memory_learned_ns >= MEMORY_LEARN_NS
        forget = now_ns - self.memory_forgot_ns >= MEMORY_LEARN_NS
        if self.grid is not None and now_ns - self.grid_learned_ns >= MEMORY_LEARN_NS:
            self._observe_free(now_ns, pose, dist, state, near)
            self.grid_learned_ns = now_ns
        observed = (dist.copy(), state.copy(), near.copy())  # what the sensors saw, before memory and grid
        if rules.memory_ms:
            remembered = self.memory.remembered(now_ns=now_ns, pose=pose)
            # in a blind zone: nearer than the beam was observed, by more than the memory's rounding
            mem = np.isfinite(remembered) & ((state == m.BeamState.UNKNOWN) | (remembered < near - BLIND_MARGIN))
            state[mem], dist[mem], near[mem] = m.BeamState.REMEMBERED, remembered[mem], remembered[mem]
        free_near = self._fill_blind_zones(now_ns, pose, dist, state, near) if self.grid is not None else None
        if rules.memory_ms and forget:  # what was observed free is forgotten, hits or not
            self.memory.forget_seen(pose=pose, dist=observed[0], state=observed[1], near=observed[2])
            self.memory_forgot_ns = now_ns
        if rules.memory_ms and learn:
            self.memory.learn(now_ns=now_ns, pose=pose, angle=self.angles, dist=observed[0], state=observed[1])
            self.memory_learned_ns = now_ns
        self.published_at, self.pending = now_s, False
        return m.TLaserData(header=m.THeader(stampNs=scan_ns, nodeId=self.base_id), angle=self.angles, dist=dist,
                            state=state, near=near,
                            freeNear=free_near if free_near is not None else np.zeros(0, np.float32))

    def _observe_free(self, now_ns: int, pose: Pose, dist: np.ndarray, state: np.ndarray, near: np.ndarray) -> None:
        """Teach the grid what this scan observed: free floor [near, dist] (a hit: up to a cell before it)."""
        grid = self.grid
        hit = state == m.BeamState.HIT
        free = state == m.BeamState.FREE
        free_to = np.where(free, dist, np.where(hit, dist - grid.cell, -np.inf))
        grid.observe(now_ns=now_ns, pose=pose, angle=self.angles.astype(np.float64), near=near.astype(np.float64),
                     free_to=free_to.astype(np.float64), hit=np.where(hit, dist, np.inf).astype(np.float64))

    def _fill_blind_zones(self, now_ns: int, pose: Pose, dist: np.ndarray, state: np.ndarray,
                          near: np.ndarray) -> np.ndarray:
        """Where the grid knows the floor free from MinRange out: a blind zone becomes observed (near =
        MinRange) when known free all the way to the beam's near limit (a remembered beam's: its
        remembered obstacle, which stays); an unknown beam becomes free out to where the grid knows it.
        Returns freeNear (N,): how far the grid knows each beam free from MinRange (0: not at all), up
        to its near limit (hit, free), its remembered obstacle, or MaxRange (unknown)."""
        grid, start = self.grid, self.spec.min_range
        free_near = np.zeros(len(dist), np.float32)
        blind = ((state == m.BeamState.FREE) | (state == m.BeamState.HIT) | (state == m.BeamState.REMEMBERED)) \
            & (near > start + grid.cell)
        unknown = state == m.BeamState.UNKNOWN
        ask = blind | unknown
        if not ask.any():
            return free_near
        end = np.where(unknown, self.spec.max_range, near)[ask].astype(np.float64)
        reach = grid.free_reach(now_ns=now_ns, pose=pose, angle=self.angles[ask].astype(np.float64), start=start,
                                end=end)
        idx = np.flatnonzero(ask)
        free_near[idx] = np.where(reach > start + grid.cell / 2, reach, 0.0)
        covered = blind[idx] & (reach >= end - 2 * grid.cell)  # the sliver just before a hit: its rays crossed it
        near[idx[covered]] = start
        opened = unknown[idx] & (reach > start + grid.cell)
        j = idx[opened]
        state[j], dist[j], near[j] = m.BeamState.FREE, reach[opened], start
        return free_near
