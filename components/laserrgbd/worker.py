"""laserrgbd: the component shell around the fusion core and its publication policy --
subscriptions (each bounded in size before decoding; one for all the cameras' frames),
discovery (a departed camera released after RELEASE_AFTER_S), the checks a frame must pass,
the clocks of its sources, publication.
Event-driven: a scan is published each time a new frame arrives (at most PublishRate per
second), from the cached contribution of every fresh source; compute() publishes when sources
go stale, releases departed cameras, and says loudly when there is nothing to fuse.
"""

from __future__ import annotations

import dataclasses
import fnmatch
from collections import deque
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
    POINT_CLOUD,
    Interface,
)

from . import kernel
from .fusion import ScanSpec
from .overlay import overlay_image
from .params import PARAMS, SPEC_KEYS, LaserRGBDSettings, fov_degrees, load_settings, spec_of
from .policy import Rules, ScanPolicy
from .reload import CurrentModel, PoseChange, carry_joints, joint_kinds, node_edits, pose_changes
from .sources import (
    MAX_DELAY_NS,
    OFFSET_WINDOW,
    CameraSource,
    FrameRejected,
    LaserSource,
    PointsSource,
    Rebin,
    Source,
    settled,
)

#: a camera that left is released (its subscription and state) after this long, s
RELEASE_AFTER_S = 5.0
#: with no source configured or discovered, say so this often, s
NO_SOURCE_EVERY_S = 10.0
#: the largest messages accepted (checked before decoding), bytes: a depth frame is its node's W x H x 2
#: plus this; a scan, points and a base state at most these
MESSAGE_SLACK = 64 * 1024
MAX_SCAN_BYTES = 4 * 1024 * 1024
MAX_POINTS_BYTES = 32 * 1024 * 1024
MAX_BASE_STATE_BYTES = 64 * 1024


#: a clock condition (off, unmeasured) is logged once it has held this long, s: a loaded host's
#: first seconds (processes starting, kernels compiling) delay whole windows of messages
CLOCK_WARN_S = 10.0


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
                     motion_compensation=cfg["MotionCompensation"], memory_ms=cfg["MemoryTime"],
                     free_space_ms=cfg["FreeSpaceTime"], start_free_radius=cfg["StartFreeRadius"])

    def on_parameters(self, changed: dict[str, Any]) -> None:
        """Editable parameters changed (their new values already in cfg): MaxFrameAge, PublishRate,
        MemoryTime, FreeSpaceTime, OverlayRate (the policy follows), and the scan's geometry (SPEC_KEYS:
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
        spec = self._checked_spec() if SPEC_KEYS & changed.keys() else self.spec
        path = self.cfg["InnerModelPath"]
        try:
            settings = load_settings(self.cfg)
        except ConfigError as exc:
            raise ValueError(f"InnerModel {path} not reloaded (the running model is kept): {exc}") from None
        if self.joints is not None:
            old_kinds, new_kinds = joint_kinds(self.im), joint_kinds(settings.innermodel)
            if old_kinds != new_kinds:
                gone = sorted(set(old_kinds.items()) - set(new_kinds.items()))
                new = sorted(set(new_kinds.items()) - set(old_kinds.items()))
                raise ValueError(f"InnerModel {path} not reloaded (the running model is kept): its joints changed "
                                 f"(running: {', '.join(f'{i} ({k})' for i, k in gone) or '-'}; in the file: "
                                 f"{', '.join(f'{i} ({k})' for i, k in new) or '-'}) while following "
                                 f"{self.cfg['JointMotorProxy']}: restart laserrgbd")
            carry_joints(settings.innermodel, self.joints.moved)  # where the motors are, not the XML's home
        self._switch(spec=spec, settings=settings)

    def _checked_spec(self) -> ScanSpec:
        """The ScanSpec of the values now in cfg; ValueError (nothing changed) when they are impossible."""
        try:
            return spec_of(self.cfg.values)
        except ValueError as exc:
            raise ValueError(f"{exc} (refused: nothing changed)") from None

    def _switch(self, *, spec: ScanSpec, settings: LaserRGBDSettings) -> None:
        """Adopt the editable parameters now in cfg, a scan geometry ``spec`` and the InnerModel of
        ``settings``: every source's cached contribution is re-binned first (a source whose last message
        does not fit any more is dropped and counted, its beams unknown until its next message), then all
        is swapped in together and a scan goes out at once. Learnt state that cannot be kept is reset and
        logged: the laser memory and the grid's floor seen free when the height band changed, the grid's
        floor seen free when a sensor's pose changed (its start-up disc and obstacle marks stay)."""
        im, old_spec = settings.innermodel, self.spec
        reloaded = im is not self.im
        geometry = spec != old_spec
        rgbd_ids = {n.id for n in im.nodes_of_type("rgbd")}
        lost = [name for name, src in self.cameras.items() if src.node_id not in rgbd_ids]
        sources = [*(src for name, src in self.cameras.items() if name not in lost), *self.others]
        rebins: list[tuple[Source, Rebin]] = []
        failed: list[tuple[Source, Exception]] = []
        if geometry or reloaded:
            for src in sources:
                try:
                    rebins.append((src, src.rebin(spec=spec, im=im, base_id=self.base_id,
                                                  decimation=settings.decimation)))
                except Exception as exc:  # this source's last message only: never the switch
                    rebins.append((src, Rebin(None)))
                    failed.append((src, exc))
        nodes = [*(n.id for n in im.nodes_of_type("rgbd")), *(src.node_id for src in self.others)]
        changes = pose_changes(self.im, im, base_id=self.base_id, node_ids=nodes) if reloaded else []
        edits = node_edits(self.im, im) if reloaded else []
        # ---- commit: nothing below fails
        self.policy.follow(self._rules())
        reset: list[str] = []
        if geometry:
            band = (spec.min_height, spec.max_height, spec.min_height_neg) != \
                (old_spec.min_height, old_spec.max_height, old_spec.min_height_neg)
            reset += self.policy.use_spec(spec, band_changed=band)
        if changes:
            reset += self.policy.forget_observed_free("seen from the old sensor poses")
        for src, rebinned in rebins:
            src.adopt(rebinned)
        self.spec = spec
        self.im, self.rgbd_ids = im, rgbd_ids
        self.settings = dataclasses.replace(settings, spec=spec)
        for name in lost:
            src = self.cameras.pop(name)
            self.log.warning("camera %s released: its node %r is not an rgbd node of the reloaded %s", name,
                             src.node_id, self.cfg["InnerModelPath"])
        for src in self.cameras.values():
            node = im.node(src.node_id)
            src.max_bytes = int(node.width) * int(node.height) * 2 + MESSAGE_SLACK
        # ---- the account
        for src, exc in failed:
            self.rt.drop(f"{getattr(exc, 'reason', 'failed')}/{src.node_id}",
                         f"its last message no longer fits ({type(exc).__name__}: {exc}): unknown until its next")
        if reloaded:
            self._log_reload(changes, edits)
        if geometry:
            self.log.info("scan geometry now %d beams over %.1f deg, ranges %g-%g mm, obstacles %g-%g mm high or "
                          "below %g mm; %d cached contribution(s) re-binned", spec.laser_size,
                          np.degrees(spec.fov), spec.min_range, spec.max_range, spec.min_height, spec.max_height,
                          spec.min_height_neg, sum(r.partial is not None for _, r in rebins))
        for what in reset:
            self.log.info("reset: %s", what)
        if geometry or reloaded:
            self._publish(self.rt.clock.monotonic(), trigger_s=None)

    def _log_reload(self, changes: list[PoseChange], edits: list[str]) -> None:
        """Say at INFO what the re-read InnerModel changed: each sensor pose (LaserBaseID frame, mm, rad)."""
        path = self.cfg["InnerModelPath"]
        if not changes:
            self.log.info("InnerModel %s reloaded: no sensor pose changed%s", path,
                          f" ({'; '.join(edits)})" if edits else "")
            return
        users: dict[str, list[str]] = {}
        for src in (*self.cameras.values(), *self.others):
            users.setdefault(src.node_id, []).append(f"{src.kind} {src.component}")
        self.log.info("InnerModel %s reloaded: %d sensor pose(s) changed (%s)", path, len(changes),
                      "; ".join(edits) or "no node attribute changed")
        for change in changes:
            self.log.info("  %s: %s", ", ".join(users.get(change.node_id, ["not fused now"])), change.describe())

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Load the InnerModel, subscribe to every configured input, watch for cameras."""
        self.settings: LaserRGBDSettings = load_settings(self.cfg)
        s = self.settings
        kernel.warm_up()  # compile or load the fusion kernel now: the first frame must not wait for it
        self.spec, self.base_id = s.spec, s.base_id
        self.im: InnerModel = s.innermodel
        self.rgbd_ids = {n.id for n in self.im.nodes_of_type("rgbd")}
        self.laser = LaserServant(self.rt, conf=self._conf, base_state=lambda: self.base_state,
                                  remote=self.cfg["RemoteScan"])
        self.overlay_pub = self.rt.publisher(LASER_RGBD_DIAGNOSTICS, "pushOverlay")
        self.policy = ScanPolicy(spec=self.spec, base_id=self.base_id, rules=self._rules())
        self.cameras: dict[str, CameraSource] = {}
        self.others: list[Source] = []
        self.base_state = m.TBaseState()
        self.latencies: deque[float] = deque(maxlen=2000)
        self.configured = {cam.component for cam in s.cameras}
        self.noticed: set[str] = set()  # clock notices logged once each
        self.standing_since: dict[str, float] = {}  # clock condition -> since when it holds (monotonic s)
        self.no_source_at = -np.inf
        self.odometry_offset_ns: int | None = None
        self.odometry_deltas: deque[int] = deque(maxlen=OFFSET_WINDOW)
        self.odometry_seen = 0
        self.odometry_first_s: float | None = None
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
                              self._on_other(src, msg.laser_data() if c else msg, a), max_bytes=MAX_SCAN_BYTES)
        for spec_in in s.point_sensors:
            src = PointsSource("points", spec_in.component, spec_in.node_id)
            self.others.append(src)
            self.rt.subscribe(spec_in.component, POINT_CLOUD, "pushPoints", lambda msg, a, src=src: self._on_other(
                src, msg, a), max_bytes=MAX_POINTS_BYTES)
        if s.odometry:
            self.rt.subscribe(s.odometry, GENERIC_BASE, "pushBaseState", self._on_base_state,
                              max_bytes=MAX_BASE_STATE_BYTES)
        else:
            self.policy.assume_start()  # no odometry: the robot is taken as standing at the origin
            if self.cfg["MotionCompensation"] or self.cfg["MemoryTime"] or self.cfg["FreeSpaceTime"]:
                self.log.warning("MotionCompensation/MemoryTime/FreeSpaceTime without DifferentialRobotProxy: "
                                 "the robot is taken as standing still")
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
        node = self.im.node(node_id)
        src.max_bytes = int(node.width) * int(node.height) * 2 + MESSAGE_SLACK  # a frame of the node's size
        self.cameras[component] = src
        return src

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
        self._maybe_overlay(src, arrival.monotonic_s)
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
        self._publish(arrival.monotonic_s, trigger_s=arrival.monotonic_s)

    def _on_base_state(self, msg: m.TBaseState, arrival: Arrival) -> None:
        """Odometry: its clock measured as a camera's is, its stamp checked, kept in this host's clock."""
        self.odometry_seen += 1
        self.odometry_first_s = arrival.monotonic_s if self.odometry_first_s is None else self.odometry_first_s
        if arrival.sent_ns is not None:
            self.odometry_deltas.append(arrival.wall_ns - arrival.sent_ns)
            self.odometry_offset_ns = -min(self.odometry_deltas)
        pose = (float(msg.x), float(msg.z), float(msg.alpha))
        stamp = int(msg.header.stampNs) - (self.odometry_offset_ns or 0) if msg.header.stampNs else arrival.wall_ns
        if not (arrival.wall_ns - MAX_DELAY_NS <= stamp <= arrival.wall_ns + 100_000_000) \
                or not all(np.isfinite(pose)):
            ahead_ms = (stamp - arrival.wall_ns) / 1e6
            self.rt.drop("time/odometry" if all(np.isfinite(pose)) else "odometry",
                         f"a base state stamped {ahead_ms:+.0f} ms from its arrival, pose {pose}")
            return
        self.base_state = msg
        self.policy.add_odometry(stamp, pose, offset_ns=self.odometry_offset_ns,
                                 settled=settled(self.odometry_seen, self.odometry_first_s,
                                                         arrival.monotonic_s))

    # ------------------------------------------------------------------ the scan
    def _publish(self, now: float, *, trigger_s: float | None) -> None:
        if not self.policy.due(now):
            return
        self.laser.publish(self.policy.scan((*self.cameras.values(), *self.others), now_s=now,
                                            now_ns=self.rt.clock.now_ns()))
        if trigger_s is not None:
            self.latencies.append((self.rt.clock.monotonic() - trigger_s) * 1000)
        standing = set()
        for reason, detail in self.policy.problems:
            if reason.startswith("clock/"):  # a standing condition: said once when it lasts, shown in getState
                standing.add(reason)
                since = self.standing_since.setdefault(reason, now)
                if reason not in self.noticed and now - since >= CLOCK_WARN_S:
                    self.noticed.add(reason)
                    self.log.warning("%s (run clock synchronisation, e.g. chrony, between the hosts)", detail)
            else:
                self.rt.drop(reason, detail)
        for reason in set(self.standing_since) - standing:
            del self.standing_since[reason]
        self.policy.problems.clear()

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
            if src.offset_ns is not None:
                self.rt.stats.gauge(f"{src.kind}/{src.node_id}/clock_offset_ms", round(src.offset_ns / 1e6, 3))
                self.rt.stats.gauge(f"{src.kind}/{src.node_id}/same_clock", float(src.same_clock))
        if self.latencies:
            lat = np.array(self.latencies)
            self.rt.stats.gauge("scan/latency_ms_p50", float(np.percentile(lat, 50)))
            self.rt.stats.gauge("scan/latency_ms_p99", float(np.percentile(lat, 99)))
        g = self.rt.stats.gauge
        g("sources/configured", float(len(self.configured) + len(self.others)))
        g("sources/cameras", float(len(self.cameras)))
        g("sources/fresh", float(len(self.policy.fresh((*self.cameras.values(), *self.others), now))))
        if self.odometry_offset_ns is not None:
            g("odometry/clock_offset_ms", round(self.odometry_offset_ns / 1e6, 3))
        g("memory/points", float(len(self.policy.memory)))
        if self.policy.grid is not None:
            g("freespace/cells", float(self.policy.grid.free_cells(self.rt.clock.now_ns())))
        scan = self.laser.scan
        if scan is not None:
            for st in m.BeamState:
                g(f"scan/beams_{st.name.lower()}", float((scan.state == st).sum()))
            seen = (scan.state == m.BeamState.HIT) | (scan.state == m.BeamState.FREE)
            g("scan/beams_blind", float((seen & (scan.near > self.spec.min_range + 1.0)).sum()))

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
