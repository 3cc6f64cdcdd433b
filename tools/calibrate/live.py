"""The panel on the bus: every camera of the robot (CameraRGBDSimple whose node is an rgbd node of the
InnerModel, discovered from liveliness tokens as laserrgbd discovers them; real, simulated or replayed),
its newest frame checked as laserrgbd checks it, the running laserrgbd's local map, and that laserrgbd told to
reload after a save.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

import zenoh

from rclaser.components.lib.frame_checks import FrameRejected, plausible_camera
from rclaser.components.runtime import CommonBehaviorPrx
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import CAMERA_RGBD_SIMPLE, LOCAL_MAP
from rclaser.tools.bus import remote

from .frames import CameraFrame
from .session import CalibrationSession

log = logging.getLogger("rc-calibrate")


class LiveCameras:
    """Keeps ``session.frames`` filled with each camera's newest frame (not while ``frozen()``); ``on_frame(node)``
    after each.
    Frames that fail laserrgbd's checks are dropped and counted (``dropped``), with one log line each kind."""

    def __init__(self, bus: zenoh.Session, session: CalibrationSession, *, lock: threading.RLock,
                 on_frame: Callable[[str], None] = lambda node: None,
                 frozen: Callable[[], bool] = lambda: False, local_map_of: str = "") -> None:
        self.bus, self.s, self.lock, self.on_frame, self.frozen = bus, session, lock, on_frame, frozen
        self.local_map: m.TLocalMap | None = None  #: the newest local map of laserrgbd ``local_map_of``
        self.nodes: dict[str, str] = {}  # component -> node
        self.dropped: dict[str, int] = {}
        self.received = 0
        rgbd = set(session.cameras)
        pattern = keys.alive_pattern(CAMERA_RGBD_SIMPLE.name)

        def on_token(sample: zenoh.Sample) -> None:
            try:
                peer = keys.parse_alive_key(str(sample.key_expr))
            except ValueError:
                return
            if sample.kind == zenoh.SampleKind.PUT and peer.node_id in rgbd:
                if peer.component not in self.nodes:
                    log.info("camera %s (node %s) found", peer.component, peer.node_id)
                self.nodes[peer.component] = peer.node_id
            elif sample.kind == zenoh.SampleKind.DELETE and self.nodes.pop(peer.component, None):
                log.info("camera %s left", peer.component)

        self._tokens = bus.liveliness().declare_subscriber(pattern, on_token, history=True)
        self._frames = bus.declare_subscriber(keys.member_key("*", CAMERA_RGBD_SIMPLE.name, "pushDepth"),
                                              self._on_sample)
        self._map = bus.declare_subscriber(keys.member_key(local_map_of, LOCAL_MAP.name, "pushLocalMap"),
                                           self._on_map) if local_map_of else None

    def _drop(self, why: str, detail: str) -> None:
        self.dropped[why] = self.dropped.get(why, 0) + 1
        if self.dropped[why] == 1:
            log.warning("frame dropped (%s): %s", why, detail)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        component = keys.component_of(str(sample.key_expr))
        node_id = self.nodes.get(component)
        if node_id is None or self.frozen():
            return
        node = self.s.im.node(node_id)
        if len(sample.payload) > m.TDepth.max_message_bytes(int(node.width), int(node.height)):
            self._drop("size", f"{len(sample.payload)} bytes from {component}")
            return
        try:
            msg = _decoded(sample, m.TDepth)
            camera = plausible_camera(msg, node)
        except (codec.DecodeError, ValueError, FrameRejected) as exc:
            self._drop(type(exc).__name__, f"{component}: {exc}")
            return
        frame = CameraFrame(node_id, msg.array(), float(msg.depthFactor), camera)
        with self.lock:
            self.s.frames[node_id] = frame
        self.received += 1
        self.on_frame(node_id)

    def _on_map(self, sample: zenoh.Sample) -> None:
        if len(sample.payload) > m.TLocalMap.MAX_BYTES:
            self._drop("size", f"a local map of {len(sample.payload)} bytes")
            return
        try:
            msg = _decoded(sample, m.TLocalMap)
        except (codec.DecodeError, ValueError) as exc:
            self._drop(type(exc).__name__, f"local map: {exc}")
            return
        self.local_map = msg

    def close(self) -> None:
        """Stop listening."""
        if self._map is not None:
            self._map.undeclare()
        self._frames.undeclare()
        self._tokens.undeclare()


def _decoded(sample: zenoh.Sample, cls: type) -> object:
    """A sample's message of type ``cls``, validated; codec.DecodeError or ValueError."""
    att = sample.attachment.to_bytes() if sample.attachment is not None else None
    msg = codec.decode(sample.payload.to_bytes(), att, cls)
    msg.validate()
    return msg


def reload_laserrgbd(bus: zenoh.Session, component: str) -> str:
    """Ask the running laserrgbd ``component`` to re-read its .conf and InnerModel; what happened, in words."""
    try:
        remote(bus, CommonBehaviorPrx, component, timeout_s=3.0).reloadConfig()
    except Exception as exc:  # noqa: BLE001 - any failure is reported to the user, never raised into the page
        return f"laserrgbd `{component}` did not reload: {exc}"
    return f"laserrgbd `{component}` reloaded its .conf and InnerModel"
