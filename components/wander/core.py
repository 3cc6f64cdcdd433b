"""The wander's pure core: per-beam clearance from a scan, and one speed command from it.

Not a navigator: a reactive stand-in so the simulated robot moves before one exists. Unknown
beams count as blocked at ``unknown_clearance`` (an unknown direction is never free), free
beams as clear up to their observed extent; anything malformed is blocked. Deterministic.
Angles rad (0 ahead, + towards +X); a positive rot turns towards +X (clockwise from above).
"""

from __future__ import annotations

import math

import numpy as np

from rclaser.components.lib.robot import Robot, Scan
from rclaser.interfaces import messages as m


def clearance(scan: m.TLaserData | Scan, *, unknown_clearance: float) -> np.ndarray:
    """(N,) mm of free way per beam: hits and remembered at their distance, free up to the observed
    extent, unknown at ``unknown_clearance``; a beam's blind zone (nearer than its ``near`` limit) is
    unknown too, so a beam observed only from farther than ``unknown_clearance`` is clear to that
    much only. A distance that is not finite or >= 0, a near limit that is not finite, or a state that
    is none of these, counts as blocked (0). ValueError if the columns differ in length."""
    dist = np.asarray(scan.dist, dtype=np.float64)
    state = np.asarray(scan.state)
    near = np.asarray(scan.near, dtype=np.float64)
    if not len(scan.angle) == len(dist) == len(state) == len(near):
        raise ValueError(f"scan of {len(scan.angle)} angles, {len(dist)} dists, {len(state)} states, "
                         f"{len(near)} near limits")
    known = np.isin(state, [m.BeamState.HIT, m.BeamState.FREE, m.BeamState.REMEMBERED])
    clear = np.where(known & np.isfinite(dist) & (dist >= 0) & np.isfinite(near), dist, 0.0)
    blind = (state != m.BeamState.REMEMBERED) & (near > unknown_clearance)
    clear = np.where(blind, np.minimum(clear, unknown_clearance), clear)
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


class WanderCore:
    """One wander decision per ``step``, against any ``Robot`` (the bus, or a fake in a test)."""

    def __init__(self, *, safe: float, front: float, max_adv: float, max_rot: float, unknown_clearance: float) -> None:
        self.safe, self.front, self.max_adv, self.max_rot = safe, front, max_adv, max_rot
        self.unknown_clearance = unknown_clearance
        self.turning = 0
        self.stopped = True

    def step(self, robot: Robot) -> str:
        """Command the robot once: stop without a fresh scan or on a malformed one, else the wander's
        speeds. Returns what it did: 'no-scan', 'bad-scan', 'drive' or 'stopped' (already stopped)."""
        scan = robot.scan()
        if scan is None:
            if self.stopped:
                return "stopped"
            self.stopped = robot.stop()
            return "no-scan"
        try:
            clear = clearance(scan, unknown_clearance=self.unknown_clearance)
        except ValueError:
            self.stopped = robot.stop()
            return "bad-scan"
        adv, rot, self.turning = wander_command(np.asarray(scan.angle, dtype=np.float64), clear, turning=self.turning,
                                                safe=self.safe, front=self.front, max_adv=self.max_adv,
                                                max_rot=self.max_rot)
        self.stopped = not robot.change_speeds(adv, rot) and self.stopped
        return "drive"

