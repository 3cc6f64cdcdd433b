"""The inputs of a laserRGBD: cameras, lasers and point sensors, each turned into a
BeamPartial in the LaserBaseID frame and cached until its next message. No I/O here.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from innermodel import InnerModel
from rclaser.components.lib.camera import PinholeCamera
from rclaser.interfaces import messages as m
from rclaser.interfaces.messages import BeamState

from .fusion import BeamPartial, CameraProjector, ScanSpec, points_partial


class FrameRejected(ValueError):
    """A message this source cannot use; ``reason`` is the drop counter's name."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason


@dataclass
class Source:
    """What every input shares: its component, node, freshness and latest contribution.

    arrival_s: host monotonic time of the latest accepted message (freshness is judged on
    this host's clock, so unsynchronised laptops still work). capture_ns: its header stamp.
    """

    kind: str
    component: str
    node_id: str
    alive: bool = True
    partial: BeamPartial | None = None
    arrival_s: float = -np.inf
    capture_ns: int = 0

    def fresh(self, now_s: float, max_age_s: float) -> bool:
        """True if alive and its latest message arrived within max_age_s."""
        return self.alive and self.partial is not None and now_s - self.arrival_s <= max_age_s

    def forget(self) -> None:
        """Drop the cached contribution (the source left)."""
        self.partial = None


@dataclass
class CameraSource(Source):
    """A depth camera at an InnerModel rgbd node."""

    projector: CameraProjector | None = None
    projector_key: tuple = ()
    last_depth: m.TDepth | None = None
    overlay_at_s: float = -np.inf
    fuse_ms: deque = field(default_factory=lambda: deque(maxlen=300))  # the latest binning times, ms

    def accept(self, msg: m.TDepth, *, spec: ScanSpec, im: InnerModel, base_id: str, decimation: int,
               arrival_s: float) -> None:
        """Check a frame against the rgbd node and bin it; FrameRejected if unusable."""
        node = im.node(self.node_id)
        if msg.header.nodeId and msg.header.nodeId != self.node_id:
            raise FrameRejected("node", f"frame of node {msg.header.nodeId!r}, this camera is {self.node_id!r}")
        if msg.compressed:
            raise FrameRejected("compressed", "compressed depth is not supported")
        if (msg.width, msg.height) != (int(node.width), int(node.height)):
            raise FrameRejected("size", f"{msg.width}x{msg.height} frame, node {self.node_id} is "
                                        f"{int(node.width)}x{int(node.height)}")
        fx, fy = (msg.focalx or node.focal), (msg.focaly or node.focal)
        cx = msg.cx if msg.focalx else msg.width / 2
        cy = msg.cy if msg.focaly else msg.height / 2
        pose = im.transformation_matrix(base_id, self.node_id)
        key = (msg.width, msg.height, fx, fy, cx, cy, pose.tobytes(), decimation)
        if key != self.projector_key:
            cam = PinholeCamera(width=msg.width, height=msg.height, fx=fx, fy=fy, cx=cx, cy=cy)
            self.projector = CameraProjector(spec=spec, camera=cam, base_from_camera=pose, decimation=decimation)
            self.projector_key = key
        t0 = time.perf_counter()
        self.partial = self.projector.project(msg.array(), depth_factor=msg.depthFactor)
        self.fuse_ms.append((time.perf_counter() - t0) * 1e3)
        self.last_depth, self.arrival_s, self.capture_ns = msg, arrival_s, msg.header.stampNs

    def recompute(self, motion: tuple[float, float, float]) -> BeamPartial | None:
        """The latest frame binned after a planar motion (motion compensation)."""
        if self.last_depth is None or self.projector is None:
            return None
        return self.projector.project(self.last_depth.array(), depth_factor=self.last_depth.depthFactor,
                                      motion=motion)


@dataclass
class LaserSource(Source):
    """A 2D laser (or another laserRGBD's scan) at an InnerModel node."""

    def accept(self, msg: m.TLaserData, *, spec: ScanSpec, im: InnerModel, base_id: str, arrival_s: float) -> None:
        """Readings -> points in the laser's node frame (x = d sin a, z = d cos a, y = 0) ->
        base frame. Hits (and remembered obstacles) may be obstacles; free readings (a
        no-return at the laser's maximum) only extend the observed extent."""
        state = np.asarray(msg.state)
        use = (state == BeamState.HIT) | (state == BeamState.FREE) | (state == BeamState.REMEMBERED)
        a, d = np.asarray(msg.angle, np.float64)[use], np.asarray(msg.dist, np.float64)[use]
        pts = np.stack([d * np.sin(a), np.zeros_like(d), d * np.cos(a)], axis=1)
        pts = im.transform(base_id, pts, self.node_id) if len(pts) else pts.reshape(0, 3)
        self.partial = points_partial(pts, spec=spec, obstacle=state[use] != BeamState.FREE)
        self.arrival_s, self.capture_ns = arrival_s, msg.header.stampNs


@dataclass
class PointsSource(Source):
    """A generic point sensor (sonar, IR, bumper, 3D): points in its node's frame."""

    def accept(self, msg: m.TPoints, *, spec: ScanSpec, im: InnerModel, base_id: str, arrival_s: float) -> None:
        """Points -> base frame -> binned with the height filter."""
        pts = msg.array().astype(np.float64)
        pts = im.transform(base_id, pts, self.node_id) if len(pts) else pts.reshape(0, 3)
        self.partial = points_partial(pts, spec=spec, height_filter=True)
        self.arrival_s, self.capture_ns = arrival_s, msg.header.stampNs
