"""rc-teleop: the key mapping (pure), and real processes: a simulator component driven by
rc-teleop through a pipe and through a pseudo-terminal, over Zenoh on loopback."""

from __future__ import annotations

import fcntl
import os
import pty
import signal
import subprocess
import sys
import termios
import time

import pytest

from helpers import LOADED_S, client_session, free_port, wait_for
from rclaser.components.runtime import ProxyUnavailable
from rclaser.components.runtime.proxies import CommonBehaviorPrx, DifferentialRobotPrx
from rclaser.components.runtime.zenoh_runtime import remote
from rclaser.tools.operator.teleop import TeleopState, action_of, line_keys, main, split_keys
from teleop_rig import Output, PipedTeleop, teleop_argv

SIMULATOR = "import sys; from rclaser.components.simulator.worker import main; sys.exit(main())"
ROBOT_XML = '<innerModel><transform id="world"><differentialrobot id="robot"/></transform></innerModel>\n'
# a large empty arena: no people to bump into the robot, no wall within the tests' few metres
WORLD = "name: empty\narena: {width: 20000, depth: 20000}\nrobot: {x: 0, z: 0, alpha: 0}\n"
STOPS = "replied/DifferentialRobot/stopBase"


# ----------------------------------------------------------------------------- pure
def test_keys_step_and_clamp():
    st = TeleopState(adv_step=100, rot_step=0.2, max_adv=600, max_rot=1.2)
    assert st.apply("w") == (100, 0) and st.apply("up") == (200, 0)
    for _ in range(10):
        st.apply("w")
    assert (st.adv, st.rot) == (600, 0)  # clamped
    assert st.apply("s") == (500, 0) and st.apply("down") == (400, 0)
    assert st.apply("d") == (400, 0.2) and st.apply("right") == (400, 0.4)  # right: rot up (clockwise)
    for _ in range(20):
        st.apply("a")
    assert st.rot == -1.2  # left: rot down, clamped
    assert st.apply(" ") == (0, 0)
    for _ in range(8):
        st.apply("s")
    assert st.adv == -600  # backwards, clamped too
    assert st.apply("x") == (0, 0)
    st.apply("w")
    assert st.apply("space") == (0, 0) and st.apply("q") == (0, 0)


def test_steps_add_back_to_exact_zero():
    st = TeleopState(rot_step=0.1, adv_step=33.3)
    for key in "dddddddwww":
        st.apply(key)
    for key in "aaaaaaasss":
        st.apply(key)
    assert (st.adv, st.rot) == (0.0, 0.0)


def test_key_names_actions_and_unknown_keys():
    assert [action_of(k) for k in ("W", "UP", "Space", "\x03", "ctrl-c", "Q")] == [
        "faster", "faster", "stop", "quit", "quit", "quit"]
    assert action_of("z") is None and action_of("") is None
    with pytest.raises(ValueError, match="unknown key 'z'"):
        TeleopState().apply("z")


def test_terminal_bytes_to_keys():
    assert split_keys("w\x1b[A\x1b[D\x1bOC d") == (["w", "up", "left", "right", " ", "d"], "")
    assert split_keys("w\x1b[") == (["w"], "\x1b[")  # cut mid-sequence: kept for the next read
    assert split_keys("\x1b") == ([], "\x1b")
    assert split_keys("\x1b[1;5Aq") == (["q"], "")  # Ctrl-Up: not an arrow of ours, dropped whole
    assert split_keys("\x1b[1;5") == ([], "\x1b[1;5")
    assert split_keys("\x1bw") == (["w"], "")  # a lone Esc


def test_input_lines_to_keys():
    assert line_keys("w") == ["w"]
    assert line_keys("w w  d\n") == ["w", "w", "d"]
    assert line_keys("wwd") == ["w", "w", "d"]
    assert line_keys("Space UP q") == ["space", "up", "q"]
    assert line_keys("hello") == ["hello"]  # refused later by apply()
    assert line_keys("   ") == []


def test_help_describes_keys_and_options(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for text in ("space, x", "q, Ctrl-C", "left, a", "--adv-step", "--rot-step", "--max-adv", "--max-rot",
                 "--rate", "--connect", "--no-scouting", "mm/s", "rad/s"):
        assert text in out, text


@pytest.mark.parametrize("argv", [["--rate", "0"], ["--adv-step", "-1"], ["--max-rot", "nan"], ["a/b"],
                                  ["--connect", "nonsense"], ["x", "y"]])
def test_bad_command_line_exits_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


# ----------------------------------------------------------------------------- processes
@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """A simulator component process (WatchdogMs 300) and a client proxy to its base."""
    tmp = tmp_path_factory.mktemp("teleop")
    (tmp / "robot.xml").write_text(ROBOT_XML)
    (tmp / "empty.yaml").write_text(WORLD)
    port = free_port()
    conf = tmp / "simulator.conf"
    conf.write_text(f"World = empty.yaml\nInnerModelPath = robot.xml\nWatchdogMs = 300\n"
                    f"Zenoh.Listen = tcp/127.0.0.1:{port}\nZenoh.Scouting = false\n")
    log = tmp / "simulator.log"
    with open(log, "wb") as fh:
        proc = subprocess.Popen([sys.executable, "-c", SIMULATOR, str(conf)], stdout=fh, stderr=subprocess.STDOUT,
                                env=dict(os.environ, PYTHONUNBUFFERED="1"))
    session = client_session(port)
    base = remote(session, DifferentialRobotPrx, "simulator", timeout_s=1.0)
    behavior = remote(session, CommonBehaviorPrx, "simulator", timeout_s=1.0)

    def answers():
        try:
            return base.getBaseState() is not None
        except ProxyUnavailable:
            return proc.poll() is not None  # ends the wait if it died

    assert wait_for(answers, timeout=LOADED_S) and proc.poll() is None, log.read_text()
    yield port, base, behavior, log
    session.close()
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(LOADED_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


def stop_count(behavior) -> int:
    return behavior.getState().counters().get(STOPS, (0, 0.0))[0]


def wait_still(base, timeout: float) -> bool:
    return wait_for(lambda: not base.getBaseState().isMoving, timeout=timeout, step=0.05)


@pytest.mark.slow
def test_piped_teleop_drives_the_simulator_and_stops_it_on_q(sim):
    port, base, behavior, log = sim
    assert wait_still(base, LOADED_S)
    stops = stop_count(behavior)
    teleop = PipedTeleop(port)
    try:
        teleop.send("w\nw\n")
        st = wait_for(lambda: (s := base.getBaseState()).isMoving and s.advVz > 150 and s, timeout=LOADED_S)
        assert st, f"base not moving: {base.getBaseState()}\n{teleop.out.text}\n{log.read_text()}"
        assert wait_for(lambda: abs(base.getBaseState().advVz - 200) < 1, timeout=LOADED_S)  # two 100 mm/s steps
        z0 = base.getBaseState().z
        # re-sent at 10 Hz: the 300 ms watchdog never fires; 200 mm is 1 s at 200 mm/s, past three of its periods
        assert wait_for(lambda: (s := base.getBaseState()).isMoving and s.z > z0 + 200, timeout=LOADED_S), \
            base.getBaseState()
        teleop.send("d\n")  # turn right: positive rot, clockwise seen from above
        assert wait_for(lambda: base.getBaseState().rotV > 0.15, timeout=LOADED_S), base.getBaseState()
        teleop.send("q\n")
        assert teleop.proc.wait(LOADED_S) == 0, teleop.out.text
        assert wait_still(base, LOADED_S), base.getBaseState()
        assert stop_count(behavior) > stops  # stopped by teleop's stopBase, not only by the watchdog
    finally:
        teleop.close()
    text = teleop.out.text
    assert "cmd adv +200 rot +0.20" in text and "moving" in text and "base simulator stopped" in text, text
    assert "not answering" not in text, text


@pytest.mark.slow
def test_killed_teleop_lets_the_watchdog_stop_the_base(sim):
    port, base, behavior, _ = sim
    assert wait_still(base, LOADED_S)
    stops = stop_count(behavior)
    teleop = PipedTeleop(port)
    try:
        teleop.send("w\n")
        assert wait_for(lambda: base.getBaseState().isMoving, timeout=LOADED_S), teleop.out.text
        teleop.proc.kill()
        teleop.proc.wait(5)
        # the 300 ms watchdog (a base without one drives on for good: this waits for nothing less)
        assert wait_still(base, LOADED_S), base.getBaseState()
        assert stop_count(behavior) == stops
    finally:
        teleop.close()


@pytest.mark.slow
def test_teleop_keeps_running_without_a_base():
    teleop = PipedTeleop(free_port(), "nobody")  # nothing listens there
    try:
        assert wait_for(lambda: "base nobody not answering" in teleop.out.text, timeout=LOADED_S), teleop.out.text
        teleop.send("w w\n")
        assert wait_for(lambda: "cmd adv +200 rot +0.00 | base nobody not answering" in teleop.out.text,
                        timeout=LOADED_S), teleop.out.text
        time.sleep(0.5)
        assert teleop.proc.poll() is None
        teleop.send("q\n")
        assert teleop.proc.wait(LOADED_S) == 0, teleop.out.text
    finally:
        teleop.close()


@pytest.mark.slow
def test_end_of_input_quits():
    teleop = PipedTeleop(free_port())
    try:
        teleop.send("w\n")
        teleop.proc.stdin.close()
        assert teleop.proc.wait(LOADED_S) == 0, teleop.out.text
    finally:
        teleop.close()


def _controlling_terminal() -> None:  # in the child, before exec: the pty becomes its terminal (for Ctrl-C)
    os.setsid()
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)


@pytest.mark.slow
@pytest.mark.parametrize("how", ["ctrl-c", "sigterm"])
def test_terminal_arrows_drive_and_the_terminal_is_restored(sim, how):
    port, base, behavior, _ = sim
    assert wait_still(base, LOADED_S)
    stops = stop_count(behavior)
    master, slave = pty.openpty()
    before = termios.tcgetattr(slave)
    proc = subprocess.Popen(teleop_argv(port), stdin=slave, stdout=slave, stderr=slave,
                            preexec_fn=_controlling_terminal)
    out = Output(master)
    try:
        assert wait_for(lambda: "\rcmd adv +0 rot +0.00" in out.text, timeout=LOADED_S), out.text  # in cbreak now
        mode = termios.tcgetattr(slave)
        assert not mode[3] & (termios.ICANON | termios.ECHO) and mode[3] & termios.ISIG  # cbreak
        os.write(master, b"\x1b[A\x1b[A\x1b[C")  # up, up, right
        assert wait_for(lambda: (s := base.getBaseState()).advVz > 150 and s.rotV > 0.1, timeout=LOADED_S), out.text
        assert wait_for(lambda: "\rcmd adv +200 rot +0.20 | simulator: x" in out.text, timeout=LOADED_S), out.text
        if how == "ctrl-c":
            os.write(master, b"\x03")  # the terminal sends SIGINT
        else:
            proc.send_signal(signal.SIGTERM)
        assert proc.wait(LOADED_S) == 0, out.text
        assert termios.tcgetattr(slave) == before
        assert wait_still(base, LOADED_S) and stop_count(behavior) > stops
        assert "base simulator stopped" in out.text
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
        out.done.set()
        os.close(slave)
        os.close(master)
