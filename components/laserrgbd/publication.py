"""laserrgbd's output: the scan when the policy says it is due, what went wrong while building it (counted drops;
clock conditions said once, when they last), the per-camera debugging overlay, and the gauges ``getState`` shows.
The worker calls it; the policy (``policy.py``) decides what a scan holds.

Times: ``now`` and ``trigger_s`` are this host's monotonic seconds; latencies are ms.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

from rclaser.components.lib.servants import LaserServant
from rclaser.components.runtime import Runtime
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import LASER_RGBD_DIAGNOSTICS

from .clocks import StreamClock
from .fusion import ScanSpec
from .overlay import overlay_image
from .policy import ScanPolicy
from .sources import CameraSource, Source

#: a clock condition (off, unmeasured) is logged once it has held this long, s: a loaded host's first seconds
#: (processes starting, kernels compiling) delay whole windows of messages
CLOCK_WARN_S = 10.0


class ScanOutput:
    """Publishes laserrgbd's scans (through its Laser servant) and overlays, and keeps their account."""

    def __init__(self, rt: Runtime, laser: LaserServant) -> None:
        self.rt, self.laser = rt, laser
        self.overlay_pub = rt.publisher(LASER_RGBD_DIAGNOSTICS, "pushOverlay")
        #: the latest frame arrival -> scan publication times, ms
        self.latencies: deque[float] = deque(maxlen=2000)
        self._noticed: set[str] = set()  # clock conditions logged once each
        self._standing_since: dict[str, float] = {}  # clock condition -> since when it holds

    def publish(self, policy: ScanPolicy, sources: Sequence[Source], *, now: float, trigger_s: float | None) -> None:
        """Publish the scan of ``sources`` if the policy says one is due at ``now``; ``trigger_s``: the arrival of
        the message that triggered it (its latency is measured), None for a scan with no new message. The
        policy's problems are counted and logged: clock conditions once they have lasted CLOCK_WARN_S, the others
        as drops."""
        if not policy.due(now):
            return
        self.laser.publish(policy.scan(sources, now_s=now, now_ns=self.rt.clock.now_ns()))
        if trigger_s is not None:
            self.latencies.append((self.rt.clock.monotonic() - trigger_s) * 1000)
        standing = set()
        for reason, detail in policy.problems:
            if reason.startswith("clock/"):  # a standing condition: said once when it lasts, shown in getState
                standing.add(reason)
                since = self._standing_since.setdefault(reason, now)
                if reason not in self._noticed and now - since >= CLOCK_WARN_S:
                    self._noticed.add(reason)
                    self.rt.log.warning("%s (run clock synchronisation, e.g. chrony, between the hosts)", detail)
            else:
                self.rt.drop(reason, detail)
        for reason in set(self._standing_since) - standing:
            del self._standing_since[reason]
        policy.problems.clear()

    def overlay(self, src: CameraSource, *, rate: float) -> None:
        """The camera's latest frame classified pixel by pixel (BGR8 on ``pushOverlay``), at most ``rate`` a
        second (0: never), spaced by when they are sent (not by their frames' arrivals, which bunch under load)."""
        now = self.rt.clock.monotonic()
        if rate <= 0 or now - src.overlay_at_s < 1.0 / rate or src.projector is None:
            return
        src.overlay_at_s = now
        labels = src.projector.classify(src.last_depth.array(), depth_factor=src.last_depth.depthFactor)
        self.overlay_pub.put(overlay_image(labels, node_id=src.node_id, stamp_ns=src.capture_ns))

    def gauges(self, *, policy: ScanPolicy, sources: Sequence[Source], configured: int, cameras: int,
               odometry: StreamClock | None, spec: ScanSpec, now: float) -> None:
        """Refresh the gauges: per source the age of its newest message (ms), whether it counts, its binning time
        and clock; the scan's latency (p50, p99 ms) and its beams by state; the sources; the memories."""
        g = self.rt.stats.gauge
        max_age = policy.rules.max_frame_age_s
        for src in sources:
            age = (now - src.arrival_s) * 1000 if np.isfinite(src.arrival_s) else -1.0
            g(f"{src.kind}/{src.node_id}/age_ms", round(age, 1))
            g(f"{src.kind}/{src.node_id}/fresh", float(src.fresh(now, max_age)))
            if isinstance(src, CameraSource) and src.fuse_ms:
                g(f"camera/{src.node_id}/fuse_ms_p50", float(np.median(src.fuse_ms)))
            if src.offset_ns is not None:
                g(f"{src.kind}/{src.node_id}/clock_offset_ms", round(src.offset_ns / 1e6, 3))
                g(f"{src.kind}/{src.node_id}/same_clock", float(src.same_clock))
        if self.latencies:
            lat = np.array(self.latencies)
            g("scan/latency_ms_p50", float(np.percentile(lat, 50)))
            g("scan/latency_ms_p99", float(np.percentile(lat, 99)))
        g("sources/configured", float(configured))
        g("sources/cameras", float(cameras))
        g("sources/fresh", float(len(policy.fresh(sources, now))))
        if odometry is not None and odometry.offset_ns is not None:
            g("odometry/clock_offset_ms", round(odometry.offset_ns / 1e6, 3))
        state = policy.map.state
        g("map/free_columns", float((state == 0).sum()))
        g("map/occupied_columns", float((state == 100).sum()))
        g("map/unknown_columns", float((state == 255).sum()))
        g("map/moving_obstacles", float(len(policy.map.moving.moving())))
        scan = self.laser.scan
        if scan is not None:
            for st in m.BeamState:
                g(f"scan/beams_{st.name.lower()}", float((scan.state == st).sum()))
            seen = (scan.state == m.BeamState.HIT) | (scan.state == m.BeamState.FREE)
            g("scan/beams_blind", float((seen & (scan.near > spec.min_range + 1.0)).sum()))
