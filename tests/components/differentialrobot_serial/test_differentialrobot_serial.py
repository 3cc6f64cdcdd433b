"""differentialrobot-serial without hardware: the protocols' bytes against the published figures, the parsers
against garbage, split frames and roll-over, and the real driver process over Zenoh against a base
emulator on a pseudo-terminal pair (tools/devices/base_emulator.py: wheel physics): commanded speeds give the
expected odometry, RoboComp's sign convention reaches the wheels byte for byte, the watchdog stops the
base within its time, a pty closed and recreated behind the same path is reconnected, garbage is survived,
and the emergency stop stops it and refuses commands."""

from __future__ import annotations

import math
import time

import pytest

from helpers import LOADED_S, client_session, free_port, start_component, stop_processes, wait_for
from rclaser.components.differentialrobot_serial import create2 as c2
from rclaser.components.differentialrobot_serial.kinematics import Mechanics, WheelOdometry, wheel_speeds
from rclaser.components.differentialrobot_serial.line import LineProtocol, sentence
from rclaser.components.runtime.proxies import CommonBehaviorPrx, DifferentialRobotPrx, RemoteError
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m
from rclaser.tools.bus import remote
from rclaser.tools.devices.base_emulator import BaseEmulator


def test_create2_bytes_match_the_open_interface():
    assert c2.Create2().start() == bytes([128, 131, 148, 8, 7, 9, 10, 11, 12, 35, 43, 44])
    # RoboComp: positive rot turns clockwise seen from above: the left wheel forward, the right back
    left, right = wheel_speeds(0.0, 1.0, axle_length=235.0)
    assert (left, right) == (117.5, -117.5)
    assert c2.drive_direct(left, right) == bytes([145, 0xFF, 0x8A, 0x00, 0x76])  # right -118, then left +118
    assert c2.drive_direct(900, -900) == bytes([145, 0xFE, 0x0C, 0x01, 0xF4])  # clamped to -500 / +500
    assert c2.drive_direct(0, 0) == bytes([145, 0, 0, 0, 0])
    frame = c2.stream_frame({c2.LEFT_COUNTS: 65530, c2.RIGHT_COUNTS: 5, c2.OI_MODE: 1, c2.BUMPS_WHEEL_DROPS: 0b1000})
    assert frame[0] == 19 and frame[1] == len(frame) - 3 and sum(frame) % 256 == 0


def test_create2_stream_survives_garbage_split_frames_and_bad_checksums():
    p = c2.Create2()
    good = c2.stream_frame({c2.LEFT_COUNTS: 100, c2.RIGHT_COUNTS: 200, c2.OI_MODE: 2})
    bad = bytearray(good)
    bad[5] ^= 0xFF
    data = b"\x13\x13junk" + bytes(bad) + good[:7]
    assert p.feed(data) == []
    got = p.feed(good[7:] + b"\x00\x01")
    assert [(r.left, r.right, r.mode) for r in got] == [(100, 200, "safe")]
    assert p.errors.bad_checksum >= 1 and p.errors.skipped_bytes > 0


def test_encoders_rolling_over_move_the_odometry_the_right_way():
    mech = Mechanics(wheel_radius=c2.WHEEL_RADIUS, axle_length=c2.AXLE_LENGTH, ticks_per_rev=c2.TICKS_PER_REV)
    odo = WheelOdometry(mech, modulo=65536)
    pose = odo.update((0.0, 0.0, 0.0), 65530, 65530, now_s=0.0)
    pose = odo.update(pose, 10, 10, now_s=0.1)  # +16 counts each across the roll-over
    assert pose[1] == pytest.approx(16 * mech.mm_per_tick) and pose[0] == pytest.approx(0.0, abs=1e-9)
    pose = odo.update(pose, 20, 0, now_s=0.2)  # left forward, right back: clockwise, alpha grows
    assert pose[2] > 0 and odo.rot > 0


def test_line_protocol_sentences_and_checksums():
    assert sentence("S,120,-120") == b"$S,120,-120*7E\n"
    p = LineProtocol()
    got = p.feed(b"noise$E,1,5,-5,OK*00\n" + sentence("E,2,-1,7,WD") + b"$E,3,1")
    assert [(r.left, r.right, r.mode) for r in got] == [(2**32 - 1, 7, "watchdog")]
    assert p.errors.bad_checksum == 1


# --------------------------------------------------------------------------- the driver against an emulator
@pytest.fixture
def rig(tmp_path):
    made: dict = {}

    def make(protocol: str, *, extra: str = "", **emu) -> tuple[BaseEmulator, DifferentialRobotPrx]:
        link = tmp_path / f"tty-{protocol}"
        made["emu"] = BaseEmulator(protocol=protocol, link=link, **emu).start()
        port = free_port()
        mech = "" if protocol == "create2" else "WheelRadius = 36\nAxleLength = 235\nEncoderTicks = 508.8\n"
        conf = tmp_path / "base.conf"
        conf.write_text(f"Name = base\nDevice = {link}\nProtocol = {protocol}\n{mech}WatchdogMs = 500\n"
                        f"MaxDeceleration = 1000\nRetryMinMs = 100\nRetryMaxMs = 500\n{extra}"
                        f"Zenoh.Listen = tcp/127.0.0.1:{port}\nZenoh.Scouting = false\n")
        made["log"] = tmp_path / "base.log"
        made["proc"] = start_component("rclaser.components.differentialrobot_serial", conf, log=made["log"])
        made["session"] = client_session(port)
        base = remote(made["session"], DifferentialRobotPrx, "base", timeout_s=2.0)
        assert wait_for(lambda: _alive(base), timeout=LOADED_S), made["log"].read_text()
        return made["emu"], base

    yield make, made
    if "session" in made:
        made["session"].close()
    if "proc" in made:
        stop_processes([made["proc"]], timeout=5)
    if "emu" in made:
        made["emu"].close()


def _alive(base: DifferentialRobotPrx) -> bool:
    try:
        return base.getBaseState().mode not in ("", "disconnected")
    except Exception:  # noqa: BLE001 - not up yet
        return False


def drive(base: DifferentialRobotPrx, adv: float, rot: float, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        base.setSpeedBase(adv, rot)
        time.sleep(0.1)


@pytest.mark.slow
@pytest.mark.parametrize("protocol", ["create2", "line"])
def test_commands_give_the_expected_odometry_and_the_watchdog_stops(rig, protocol):
    make, made = rig
    emu, base = make(protocol)
    assert base.getBaseState().mode == ("safe" if protocol == "create2" else "running")
    drive(base, 200.0, 0.0, 2.0)
    state = base.getBaseState()
    assert 300 < state.z < 460 and abs(state.x) < 10 and state.isMoving, state  # ~2 s at 200 mm/s, minus the ramp
    # the sign convention reaches the wheels: positive rot, left forward, right back
    drive(base, 0.0, 0.5, 0.6)
    _, left, right = emu.commands[-1]
    assert left > 0 > right and left == pytest.approx(-right, abs=1)
    # the watchdog: no command for WatchdogMs -> a zero command at once, the wheels below 10 mm/s in
    # v / MaxDeceleration + 100 ms
    drive(base, 300.0, 0.0, 1.5)
    last = time.monotonic()
    assert wait_for(lambda: emu.commands[-1][1:] == (0.0, 0.0), timeout=LOADED_S)  # when: measured below
    zero_at = next(t for t, lft, rgt in emu.commands if t > last and lft == 0 and rgt == 0)
    assert zero_at - last <= 0.5 + 0.1, zero_at - last
    assert wait_for(lambda: max(abs(v) for v in emu.speed) < 10, timeout=LOADED_S)
    stopped_in = time.monotonic() - zero_at
    assert stopped_in < 300 / 1000 + 0.1 + 0.2, stopped_in  # v/MaxDec + 100 ms (+ this test's polling)
    counters = remote(made["session"], CommonBehaviorPrx, "base").getState().counters()
    assert counters["watchdog/stops"][0] >= 1


@pytest.mark.slow
def test_a_recreated_pty_is_reconnected_and_garbage_survived(rig):
    make, made = rig
    emu, base = make("create2", garbage_per_s=400.0)
    drive(base, 150.0, 0.0, 1.0)
    z1 = base.getBaseState().z
    assert z1 > 50
    emu.recreate()  # the cable pulled and plugged back: a new pty behind the same path

    def counters() -> dict:
        return remote(made["session"], CommonBehaviorPrx, "base").getState().counters()

    assert wait_for(lambda: counters().get("serial/lost", (0, 0))[0] >= 1, timeout=LOADED_S), made["log"].read_text()
    assert wait_for(lambda: base.getBaseState().mode == "safe", timeout=LOADED_S), made["log"].read_text()[-1500:]
    drive(base, 150.0, 0.0, 1.0)
    assert base.getBaseState().z > z1 + 50  # the odometry carries on from where it was
    assert counters().get("serial/skipped_bytes", (0, 0))[0] > 0 and made["proc"].poll() is None
    assert "Traceback" not in made["log"].read_text()


@pytest.mark.slow
def test_the_emergency_stop_stops_and_refuses(rig):
    make, made = rig
    emu, base = make("create2")
    drive(base, 200.0, 0.0, 0.8)
    payload, att = codec.encode(m.TEmergencyStop(engaged=True, reason="test"))
    made["session"].put(keys.member_key("estop", "EmergencyStop", "pushEmergencyStop"), payload, attachment=att)
    assert wait_for(lambda: emu.commands[-1][1:] == (0.0, 0.0), timeout=LOADED_S)
    with pytest.raises(RemoteError, match="emergency stop"):
        base.setSpeedBase(100.0, 0.0)
    assert "emergency-stop" in base.getBaseState().flags
    payload, att = codec.encode(m.TEmergencyStop(engaged=False))
    made["session"].put(keys.member_key("estop", "EmergencyStop", "pushEmergencyStop"), payload, attachment=att)
    assert wait_for(lambda: _accepts(base), timeout=LOADED_S)


def _accepts(base: DifferentialRobotPrx) -> bool:
    try:
        base.setSpeedBase(50.0, 0.0)
        return True
    except RemoteError:
        return False


@pytest.mark.slow
def test_a_cliff_drops_the_create2_to_passive_until_resumed(rig):
    make, made = rig
    emu, base = make("create2", cliff_after_s=2.5)
    assert wait_for(lambda: base.getBaseState().mode == "passive", timeout=LOADED_S)
    state = base.getBaseState()
    assert "cliff-front-left" in state.flags and not math.isnan(state.z)


@pytest.mark.slow
def test_teleop_and_the_navigator_drive_the_emulated_base(rig, tmp_path):
    """rc-teleop (piped keys) drives the emulated Create 2 through the driver; then the navigator, with this
    driver as its DifferentialRobotProxy and a free scan, drives it towards a goal."""
    import threading

    import numpy as np

    from rclaser.components.lib.scan import bin_centre_angles
    from rclaser.components.runtime.proxies import TrajectoryRobot2DPrx
    from teleop_rig import PipedTeleop

    make, made = rig
    emu, base = make("create2")
    conf_text = (tmp_path / "base.conf").read_text()
    port = int(conf_text.split("Zenoh.Listen = tcp/127.0.0.1:")[1].split("\n")[0])
    teleop = PipedTeleop(port, "base")
    try:
        teleop.send("w\nw\n")
        assert wait_for(lambda: base.getBaseState().z > 100, timeout=LOADED_S), teleop.out.text
        assert emu.commands[-1][1] > 0 and emu.commands[-1][2] > 0
        teleop.send("q\n")
        assert teleop.proc.wait(LOADED_S) == 0
    finally:
        teleop.close()
    assert wait_for(lambda: max(abs(v) for v in emu.speed) < 10, timeout=LOADED_S)
    z0 = base.getBaseState().z
    nav_conf = tmp_path / "navigator.conf"
    nav_conf.write_text("Name = navigator\nLaserProxy = fake-laser\nDifferentialRobotProxy = base\n"
                        f"CorrectedPose = false\nMaxAdvance = 250\nZenoh.Connect = tcp/127.0.0.1:{port}\n"
                        "Zenoh.Scouting = false\n")
    nav_proc = start_component("rclaser.components.navigator", nav_conf, log=tmp_path / "navigator.log")
    quit_scan = threading.Event()

    def scans() -> None:
        pub = made["session"].declare_publisher(keys.member_key("fake-laser", "Laser", "pushLaserData"))
        angle = bin_centre_angles(360, 2 * math.pi)
        while not quit_scan.is_set():
            scan = m.TLaserData(header=m.THeader(stampNs=time.time_ns(), nodeId="robot"), angle=angle,
                                dist=np.full(360, 4000.0, np.float32), state=np.full(360, m.BeamState.FREE, np.uint8),
                                near=np.zeros(360, np.float32))
            pub.put(*codec.encode(scan)[:1], attachment=codec.encode(scan)[1])
            time.sleep(0.05)

    t = threading.Thread(target=scans, daemon=True)
    t.start()
    try:
        nav = remote(made["session"], TrajectoryRobot2DPrx, "navigator", timeout_s=2)
        assert wait_for(lambda: _goes(nav, z0 + 2000.0), timeout=LOADED_S), (tmp_path / "navigator.log").read_text()
        assert wait_for(lambda: base.getBaseState().z > z0 + 300, timeout=LOADED_S), \
            (tmp_path / "navigator.log").read_text()
    finally:
        quit_scan.set()
        t.join(2)
        stop_processes([nav_proc], timeout=5)
    assert wait_for(lambda: max(abs(v) for v in emu.speed) < 10, timeout=LOADED_S)  # stopped on the navigator's exit


def _goes(nav, z: float) -> bool:
    try:
        return nav.go(m.TargetPose(x=0.0, z=z)) >= 0
    except Exception:  # noqa: BLE001 - not up yet
        return False


@pytest.mark.slow
def test_a_terminated_driver_leaves_the_create2_stopped(rig):
    """The Create 2 has no command timeout: a driver stopped by SIGTERM sends zero speeds before it closes."""
    make, made = rig
    emu, base = make("create2")
    drive(base, 200.0, 0.0, 0.8)
    assert max(abs(v) for v in emu.speed) > 100
    stop_processes([made.pop("proc")], timeout=LOADED_S)  # killed, it would send nothing: stopped by SIGTERM
    assert emu.commands[-1][1:] == (0.0, 0.0)
    assert wait_for(lambda: max(abs(v) for v in emu.speed) < 10, timeout=LOADED_S)
