"""rc-launch: bad launch files exit 2; a launch starts components, shows them, stops them cleanly."""

from __future__ import annotations

import subprocess
import sys

import pytest

from helpers import REPO, free_port, shared


def run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rclaser.tools.deploy.launch", *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.slow
@pytest.mark.parametrize("text, message", [
    ("components: []\n", "expected a non-empty list"),
    ("components:\n  - command: laser-replay\n    conf: nope.conf\n", "components[0].conf: no such file"),
    ("routr: x\ncomponents: []\n", "unknown key(s) routr"),
    ("components: [\n", "malformed YAML"),
    ("components:\n  - command: no-such-cmd\n    conf: a.conf\n", "no such command 'no-such-cmd'"),
])
def test_bad_launch_files_exit_2(tmp_path, text, message):
    (tmp_path / "a.conf").write_text("")
    f = tmp_path / "l.yaml"
    f.write_text(text)
    out = run(str(f))
    assert out.returncode == 2 and message in out.stderr


@pytest.mark.slow
def test_launch_starts_shows_and_stops(tmp_path):
    log = shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl")
    port = free_port()
    (tmp_path / "laser.conf").write_text(
        f"Name = laserA\nLogPath = {log}\nPeriod = 100\nZenoh.Connect = tcp/127.0.0.1:{port}\n"
        "Zenoh.Scouting = false\n")
    (tmp_path / "l.yaml").write_text(
        f"router: tcp/127.0.0.1:{port}\nstatus_every_s: 1.5\ncomponents:\n"
        "  - command: laser-replay\n    conf: laser.conf\n")
    out = run(str(tmp_path / "l.yaml"), "--seconds", "5")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "[status] laserA: Running" in out.stdout
    assert "published/Laser/pushLaserData" in out.stdout
    assert "laserA: stopped" in out.stderr


@pytest.mark.slow
def test_a_router_port_in_use_is_one_clear_line_and_exit_2(tmp_path):
    import socket

    log = shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl")
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        (tmp_path / "laser.conf").write_text(f"LogPath = {log}\n")
        (tmp_path / "l.yaml").write_text(f"router: tcp/127.0.0.1:{port}\ncomponents:\n"
                                         "  - command: laser-replay\n    conf: laser.conf\n")
        out = run(str(tmp_path / "l.yaml"), "--seconds", "3")
    assert out.returncode == 2, out.stdout + out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert f"tcp/127.0.0.1:{port}" in lines[0] and "already in use" in lines[0] and "--router" in lines[0]
    assert "[launch] started" not in out.stdout  # nothing was started


@pytest.mark.slow
def test_a_shared_setting_stated_twice_with_another_value_is_refused(tmp_path):
    (tmp_path / "sim.conf").write_text("World = office\n")
    (tmp_path / "l.yaml").write_text(f"settings:\n  World: arena5x5\n  InnerModelPath: {REPO}/deploy/innermodel/"
                                     "sim_robot.xml\ncomponents:\n  - command: simulator\n    conf: sim.conf\n")
    out = run(str(tmp_path / "l.yaml"), "--seconds", "1")
    assert out.returncode == 2 and "sim.conf:1: World" in out.stderr and "l.yaml:2" in out.stderr, out.stderr
    assert "state it once" in out.stderr


@pytest.mark.slow
def test_the_simulated_robot_stops_in_reverse_order_without_a_traceback(tmp_path):
    """deploy/sim/robot.yaml's robot but the browser scene (simulator, three cameras, laserrgbd, wander) on a
    router of its own: every component stops cleanly, the wander before the base it commands, and
    nothing logs an error or a traceback on the way out (laserrgbd used to publish after its publisher
    was withdrawn)."""
    port = free_port()
    conf = REPO / "deploy" / "conf"
    entries = [("simulator", "sim-simulator.conf"), ("camerargbd-sim", "sim-camera-front.conf"),
               ("camerargbd-sim", "sim-camera-right.conf"), ("camerargbd-sim", "sim-camera-left.conf"),
               ("laserrgbd", "sim-laserrgbd.conf"), ("wander", "sim-wander.conf")]
    (tmp_path / "l.yaml").write_text(
        f"router: tcp/127.0.0.1:{port}\nstatus_every_s: 0\nsettings:\n  World: arena5x5\n"
        f"  InnerModelPath: {REPO}/deploy/innermodel/sim_robot.xml\n"
        "components:\n" + "".join(f"  - command: {c}\n    conf: {conf / f}\n" for c, f in entries))
    # the simulator's picture goes to the test's folder
    picture = f"sim-simulator.conf\n    set: {{PicturePath: {tmp_path}/run.png}}\n"
    text = (tmp_path / "l.yaml").read_text().replace("sim-simulator.conf\n", picture)
    (tmp_path / "l.yaml").write_text(text)
    out = run(str(tmp_path / "l.yaml"), "--seconds", "10", timeout=120)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    err = out.stderr
    for bad in ("Traceback", " ERROR ", "Undeclared", "could not stop the base"):
        assert bad not in err, err[-4000:]
    stopped = [line.split()[3].rstrip(":") for line in err.splitlines() if line.endswith(": stopped")]
    assert stopped == ["wander", "laserrgbd", "camera-left", "camera-right", "camera-front", "simulator"], stopped
    assert (tmp_path / "run.png").exists()
