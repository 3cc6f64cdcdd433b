"""wander: a simple scripted wander that drives a DifferentialRobot from a Laser scan.

Not a navigator: a reactive stand-in so the simulated robot moves before one exists, and the
load the simulator benchmark drives. Every Period ms: with no scan newer than MaxScanAge it
stops the base; with something closer than SafeDistance ahead (+-FrontAngle) it turns in
place towards the more open side (keeping that side until the way is clear); otherwise it
advances, slower near obstacles, steering towards the most open direction. Unknown beams
count as blocked at UnknownClearance mm (an unknown direction is never free), free beams as
clear up to their observed extent. Deterministic: the same scans give the same commands.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

import numpy as np

from ...interfaces import messages as m
from ...interfaces.idsl import DIFFERENTIAL_ROBOT, LASER
from ..runtime import Param, ProxyUnavailable, RemoteError, Worker, run_component


def clearance(scan: m.TLaserData, *, unknown_clearance: float) -> np.ndarray:
    """(N,) mm of free way per beam: hits and remembered at their distance, free up to the observed
    extent, unknown at ``unknown_clearance``; a distance that is not finite or >= 0, or a state that
    is none of these, counts as blocked (0). ValueError if angle, dist and state differ in length."""
    dist = np.asarray(scan.dist, dtype=np.float64)
    state = np.asarray(scan.state)
    if not len(scan.angle) == len(dist) == len(state):
        raise ValueError(f"scan of {len(scan.angle)} angles, {len(dist)} dists, {len(state)} states")
    known = np.isin(state, [m.BeamState.HIT, m.BeamState.FREE, m.BeamState.REMEMBERED])
    clear = np.where(known & np.isfinite(dist) & (dist >= 0), dist, 0.0)
    return np.where(state == m.BeamState.UNKNOWN, np.minimum(np.nan_to_num(dist, nan=0.0), unknown_clearance), clear)


def wander_command(angles: np.ndarray, clear: np.ndarray, *, turning: int, safe: float, front: float,
                   max_adv: float, max_rot: float) -> tuple[float, float, int]:
    """(adv mm/s, rot rad/s, turning side) from per-beam clearance; turning: 0, or +1/-1 while turning.

    angles rad (0 ahead, + towards +X); a positive rot turns towards +X (clockwise from above).
    """
    ahead = np.abs(angles) <= front
    front_clear = float(clear[ahead].min()) if ahead.any() else 0.0
    if front_clear < safe or (turning and front_clear < safe + 300.0):
        if not turning:
            right = clear[(angles > 0) & (angles < math.pi / 2)]
            left = clear[(angles < 0) & (angles > -math.pi / 2)]
            turning = 1 if (right.mean() if right.size else 0.0) >= (left.mean() if left.size else 0.0) else -1
        return 0.0, turning * max_rot, turning
    wide = np.flatnonzero(np.abs(angles) <= 2 * front)
    if wide.size:  # the most open direction; among equals the one nearest ahead
        most = wide[clear[wide] >= clear[wide].max()]
        best = float(angles[most[np.argmin(np.abs(angles[most]))]])
    else:
        best = 0.0
    adv = max_adv * min(1.0, (front_clear - safe) / 1000.0 + 0.3)
    return adv, float(np.clip(0.8 * best, -max_rot, max_rot)), 0


class Wander(Worker):
    """Drives a DifferentialRobot by a reactive wander on a Laser scan."""

    NAME = "wander"
    HELP = "Scripted reactive wander: drive a DifferentialRobot away from what a Laser sees."
    DEFAULT_PERIOD_MS = 100
    PARAMS = (
        Param("LaserProxy", "str", "laserrgbd", "the Laser component whose scan stream it follows"),
        Param("DifferentialRobotProxy", "str", "simulator", "the base it drives"),
        Param("SafeDistance", "float", 700.0, "turn in place when an obstacle is closer than this ahead, mm", min=1),
        Param("FrontAngle", "float", 0.45, "half-width of the sector counted as ahead, rad", min=0.05, max=math.pi),
        Param("MaxAdvance", "float", 400.0, "advance speed in the open, mm/s", min=1),
        Param("MaxRotation", "float", 0.6, "turning speed, rad/s", min=0.01),
        Param("UnknownClearance", "float", 400.0, "an unknown beam counts as blocked this far, mm", min=0),
        Param("MaxScanAge", "int", 500, "stop the base when the newest scan is older, ms", min=1),
    )

    def start(self) -> None:
        """Follow the scan stream; get a proxy to the base."""
        self.base = self.rt.proxy(DIFFERENTIAL_ROBOT, self.cfg["DifferentialRobotProxy"])
        self.scan: m.TLaserData | None = None
        self.scan_s = -math.inf
        self.turning = 0
        self.stopped = True
        self.rt.subscribe(self.cfg["LaserProxy"], LASER, "pushLaserData", self._on_scan, with_arrival=True)

    def stop(self) -> None:
        """Leave the base stopped (best effort: the base's watchdog stops it anyway)."""
        try:
            self.base.stopBase()
        except (ProxyUnavailable, RemoteError) as exc:
            self.log.info("could not stop the base on exit: %s", exc)

    def _on_scan(self, scan: m.TLaserData, arrival_s: float) -> None:
        self.scan, self.scan_s = scan, arrival_s

    def compute(self) -> None:
        """One command: stop without a fresh scan, else the wander's speeds."""
        cfg = self.cfg
        try:
            if self.scan is None or (self.rt.clock.monotonic() - self.scan_s) * 1000 > cfg["MaxScanAge"]:
                if not self.stopped:
                    self.log.warning("no fresh scan from %s: stopping the base", cfg["LaserProxy"])
                    self.base.stopBase()
                    self.stopped = True
                return
            try:
                clear = clearance(self.scan, unknown_clearance=cfg["UnknownClearance"])
            except ValueError as exc:  # a malformed scan: stop, never drive on it
                self.rt.drop("scan", exc)
                self.base.stopBase()
                self.stopped = True
                return
            adv, rot, self.turning = wander_command(
                np.asarray(self.scan.angle, dtype=np.float64), clear, turning=self.turning, safe=cfg["SafeDistance"],
                front=cfg["FrontAngle"], max_adv=cfg["MaxAdvance"], max_rot=cfg["MaxRotation"])
            self.base.setSpeedBase(adv=adv, rot=rot)
            self.stopped = False
        except (ProxyUnavailable, RemoteError) as exc:
            self.rt.drop("base-unavailable", exc)


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(Wander, argv)


if __name__ == "__main__":
    sys.exit(main())
