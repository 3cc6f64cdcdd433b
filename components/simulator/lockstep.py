"""Lockstep: the whole simulated robot in one process on a simulated clock, with no network.

The same Worker classes as live -- simulator, camerargbd-sim, laserrgbd, wander (later the
navigator) -- each on a ``LocalRuntime`` over one ``LocalBus``. Every tick (``tick_ms`` of
simulated time) each component whose Period has come runs compute() in the order they
were added; streams are delivered synchronously as they are published. Simulated time
advances as fast as the machine allows, and a run depends only on the world, the seed and
the components -- not on CPU speed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from pathlib import Path

from ..laserrgbd.worker import LaserRGBD
from ..runtime.component import Worker
from ..runtime.conf import parse_conf_text
from ..runtime.local import LocalBus, LocalRuntime, SimClock
from ..runtime.main import config_of
from .camera import CameraRGBDSim
from .wander import Wander
from .worker import SimulatorWorker

#: The paper's Gualzru layout: three cameras 120 degrees apart on the rim, 900 mm high, tilted down.
CAMERA_LAYOUT = (("rgbd_front", 0.0), ("rgbd_right", 2 * math.pi / 3), ("rgbd_left", -2 * math.pi / 3))


def robot_innermodel(*, width: int = 160, height: int = 120, focal: float | None = None,
                     cameras: tuple[tuple[str, float], ...] = CAMERA_LAYOUT, rim: float = 150.0,
                     camera_height: float = 900.0, tilt: float = 0.15, laser: bool = False) -> str:
    """InnerModel XML of a differentialrobot ``robot`` with rgbd cameras (id, yaw rad) on its rim, and
    with ``laser`` a 180 degree, 361-beam laser ``laser`` 300 mm high, 200 mm ahead of the centre.

    focal defaults to 525 px scaled to the width (a Kinect's 58 degree field of view)."""
    f = focal if focal is not None else 525.0 * width / 640
    parts = []
    for cam_id, yaw in cameras:
        tx, tz = rim * math.sin(yaw), rim * math.cos(yaw)
        parts.append(f'<transform id="{cam_id}_pose" tx="{tx:.3f}" ty="{camera_height:g}" tz="{tz:.3f}" '
                     f'ry="{yaw:.9f}"><transform id="{cam_id}_tilt" rx="{tilt:g}">'
                     f'<rgbd id="{cam_id}" width="{width}" height="{height}" focal="{f:.4f}" />'
                     '</transform></transform>')
    if laser:
        parts.append('<transform id="laser_pose" ty="300" tz="200"><laser id="laser" min="100" max="30000" '
                     'measures="361" angle="3.14159265" /></transform>')
    body = "\n".join(parts)
    return (f'<innerModel>\n<transform id="world">\n<differentialrobot id="robot">\n{body}\n'
            '</differentialrobot>\n</transform>\n</innerModel>\n')


class Lockstep:
    """Components stepped in a fixed order on one simulated clock."""

    def __init__(self, *, folder: str | Path, tick_ms: int = 10, use_codec: bool = False) -> None:
        self.folder = Path(folder)
        self.tick_ns = int(tick_ms) * 1_000_000
        self.clock = SimClock()
        self.bus = LocalBus(use_codec=use_codec)
        self.runtimes: list[LocalRuntime] = []
        #: wall seconds spent in each component's compute() (and what it published, delivered in it)
        self.spent_s: dict[str, float] = {}

    def add(self, worker_cls: type[Worker], values: Mapping[str, object], *, name: str | None = None) -> LocalRuntime:
        """A component configured by ``values`` (.conf keys; paths relative to ``folder``); ConfigError."""
        name = name or worker_cls.NAME
        text = "\n".join(f"{k} = {v}" for k, v in {"Name": name, **values}.items())
        cfg = config_of(worker_cls, parse_conf_text(text, path=str(self.folder / f"{name}.conf")))
        for other in self.runtimes:
            if other.name == cfg["Name"]:
                raise ValueError(f"two components named {other.name!r}")
        rt = LocalRuntime(worker_cls, cfg, self.bus, clock=self.clock)
        self.runtimes.append(rt)
        return rt

    def start(self) -> None:
        """Start every component, in order."""
        for rt in self.runtimes:
            rt.start()

    def run(self, seconds: float) -> None:
        """Advance ``seconds`` of simulated time."""
        end = self.clock.t_ns + int(round(seconds * 1e9))
        spent = self.spent_s
        while self.clock.t_ns < end:
            now = self.clock.t_ns
            for rt in self.runtimes:
                t0 = time.perf_counter()
                if rt.compute_due(now):
                    spent[rt.name] = spent.get(rt.name, 0.0) + time.perf_counter() - t0
            self.clock.advance(self.tick_ns)

    def close(self) -> None:
        """Stop every component, in reverse order."""
        for rt in reversed(self.runtimes):
            rt.close()

    def runtime(self, name: str) -> LocalRuntime:
        """The component called ``name``."""
        for rt in self.runtimes:
            if rt.name == name:
                return rt
        raise KeyError(name)


def simulated_robot(*, folder: str | Path, world: str = "arena5x5", width: int = 160, height: int = 120,
                    rate_hz: float = 10.0, seed: int = 0, wander: bool = True, noise: bool = False,
                    laser: Mapping[str, object] | None = None, simulator: Mapping[str, object] | None = None,
                    use_codec: bool = False) -> Lockstep:
    """The simulator, three cameras (``CAMERA_LAYOUT``) at width x height and rate_hz, laserrgbd fusing
    them (360 beams, 2 pi) and optionally the wander, ready to ``start()``; files go to ``folder``.
    use_codec: round-trip every message through the CDR codec as on the wire (the same run, 20 % slower)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    im_path = folder / "robot.xml"
    im_path.write_text(robot_innermodel(width=width, height=height))
    ls = Lockstep(folder=folder, use_codec=use_codec)
    common = {"World": world, "InnerModelPath": im_path.name}
    ls.add(SimulatorWorker, {**common, "Seed": seed, "Period": 20, **(simulator or {})})
    period = max(1, int(round(1000 / rate_hz)))
    for k, (cam_id, _) in enumerate(CAMERA_LAYOUT):
        ls.add(CameraRGBDSim, {**common, "CameraID": cam_id, "Period": period, "Noise": str(noise).lower(),
                               "Seed": seed * 10 + k, "PublishImage": "false"}, name=f"camera-{cam_id}")
    ls.add(LaserRGBD, {"InnerModelPath": im_path.name, "LaserBaseID": "robot", "LaserSize": 360,
                       "MinHeight": 100, "MaxHeight": 1800, "MinHeightNeg": -100, "MinRange": 300,
                       "MaxRange": 4000, "RGBDProxies": "camera-*", "MaxFrameAge": max(400, 3 * period),
                       "DifferentialRobotProxy": "simulator", **(laser or {})})
    if wander:
        ls.add(Wander, {})
    return ls
