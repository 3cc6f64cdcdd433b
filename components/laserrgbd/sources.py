"""The inputs of a laserRGBD: cameras, lasers and point sensors, each turned into a
BeamPartial in the LaserBaseID frame and cached until its next message. No I/O here.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from innermodel import InnerModel
from rclaser.components.lib.frame_checks import (  # noqa: F401 - re-exported: laserrgbd's own rules
    DEPTH_FACTOR_RANGE,
    FOCAL_ASPECT,
    FOCAL_FACTOR,
    MAX_FRAME_DECIMATION,
    FrameRejected,
    plausible_camera,
)
from rclaser.components.runtime import Arrival
from rclaser.interfaces import messages as m
from rclaser.interfaces.depthcodec import DepthCodecError
from rclaser.interfaces.messages import BeamState

from .clocks import StreamClock
from .fusion import BeamPartial, CameraProjector, ScanSpec, points_partial


@dataclass
class Rebin:
    """A source's cached contribution recomputed under a new scan geometry or InnerModel, not yet adopted
    (``Source.rebin`` computes it without changing the source; ``Source.adopt`` takes it): the partial
    (None: nothing cached, or its last message does not fit the new model), and for a camera the
    projector that made it and its cache key."""

    partial: BeamPartial | None
    projector: CameraProjector | None = None
    projector_key: tuple = ()


@dataclass
class Source:
    """What every input shares: its component, node, freshness, clock and latest contribution.

    arrival_s: host monotonic time of the latest accepted message (freshness is judged on this
    host's clock, so unsynchronised laptops still work). capture_ns: its capture stamp in THIS
    host's clock (the header stamp minus the measured clock offset). clock: its clock against this
    host's (``clocks.StreamClock``). gone_s: when it left.
    """

    kind: str
    component: str
    node_id: str
    alive: bool = True
    partial: BeamPartial | None = None
    arrival_s: float = -np.inf
    capture_ns: int = 0
    clock: StreamClock = field(default_factory=StreamClock)
    gone_s: float | None = None

    def fresh(self, now_s: float, max_age_s: float) -> bool:
        """True if alive and its latest message arrived within max_age_s."""
        return self.alive and self.partial is not None and now_s - self.arrival_s <= max_age_s

    def forget(self) -> None:
        """Drop the cached contribution (the source left)."""
        self.partial = None

    def rebin(self, *, spec: ScanSpec, im: InnerModel, base_id: str, decimation: int = 1) -> Rebin:
        """Its cached contribution recomputed from its last accepted message under ``spec`` and the model
        ``im`` (scan in ``base_id``'s frame; ``decimation``: every n-th row and column of a camera),
        changing nothing here; Rebin(None) when nothing is cached. Raises what binning the last message
        raises (a node the new model lacks, a frame that does not fit its new node)."""
        if self.partial is None:
            return Rebin(None)
        return Rebin(self._bin_last(spec=spec, im=im, base_id=base_id))

    def _bin_last(self, *, spec: ScanSpec, im: InnerModel, base_id: str) -> BeamPartial | None:
        return None

    def adopt(self, rebinned: Rebin) -> None:
        """Take a contribution made by ``rebin`` (freshness, stamps and clock stay)."""
        self.partial = rebinned.partial

    @property
    def offset_ns(self) -> int | None:
        """How far the source's clock is ahead of this host's, ns (None: unmeasured)."""
        return self.clock.offset_ns

    @property
    def same_clock(self) -> bool:
        """Is the source's clock within SAME_CLOCK_NS of this host's (motion compensation)?"""
        return self.clock.same_clock

    @property
    def clock_settled(self) -> bool:
        """Is its clock measured over a full window (``StreamClock.settled``)?"""
        return self.clock.settled

    def admit(self, stamp_ns: int, arrival: Arrival) -> int:
        """Measure the clock from a message and check its capture stamp (``StreamClock.admit``): the capture
        time in this host's clock, or FrameRejected('time')."""
        return self.clock.admit(stamp_ns, arrival)


@dataclass
class CameraSource(Source):
    """A depth camera at an InnerModel rgbd node."""

    projector: CameraProjector | None = None
    projector_key: tuple = ()
    max_bytes: int | None = None  #: the largest frame message accepted, bytes
    last_depth: m.TDepth | None = None
    overlay_at_s: float = -np.inf
    fuse_ms: deque = field(default_factory=lambda: deque(maxlen=300))  # the latest binning times, ms

    def accept(self, msg: m.TDepth, *, spec: ScanSpec, im: InnerModel, base_id: str, decimation: int,
               arrival: Arrival) -> None:
        """Check a frame against the rgbd node (size, intrinsics, stamp) and bin it; FrameRejected if it
        cannot be used. A rejected frame changes nothing: the last good model and partial stay."""
        node = im.node(self.node_id)
        if msg.header.nodeId and msg.header.nodeId != self.node_id:
            raise FrameRejected("node", f"frame of node {msg.header.nodeId!r}, this camera is {self.node_id!r}")
        camera = plausible_camera(msg, node)
        if msg.codec:
            try:
                msg.array()  # decoded once, here: a corrupt payload is a counted drop, never a wrong scan
            except DepthCodecError as exc:
                raise FrameRejected("codec", str(exc)) from None
        capture_ns = self.admit(msg.header.stampNs, arrival)
        pose = im.transformation_matrix(base_id, self.node_id)
        key = (camera, pose.tobytes(), decimation, spec)  # a new pose, intrinsics or scan geometry: a new projector
        projector = self.projector
        if key != self.projector_key:
            try:
                projector = CameraProjector(spec=spec, camera=camera, base_from_camera=pose, decimation=decimation)
            except ValueError as exc:
                raise FrameRejected("geometry", str(exc)) from None
        t0 = time.perf_counter()
        try:
            partial = projector.project(msg.array(), depth_factor=msg.depthFactor)
        except ValueError as exc:  # a geometry the kernel must not see (points beyond float32)
            raise FrameRejected("geometry", str(exc)) from None
        self.fuse_ms.append((time.perf_counter() - t0) * 1e3)
        self.projector, self.projector_key = projector, key
        self.partial, self.last_depth, self.arrival_s, self.capture_ns = partial, msg, arrival.monotonic_s, capture_ns

    def rebin(self, *, spec: ScanSpec, im: InnerModel, base_id: str, decimation: int = 1) -> Rebin:
        """The last frame binned by a projector built from its node's pose in ``im`` (mm, rad) and ``spec``;
        changing nothing here. FrameRejected when the frame does not fit the node of ``im`` (its size or
        intrinsics) or the geometry is unusable; InnerModelError when ``im`` lacks the node."""
        if self.partial is None or self.last_depth is None:
            return Rebin(None)
        msg = self.last_depth
        camera = plausible_camera(msg, im.node(self.node_id))
        pose = im.transformation_matrix(base_id, self.node_id)
        try:
            projector = CameraProjector(spec=spec, camera=camera, base_from_camera=pose, decimation=decimation)
            partial = projector.project(msg.array(), depth_factor=msg.depthFactor)
        except ValueError as exc:
            raise FrameRejected("geometry", str(exc)) from None
        return Rebin(partial, projector, (camera, pose.tobytes(), decimation, spec))

    def adopt(self, rebinned: Rebin) -> None:
        """Take a contribution made by ``rebin``, and its projector (motion compensation and the next
        frame of the same pose use it)."""
        self.partial, self.projector, self.projector_key = (rebinned.partial, rebinned.projector,
                                                            rebinned.projector_key)

    def recompute(self, motion: tuple[float, float, float]) -> BeamPartial | None:
        """The latest frame binned after a planar motion (motion compensation)."""
        if self.last_depth is None or self.projector is None:
            return None
        return self.projector.project(self.last_depth.array(), depth_factor=self.last_depth.depthFactor,
                                      motion=motion)


@dataclass
class LaserSource(Source):
    """A 2D laser (or another laserRGBD's scan) at an InnerModel node: ray_origin (x, y, z) mm and heading (rad,
    about Y) of its node in the base frame, as of its latest message."""

    last_msg: m.TLaserData | None = None
    ray_origin: tuple[float, float, float] | None = None
    heading: float = 0.0

    def accept(self, msg: m.TLaserData, *, spec: ScanSpec, im: InnerModel, base_id: str, arrival: Arrival) -> None:
        """Readings -> points in the laser's node frame (x = d sin a, z = d cos a, y = 0) ->
        base frame. Hits (and remembered obstacles) may be obstacles; free readings (a no-return at
        the laser's maximum) show free space out to them; each reading's ray is observed from its
        ``near`` limit on (a laser's minimum range; another laserRGBD's blind zone), never nearer."""
        partial = self._bin(msg, spec=spec, im=im, base_id=base_id)
        capture_ns = self.admit(msg.header.stampNs, arrival)
        self.partial, self.last_msg, self.arrival_s, self.capture_ns = partial, msg, arrival.monotonic_s, capture_ns

    def _bin(self, msg: m.TLaserData, *, spec: ScanSpec, im: InnerModel, base_id: str) -> BeamPartial:
        state = np.asarray(msg.state)
        use = (state == BeamState.HIT) | (state == BeamState.FREE) | (state == BeamState.REMEMBERED)
        a, d = np.asarray(msg.angle, np.float64)[use], np.asarray(msg.dist, np.float64)[use]
        pts = np.stack([d * np.sin(a), np.zeros_like(d), d * np.cos(a)], axis=1)
        pts = im.transform(base_id, pts, self.node_id) if len(pts) else pts.reshape(0, 3)
        T = im.transformation_matrix(base_id, self.node_id)
        origin = T[:3, 3]
        self.ray_origin = (float(origin[0]), float(origin[1]), float(origin[2]))
        self.heading = math.atan2(float(T[0, 2]), float(T[2, 2]))
        return points_partial(pts, spec=spec, obstacle=state[use] != BeamState.FREE, origin=origin,
                              near=np.asarray(msg.near, np.float64)[use])

    def _bin_last(self, *, spec: ScanSpec, im: InnerModel, base_id: str) -> BeamPartial | None:
        return None if self.last_msg is None else self._bin(self.last_msg, spec=spec, im=im, base_id=base_id)


@dataclass
class PointsSource(Source):
    """A generic point sensor (sonar, IR, bumper, 3D): points in its node's frame (``last_points``: its latest, in
    the base frame, (P, 3) mm)."""

    last_msg: m.TPoints | None = None
    last_points: np.ndarray | None = None

    def accept(self, msg: m.TPoints, *, spec: ScanSpec, im: InnerModel, base_id: str, arrival: Arrival) -> None:
        """Points -> base frame -> binned with the height filter."""
        capture_ns = self.admit(msg.header.stampNs, arrival)
        self.partial = self._bin(msg, spec=spec, im=im, base_id=base_id)
        self.last_msg, self.arrival_s, self.capture_ns = msg, arrival.monotonic_s, capture_ns

    def _bin(self, msg: m.TPoints, *, spec: ScanSpec, im: InnerModel, base_id: str) -> BeamPartial:
        pts = msg.array().astype(np.float64)
        pts = im.transform(base_id, pts, self.node_id) if len(pts) else pts.reshape(0, 3)
        self.last_points = pts
        return points_partial(pts, spec=spec, height_filter=True)

    def _bin_last(self, *, spec: ScanSpec, im: InnerModel, base_id: str) -> BeamPartial | None:
        return None if self.last_msg is None else self._bin(self.last_msg, spec=spec, im=im, base_id=base_id)
