"""laserrgbd's publication policy, pure: when a scan is due, which sources count, and what the scan
holds -- freshness, the rate cap, motion compensation, the laser memory. No I/O and no clock:
times come in as arguments (host monotonic seconds for arrivals, ns stamps for captures), so the
same rules run live, in lockstep and in unit tests, and the shell (``worker.py``) only calls them.

- **Freshness.** A source counts while its newest message arrived within ``max_frame_age_s``
  (this host's clock, so unsynchronised laptops still work).
- **Rate.** At most ``publish_rate`` scans a second (0: one per new message); a scan held back is
  ``pending`` and goes out at the next chance. ``stale_due`` says when compute() must publish
  without a new message (stale sources must turn unknown).
- **Stamp.** The oldest contributing capture time; with motion compensation the newest, every
  camera's points moved there with odometry.
- **Memory.** Obstacles remembered in the odometry frame fill beams with no current observation;
  learned from one scan with hits per 100 ms at most.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.odometry import OdometryBuffer
from rclaser.components.lib.pose import Pose, relative
from rclaser.interfaces import messages as m

from .fusion import ScanSpec, combine
from .memory import LaserMemory
from .sources import CameraSource, Source

#: the laser memory learns from one scan per this many ns at most
MEMORY_LEARN_NS = 100_000_000


@dataclass(frozen=True, kw_only=True)
class Rules:
    """The editable keys the policy follows: MaxFrameAge (s here), PublishRate (scans/s, 0 = every
    message), MotionCompensation, MemoryTime (ms, 0 = off)."""

    max_frame_age_s: float = 0.2
    publish_rate: float = 0.0
    motion_compensation: bool = False
    memory_ms: int = 0


class ScanPolicy:
    """Decides when laserrgbd publishes and builds each scan from its sources' cached partials."""

    def __init__(self, *, spec: ScanSpec, base_id: str, rules: Rules) -> None:
        self.spec, self.base_id, self.rules = spec, base_id, rules
        self.angles = spec.angles()
        self.odometry = OdometryBuffer()
        self.memory = LaserMemory(spec=spec, memory_ms=rules.memory_ms)
        self.memory_learned_ns = -MEMORY_LEARN_NS
        self.published_at = -np.inf
        self.pending = False

    def follow(self, rules: Rules) -> None:
        """Editable parameters changed."""
        self.rules = rules
        self.memory.memory_ns = rules.memory_ms * 1_000_000

    def add_odometry(self, stamp_ns: int, pose: Pose) -> None:
        """A base pose at a capture-clock stamp (x, z mm, alpha rad, odometry frame)."""
        self.odometry.add(stamp_ns, pose)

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

    def scan(self, sources: Iterable[Source], *, now_s: float, now_ns: int) -> m.TLaserData:
        """The scan of the fresh ``sources`` at host time ``now_s``; ``now_ns`` stamps a scan with no
        source. Marks it published (``published_at``, no longer pending) and teaches the memory."""
        rules = self.rules
        fresh = self.fresh(sources, now_s)
        stamps = [s.capture_ns for s in fresh if s.capture_ns]
        partials = [s.partial for s in fresh]
        scan_ns = min(stamps) if stamps else now_ns
        if rules.motion_compensation and stamps and len(self.odometry):
            scan_ns = max(stamps)
            to_pose = self.odometry.pose_at(scan_ns)
            partials = []
            for s in fresh:
                motion = relative(self.odometry.pose_at(s.capture_ns), to_pose) if s.capture_ns else None
                moved = s.recompute(motion) if isinstance(s, CameraSource) and motion and any(motion) else None
                partials.append(moved or s.partial)
        remembered = None
        pose = self.odometry.pose_at(scan_ns) or (0.0, 0.0, 0.0)  # the base at the scan's time
        if rules.memory_ms:
            remembered = self.memory.remembered(now_ns=scan_ns, pose=pose)
        dist, state = combine(partials, spec=self.spec, remembered=remembered)
        has_hits = bool(np.any(state == m.BeamState.HIT))
        if rules.memory_ms and has_hits and scan_ns - self.memory_learned_ns >= MEMORY_LEARN_NS:
            # learn (and clear) from at most 10 scans with hits a second: at 90 scans/s the
            # memory would otherwise hold ~9x the points for the same picture of the world
            self.memory.update(now_ns=scan_ns, pose=pose, angle=self.angles, dist=dist, state=state)
            self.memory_learned_ns = scan_ns
        self.published_at, self.pending = now_s, False
        return m.TLaserData(header=m.THeader(stampNs=scan_ns, nodeId=self.base_id), angle=self.angles, dist=dist,
                            state=state)
