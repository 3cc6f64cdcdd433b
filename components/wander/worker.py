"""wander: a scripted reactive wander that drives a DifferentialRobot from a Laser scan.

Not a navigator: a reactive stand-in so the simulated robot moves before one exists, and the
load the simulator benchmark drives. Every Period ms (``core.py``): with no scan newer than
MaxScanAge it stops the base; with something closer than SafeDistance ahead (+-FrontAngle)
it turns in place towards the more open side (keeping that side until the way is clear);
otherwise it advances, slower near obstacles, steering towards the most open direction.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

from rclaser.components.lib.robot import BusRobot
from rclaser.components.runtime import Param, Worker, run_component

from .core import WanderCore


class Wander(Worker):
    """Drives a DifferentialRobot by a reactive wander on a Laser scan."""

    NAME = "wander"
    HELP = "Scripted reactive wander: drive a DifferentialRobot away from what a Laser sees."
    DEFAULT_PERIOD_MS = 100
    PARAMS = (
        Param("LaserProxy", "proxy", "laserrgbd", "the Laser component whose scan stream it follows"),
        Param("DifferentialRobotProxy", "proxy", "simulator", "the base it drives"),
        Param("SafeDistance", "float", 700.0, "turn in place when an obstacle is closer than this ahead, mm", min=1),
        Param("FrontAngle", "float", 0.45, "half-width of the sector counted as ahead, rad", min=0.05, max=math.pi),
        Param("MaxAdvance", "float", 400.0, "advance speed in the open, mm/s", min=1),
        Param("MaxRotation", "float", 0.6, "turning speed, rad/s", min=0.01),
        Param("UnknownClearance", "float", 400.0, "an unknown beam counts as blocked this far, mm", min=0),
        Param("MaxScanAge", "int", 500, "stop the base when the newest scan is older, ms", min=1),
    )

    def start(self) -> None:
        """Follow the scan stream; the base's proxy; the core."""
        cfg = self.cfg
        self.robot = BusRobot(self.rt, laser=cfg["LaserProxy"], base=cfg["DifferentialRobotProxy"],
                              max_scan_age_s=cfg["MaxScanAge"] / 1000, odometry=False)
        self.core = WanderCore(safe=cfg["SafeDistance"], front=cfg["FrontAngle"], max_adv=cfg["MaxAdvance"],
                               max_rot=cfg["MaxRotation"], unknown_clearance=cfg["UnknownClearance"])

    def stop(self) -> None:
        """Leave the base stopped (best effort: the base's watchdog stops it anyway)."""
        if not self.robot.stop():
            self.log.info("could not stop the base on exit (%s did not answer)", self.cfg["DifferentialRobotProxy"])

    def compute(self) -> None:
        """One command: stop without a fresh scan or on a malformed one, else the wander's speeds."""
        did = self.core.step(self.robot)
        if did == "no-scan":
            self.log.warning("no fresh scan from %s: stopping the base", self.cfg["LaserProxy"])
        elif did == "bad-scan":
            self.rt.drop("scan", "a malformed scan: the base is stopped, never driven on it")


WORKER = Wander


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(Wander, argv)


if __name__ == "__main__":
    sys.exit(main())
