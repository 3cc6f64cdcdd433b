"""laser-replay: serves Laser from a recorded log, publishing one scan per Period."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rclaser.components.lib.servants import LaserServant
from rclaser.components.runtime import Config, Param, Worker, run_component
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import LASER, Interface

from .log import LaserLogError, read_laser_log


class LaserReplay(Worker):
    """Replays a recorded 2D laser log (MRPT JSON lines) as a RoboComp Laser."""

    NAME = "laser-replay"
    HELP = "Serve Laser from a recorded 2D laser log (MRPT .scans.jsonl), one scan per Period."
    DEFAULT_PERIOD_MS = 250
    IMPLEMENTS = ((LASER, "laserComp"),)
    PARAMS = (
        Param("LogPath", "path", required=True, help="the .scans.jsonl log (relative to this .conf)"),
        Param("LaserID", "str", "laser", "InnerModel node id of the laser (the scans' frame)"),
        Param("Loop", "bool", True, "start again at the end of the log"),
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """The log must be readable and hold scans."""
        try:
            read_laser_log(cfg["LogPath"])
        except (OSError, LaserLogError) as exc:
            raise cfg.error("LogPath", str(exc)) from None

    def start(self) -> None:
        """Load the scans and declare the stream."""
        self.scans = read_laser_log(self.cfg["LogPath"])
        self.index = -1
        self.laser = LaserServant(self.rt, conf=self._conf())
        self.log.info("%d scans of %d beams from %s", len(self.scans), len(self.scans[0].angle),
                      self.cfg["LogPath"])

    def node_id(self) -> str:
        """The laser's InnerModel node."""
        return self.cfg["LaserID"]

    def servant(self, interface: Interface) -> object:
        """Laser is the shared laser servant."""
        return self.laser

    def compute(self) -> None:
        """Publish the next scan."""
        if self.index + 1 >= len(self.scans):
            if not self.cfg["Loop"]:
                return
            self.index = -1
        self.index += 1
        scan = self.scans[self.index]
        header = m.THeader(stampNs=self.rt.clock.now_ns(), nodeId=self.cfg["LaserID"])
        self.laser.publish(m.TLaserData.laser(header=header, angle=scan.angle, dist=scan.dist, state=scan.state))

    def _conf(self) -> m.LaserConfData:
        """The log's beams, field of view and range."""
        scan = self.scans[0]
        n = len(scan.angle)
        res = float(np.mean(np.diff(scan.angle.astype(np.float64))))
        return m.LaserConfData(
            driver="laser-replay", device=self.cfg["LogPath"], staticConf=1, maxMeasures=n,
            maxDegrees=round(np.rad2deg(res * (n - 1))), maxRange=int(scan.max_range), minRange=0,
            iniRange=0, endRange=n - 1, cluster=1, sampleRate=round(1000 / max(self.cfg["Period"], 1)),
            angleRes=res, angleIni=float(scan.angle[0]))


WORKER = LaserReplay


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(LaserReplay, argv)
