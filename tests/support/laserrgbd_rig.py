"""laserrgbd as a real process on the bus, driven from the test's own process: its ``.conf`` and InnerModel written
to the test's folder, listening on a free port of 127.0.0.1; a client session of this process subscribes to its
scans and calls its CommonBehavior and Laser (whatever plays the cameras and the base is the test's).

``wait`` is how a test waits for something the process does: it polls with a deadline (``BUDGET_S``, tens of
seconds: enough on the 2-core machine loaded by the rest of the suite), returns as soon as the event has happened,
and fails at once, with the process's log, if laserrgbd has exited.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh

from helpers import LOADED_S, client_session, free_port, start_component, stop_processes
from rclaser.components.runtime import CommonBehaviorPrx, LaserPrx, ProxyUnavailable, RemoteError
from rclaser.components.runtime.zenoh_runtime import remote
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m

#: how long a wait on the process may take, s (it returns as soon as the event happens): the suite's budget
BUDGET_S = LOADED_S
#: how much of laserrgbd's log a failed wait shows, characters (its end)
LOG_TAIL = 6000


class LaserRGBDRig:
    """laserrgbd called ``name`` with ``tmp/robot.xml`` (``xml``) and ``tmp/<name>.conf``: ``Name``,
    ``InnerModelPath``, then ``conf`` (its other keys, one per line), then the Zenoh keys; its log in
    ``tmp/<name>.log``. Returns once it is Running; ``close()`` stops it."""

    def __init__(self, tmp: Path, *, xml: str, conf: str, name: str = "vlaser") -> None:
        self.tmp, self.name, self.port = tmp, name, free_port()
        self.xml = tmp / "robot.xml"
        self.xml.write_text(xml)
        self.conf = tmp / f"{name}.conf"
        self.conf_text = (f"Name = {name}\nInnerModelPath = robot.xml\n{conf}"
                          f"Zenoh.Listen = tcp/127.0.0.1:{self.port}\nZenoh.Scouting = false\n")
        self.conf.write_text(self.conf_text)
        self.proc = start_component("rclaser.components.laserrgbd", self.conf, log=tmp / f"{name}.log")
        self.session = client_session(self.port)
        self.scans: list[m.TLaserData] = []
        self.session.declare_subscriber(keys.member_key(name, "Laser", "pushLaserData"), self._on_scan)
        self.behavior = remote(self.session, CommonBehaviorPrx, name, timeout_s=10.0)
        self.laser = remote(self.session, LaserPrx, name, timeout_s=10.0)
        try:
            self.wait(self.up, "laserrgbd Running")
        except BaseException:
            self.close()
            raise

    def _on_scan(self, sample: zenoh.Sample) -> None:
        self.scans.append(codec.decode(sample.payload.to_bytes(), sample.attachment.to_bytes(), m.TLaserData))

    def wait(self, predicate: Callable[[], Any], what: str, *, timeout: float = BUDGET_S, step: float = 0.02,
             detail: Callable[[], object] | None = None) -> Any:
        """Poll ``predicate()`` every ``step`` s until it is truthy (its value) or ``timeout`` s pass; AssertionError
        naming ``what`` (and ``detail()``, e.g. the counters) with the end of the log, at once if laserrgbd
        exited."""
        end = time.monotonic() + timeout
        while True:
            value = predicate()
            if value:
                return value
            if self.proc.poll() is not None:
                raise AssertionError(f"laserrgbd exited with {self.proc.returncode} before {what}\n{self.log_tail()}")
            if time.monotonic() > end:
                extra = f": {detail()}" if detail else ""
                raise AssertionError(f"{what}: not within {timeout:g} s{extra}\n{self.log_tail()}")
            time.sleep(step)

    def up(self) -> bool:
        """getState answers Running."""
        try:
            return self.behavior.getState().state == "Running"
        except (ProxyUnavailable, RemoteError):
            return False

    def log(self) -> str:
        return (self.tmp / f"{self.name}.log").read_text()

    def log_tail(self) -> str:
        return f"--- the end of {self.name}.log ---\n{self.log()[-LOG_TAIL:]}"

    def latest(self) -> m.TLaserData | None:
        """The last scan received, None before the first."""
        return self.scans[-1] if self.scans else None

    def counters(self) -> dict[str, int]:
        return {k: c for k, (c, _) in self.behavior.getState().counters().items()}

    def gauges(self) -> dict[str, float]:
        return self.behavior.getState().gauge_values()

    def params(self) -> dict[str, str]:
        return self.behavior.getParameterList().as_dict()

    def close(self) -> None:
        stop_processes([self.proc])
        self.session.close()
