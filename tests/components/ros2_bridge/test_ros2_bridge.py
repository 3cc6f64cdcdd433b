"""ros2-bridge: rmw_zenoh's wire format and REP-103/117 conversions (pure), then the bridge beside a simulated
robot (simulator, laser-sim, real processes on a real router) as ROS 2 sees it: through ROBOTIS's
zenoh-ros2-sdk (an rmw_zenoh implementation this project did not write: discovery, decoding, /cmd_vel moving
the base), and decoded with rosbags' ROS 2 Jazzy types."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest

from helpers import LOADED_S, REPO, client_session, free_port, start_on_loopback, stop_processes, wait_for
from rclaser.components.ros2_bridge import convert as cv
from rclaser.components.ros2_bridge import rmw
from rclaser.components.runtime import CommonBehaviorPrx, DifferentialRobotPrx, LaserPrx
from rclaser.interfaces import messages as m
from rclaser.interfaces.messages import BeamState, localmap
from rclaser.tools.bus import remote

#: what a real ROS 2 Jazzy reports (the issue's values)
JAZZY_HASHES = {
    "sensor_msgs/msg/LaserScan": "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828",
    "nav_msgs/msg/Odometry": "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    "geometry_msgs/msg/Twist": "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    # (as `ros2 topic info -v` reports it for RViz's map subscription, and other rmw_zenoh implementations pin it)
    "nav_msgs/msg/OccupancyGrid": "RIHS01_8d348150c12913a31ee0ec170fbf25089e4745d17035792a1ba94d6f0bc0cfc7",
}


def test_type_hashes_are_jazzys():
    for ros_type, h in JAZZY_HASHES.items():
        assert cv.type_hash(ros_type) == h


def test_keys_tokens_qos_and_attachments_are_rmw_zenohs():
    h = JAZZY_HASHES["sensor_msgs/msg/LaserScan"]
    assert rmw.topic_key(domain=0, topic="/scan", ros_type=cv.LASER_SCAN, type_hash=h) == \
        f"0/scan/sensor_msgs::msg::dds_::LaserScan_/{h}"
    assert rmw.topic_key(domain=3, topic=rmw.qualified("scan", "/robot1"), ros_type=cv.LASER_SCAN, type_hash=h) == \
        f"3/robot1/scan/sensor_msgs::msg::dds_::LaserScan_/{h}"
    zid = "95d9f45ae8d6d88dff42aa84ff648d63"
    assert rmw.node_token(domain=0, zid=zid, node_id=0, namespace="/", node="n") == f"@ros2_lv/0/{zid}/0/0/NN/%/%/n"
    assert rmw.endpoint_token(kind="MP", domain=0, zid=zid, node_id=2, entity_id=2, namespace="/robot1", node="t",
                              topic="/robot1/scan", ros_type=cv.LASER_SCAN, type_hash=h,
                              qos=rmw.QoS(reliability="best_effort", depth=5)) == \
        f"@ros2_lv/0/{zid}/2/2/MP/%/%robot1/t/%robot1%scan/sensor_msgs::msg::dds_::LaserScan_/{h}/2::,5:,:,:,,"
    assert rmw.QoS().chunk() == "::,10:,:,:,," and rmw.QoS(durability="transient_local", depth=1).chunk() == \
        ":1:,1:,:,:,,"
    gid = rmw.gid("token")
    att = rmw.attachment(seq=7, source_ns=1_797_474_055_869_617_920, publisher_gid=gid)
    assert len(att) == 33 and att[16] == 16 and rmw.parse_attachment(att) == (7, 1_797_474_055_869_617_920, gid)
    with pytest.raises(ValueError):
        rmw.parse_attachment(att[:32])


def scan_of(states, dists, *, near=300.0) -> m.TLaserData:
    n = len(states)
    angle = (-math.pi + (np.arange(n) + 0.5) * 2 * math.pi / n).astype(np.float32)
    return m.TLaserData(header=m.THeader(stampNs=1_700_000_000_123_456_789, nodeId="robot"), angle=angle,
                        dist=np.asarray(dists, np.float32), state=np.asarray(states, np.uint8),
                        near=np.full(n, near, np.float32))


def test_a_scan_in_rep103_order_and_rep117_states():
    H, F, U, R = BeamState.HIT, BeamState.FREE, BeamState.UNKNOWN, BeamState.REMEMBERED
    scan = scan_of([H, F, F, U, R, H], [1500, 4000, 2500, 4000, 800, 50])
    ros, near = cv.laser_scans(scan, frame_id="base_link", range_min_mm=100, range_max_mm=4000)
    # RoboComp's clockwise angles, beam 0 first, become ROS's counter-clockwise ones, beam 0 last
    assert ros.angle_min == pytest.approx(-float(scan.angle[-1])) and ros.angle_increment == pytest.approx(math.pi / 3)
    assert ros.angle_max == pytest.approx(-float(scan.angle[0]), abs=1e-6)
    got = list(ros.ranges[::-1])                          # back in RoboComp's beam order
    assert got[0] == 1.5 and got[1] == math.inf and math.isnan(got[2]) and math.isnan(got[3])  # hit, free to max,
    assert got[4] == pytest.approx(0.8) and got[5] == -math.inf  # free short of it, unknown; remembered; too near
    assert ros.range_min == pytest.approx(0.1) and ros.range_max == pytest.approx(4.0)
    assert ros.header.stamp.sec == 1_700_000_000 and ros.header.stamp.nanosec == 123_456_789
    assert np.isnan(near.ranges[::-1][3]) and near.ranges[0] == pytest.approx(0.3)
    uneven = scan_of([H, H, H], [1, 2, 3])
    uneven.angle[1] += 0.1
    with pytest.raises(ValueError, match="evenly spaced"):
        cv.laser_scans(uneven, frame_id="x", range_min_mm=0, range_max_mm=1)


def test_odometry_twist_and_static_transforms_in_rep103():
    st = m.TBaseState(header=m.THeader(stampNs=5_000_000_001), x=1000.0, z=2000.0, alpha=0.5, advVz=300.0, rotV=0.2)
    odom, tf = cv.odometry(st, odom_frame="odom", base_frame="base_link")
    assert (odom.pose.pose.position.x, odom.pose.pose.position.y) == (2.0, -1.0)
    q = odom.pose.pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(-0.5)          # clockwise alpha -> counter-clockwise yaw
    assert odom.twist.twist.linear.x == 0.3 and odom.twist.twist.angular.z == -0.2
    assert tf.child_frame_id == "base_link" and tf.header.frame_id == "odom" and tf.header.stamp.nanosec == 1
    twist = cv.typestore().types[cv.TWIST](linear=_vec(0.25, 0, 0), angular=_vec(0, 0, 0.5))
    assert cv.twist_command(twist) == (250.0, -0.5)
    with pytest.raises(ValueError):
        cv.twist_command(cv.typestore().types[cv.TWIST](linear=_vec(math.nan, 0, 0), angular=_vec(0, 0, 0)))
    # a laser 300 mm up and 200 mm ahead of the base, turned 90 deg clockwise (towards +X, right)
    c, s = 0.0, 1.0
    matrix = np.array([[c, 0, s, 0], [0, 1, 0, 300], [-s, 0, c, 200], [0, 0, 0, 1.0]])
    t = cv.static_transform(matrix, ns=0, parent="base_link", child="laser")
    assert (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z) == \
        pytest.approx((0.2, 0.0, 0.3))
    r = t.transform.rotation
    assert 2 * math.atan2(r.z, r.w) == pytest.approx(-math.pi / 2)  # right of forward: yaw -90 deg


def local_map_of(cells: dict[tuple[float, float], int], *, width: int = 5, height: int = 7, res: float = 100.0,
                 origin: tuple[float, float] = (-250.0, -300.0), stamp_ns: int = 1_700_000_001_250_000_000
                 ) -> m.TLocalMap:
    """A TLocalMap (width cells along X, height along Z, mm) all free but the cells holding the points
    (x, z) mm of ``cells``, which get the state given."""
    lm = m.TLocalMap(header=m.THeader(stampNs=stamp_ns, nodeId="robot"), originX=origin[0], originZ=origin[1],
                     resolution=res, width=width, height=height, state=np.zeros(width * height, np.uint8),
                     top=np.zeros(width * height, np.uint16), freeFor=np.zeros(width * height, np.uint16))
    for (x, z), value in cells.items():
        jz, ix, inside = lm.cell_of(np.array([x]), np.array([z]))
        assert inside[0]
        lm.state[jz[0] * width + ix[0]] = value
    lm.validate()
    return lm


def ros_cell(grid, x_m: float, y_m: float) -> int:
    """The OccupancyGrid's value at the ROS point (x, y) m, by its info (origin unrotated, row-major, rows along y)."""
    info = grid.info
    c = math.floor((x_m - info.origin.position.x) / info.resolution)
    r = math.floor((y_m - info.origin.position.y) / info.resolution)
    assert 0 <= c < info.width and 0 <= r < info.height, (x_m, y_m)
    return int(grid.data[r * info.width + c])


def test_the_local_map_as_an_occupancy_grid_in_rep103_where_its_cells_are():
    occupied, hole, unknown = (170.0, 260.0), (-130.0, 60.0), (60.0, -240.0)   # (x right, z forward) mm
    lm = local_map_of({occupied: localmap.OCCUPIED, hole: localmap.HOLE, unknown: localmap.UNKNOWN})
    grid = cv.from_cdr(cv.cdr(cv.occupancy_grid(lm, frame_id="odom"), cv.OCCUPANCY_GRID), cv.OCCUPANCY_GRID)
    assert grid.header.frame_id == "odom"
    assert (grid.header.stamp.sec, grid.header.stamp.nanosec) == (1_700_000_001, 250_000_000)
    assert (grid.info.map_load_time.sec, grid.info.map_load_time.nanosec) == (1_700_000_001, 250_000_000)
    # cells along ROS x are the map's along Z (height), rows along ROS y its cells along X (width)
    assert (grid.info.width, grid.info.height) == (7, 5) and len(grid.data) == 35 and grid.data.dtype == np.int8
    assert grid.info.resolution == pytest.approx(0.1)
    o = grid.info.origin
    assert (o.position.x, o.position.y, o.position.z) == pytest.approx((-0.3, -0.25, 0.0))   # (Z, -(X + w res))
    assert (o.orientation.x, o.orientation.y, o.orientation.z, o.orientation.w) == (0.0, 0.0, 0.0, 1.0)
    # each point lands where the odometry puts it: (x, z) mm -> (z, -x) m, as nav_msgs/Odometry's pose
    for (x, z), want in ((occupied, 100), (hole, 100), (unknown, -1), ((-40.0, -40.0), 0)):
        odom, _ = cv.odometry(m.TBaseState(x=x, z=z), odom_frame="odom", base_frame="base_link")
        p = odom.pose.pose.position
        assert (p.x, p.y) == pytest.approx((z / 1000, -x / 1000))
        assert ros_cell(grid, p.x, p.y) == want, (x, z)
    assert sorted(grid.data.tolist()) == [-1] + [0] * 32 + [100, 100]
    # every cell: the map's cell (jz, ix) centre, in ROS, reads the map's state
    values = {localmap.FREE: 0, localmap.OCCUPIED: 100, localmap.HOLE: 100, localmap.UNKNOWN: -1}
    for jz in range(lm.height):
        for ix in range(lm.width):
            x, z = lm.originX + (ix + 0.5) * lm.resolution, lm.originZ + (jz + 0.5) * lm.resolution
            assert ros_cell(grid, z / 1000, -x / 1000) == values[int(lm.grid()[jz, ix])]
    empty = cv.occupancy_grid(m.TLocalMap(), frame_id="odom")
    assert (empty.info.width, empty.info.height, len(empty.data)) == (0, 0, 0)


def _vec(x, y, z):
    return cv.typestore().types["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


# ----------------------------------------------------------------------------- the bridge on the bus

SDK_CLIENT = r"""
import json, os, sys, time
port, msgs = int(sys.argv[1]), sys.argv[2]
sys.path.insert(0, os.path.dirname(msgs))
from zenoh_ros2_sdk import ROS2Publisher, ROS2Subscriber, ZenohSession, get_registry
from zenoh_ros2_sdk.discovery import get_topic_names_and_types
get_registry(msgs)
out = {"topics": {}, "scans": [], "odom": []}
deadline = time.monotonic() + 20
while time.monotonic() < deadline:
    out["topics"] = dict(get_topic_names_and_types(router_port=port))
    if {"/sim/scan", "/sim/odom", "/sim/cmd_vel", "/tf"} <= set(out["topics"]):
        break
    time.sleep(0.3)
scan_sub = ROS2Subscriber(topic="/sim/scan", msg_type="sensor_msgs/msg/LaserScan", router_port=port,
                          callback=lambda s: out["scans"].append({"frame": s.header.frame_id, "n": len(s.ranges),
                              "angle_min": s.angle_min, "inc": s.angle_increment, "range_max": s.range_max,
                              "sec": s.header.stamp.sec, "finite": int(sum(r == r and abs(r) != float("inf")
                                                                            for r in s.ranges))}))
odom_sub = ROS2Subscriber(topic="/sim/odom", msg_type="nav_msgs/msg/Odometry", router_port=port,
                          callback=lambda o: out["odom"].append({"frame": o.header.frame_id,
                              "child": o.child_frame_id, "x": o.pose.pose.position.x, "vx": o.twist.twist.linear.x}))
pub = ROS2Publisher(topic="/sim/cmd_vel", msg_type="geometry_msgs/msg/Twist", router_port=port)
V = ZenohSession.get_instance().store.types["geometry_msgs/msg/Vector3"]
for _ in range(30):   # nav2's controller at 10 Hz: 0.25 m/s ahead
    pub.publish(linear=V(x=0.25, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=0.0))
    time.sleep(0.1)
print(json.dumps(out), flush=True)
os._exit(0)  # the SDK's session threads would keep the process alive
"""


def write_msgs(folder) -> None:
    """The .msg texts of the types the SDK needs, from rosbags' Jazzy store (its registry reads a folder)."""
    from rosbags.typesys.base import Nodetype

    ts = cv.typestore()
    seen: set[str] = set()

    def walk(t: str) -> None:
        if t in seen:
            return
        seen.add(t)
        for _, (kind, rest) in ts.fielddefs[t][1]:
            stack = [(kind, rest)]
            while stack:
                k, r = stack.pop()
                if k == Nodetype.NAME:
                    walk(r)
                elif k in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                    stack.append(r[0])

    for root in (cv.LASER_SCAN, cv.ODOMETRY, cv.TWIST, cv.TF_MESSAGE):
        walk(root)
    for t in seen:
        text, _ = ts.generate_msgdef(t, ros_version=2)
        pkg, _, name = t.split("/")
        (folder / pkg / "msg").mkdir(parents=True, exist_ok=True)
        (folder / pkg / "msg" / f"{name}.msg").write_text(text.split("=" * 80 + "\n")[0])


@pytest.fixture()
def bridge(tmp_path):
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    xml = REPO / "deploy" / "innermodel" / "robot3cams.xml"
    world = f"World = arena5x5\nInnerModelPath = {xml}\n"
    procs = [start_on_loopback(tmp_path, "simulator", "rclaser.components.simulator.worker",
                               world + "EmergencyStopFile = estop.json\nZenoh.Mode = router\n", endpoint=ep,
                               listen=True)]
    time.sleep(0.3)
    procs.append(start_on_loopback(tmp_path, "laser", "rclaser.components.laser_sim", world + "LaserID = laser\n",
                                   endpoint=ep))
    # (the robot's namespace, /sim in ROS, given directly: these components have no Zenoh namespace)
    procs.append(start_on_loopback(tmp_path, "ros2-bridge", "rclaser.components.ros2_bridge",
                                   f"LaserProxy = laser\nLocalMapProxy = laserrgbd\nInnerModelPath = {xml}\n"
                                   "RosNamespace = /sim\n", endpoint=ep))
    session = client_session(port)
    yield port, session, tmp_path
    session.close()
    stop_processes(procs, timeout=5)


@pytest.mark.slow
def test_ros2_sees_the_robot_through_an_rmw_zenoh_implementation_and_drives_it(bridge):
    port, session, folder = bridge
    log = folder / "ros2-bridge.log"
    assert wait_for(lambda: "ROS 2 node rclaser_bridge" in log.read_text(), timeout=LOADED_S), log.read_text()
    write_msgs(folder / "msgs")
    out = subprocess.run([sys.executable, "-c", SDK_CLIENT, str(port), str(folder / "msgs")], capture_output=True,
                         text=True, timeout=90, env={"ZENOH_ROS2_SDK_CACHE": str(folder / "sdk-cache"),
                                                     "PATH": "/usr/bin:/bin", "HOME": str(folder)})
    assert out.returncode == 0, out.stderr[-3000:] + log.read_text()[-2000:]
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    topics = doc["topics"]
    assert topics["/sim/scan"] == ["sensor_msgs/msg/LaserScan"] and topics["/sim/odom"] == ["nav_msgs/msg/Odometry"]
    assert topics["/sim/cmd_vel"] == ["geometry_msgs/msg/Twist"] and topics["/tf"] == ["tf2_msgs/msg/TFMessage"]
    assert topics["/sim/scan_near"] == ["sensor_msgs/msg/LaserScan"]
    assert topics["/sim/local_map"] == ["nav_msgs/msg/OccupancyGrid"]
    assert doc["scans"] and doc["odom"], doc
    conf = remote(session, LaserPrx, "laser").getLaserConfData()
    s = doc["scans"][-1]
    assert s["frame"] == "laser" and s["n"] == conf.maxMeasures and s["finite"] > 10
    assert s["range_max"] == pytest.approx(conf.maxRange / 1000) and abs(s["sec"] - time.time()) < 30
    o = doc["odom"][-1]
    assert o["frame"] == "odom" and o["child"] == "base_link"
    assert max(od["vx"] for od in doc["odom"]) > 0.2                     # /cmd_vel drove the base ...
    base = remote(session, DifferentialRobotPrx, "simulator").getBaseState()
    assert base.z > 100                                                  # ... forward (RoboComp's +Z)
    state = remote(session, CommonBehaviorPrx, "ros2-bridge").getState().counters()
    assert state["forwarded/cmd_vel"][0] == 30 and "tf_static" in str(state)   # once per message, never re-sent
    time.sleep(1.0)
    assert remote(session, DifferentialRobotPrx, "simulator").getBaseState().advVz == 0.0   # the watchdog stopped it


@pytest.mark.slow
def test_samples_decode_with_rosbags_jazzy_types_with_the_capture_stamp(bridge):
    port, session, folder = bridge
    got: dict[str, list] = {"scan": [], "odom": []}
    h_scan, h_odom = JAZZY_HASHES[cv.LASER_SCAN], JAZZY_HASHES[cv.ODOMETRY]
    subs = [session.declare_subscriber(f"0/sim/scan/sensor_msgs::msg::dds_::LaserScan_/{h_scan}",
                                       lambda s: got["scan"].append((s.payload.to_bytes(), s.attachment.to_bytes()))),
            session.declare_subscriber(f"0/sim/odom/nav_msgs::msg::dds_::Odometry_/{h_odom}",
                                       lambda s: got["odom"].append((s.payload.to_bytes(), s.attachment.to_bytes())))]
    laser_stamps: list[int] = []
    from rclaser.interfaces import codec, keys

    subs.append(session.declare_subscriber(keys.member_key("laser", "Laser", "pushLaserData"), lambda s: laser_stamps
                                           .append(codec.decode(s.payload.to_bytes(), s.attachment.to_bytes(),
                                                                m.TLaserData).header.stampNs)))
    assert wait_for(lambda: len(got["scan"]) >= 5 and len(got["odom"]) >= 5, timeout=LOADED_S), \
        (folder / "ros2-bridge.log").read_text()[-2000:]
    payload, att = got["scan"][-1]
    scan = cv.from_cdr(payload, cv.LASER_SCAN)
    stamp_ns = scan.header.stamp.sec * 1_000_000_000 + scan.header.stamp.nanosec
    assert stamp_ns in laser_stamps                      # the capture stamp, not the time of sending
    seqs = [rmw.parse_attachment(a)[0] for _, a in got["scan"]]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs) and len(att) == 33
    assert payload[:4] == b"\x00\x01\x00\x00"
    ref = remote(session, LaserPrx, "laser").getLaserData()
    assert len(scan.ranges) == len(ref.dist) and scan.angle_min == pytest.approx(-float(ref.angle[-1]), abs=1e-6)
    odom = cv.from_cdr(got["odom"][-1][0], cv.ODOMETRY)
    assert odom.header.frame_id == "odom" and odom.child_frame_id == "base_link"
    for sub in subs:
        sub.undeclare()


@pytest.mark.slow
def test_laserrgbds_local_map_arrives_as_an_occupancy_grid(bridge):
    """A TLocalMap on laserrgbd's pushLocalMap (the test plays laserrgbd: a 160 x 160 map, ~128 kB, the default's
    size) reaches ROS as an OccupancyGrid on /sim/local_map in odom, decoded with rosbags' Jazzy types."""
    from rclaser.interfaces import codec, keys

    port, session, folder = bridge
    log = folder / "ros2-bridge.log"
    assert wait_for(lambda: "ROS 2 node rclaser_bridge" in log.read_text(), timeout=LOADED_S), log.read_text()
    got: list[tuple[bytes, bytes]] = []
    key = f"0/sim/local_map/nav_msgs::msg::dds_::OccupancyGrid_/{JAZZY_HASHES[cv.OCCUPANCY_GRID]}"
    sub = session.declare_subscriber(key, lambda s: got.append((s.payload.to_bytes(), s.attachment.to_bytes())))
    occupied = (1234.0, 2345.0)                                            # (x right, z forward) mm
    lm = local_map_of({occupied: localmap.OCCUPIED, (-920.0, 130.0): localmap.HOLE, (-30.0, -2970.0): localmap.UNKNOWN},
                      width=160, height=160, res=50.0, origin=(-4000.0, -4000.0), stamp_ns=time.time_ns())
    payload, att = codec.encode(lm, sender="laserrgbd")
    assert 100_000 < len(payload) < 140_000
    pub = session.declare_publisher(keys.member_key("laserrgbd", "LocalMap", "pushLocalMap"))
    # (the bridge subscribes once started: publish until a map comes back)
    assert wait_for(lambda: pub.put(payload, attachment=att) or got, timeout=LOADED_S, step=0.2), \
        log.read_text()[-2000:]
    data, attachment = got[-1]
    assert len(attachment) == 33 and data[:4] == b"\x00\x01\x00\x00"
    grid = cv.from_cdr(data, cv.OCCUPANCY_GRID)
    assert grid.header.frame_id == "odom"
    assert grid.header.stamp.sec * 1_000_000_000 + grid.header.stamp.nanosec == lm.header.stampNs
    assert (grid.info.width, grid.info.height, len(grid.data)) == (160, 160, 160 * 160)
    assert ros_cell(grid, occupied[1] / 1000, -occupied[0] / 1000) == 100
    assert ros_cell(grid, 0.13, 0.92) == 100 and ros_cell(grid, -2.97, 0.03) == -1
    assert sorted(set(grid.data.tolist())) == [-1, 0, 100] and int((grid.data == 100).sum()) == 2
    pub.undeclare()
    sub.undeclare()
