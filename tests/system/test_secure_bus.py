"""The secure profile (rc-deploy certs; TLS, logins, access control at the routers) on two supervised hosts
on loopback, real processes: strangers cannot connect, so cannot move the base or inject data; a sensor
host cannot command the base or reconfigure a component, not even with shared memory; the operator can;
data still crosses the two routers' link."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest
import zenoh

from helpers import LOADED_S, REPO, free_port, shared, wait_for
from rclaser.components.runtime import CommonBehaviorPrx, DifferentialRobotPrx, ProxyUnavailable
from rclaser.components.runtime.session import build_config, client_config
from rclaser.interfaces import codec
from rclaser.interfaces import messages as m
from rclaser.tools.bus import remote
from rclaser.tools.deploy.secure import login_settings


def open_as(endpoint: str, folder, user: str | None, *, password: str | None = None, shm: bool = False):
    zc = client_config(mode="client", connect=[endpoint], scouting=False, namespace="sec", shared_memory=shm)
    if user is not None:
        settings = login_settings(folder, "operator")
        settings["transport/auth/usrpwd/user"] = user
        settings["transport/auth/usrpwd/password"] = password or login_settings(folder, user)[
            "transport/auth/usrpwd/password"]
        zc = build_config(settings, base=zc)
    else:
        zc = build_config({"transport/link/tls/root_ca_certificate": str(folder / "ca.pem")}, base=zc)
    return zenoh.open(zc)


@pytest.fixture()
def robot(tmp_path):
    p1, p2 = free_port(), free_port()
    log = shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl")
    (tmp_path / "laser.conf").write_text(f"Name = laser\nLogPath = {log}\nPeriod = 100\n")
    (tmp_path / "sim.conf").write_text("Name = base\nPeriod = 50\n")
    (tmp_path / "nav.conf").write_text("LaserProxy = laser\nDifferentialRobotProxy = base\n")
    f = tmp_path / "d.yaml"
    f.write_text(f"robot: sec\nsecure: secure\nhosts:\n  laptop1: {{router: tls/127.0.0.1:{p1}}}\n"
                 f"  laptop2: {{router: tls/127.0.0.1:{p2}, links: [laptop1]}}\nstatus_every_s: 0\n"
                 f"settings:\n  World: arena5x5\n  InnerModelPath: {REPO}/deploy/innermodel/sim_robot.xml\n"
                 "components:\n  - {command: laser-replay, conf: laser.conf, host: laptop1}\n"
                 "  - {command: simulator, conf: sim.conf, host: laptop2}\n"
                 "  - {command: navigator, conf: nav.conf, host: laptop2, requires: [laser, base]}\n"
                 "  - {command: ros2-bridge, conf: ros.conf, host: laptop2, requires: [laser, base]}\n")
    (tmp_path / "ros.conf").write_text("LaserProxy = laser\nDifferentialRobotProxy = base\n")
    cli = [sys.executable, "-m", "rclaser.tools.deploy.cli"]
    made = subprocess.run([*cli, "certs", str(f)], capture_output=True, text=True, timeout=30)
    assert made.returncode == 0, made.stderr
    again = subprocess.run([*cli, "certs", str(f)], capture_output=True, text=True, timeout=30)
    assert again.returncode == 2 and "--force" in again.stderr     # never overwritten by accident
    ups = [subprocess.Popen([*cli, "up", str(f), "--host", h, "--log-dir", str(tmp_path / h)],
                            stdout=open(tmp_path / f"{h}.out", "wb"), stderr=subprocess.STDOUT)
           for h in ("laptop1", "laptop2")]
    yield tmp_path / "secure", f"tls/127.0.0.1:{p2}", p2
    for up in ups:
        up.send_signal(signal.SIGTERM)
    for up in ups:
        up.wait(30)


@pytest.mark.slow
def test_strangers_cannot_connect_a_sensor_host_cannot_command_and_the_operator_can(robot):
    folder, endpoint, port = robot
    op = wait_for(lambda: _try(endpoint, folder, "operator"), timeout=LOADED_S, step=0.3)
    assert op is not None, "the routers did not come up"
    with op:
        base = remote(op, DifferentialRobotPrx, "base", sender="rc-teleop")
        nav = remote(op, CommonBehaviorPrx, "navigator")
        # data crosses the routers' link: laptop1's laser reaches laptop2's navigator
        assert wait_for(lambda: _rate(nav, "received/laser/Laser/pushLaserData") > 0, timeout=LOADED_S, step=0.5)

        # strangers: no login, a wrong password, plain TCP -- refused at the link
        for user, pw in ((None, None), ("laptop1", "guessed"), ("nobody", "x")):
            with pytest.raises(zenoh.ZError):
                open_as(endpoint, folder, user, password=pw)
        with pytest.raises(zenoh.ZError):
            zenoh.open(client_config(mode="client", connect=[f"tcp/127.0.0.1:{port}"], scouting=False))
        # a stranger peer on this machine, multicast scouting and shared memory on, finds no one to talk to:
        # its emergency stop (which every base obeys) reaches no base
        with zenoh.open(client_config(scouting=True, namespace="sec", shared_memory=True)) as peer:
            payload, att = codec.encode(m.TEmergencyStop(engaged=True, reason="stranger"))
            for _ in range(5):
                peer.put("rc/estop/EmergencyStop/pushEmergencyStop", payload, attachment=att)
                time.sleep(0.1)
            assert not list(peer.liveliness().get("rc/alive/**", timeout=1.0))

        # laptop1 (a sensor host, no commander on it): reads yes; commands and reconfiguration never reach
        # the base, not even a request large enough for shared memory
        with open_as(endpoint, folder, "laptop1", shm=True) as sensor:
            as_sensor = remote(sensor, DifferentialRobotPrx, "base", timeout_s=1.0, sender="rc-teleop")
            assert as_sensor.getBaseState() is not None
            t0 = time.monotonic()
            with pytest.raises(ProxyUnavailable):
                as_sensor.setSpeedBase(300.0, 0.0)
            assert time.monotonic() - t0 < 0.9               # refused at the router, not timed out
            big = m.TSpeedBase(adv=300.0, rot=0.0)
            payload, att = codec.encode(big, sender="rc-teleop")
            key = "rc/base/DifferentialRobot/setSpeedBase"
            assert not [r for r in sensor.get(key, payload=payload + bytes(200_000), attachment=att, timeout=1.0)
                        if r.ok is not None]
            cb = remote(sensor, CommonBehaviorPrx, "base", timeout_s=1.0)
            with pytest.raises(ProxyUnavailable):
                cb.setParameterList({"Period": "40"})
            with pytest.raises(ProxyUnavailable):
                cb.killYourSelf()
        time.sleep(0.5)
        st = remote(op, CommonBehaviorPrx, "base").getState()
        assert st.state == "Running" and st.gauge_values()["base/emergency_stop"] == 0.0
        assert remote(op, DifferentialRobotPrx, "base").getBaseState().advVz == 0.0
        assert "received/DifferentialRobot/setSpeedBase" not in st.counters()  # never reached the base

        # the operator drives, reconfigures, and engages the emergency stop through the secure profile
        teleop = subprocess.Popen([sys.executable, "-m", "rclaser.tools.operator.teleop", "base", "--robot", "sec",
                                   "--connect", endpoint, "--secure", str(folder)], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        try:
            teleop.stdin.write(b"w\nw\n")
            teleop.stdin.flush()
            assert wait_for(lambda: base.getBaseState().advVz > 0, timeout=LOADED_S)
            teleop.stdin.write(b"q\n")
            teleop.stdin.flush()
            assert teleop.wait(LOADED_S) == 0
        finally:
            if teleop.poll() is None:
                teleop.kill()
        estop = subprocess.run([sys.executable, "-m", "rclaser.tools.operator.estop", "--robot", "sec", "--connect",
                                endpoint, "--secure", str(folder)], capture_output=True, text=True, timeout=30)
        assert estop.returncode == 0 and "ENGAGED on base" in estop.stdout, estop.stdout + estop.stderr
        remote(op, CommonBehaviorPrx, "navigator").setParameterList({"Period": "100"})
        subprocess.run([sys.executable, "-m", "rclaser.tools.operator.estop", "--release", "--robot", "sec",
                        "--connect", endpoint, "--secure", str(folder)], capture_output=True, timeout=30)

    # ROS 2 nodes log in as ros: they read the bridge's /scan and their /cmd_vel drives the base; a sensor
    # host's /cmd_vel (a key outside its rights) never reaches the bridge
    from rclaser.components.ros2_bridge import convert as cv
    from rclaser.components.ros2_bridge import rmw

    twist = cv.typestore().types[cv.TWIST]
    vec = cv.typestore().types["geometry_msgs/msg/Vector3"]
    payload = cv.cdr(twist(linear=vec(x=0.2, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)), cv.TWIST)
    cmd = rmw.topic_key(domain=0, topic="/sec/cmd_vel", ros_type=cv.TWIST, type_hash=cv.type_hash(cv.TWIST))
    scan_key = rmw.topic_key(domain=0, topic="/sec/scan", ros_type=cv.LASER_SCAN,
                             type_hash=cv.type_hash(cv.LASER_SCAN))
    att = rmw.attachment(seq=1, source_ns=time.time_ns(), publisher_gid=bytes(16))
    with open_as(endpoint, folder, "operator") as op:
        bridge = remote(op, CommonBehaviorPrx, "ros2-bridge")
        with zenoh.open(_plain_as(endpoint, folder, "laptop1")) as sensor:  # its login, no namespace
            for _ in range(5):
                sensor.put(cmd, payload, attachment=att)
                time.sleep(0.05)
        time.sleep(0.5)
        assert "forwarded/cmd_vel" not in bridge.getState().counters()
        scans = []
        with zenoh.open(_plain_as(endpoint, folder, "ros")) as ros:
            sub = ros.declare_subscriber(scan_key, lambda s: scans.append(s.payload.to_bytes()))
            for _ in range(5):
                ros.put(cmd, payload, attachment=att)
                time.sleep(0.05)
            assert wait_for(lambda: len(scans) >= 2, timeout=LOADED_S)
            sub.undeclare()
        assert wait_for(lambda: bridge.getState().counters().get("forwarded/cmd_vel", (0,))[0] == 5, timeout=LOADED_S)
        assert cv.from_cdr(scans[-1], cv.LASER_SCAN).header.frame_id


def _plain_as(endpoint, folder, user):
    """A client config logged in as ``user``, without the robot's namespace (ROS 2's keys)."""
    zc = client_config(mode="client", connect=[endpoint], scouting=False)
    return build_config(login_settings(folder, user), base=zc)


def _try(endpoint, folder, user):
    try:
        return open_as(endpoint, folder, user)
    except zenoh.ZError:
        return None


def _rate(prx: CommonBehaviorPrx, name: str) -> float:
    try:
        return prx.getState().counters().get(name, (0, 0.0))[0]
    except ProxyUnavailable:
        return 0
