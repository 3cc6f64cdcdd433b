"""rc-deploy on one host, real processes on a real router: start by dependency, a log per component, a
crashed base restarted by the supervisor and still emergency-stopped, one commander at a time, the status
of the network, the robot's namespace, down from another terminal; deploy/run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import LOADED_S, REPO, free_port, shared, wait_for
from rclaser.components.runtime import DifferentialRobotPrx, RemoteError
from rclaser.components.runtime.session import client_config
from rclaser.tools.bus import discover, remote


def rc(*args: str, timeout: float = 30) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=timeout)


def tool(capsys, module: str, *args: str) -> subprocess.CompletedProcess:
    """A tool's main() in this process (its own Zenoh session; no interpreter start-up): exit status and output."""
    import importlib

    capsys.readouterr()
    code = importlib.import_module(module).main(list(args))
    out = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, out.out, out.err)


@pytest.fixture()
def robot(tmp_path):
    port = free_port()
    log = shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl")
    (tmp_path / "sim.conf").write_text("Period = 50\n")
    (tmp_path / "laser.conf").write_text(f"Name = laser\nLogPath = {log}\nPeriod = 200\n")
    f = tmp_path / "robot.yaml"
    f.write_text(f"robot: t1\nrouter: tcp/127.0.0.1:{port}\nstatus_every_s: 0\nsettings:\n  World: arena5x5\n"
                 f"  InnerModelPath: {REPO}/deploy/innermodel/sim_robot.xml\ncomponents:\n"
                 "  - command: laser-replay\n    conf: laser.conf\n    requires: [simulator]\n"
                 "  - command: simulator\n    conf: sim.conf\n")
    up = subprocess.Popen([sys.executable, "-m", "rclaser.tools.deploy.cli", "up", str(f), "--log-dir",
                           str(tmp_path / "logs")], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    session = wait_for(lambda: try_open(port, namespace="t1"), timeout=LOADED_S, step=0.2)
    assert session is not None, "the supervisor's router did not come up"
    yield f, port, up, session
    session.close()
    if up.poll() is None:
        up.send_signal(signal.SIGTERM)
        up.wait(30)


def try_open(port: int, *, namespace: str = ""):
    import zenoh

    try:
        return zenoh.open(client_config(mode="client", connect=[f"tcp/127.0.0.1:{port}"], scouting=False,
                                        namespace=namespace))
    except zenoh.ZError:
        return None


def alive(session, name: str) -> bool:
    return any(p.component == name for p in discover(session, timeout_s=0.5))


@pytest.mark.slow
def test_supervised_host_restarts_a_crashed_base_still_stopped_and_one_commander_drives(robot, tmp_path, capsys):
    f, port, up, s = robot
    bus = ["--robot", "t1", "--connect", f"tcp/127.0.0.1:{port}", "--no-scouting"]
    assert wait_for(lambda: alive(s, "simulator") and alive(s, "laser"), timeout=LOADED_S), "components did not come up"
    state_file = Path(os.environ["XDG_STATE_HOME"]) / "rclaser" / "t1" / "local.json"
    pids = json.loads(state_file.read_text())["components"]
    assert set(pids) == {"simulator", "laser"}
    # the robot's namespace: a session without it sees none of its components
    with try_open(port) as plain:
        assert not discover(plain, timeout_s=0.5)

    teleop = remote(s, DifferentialRobotPrx, "simulator", sender="rc-teleop")
    nav = remote(s, DifferentialRobotPrx, "simulator", sender="navigator")
    nav.setSpeedBase(100.0, 0.0)
    teleop.setSpeedBase(50.0, 0.0)                      # teleop over the navigator
    with pytest.raises(RemoteError, match="commanded by rc-teleop"):
        nav.setSpeedBase(100.0, 0.0)

    out = tool(capsys, "rclaser.tools.operator.estop", *bus, "--reason", "test")
    assert out.returncode == 0 and "ENGAGED on simulator" in out.stdout, out.stdout + out.stderr
    with pytest.raises(RemoteError, match="emergency stop engaged"):
        teleop.setSpeedBase(50.0, 0.0)

    os.kill(pids["simulator"], signal.SIGKILL)          # the base crashes: the supervisor restarts it ...
    assert wait_for(lambda: json.loads(state_file.read_text())["components"].get("simulator") not in
                    (None, pids["simulator"]), timeout=LOADED_S)
    assert wait_for(lambda: alive(s, "simulator"), timeout=LOADED_S)
    time.sleep(0.5)
    with pytest.raises(RemoteError, match="emergency stop engaged"):   # ... and it comes back stopped
        remote(s, DifferentialRobotPrx, "simulator", sender="rc-teleop").setSpeedBase(50.0, 0.0)
    state = remote(s, DifferentialRobotPrx, "simulator").getBaseState()
    assert "emergency-stop" in state.flags and state.advVz == 0.0

    st = tool(capsys, "rclaser.tools.deploy.cli", "status", str(f), "--json")
    assert st.returncode == 0, st.stderr
    doc = json.loads(st.stdout)
    comps = {c["name"]: c for c in doc["components"]}
    assert doc["robot"] == "t1" and set(comps) == {"simulator", "laser"}
    sim = comps["simulator"]
    assert sim["state"] == "Running" and sim["gauges"]["base/emergency_stop"] == 1.0 and sim["host"]
    assert "DifferentialRobot" in sim["interfaces"] and "EmergencyStop" in sim["interfaces"]
    assert any(k.startswith("published/") for k in comps["laser"]["rates"])
    assert len(doc["clocks"]) == 1 and abs(doc["clocks"][0]["offset_ms"]) < 5
    text = tool(capsys, "rclaser.tools.deploy.cli", "status", str(f)).stdout
    assert "E-STOP ENGAGED" in text and "clock of" in text

    out = tool(capsys, "rclaser.tools.operator.estop", "--release", *bus)
    assert out.returncode == 0 and "released on simulator" in out.stdout, out.stdout + out.stderr
    nav.setSpeedBase(100.0, 0.0)                        # a fresh command after the release moves it
    assert wait_for(lambda: remote(s, DifferentialRobotPrx, "simulator").getBaseState().advVz > 0, timeout=LOADED_S)

    down = tool(capsys, "rclaser.tools.deploy.cli", "down", str(f))
    assert down.returncode == 0, down.stdout + down.stderr
    text = up.communicate(timeout=LOADED_S)[0]
    assert up.returncode == 1, text                     # a component crashed during the run
    lines = text.splitlines()
    first = lambda needle: next(i for i, line in enumerate(lines) if needle in line)  # noqa: E731
    assert first("laser waits for simulator") < first("started simulator") < first("started laser")
    assert "simulator exited with status -9: restart 1 in 1 s" in text and "restarts: simulator 1" in text
    assert first("stopping, in reverse start order") < len(lines)
    logs = (tmp_path / "logs")
    assert "simulator: stopped" in (logs / "simulator.log").read_text()
    assert "EMERGENCY STOP still engaged" in (logs / "simulator.log").read_text()
    assert not state_file.exists()
    assert "is not running" in tool(capsys, "rclaser.tools.deploy.cli", "down", str(f)).stderr


@pytest.mark.slow
def test_deploy_run_says_which_conf_it_runs_and_refuses_unknown_names(capsys):
    out = subprocess.run(["bash", str(REPO / "deploy" / "run"), "laserrgbd", "--help"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "deploy/conf/sim-laserrgbd.conf" in out.stdout and "usage: laserrgbd" in out.stdout
    listing = tool(capsys, "rclaser.tools.deploy.cli", "run")        # what deploy/run runs, in this process
    assert "camera-front" in listing.stdout and "calibration" in listing.stdout
    bad = tool(capsys, "rclaser.tools.deploy.cli", "run", "nope")
    assert bad.returncode == 2 and "no component 'nope'" in bad.stderr


@pytest.mark.slow
@pytest.mark.parametrize("text, message", [
    ("hosts: {a: {router: tcp/127.0.0.1:1}}\ncomponents:\n  - command: laser-replay\n    conf: a.conf\n",
     "components[0].host: expected one of the hosts (a)"),
    ("components:\n  - command: laser-replay\n    conf: a.conf\n    restart: sometimes\n",
     "restart: expected one of never, on-failure, always"),
    ("components:\n  - command: laser-replay\n    conf: a.conf\n    requires: [ghost]\n", "requires 'ghost'"),
    ("robot: two words\ncomponents:\n  - command: laser-replay\n    conf: a.conf\n", "robot: invalid robot name"),
    ("router: tcp/127.0.0.1:1\nhosts: {a: {router: tcp/127.0.0.1:2}}\ncomponents:\n  - command: laser-replay\n"
     "    conf: a.conf\n    host: a\n", "each host names its router"),
])
def test_bad_deployment_files_are_refused_with_the_key(tmp_path, text, message):
    log = shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl")
    (tmp_path / "a.conf").write_text(f"LogPath = {log}\n")
    (tmp_path / "d.yaml").write_text(text)
    out = rc("rclaser.tools.deploy.cli", "up", str(tmp_path / "d.yaml"), "--host", "a" if "hosts" in text else "")
    assert out.returncode == 2 and message in out.stderr, out.stderr


@pytest.mark.slow
def test_two_identical_robots_on_one_bus_each_fuse_their_own_camera_and_move_their_own_base(tmp_path, capsys):
    """Same component names, same InnerModel node ids, one network: each robot's namespace keeps its laserrgbd
    to its own camera and a command to its base off the other's."""
    port = free_port()
    (tmp_path / "sim.conf").write_text("Period = 50\n")
    (tmp_path / "cam.conf").write_text("Name = camera-front\nCameraID = rgbd_front\nPeriod = 100\n"
                                       "PublishImage = false\n")
    (tmp_path / "laser.conf").write_text((REPO / "deploy" / "conf" / "sim-laserrgbd.conf").read_text())
    ups = []
    for robot, bus in (("r1", f"router: tcp/127.0.0.1:{port}\n"), ("r2", "")):
        f = tmp_path / f"{robot}.yaml"
        f.write_text(f"robot: {robot}\n{bus}status_every_s: 0\nsettings:\n  World: arena5x5\n"
                     f"  InnerModelPath: {REPO}/deploy/innermodel/sim_robot.xml\n"
                     + ("" if bus else f"  Zenoh.Connect: tcp/127.0.0.1:{port}\n") +
                     "components:\n  - {command: simulator, conf: sim.conf}\n"
                     "  - {command: camerargbd-sim, conf: cam.conf, requires: [simulator]}\n"
                     "  - {command: laserrgbd, conf: laser.conf, requires: [simulator]}\n")
        ups.append(subprocess.Popen([sys.executable, "-m", "rclaser.tools.deploy.cli", "up", str(f), "--log-dir",
                                     str(tmp_path / robot)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    try:
        sessions = {r: wait_for(lambda r=r: try_open(port, namespace=r), timeout=LOADED_S, step=0.2)
                    for r in ("r1", "r2")}
        for r, s in sessions.items():
            assert wait_for(lambda s=s: {p.component for p in discover(s, timeout_s=0.5)} ==
                            {"simulator", "camera-front", "laserrgbd"}, timeout=LOADED_S), r
        time.sleep(2)
        from rclaser.components.runtime import CommonBehaviorPrx

        def fused(s) -> tuple[float, int]:  # noqa: ANN001 - a Zenoh session
            return time.monotonic(), remote(s, CommonBehaviorPrx, "laserrgbd").getState().counters()[
                "camera/rgbd_front/frames"][0]

        # frames counted over 3 s (the counter's own rate is over a short window: arrivals bunched by a loaded
        # machine read high)
        before = {r: fused(s) for r, s in sessions.items()}
        time.sleep(3)
        for r, s in sessions.items():
            (t0, n0), (t1, n1) = before[r], fused(s)
            rate = (n1 - n0) / (t1 - t0)
            assert 5 < rate < 14, (r, rate)             # its own camera's 10 Hz, not both robots' 20 Hz
        remote(sessions["r1"], DifferentialRobotPrx, "simulator", sender="rc-teleop").setSpeedBase(200.0, 0.0)
        assert wait_for(lambda: remote(sessions["r1"], DifferentialRobotPrx, "simulator").getBaseState().advVz > 0,
                        timeout=LOADED_S)
        assert remote(sessions["r2"], DifferentialRobotPrx, "simulator").getBaseState().advVz == 0.0
        out = tool(capsys, "rclaser.tools.operator.status", "--robot", "r2", "--connect", f"tcp/127.0.0.1:{port}",
                   "--no-scouting", "--json")
        assert out.returncode == 0 and set(json.loads(out.stdout)) == {"simulator", "camera-front", "laserrgbd"}, \
            out.stdout + out.stderr
        for s in sessions.values():
            s.close()
    finally:
        for up in ups:
            up.send_signal(signal.SIGTERM)
        for up in ups:
            up.wait(30)


def test_clock_offsets_beyond_5_ms_between_hosts_are_warned_about():
    from rclaser.tools.deploy.netstatus import ComponentStatus, HostClock, clock_warnings, render

    near = [HostClock("laptop1", 0.2, 0.3), HostClock("laptop2", -1.5, 0.4)]
    far = [HostClock("laptop1", 0.2, 0.3), HostClock("laptop2", 9.0, 0.4)]
    assert clock_warnings(near) == []
    (warning,) = clock_warnings(far)
    assert "laptop1 and laptop2 differ by 8.8 ms" in warning and "chrony" in warning
    text = render([ComponentStatus("base", {"DifferentialRobot": "robot"}, state="Running", host="laptop2",
                                   gauges={"base/emergency_stop": 1.0})], far, robot="r1")
    assert "robot r1: 1 component(s) on 1 host(s)" in text and "E-STOP ENGAGED" in text and "WARNING" in text


def test_optional_components_start_only_when_asked(capsys):
    out = tool(capsys, "rclaser.tools.deploy.cli", "up", str(REPO / "deploy" / "sim" / "robot.yaml"), "--with",
               "navigator", "--seconds", "0")
    assert out.returncode == 2 and "not an optional component" in out.stderr and "ros2-bridge" in out.stderr
