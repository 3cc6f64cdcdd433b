"""Shared test helpers (imported as ``from helpers import ...``): the shared data folder, free ports,
client sessions, component processes, the simulated robot in lockstep."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

from rclaser.components.runtime.lockstep import Lockstep
from rclaser.components.runtime.session import client_config

REPO = Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared"
#: the simulated robot: the deployment `bash deploy/main` starts, also run in lockstep by the tests
LOCAL = REPO / "deploy" / "sim" / "robot.yaml"
#: deploy/sim/robot.yaml with the scripted wander in the navigator's place
WANDER = REPO / "deploy" / "wander.yaml"
#: how long a test waits for a process to do something (start, answer, move, stop), s: a bound that holds on a
#: 2-core machine loaded by the suite's own two workers and more (there, fixed budgets of 5 and 30 s ran out);
#: every wait with it polls and returns the moment the thing happens, so it costs nothing when all is well. A
#: test that measures a time compares it with a bound of its own, stated with its reason.
LOADED_S = 90.0


def shared(*parts: str) -> Path:
    """A path under ../shared, or skip the test with a clear message if it is absent."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not found: {path} (the ../shared folder is absent)")
    return path


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def client_session(port: int) -> zenoh.Session:
    """A peer session connecting to 127.0.0.1:port (scouting off, 1 s lease): the test's client."""
    return zenoh.open(client_config(connect=[f"tcp/127.0.0.1:{port}"], scouting=False, lease_ms=1000))


def start_component(module: str, conf: Path, *, log: Path) -> subprocess.Popen:
    """Start ``python -m <module> <conf>`` with its stderr in ``log``."""
    fh = open(log, "wb")  # noqa: SIM115 - closed by the OS with the process
    return subprocess.Popen([sys.executable, "-m", module, str(conf)], stdout=fh, stderr=subprocess.STDOUT,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))


def start_on_loopback(folder: Path, name: str, module: str, text: str, *, endpoint: str,
                      listen: bool = False) -> subprocess.Popen:
    """Write ``folder/<name>.conf`` (Name, ``text``, the Zenoh endpoint to listen on or connect to, scouting
    off) and start the component with its log in ``folder/<name>.log``."""
    conf = folder / f"{name}.conf"
    conf.write_text(f"Name = {name}\n{text}Zenoh.{'Listen' if listen else 'Connect'} = {endpoint}\n"
                    "Zenoh.Scouting = false\n")
    return start_component(module, conf, log=folder / f"{name}.log")


def wait_for(predicate, *, timeout: float = 10.0, step: float = 0.02):
    """Poll ``predicate()`` until it returns a truthy value or ``timeout`` s pass."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(step)
    return predicate()


def stop_processes(procs, *, timeout: float = 10.0) -> None:
    """SIGTERM every process still running, wait for each (up to ``timeout`` s), kill what is left."""
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
    for proc in procs:
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def sim_robot(folder: Path, *, world: str = "arena5x5", seed: int = 0, width: int = 160, height: int | None = None,
              rate_hz: float = 10.0, wander: bool = True, noise: bool = False, use_codec: bool = False,
              laser: dict | None = None, simulator: dict | None = None, innermodel: Path | None = None) -> Lockstep:
    """The simulated robot of deploy/wander.yaml (deploy/sim/robot.yaml's, the wander driving) in lockstep, with a
    test's settings: its cameras ``width`` px wide (``height`` None: their own aspect ratio) at rate_hz (noise and
    colour images off unless ``noise``), laserrgbd without motion compensation unless ``laser`` says otherwise;
    without ``wander`` nothing drives the base; ``innermodel``: another robot (e.g. deploy/gualzru/sim_robot.xml)."""
    period = max(1, int(round(1000 / rate_hz)))
    components = {"simulator": {"Seed": seed, "PicturePath": "", **(simulator or {})},
                  "camera-*": {"Period": period, "Noise": noise, "PublishImage": False},
                  "laserrgbd": {"MotionCompensation": False, "MaxFrameAge": max(400, 3 * period), **(laser or {})}}
    settings = {"World": world, **({"InnerModelPath": str(innermodel)} if innermodel else {})}
    return Lockstep.from_deployment(WANDER, folder=folder, settings=settings, camera_size=(width, height),
                                    components=components, exclude=() if wander else ("wander",),
                                    use_codec=use_codec)


def sim_robot_xml(path: Path, *, width: int = 160, height: int | None = None) -> Path:
    """deploy/innermodel/sim_robot.xml (the simulated robot's three cameras) with its cameras ``width`` px wide
    (``height`` None: their aspect ratio; focal scaled), written to ``path``."""
    from innermodel import InnerModel

    im = InnerModel.load(REPO / "deploy" / "innermodel" / "sim_robot.xml")
    for node in im.nodes_of_type("rgbd"):
        scale = width / float(node.width)
        im.update_sensor(node.id, width=width, height=height or int(round(float(node.height) * scale)),
                         focal=float(node.focal) * scale)
    im.save(path)
    return path
