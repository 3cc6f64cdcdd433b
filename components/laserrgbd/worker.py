"""laserrgbd: the component shell. It wires the jobs -- the sources and their clocks (``sources.py``,
``clocks.py``), the publication policy (``policy.py``) and the output (``publication.py``), the reconfiguration
transaction (``reload.py``) -- to the bus: subscriptions (each bounded in size before decoding; one for all the
cameras' frames) and discovery (a departed camera released after RELEASE_AFTER_S).
Event-driven: a scan is published each time a new frame arrives (at most PublishRate per second), from the cached
contribution of every fresh source; compute() publishes when sources go stale, releases departed cameras, and says
loudly when there is nothing to fuse.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import logging
from collections.abc import Sequence
from typing import Any

import numpy as np

from innermodel import InnerModel
from rclaser.components.lib.servants import LaserServant
from rclaser.components.runtime import Arrival, Config, ConfigError, Param, Worker, run_component
from rclaser.components.runtime.joints import follow_joints
from rclaser.interfaces import keys
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import (
    CAMERA_RGBD_SIMPLE,
    GENERIC_BASE,
    LASER,
    LASER_RGBD_DIAGNOSTICS,
    LOCAL_MAP,
    POINT_CLOUD,
    Interface,
)

from . import kernel, localmap
from .clocks import StreamClock
from .fusion import ScanSpec
from .localmap import MapSpec
from .params import PARAMS, REMOVED_KEYS, SPEC_KEYS, LaserRGBDSettings, fov_degrees, load_settings, map_spec, spec_of
from .policy import Rules, ScanPolicy
from .publication import ScanOutput
from .reload import CurrentModel, carry_joints, joints_refusal, plan_switch, reload_report
from .sources import CameraSource, FrameRejected, LaserSource, PointsSource, Source

#: a camera that left is released (its subscription and state) after this long, s
RELEASE_AFTER_S = 5.0
#: with no source configured or discovered, say so this often, s
NO_SOURCE_EVERY_S = 10.0
#: the largest messages accepted (checked before decoding), bytes: a depth frame is its node's raw frame
#: (``TDepth.max_message_bytes``); a scan and a base state their messages' own (``MAX_BYTES``); points this
MAX_POINTS_BYTES = 32 * 1024 * 1024


class LaserRGBD(Worker):
    """Fuses RGBD cameras, lasers and point sensors into one virtual laser (RoboComp Laser)."""

    NAME = "laserrgbd"
    HELP = "Fuse RGBD cameras (and lasers, point sensors) into one virtual 2D laser served as Laser."
    PARAMS: tuple[Param, ...] = PARAMS
    IMPLEMENTS = ((LASER, "laserRGBComp"), (LOCAL_MAP, "localMapComp"), (LASER_RGBD_DIAGNOSTICS,
                                                                         "laserRGBDDiagnostics"))
    DEFAULT_PERIOD_MS = 50

    @classmethod
    def check(cls, cfg: Config) -> None:
        """Impossible values and unknown nodes are errors before the bus is touched; a removed key is told what
        replaced it."""
        load_settings(cfg)
        for key, why in REMOVED_KEYS.items():
            if key in cfg.conf.entries:
                logging.getLogger(cfg["Name"] or cls.NAME).warning("%s: %s is no longer a key of laserrgbd (ignored): "
                                                                   "%s", cfg.conf.entries[key].where(cfg.conf.path),
                                                                   key, why)

    def node_id(self) -> str:
        """The scan's frame."""
        return self.cfg["LaserBaseID"]

    def servant(self, interface: Interface) -> object:
        """Laser is the shared laser servant; LocalMap and LaserRGBDDiagnostics the worker."""
        return self.laser if interface is LASER else self

    def _rules(self) -> Rules:
        cfg = self.cfg
        return Rules(max_frame_age_s=cfg["MaxFrameAge"] / 1000, publish_rate=cfg["PublishRate"],
                     motion_compensation=cfg["MotionCompensation"], start_free_radius=cfg["StartFreeRadius"],
                     map_rate=cfg["LocalMapRate"], mapping=cfg["LocalMap"])

    def on_parameters(self, changed: dict[str, Any]) -> None:
        """Editable parameters changed (their new values already in cfg): MaxFrameAge, PublishRate, LocalMapRate,
        MemoryTime, MaxObstacleSpeed, OverlayRate (the policy and the map follow), and the scan's geometry (SPEC_KEYS:
        LaserSize beams, FOV rad, MinHeight/MaxHeight/MinHeightNeg/MinRange/MaxRange mm): every source's
        cached contribution is re-binned and the next scan has the new geometry. An impossible combination
        (MinHeight > MaxHeight, MinRange >= MaxRange, a FOV outside (0, 2*pi]) raises ValueError before
        anything changed (CommonBehavior then puts the old values back)."""
        spec = self._checked_spec() if SPEC_KEYS & changed.keys() else self.spec
        self._switch(spec=spec, settings=self.settings)

    def on_reload(self, changed: dict[str, Any]) -> None:
        """reloadConfig: the .conf was re-read (its changed editable keys in ``changed``, already in cfg),
        and the InnerModel file (InnerModelPath) is re-read now, changed or not: every sensor's pose in
        LaserBaseID's frame is taken from it, cached contributions re-binned with the new poses, and the
        poses that changed are logged (mm, rad). A model that does not load (or lacks a configured node,
        or whose joints differ while following a JointMotor) raises ValueError and the running model,
        geometry and parameters are kept, all of them."""
        path = self.cfg["InnerModelPath"]
        try:
            settings = load_settings(self.cfg)  # the geometry now in cfg, with the body the model states
        except ConfigError as exc:
            raise ValueError(f"InnerModel {path} not reloaded (the running model is kept): {exc}") from None
        spec = settings.spec
        if self.joints is not None:
            refusal = joints_refusal(self.im, settings.innermodel, path=path, follower=self.cfg["JointMotorProxy"])
            if refusal:
                raise ValueError(refusal)
            carry_joints(settings.innermodel, self.joints.moved)  # where the motors are, not the XML's home
        self._switch(spec=spec, settings=settings)

    def _checked_spec(self) -> ScanSpec:
        """The ScanSpec of the values now in cfg; ValueError (nothing changed) when they are impossible."""
        try:
            return spec_of(self.cfg.values, body=self.spec.body)
        except ValueError as exc:
            raise ValueError(f"{exc} (refused: nothing changed)") from None

    def _switch(self, *, spec: ScanSpec, settings: LaserRGBDSettings) -> None:
        """Adopt the editable parameters now in cfg, a scan geometry ``spec`` and the InnerModel of
        ``settings``: every source's cached contribution is re-binned first (``reload.plan_switch``: a source
        whose last message does not fit any more is dropped and counted, its beams unknown until its next
        message), then all is swapped in together and a scan goes out at once. The local map, learnt under the
        old height band, range or body, starts afresh when one of them changed, and when a sensor's pose changed (a
        calibration: what it learnt stands where the wrong pose put it); logged."""
        plan = plan_switch(cameras=self.cameras, others=self.others, im_now=self.im, spec_now=self.spec,
                           base_id=self.base_id, spec=spec, im=settings.innermodel, decimation=settings.decimation)
        # ---- commit: nothing below fails
        self.policy.follow(self._rules())
        new_map = map_spec(self.cfg.values, settings.body)
        reset: list[str] = self.policy.use_spec(spec) if plan.geometry else []
        if _map_geometry(new_map) != _map_geometry(self.policy.map.spec):
            reset += self.policy.reset_map(new_map, "its height band, range, size or the robot's body changed")
        else:
            self.policy.follow_map(new_map)
            if plan.changes:  # a calibration: what was learnt with the old poses stands in the wrong place
                reset += self.policy.reset_map(self.policy.map.spec, f"learnt with {len(plan.changes)} sensor "
                                               "pose(s) the reloaded InnerModel corrects")
        for src, rebinned in plan.rebins:
            src.adopt(rebinned)
        users: dict[str, list[str]] = {}
        for src in (*self.cameras.values(), *self.others):
            users.setdefault(src.node_id, []).append(f"{src.kind} {src.component}")
        self.spec, self.im = spec, plan.im
        self.rgbd_ids = {n.id for n in plan.im.nodes_of_type("rgbd")}
        self.settings = dataclasses.replace(settings, spec=spec)
        for name in plan.lost:
            src = self.cameras.pop(name)
            self.log.warning("camera %s released: its node %r is not an rgbd node of the reloaded %s", name,
                             src.node_id, self.cfg["InnerModelPath"])
        for src in self.cameras.values():
            src.max_bytes = self._frame_cap(src.node_id)
        # ---- the account
        for src, exc in plan.failed:
            self.rt.drop(f"{getattr(exc, 'reason', 'failed')}/{src.node_id}",
                         f"its last message no longer fits ({type(exc).__name__}: {exc}): unknown until its next")
        if plan.reloaded:
            for line in reload_report(plan, path=self.cfg["InnerModelPath"], users=users):
                self.log.info("%s", line)
        if plan.geometry:
            self.log.info("scan geometry now %d beams over %.1f deg, ranges %g-%g mm, obstacles %g-%g mm high or "
                          "below %g mm; %d cached contribution(s) re-binned", spec.laser_size,
                          np.degrees(spec.fov), spec.min_range, spec.max_range, spec.min_height, spec.max_height,
                          spec.min_height_neg, sum(r.partial is not None for _, r in plan.rebins))
        for what in reset:
            self.log.info("reset: %s", what)
        if plan.geometry or plan.reloaded:
            self._publish(self.rt.clock.monotonic(), trigger_s=None)

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Load the InnerModel, subscribe to every configured input, watch for cameras."""
        self.settings: LaserRGBDSettings = load_settings(self.cfg)
        s = self.settings
        kernel.warm_up()  # compile or load the fusion and map kernels now: the first frame must not wait for them
        localmap.warm_up()
        self.spec, self.base_id = s.spec, s.base_id
        self.im: InnerModel = s.innermodel
        self.rgbd_ids = {n.id for n in self.im.nodes_of_type("rgbd")}
        self.laser = LaserServant(self.rt, conf=self._conf, base_state=lambda: self.base_state,
                                  remote=self.cfg["RemoteScan"])
        self.output = ScanOutput(self.rt, self.laser)
        self.map_pub = self.rt.publisher(LOCAL_MAP, "pushLocalMap")
        self.policy = ScanPolicy(spec=self.spec, base_id=self.base_id, rules=self._rules(), map_spec=s.map_spec)
        self.log.info("the robot's %s; a local map of %.0f x %.0f mm at %.0f mm, slices %s mm, free up to %.0f mm",
                      s.body.describe(), s.map_spec.size, s.map_spec.size, s.map_spec.resolution,
                      "/".join(f"{b:.0f}" for b in s.map_spec.bounds), s.body.height)
        self.said_assumption = False
        self.cameras: dict[str, CameraSource] = {}
        self.others: list[Source] = []
        self.base_state = m.TBaseState()
        self.configured = {cam.component for cam in s.cameras}
        self.no_source_at = -np.inf
        self.odometry_clock: StreamClock | None = StreamClock() if s.odometry else None
        for cam in s.cameras:
            self._add_camera(cam.component, cam.node_id)
        # one subscription to every camera's frames (configured or discovered: no declaration per camera)
        # (only the configured cameras' and the RGBDProxies pattern's: other hosts' depth never crosses the link)
        wanted = [*(cam.component for cam in s.cameras), *([s.auto_pattern] if s.auto_pattern else [])]
        self.rt.subscribe_any(CAMERA_RGBD_SIMPLE, self.cfg["DepthStream"], self._on_any_depth,
                              max_bytes=self._depth_limit, components=wanted or ["*"])
        for spec_in in s.lasers:
            src = LaserSource("laser", spec_in.component, spec_in.node_id)
            self.others.append(src)
            compact = self.cfg["LaserStream"] == "pushLaserDataRemote"
            self.rt.subscribe(spec_in.component, LASER, self.cfg["LaserStream"], lambda msg, a, src=src, c=compact:
                              self._on_other(src, msg.laser_data() if c else msg, a))
        for spec_in in s.point_sensors:
            src = PointsSource("points", spec_in.component, spec_in.node_id)
            self.others.append(src)
            self.rt.subscribe(spec_in.component, POINT_CLOUD, "pushPoints", lambda msg, a, src=src: self._on_other(
                src, msg, a), max_bytes=MAX_POINTS_BYTES)
        if s.odometry:
            self.rt.subscribe(s.odometry, GENERIC_BASE, "pushBaseState", self._on_base_state)
        else:  # no odometry: the robot is taken as standing at the origin
            self.log.warning("no DifferentialRobotProxy: the robot is taken as standing still at the origin (the "
                             "local map%s cannot follow it)", " and MotionCompensation" if self.cfg[
                                 "MotionCompensation"] else "")
        self.joints: CurrentModel | None = None
        if self.cfg["UpdateJoint"] and self.cfg["JointMotorProxy"]:
            # the motors move the joints of whatever model is current (reloadConfig replaces it); cameras are
            # re-projected from their new poses
            self.joints = CurrentModel(lambda: self.im)
            follow_joints(self, self.joints, self.cfg["JointMotorProxy"])  # type: ignore[arg-type]
            self.log.info("joints follow %s", self.cfg["JointMotorProxy"])
        elif self.cfg["UpdateJoint"]:
            self.log.warning("UpdateJoint without JointMotorProxy: joints keep their InnerModel values")
        self.rt.watch(CAMERA_RGBD_SIMPLE, on_join=self._on_camera_join, on_leave=self._on_camera_leave)
        self.log.info("%d beams over %.1f deg, %d cameras configured%s, %d other inputs", self.spec.laser_size,
                      np.degrees(self.spec.fov), len(self.cameras),
                      f", discovering '{s.auto_pattern}'" if s.auto_pattern else "", len(self.others))
        self._say_if_nothing_to_fuse(self.rt.clock.monotonic())

    def compute(self) -> None:
        """Publish when a scan is due but no frame came (stale sources must turn unknown); release
        departed cameras; say so when nothing is there to fuse."""
        now = self.rt.clock.monotonic()
        if self.policy.stale_due(now, self.cfg["Period"] / 1000):
            self._publish(now, trigger_s=None)
        gone = [name for name, src in self.cameras.items() if src.gone_s is not None
                and now - src.gone_s >= RELEASE_AFTER_S and name not in self.configured]
        for name in gone:
            self._release_camera(name)
        self._say_if_nothing_to_fuse(now)

    def _say_if_nothing_to_fuse(self, now: float) -> None:
        """No source configured, and none discovered: every beam is unknown. Say it at start and every
        NO_SOURCE_EVERY_S (a .conf that lost its RGBDProxies must not look like a working laser)."""
        if self.cameras or self.others or now - self.no_source_at < NO_SOURCE_EVERY_S:
            return
        self.no_source_at = now
        how = (f"none discovered yet (RGBDProxies = {self.settings.auto_pattern}: waiting for a camera whose node "
               f"is an rgbd node of {self.cfg['InnerModelPath']})" if self.settings.auto_pattern else
               "set RGBDProxies = auto, or RGBDProxyN/RGBDIDN, LaserProxyN/LaserIDN or PointsProxyN/PointsIDN")
        self.log.warning("NO SOURCE TO FUSE: every beam of the scan is unknown -- %s", how)

    # ------------------------------------------------------------------ discovery
    def _add_camera(self, component: str, node_id: str) -> CameraSource:
        src = CameraSource("camera", component, node_id, alive=True)
        src.max_bytes = self._frame_cap(node_id)
        self.cameras[component] = src
        return src

    def _frame_cap(self, node_id: str) -> int:
        """The largest frame message accepted for an rgbd node: a raw frame of the node's size, and its fields."""
        node = self.im.node(node_id)
        return m.TDepth.max_message_bytes(int(node.width), int(node.height))

    def _depth_limit(self, component: str) -> int | None:
        """The largest frame accepted from a camera, checked before decoding; None: not a camera fused."""
        src = self.cameras.get(component)
        return None if src is None else src.max_bytes

    def _on_any_depth(self, component: str, msg: m.TDepth, arrival: Arrival) -> None:
        src = self.cameras.get(component)
        if src is not None:
            self._on_depth(src, msg, arrival)

    def _release_camera(self, component: str) -> None:
        """Forget a departed camera entirely (it is re-added if it comes back)."""
        src = self.cameras.pop(component)
        self.rt.stats.count("released/camera")
        self.log.debug("released camera %s (node %s): gone for %.0f s", component, src.node_id, RELEASE_AFTER_S)

    def _on_camera_join(self, peer: keys.Peer) -> None:
        if peer.component in self.cameras:
            self.cameras[peer.component].alive = True
            self.cameras[peer.component].gone_s = None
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
            src.gone_s = self.rt.clock.monotonic()
            src.forget()
            self._publish(self.rt.clock.monotonic(), trigger_s=None)

    # ------------------------------------------------------------------ inputs
    def _on_depth(self, src: CameraSource, msg: m.TDepth, arrival: Arrival) -> None:
        if src.gone_s is not None and not src.alive:
            return  # a last frame after it left
        try:
            src.accept(msg, spec=self.spec, im=self.im, base_id=self.base_id,
                       decimation=self.settings.decimation, arrival=arrival)
        except FrameRejected as exc:  # counted against this camera only; nothing of it reaches the scan
            self.rt.drop(f"{exc.reason}/{src.node_id}", exc)
            return
        except Exception as exc:  # anything else a frame can cause: still this camera's, never an error
            self.rt.drop(f"failed/{src.node_id}", f"{type(exc).__name__}: {exc}")
            return
        src.alive = True
        self.rt.stats.count(f"camera/{src.node_id}/frames")
        self.policy.observe(src, arrival_ns=arrival.wall_ns)
        self.output.overlay(src, rate=self.cfg["OverlayRate"])
        self._publish(arrival.monotonic_s, trigger_s=arrival.monotonic_s)

    def _on_other(self, src: Source, msg: object, arrival: Arrival) -> None:
        try:
            src.accept(msg, spec=self.spec, im=self.im, base_id=self.base_id, arrival=arrival)
        except FrameRejected as exc:
            self.rt.drop(f"{exc.reason}/{src.node_id}", exc)
            return
        except Exception as exc:  # a malformed reading array, an unknown node
            self.rt.drop(f"{src.kind}/{src.node_id}", f"{type(exc).__name__}: {exc}")
            return
        self.rt.stats.count(f"{src.kind}/{src.node_id}/messages")
        self.policy.observe(src, arrival_ns=arrival.wall_ns)
        self._publish(arrival.monotonic_s, trigger_s=arrival.monotonic_s)

    def _on_base_state(self, msg: m.TBaseState, arrival: Arrival) -> None:
        """Odometry: its clock measured as a camera's is (one estimator), its stamp checked, kept in this host's
        clock; an unstamped state is taken at its arrival."""
        pose = (float(msg.x), float(msg.z), float(msg.alpha))
        clock = self.odometry_clock
        try:
            stamp = clock.admit(msg.header.stampNs, arrival, unstamped_ok=True)
        except FrameRejected as exc:
            self.rt.drop("time/odometry", f"a base state {exc}, pose {pose}")
            return
        if not all(np.isfinite(pose)):
            self.rt.drop("odometry", f"a base state with a pose that is not finite: {pose}")
            return
        self.base_state = msg
        for what in self.policy.add_odometry(stamp, pose, clock=clock):
            self.rt.stats.count("map/resets")
            self.log.warning("%s", what)

    # ------------------------------------------------------------------ the scan
    def _publish(self, now: float, *, trigger_s: float | None) -> None:
        self.output.publish(self.policy, (*self.cameras.values(), *self.others), now=now, trigger_s=trigger_s)
        if not self.said_assumption and self.policy.assumed is not None:
            self.said_assumption = True
            if self.policy.assumed:
                self.log.warning("start-up assumption (StartFreeRadius = %g mm): the %d columns within it taken as "
                                 "free until seen otherwise", self.cfg["StartFreeRadius"], self.policy.assumed)
        if self.policy.map_due(now):
            self.map_pub.put(self.policy.local_map(now_ns=self.rt.clock.now_ns()))

    def getLocalMap(self) -> m.TLocalMap:
        """LocalMap: the local map now."""
        return self.policy.local_map(now_ns=self.rt.clock.now_ns())

    def update_gauges(self) -> None:
        """Per source: age, freshness, binning time and clock; the scan's latency and beams; the memories."""
        self.output.gauges(policy=self.policy, sources=(*self.cameras.values(), *self.others),
                           configured=len(self.configured) + len(self.others), cameras=len(self.cameras),
                           odometry=self.odometry_clock, spec=self.spec, now=self.rt.clock.monotonic())

    def _conf(self) -> m.LaserConfData:
        """The scan's geometry: angleIni/angleRes in rad, ranges in mm, maxDegrees in degrees."""
        spec = self.spec
        return m.LaserConfData(
            driver="laserrgbd", device=",".join(sorted(self.cameras)) or "auto", staticConf=1,
            maxMeasures=spec.laser_size, maxDegrees=fov_degrees(spec), maxRange=round(spec.max_range),
            minRange=round(spec.min_range), iniRange=0, endRange=spec.laser_size - 1, cluster=1,
            sampleRate=round(self.cfg["PublishRate"]) if self.cfg["PublishRate"] else 0,
            angleRes=spec.beam_width, angleIni=float(spec.angles()[0]))


def _map_geometry(spec: MapSpec) -> tuple:
    """What a local map's content depends on (all but its editable rules)."""
    return dataclasses.astuple(dataclasses.replace(spec, max_obstacle_speed=0.0, memory_s=0.0))


WORKER = LaserRGBD


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(LaserRGBD, argv)
