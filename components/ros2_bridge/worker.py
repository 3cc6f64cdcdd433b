"""ros2-bridge: the robot on ROS 2's Zenoh middleware (rmw_zenoh, Jazzy), on the robot's own Zenoh session --
no bridge process and no ROS installation on this side: ``/scan`` and ``/scan_near`` from the Laser,
``/local_map`` from laserrgbd's LocalMap, ``/odom`` and ``/tf`` from the base, ``/cmd_vel`` to it. Conversions
in ``convert.py``, the wire format in ``rmw.py``; the topics, frames and keys: README.md.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence

from innermodel import InnerModel, InnerModelError
from rclaser.components.runtime import (
    Arrival,
    Config,
    DifferentialRobotPrx,
    ForeignKeys,
    LaserPrx,
    Param,
    ProxyUnavailable,
    RemoteError,
    Worker,
    run_component,
)
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import GENERIC_BASE, LASER, LOCAL_MAP

from . import convert as cv
from . import rmw

#: the largest /cmd_vel payload read (a Twist is 52 bytes)
MAX_TWIST_BYTES = 4096
#: the largest local map read, bytes (laserrgbd's default map, 160 x 160 cells, is ~128 kB; this is ~1.6 M cells,
#: e.g. 1280 x 1280: a 40 m map at 31 mm); larger ones are dropped and counted (size/...)
MAX_MAP_BYTES = 8 * 1024 * 1024
#: /tf_static is re-sent this often (a late subscriber gets it within this; see the README), s
TF_STATIC_EVERY_S = 1.0


class Ros2Bridge(Worker):
    """The virtual laser, the local map, odometry and velocity commands as ROS 2 topics on rmw_zenoh's wire
    format."""

    NAME = "ros2-bridge"
    HELP = ("Publish the Laser as sensor_msgs/LaserScan, laserrgbd's local map as nav_msgs/OccupancyGrid and the "
            "base's odometry as nav_msgs/Odometry and /tf in rmw_zenoh's wire format (ROS 2 Jazzy); forward "
            "/cmd_vel (geometry_msgs/Twist) to the base.")
    DEFAULT_PERIOD_MS = 100
    PARAMS = (
        Param("LaserProxy", "proxy", "laserrgbd", "the Laser whose scans are /scan"),
        Param("LocalMapProxy", "proxy", "", "the LocalMap whose pushLocalMap is /local_map (default: LaserProxy; "
              "laserrgbd serves both)"),
        Param("DifferentialRobotProxy", "proxy", "simulator", "the base: /odom, /tf, and /cmd_vel's target"),
        Param("DomainId", "int", 0, "the ROS domain id (ROS_DOMAIN_ID)", min=0, max=232),
        Param("RosNamespace", "str", "", "the ROS namespace of the topics (default: '/' + the robot's name, "
              "Zenoh.Namespace; '/' without one)"),
        Param("NodeName", "str", "rclaser_bridge", "the ROS node's name"),
        Param("ScanTopic", "str", "scan", "the LaserScan topic (relative to RosNamespace unless absolute)"),
        Param("NearScanTopic", "str", "scan_near", "the LaserScan of each beam's near limit (empty: none)"),
        Param("OdomTopic", "str", "odom", "the Odometry topic"),
        Param("LocalMapTopic", "str", "local_map", "the OccupancyGrid of the local map, in OdomFrame (empty: none, "
              "and the map is not subscribed to: ~128 kB at laserrgbd's LocalMapRate, 5 Hz)"),
        Param("CmdVelTopic", "str", "cmd_vel", "the Twist topic forwarded to the base (empty: none)"),
        Param("TfTopic", "str", "/tf", "the transforms topic"),
        Param("TfStaticTopic", "str", "/tf_static", "the static transforms topic"),
        Param("OdomFrame", "str", "odom", "the odometry's frame id"),
        Param("BaseFrame", "str", "base_link", "the base's frame id (the base's InnerModel node, REP-103 axes)"),
        Param("ScanFrame", "str", "", "the scan's frame id (default: BaseFrame when the scan is in the base's "
              "node, else the scan's node id)"),
        Param("BaseNode", "str", "robot", "the base's InnerModel node until its state names one (its header's "
              "nodeId): a scan in it is in BaseFrame"),
        Param("InnerModelPath", "path", "", "the robot's InnerModel: the scan's /tf_static when its node is not "
              "the base's"),
        Param("Reliability", "str", "reliable", "the publishers' QoS reliability (ROS's default: reliable)",
              choices=("reliable", "best_effort")),
        Param("Depth", "int", 10, "the publishers' QoS history depth (KEEP_LAST; ROS's default 10)", min=1,
              max=10000),
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """Topic and frame names non-empty where needed; the InnerModel loads if given."""
        for key in ("ScanTopic", "OdomTopic", "TfTopic", "TfStaticTopic", "OdomFrame", "BaseFrame", "NodeName"):
            if not cfg[key] or any(c.isspace() for c in cfg[key]):
                raise cfg.error(key, "expected a ROS name (no spaces)")
        if any(c.isspace() for c in cfg["LocalMapTopic"]):
            raise cfg.error("LocalMapTopic", "expected a ROS name (no spaces) or nothing")
        if cfg["RosNamespace"] and not cfg["RosNamespace"].startswith("/"):
            raise cfg.error("RosNamespace", "expected an absolute namespace, e.g. /robot1")
        if cfg["InnerModelPath"]:
            try:
                InnerModel.load(cfg["InnerModelPath"])
            except InnerModelError as exc:
                raise cfg.error("InnerModelPath", str(exc)) from None

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """The ROS node, its publishers and subscription (tokens and keys); the robot's streams."""
        cfg = self.cfg
        foreign = self.rt.capability(ForeignKeys)
        if foreign is None:
            raise RuntimeError("ros2-bridge needs a Zenoh session (rmw_zenoh's keys): it cannot run in process")
        self.foreign = foreign
        robot = foreign.namespace
        self.ns = cfg["RosNamespace"] or (f"/{robot}" if robot else "/")
        self.domain, self.zid = cfg["DomainId"], foreign.session_id()
        self.qos = rmw.QoS(reliability=cfg["Reliability"], depth=cfg["Depth"])
        self.entities = 0
        foreign.token(rmw.node_token(domain=self.domain, zid=self.zid, node_id=0, namespace=self.ns,
                                             node=cfg["NodeName"]))
        #: name -> (its publisher, its GID, its sequence number (a one-item list), its ROS type)
        self.pubs: dict[str, tuple[object, bytes, list[int], str]] = {}
        self.im = InnerModel.load(cfg["InnerModelPath"]) if cfg["InnerModelPath"] else None
        self._publisher("scan", cfg["ScanTopic"], cv.LASER_SCAN)
        if cfg["NearScanTopic"]:
            self._publisher("near", cfg["NearScanTopic"], cv.LASER_SCAN)
        self._publisher("odom", cfg["OdomTopic"], cv.ODOMETRY)
        if cfg["LocalMapTopic"]:
            self._publisher("local_map", cfg["LocalMapTopic"], cv.OCCUPANCY_GRID)
        self._publisher("tf", cfg["TfTopic"], cv.TF_MESSAGE, qos=rmw.QoS(depth=100))
        self.base = self.rt.proxy(DifferentialRobotPrx, cfg["DifferentialRobotProxy"])
        self.laser = self.rt.proxy(LaserPrx, cfg["LaserProxy"])
        self.laser_conf: m.LaserConfData | None = None
        self.static: list[object] = []
        self.static_frames: tuple[str, str] | None = None
        self.static_at = 0.0
        self.base_node = cfg["BaseNode"]
        if cfg["CmdVelTopic"]:
            token, key = self._endpoint("MS", cfg["CmdVelTopic"], cv.TWIST, self.qos)
            foreign.subscribe(key, self._on_twist, max_bytes=MAX_TWIST_BYTES, counter="ros/cmd_vel")
            foreign.token(token)
        self.rt.subscribe(cfg["LaserProxy"], LASER, "pushLaserData", self._on_scan)
        self.rt.subscribe(cfg["DifferentialRobotProxy"], GENERIC_BASE, "pushBaseState", self._on_base_state)
        if cfg["LocalMapTopic"]:  # ~128 kB a map: only wanted where it is published
            self.rt.subscribe(cfg["LocalMapProxy"] or cfg["LaserProxy"], LOCAL_MAP, "pushLocalMap", self._on_local_map,
                              max_bytes=MAX_MAP_BYTES)
        self.log.info("ROS 2 node %s in namespace %s (domain %d, rmw_zenoh, session %s): %s", cfg["NodeName"],
                      self.ns, self.domain, self.zid, ", ".join(sorted(p for p in self.pubs)))

    def _endpoint(self, kind: str, topic: str, ros_type: str, qos: rmw.QoS) -> tuple[str, str]:
        """(liveliness token, data key) of a new publisher (MP) or subscription (MS) of this node."""
        self.entities += 1
        topic, type_hash = rmw.qualified(topic, self.ns), cv.type_hash(ros_type)
        token = rmw.endpoint_token(kind=kind, domain=self.domain, zid=self.zid, node_id=0, entity_id=self.entities,
                                   namespace=self.ns, node=self.cfg["NodeName"], topic=topic, ros_type=ros_type,
                                   type_hash=type_hash, qos=qos)
        return token, rmw.topic_key(domain=self.domain, topic=topic, ros_type=ros_type, type_hash=type_hash)

    def _publisher(self, name: str, topic: str, ros_type: str, *, qos: rmw.QoS | None = None) -> None:
        token, key = self._endpoint("MP", topic, ros_type, qos or self.qos)
        self.foreign.token(token)
        self.pubs[name] = (self.foreign.publisher(key, encoding="application/cdr"), rmw.gid(token), [0], ros_type)

    def _put(self, name: str, msg: object) -> None:
        pub, gid, seq, ros_type = self.pubs[name]
        seq[0] += 1
        pub.put(cv.cdr(msg, ros_type), attachment=rmw.attachment(seq=seq[0], source_ns=time.time_ns(),
                                                                 publisher_gid=gid))
        self.rt.stats.count(f"published/ros/{name}")

    # ------------------------------------------------------------------ inputs
    def _on_scan(self, scan: m.TLaserData, _arrival: Arrival) -> None:
        conf = self.laser_conf
        if conf is None:
            self.rt.drop("scan/no-laser-conf", f"{self.cfg['LaserProxy']}'s getLaserConfData not answered yet")
            return
        frame = self.cfg["ScanFrame"] or (self.cfg["BaseFrame"] if scan.header.nodeId in ("", self.base_node)
                                          else scan.header.nodeId)
        try:
            ros, near = cv.laser_scans(scan, frame_id=frame, range_min_mm=conf.minRange, range_max_mm=conf.maxRange)
        except ValueError as exc:
            self.rt.drop("scan/not-a-laserscan", exc)
            return
        self._put("scan", ros)
        if "near" in self.pubs:
            self._put("near", near)
        self.static_frames = (scan.header.nodeId, frame) if frame != self.cfg["BaseFrame"] else None

    def _on_base_state(self, state: m.TBaseState, _arrival: Arrival) -> None:
        self.base_node = state.header.nodeId or self.base_node
        odom, tf = cv.odometry(state, odom_frame=self.cfg["OdomFrame"], base_frame=self.cfg["BaseFrame"])
        self._put("odom", odom)
        self._put("tf", cv.tf_message([tf]))

    def _on_local_map(self, local_map: m.TLocalMap, _arrival: Arrival) -> None:
        # (validated by the decoder: width * height columns, a finite origin, resolution > 0)
        self._put("local_map", cv.occupancy_grid(local_map, frame_id=self.cfg["OdomFrame"]))

    def _on_twist(self, payload: bytes, attachment: bytes | None, key: str) -> None:
        try:
            adv, rot = cv.twist_command(cv.from_cdr(payload, cv.TWIST))
        except Exception as exc:  # rosbags raises several kinds on malformed CDR
            self.rt.drop("ros/cmd_vel/malformed", f"{type(exc).__name__}: {exc}")
            return
        try:
            self.base.setSpeedBase(adv, rot)  # once per message: never re-sent
            self.rt.stats.count("forwarded/cmd_vel")
        except (ProxyUnavailable, RemoteError) as exc:
            self.rt.drop("ros/cmd_vel/refused", exc)

    # ------------------------------------------------------------------ compute
    def compute(self) -> None:
        """Ask the laser's geometry until known; /tf_static for a scan frame that is not the base's."""
        if self.laser_conf is None:
            try:
                self.laser_conf = self.laser.getLaserConfData()
                self.log.info("%s: %d beams, %.0f-%.0f mm", self.cfg["LaserProxy"], self.laser_conf.maxMeasures,
                              self.laser_conf.minRange, self.laser_conf.maxRange)
            except (ProxyUnavailable, RemoteError):
                return
        if self.static_frames is not None and time.monotonic() - self.static_at >= TF_STATIC_EVERY_S:
            self._send_static()

    def _send_static(self) -> None:
        node, frame = self.static_frames
        if self.im is None or not self.base_node:
            self.rt.drop("tf_static/no-innermodel", f"the scan is in {node}, not the base's node: set InnerModelPath")
            self.static_at = time.monotonic()
            return
        if "tf_static" not in self.pubs:
            self._publisher("tf_static", self.cfg["TfStaticTopic"], cv.TF_MESSAGE,
                            qos=rmw.QoS(durability="transient_local", depth=1))
        try:
            matrix = self.im.transformation_matrix(self.base_node, node)
        except Exception as exc:  # an unknown node
            self.rt.drop("tf_static/node", exc)
            self.static_at = time.monotonic()
            return
        self._put("tf_static", cv.tf_message([cv.static_transform(matrix, ns=time.time_ns(),
                                                                  parent=self.cfg["BaseFrame"], child=frame)]))
        self.static_at = time.monotonic()


WORKER = Ros2Bridge


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(Ros2Bridge, argv)


if __name__ == "__main__":
    sys.exit(main())
