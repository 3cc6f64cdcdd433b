"""laserrgbd: the component shell around the fusion core -- subscriptions, discovery,
freshness, memory, motion compensation, publication. Event-driven: a scan is published
each time a new frame arrives (at most PublishRate per second), from the cached
contribution of every fresh source; compute() only publishes when sources go stale.
"""

from __future__ import annotations

import fnmatch
from collections import deque
from collections.abc import Sequence

import numpy as np

from rclaser.components.lib.servants import LaserServant
from rclaser.components.runtime import Config, Param, Worker, run_component
from rclaser.components.runtime.joints import follow_joints
from rclaser.interfaces import keys
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import (
    CAMERA_RGBD_SIMPLE,
    GENERIC_BASE,
    LASER,
    LASER_RGBD_DIAGNOSTICS,
    POINT_CLOUD,
    Interface,
)

from . import kernel
from .overlay import overlay_image
from .params import PARAMS, LaserRGBDSettings, fov_degrees, load_settings
from .policy import Rules, ScanPolicy
from .sources import CameraSource, FrameRejected, LaserSource, PointsSource, Source


class LaserRGBD(Worker):
    """Fuses RGBD cameras, lasers and point sensors into one virtual laser (RoboComp Laser)."""

    NAME = "laserrgbd"
    HELP = "Fuse RGBD cameras (and lasers, point sensors) into one virtual 2D laser served as Laser."
    PARAMS: tuple[Param, ...] = PARAMS
    IMPLEMENTS = ((LASER, "laserRGBComp"), (LASER_RGBD_DIAGNOSTICS, "laserRGBDDiagnostics"))
    DEFAULT_PERIOD_MS = 50

    @classmethod
    def check(cls, cfg: Config) -> None:
        """Impossible values and unknown nodes are errors before the bus is touched."""
        load_settings(cfg)

    def node_id(self) -> str:
        """The scan's frame."""
        return self.cfg["LaserBaseID"]

    def servant(self, interface: Interface) -> object:
        """Laser is the shared laser servant; LaserRGBDDiagnostics has only a stream."""
        return self.laser if interface is LASER else self

    def _rules(self) -> Rules:
        cfg = self.cfg
        return Rules(max_frame_age_s=cfg["MaxFrameAge"] / 1000, publish_rate=cfg["PublishRate"],
                     motion_compensation=cfg["MotionCompensation"], memory_ms=cfg["MemoryTime"])

    def on_parameters(self, changed: dict) -> None:
        """MaxFrameAge, PublishRate, MemoryTime changed: the policy follows."""
        self.policy.follow(self._rules())

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Load the InnerModel, subscribe to every configured input, watch for cameras."""
        self.settings: LaserRGBDSettings = load_settings(self.cfg)
        s = self.settings
        kernel.warm_up()  # compile or load the fusion kernel now: the first frame must not wait for it
        self.spec, self.im, self.base_id = s.spec, s.innermodel, s.base_id
        self.rgbd_ids = {n.id for n in self.im.nodes_of_type("rgbd")}
        self.laser = LaserServant(self.rt, conf=self._conf, base_state=lambda: self.base_state)
        self.overlay_pub = self.rt.publisher(LASER_RGBD_DIAGNOSTICS, "pushOverlay")
        self.policy = ScanPolicy(spec=self.spec, base_id=self.base_id, rules=self._rules())
        self.cameras: dict[str, CameraSource] = {}
        self.others: list[Source] = []
        self.base_state = m.TBaseState()
        self.latencies: deque[float] = deque(maxlen=2000)
        for cam in s.cameras:
            self._add_camera(cam.component, cam.node_id)
        for spec_in in s.lasers:
            src = LaserSource("laser", spec_in.component, spec_in.node_id)
            self.others.append(src)
            self.rt.subscribe(spec_in.component, LASER, "pushLaserData", lambda msg, src=src: self._on_other(src, msg))
        for spec_in in s.point_sensors:
            src = PointsSource("points", spec_in.component, spec_in.node_id)
            self.others.append(src)
            self.rt.subscribe(spec_in.component, POINT_CLOUD, "pushPoints",
                              lambda msg, src=src: self._on_other(src, msg))
        if s.odometry:
            self.rt.subscribe(s.odometry, GENERIC_BASE, "pushBaseState", self._on_base_state)
        elif self.cfg["MotionCompensation"] or self.cfg["MemoryTime"]:
            self.log.warning("MotionCompensation/MemoryTime without DifferentialRobotProxy: the robot is "
                             "taken as standing still")
        if self.cfg["UpdateJoint"] and self.cfg["JointMotorProxy"]:
            follow_joints(self, self.im, self.cfg["JointMotorProxy"])  # cameras are re-projected from new poses
            self.log.info("joints follow %s", self.cfg["JointMotorProxy"])
        elif self.cfg["UpdateJoint"]:
            self.log.warning("UpdateJoint without JointMotorProxy: joints keep their InnerModel values")
        self.rt.watch(CAMERA_RGBD_SIMPLE, on_join=self._on_camera_join, on_leave=self._on_camera_leave)
        self.log.info("%d beams over %.1f deg, %d cameras configured%s, %d other inputs", self.spec.laser_size,
                      np.degrees(self.spec.fov), len(self.cameras),
                      f", discovering '{s.auto_pattern}'" if s.auto_pattern else "", len(self.others))

    def compute(self) -> None:
        """Publish when a scan is due but no frame came (stale sources must turn unknown)."""
        now = self.rt.clock.monotonic()
        if self.policy.stale_due(now, self.cfg["Period"] / 1000):
            self._publish(now, trigger_s=None)

    # ------------------------------------------------------------------ discovery
    def _add_camera(self, component: str, node_id: str) -> CameraSource:
        src = CameraSource("camera", component, node_id, alive=True)
        self.cameras[component] = src
        self.rt.subscribe(component, CAMERA_RGBD_SIMPLE, "pushDepth",
                          lambda msg, arrival, src=src: self._on_depth(src, msg, arrival), with_arrival=True)
        return src

    def _on_camera_join(self, peer: keys.Peer) -> None:
        if peer.component in self.cameras:
            self.cameras[peer.component].alive = True
            return
        pattern = self.settings.auto_pattern
        if not pattern:
            return
        if not fnmatch.fnmatchcase(peer.component, "*" if pattern == "auto" else pattern):
            return
        if peer.node_id not in self.rgbd_ids:
            self.rt.stats.count("ignored/camera-node")
            self.log.warning("camera %s ignored: its node %r is not an rgbd node of %s", peer.component,
                             peer.node_id, self.cfg["InnerModelPath"])
            return
        self.log.info("fusing discovered camera %s (node %s)", peer.component, peer.node_id)
        self._add_camera(peer.component, peer.node_id)

    def _on_camera_leave(self, peer: keys.Peer) -> None:
        src = self.cameras.get(peer.component)
        if src is not None:
            src.alive = False
            src.forget()
            self._publish(self.rt.clock.monotonic(), trigger_s=None)

    # ------------------------------------------------------------------ inputs
    def _on_depth(self, src: CameraSource, msg: m.TDepth, arrival: float) -> None:
        try:
            src.accept(msg, spec=self.spec, im=self.im, base_id=self.base_id,
                       decimation=self.settings.decimation, arrival_s=arrival)
        except FrameRejected as exc:
            self.rt.drop(f"{exc.reason}/{src.node_id}", exc)
            return
        src.alive = True
        self.rt.stats.count(f"camera/{src.node_id}/frames")
        self._maybe_overlay(src, arrival)
        self._publish(arrival, trigger_s=arrival)

    def _on_other(self, src: Source, msg: object) -> None:
        arrival = self.rt.clock.monotonic()
        try:
            src.accept(msg, spec=self.spec, im=self.im, base_id=self.base_id, arrival_s=arrival)
        except Exception as exc:  # a malformed reading array, an unknown node
            self.rt.drop(f"{src.kind}/{src.node_id}", exc)
            return
        self.rt.stats.count(f"{src.kind}/{src.node_id}/messages")
        self._publish(arrival, trigger_s=arrival)

    def _on_base_state(self, msg: m.TBaseState) -> None:
        self.base_state = msg
        self.policy.add_odometry(msg.header.stampNs or self.rt.clock.now_ns(),
                                 (float(msg.x), float(msg.z), float(msg.alpha)))

    # ------------------------------------------------------------------ the scan
    def _publish(self, now: float, *, trigger_s: float | None) -> None:
        if not self.policy.due(now):
            return
        self.laser.publish(self.policy.scan((*self.cameras.values(), *self.others), now_s=now,
                                            now_ns=self.rt.clock.now_ns()))
        if trigger_s is not None:
            self.latencies.append((self.rt.clock.monotonic() - trigger_s) * 1000)

    def _maybe_overlay(self, src: CameraSource, now: float) -> None:
        rate = self.cfg["OverlayRate"]
        if rate <= 0 or now - src.overlay_at_s < 1.0 / rate or src.projector is None:
            return
        src.overlay_at_s = now
        labels = src.projector.classify(src.last_depth.array(), depth_factor=src.last_depth.depthFactor)
        self.overlay_pub.put(overlay_image(labels, node_id=src.node_id, stamp_ns=src.capture_ns))

    def update_gauges(self) -> None:
        """Per camera: age of its newest frame (ms) and whether it contributes; scan latency."""
        now = self.rt.clock.monotonic()
        max_age = self.policy.rules.max_frame_age_s
        for src in (*self.cameras.values(), *self.others):
            age = (now - src.arrival_s) * 1000 if np.isfinite(src.arrival_s) else -1.0
            self.rt.stats.gauge(f"{src.kind}/{src.node_id}/age_ms", round(age, 1))
            self.rt.stats.gauge(f"{src.kind}/{src.node_id}/fresh", float(src.fresh(now, max_age)))
            if isinstance(src, CameraSource) and src.fuse_ms:
                self.rt.stats.gauge(f"camera/{src.node_id}/fuse_ms_p50", float(np.median(src.fuse_ms)))
        if self.latencies:
            lat = np.array(self.latencies)
            self.rt.stats.gauge("scan/latency_ms_p50", float(np.percentile(lat, 50)))
            self.rt.stats.gauge("scan/latency_ms_p99", float(np.percentile(lat, 99)))
        if self.laser.scan is not None:
            for st in m.BeamState:
                self.rt.stats.gauge(f"scan/beams_{st.name.lower()}", float((self.laser.scan.state == st).sum()))

    def _conf(self) -> m.LaserConfData:
        """The scan's geometry: angleIni/angleRes in rad, ranges in mm, maxDegrees in degrees."""
        spec = self.spec
        return m.LaserConfData(
            driver="laserrgbd", device=",".join(sorted(self.cameras)) or "auto", staticConf=1,
            maxMeasures=spec.laser_size, maxDegrees=fov_degrees(spec), maxRange=round(spec.max_range),
            minRange=round(spec.min_range), iniRange=0, endRange=spec.laser_size - 1, cluster=1,
            sampleRate=round(self.cfg["PublishRate"]) if self.cfg["PublishRate"] else 0,
            angleRes=spec.beam_width, angleIni=float(spec.angles()[0]))


WORKER = LaserRGBD


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(LaserRGBD, argv)
