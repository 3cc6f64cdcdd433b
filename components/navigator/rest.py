"""What the robot knew around itself when it came to rest, kept while it stays there (pure), so a
robot that waits does not lose what it knew of its blind zone.

Frames and units: base and odometry frames, mm, rad.
"""

from __future__ import annotations

import math

import numpy as np

from rclaser.components.lib.pose import Pose

from .geometry import HIT, REMEMBERED, ScanView


def known_reach(view: ScanView) -> np.ndarray:
    """(N,) mm: how far each beam is known free from the sensor's minimum range out (-inf: not at all)."""
    observed = np.where(view.free_lo <= view.band_to, view.free_hi, -np.inf)
    return np.maximum(view.grid_hi, observed)


class RestMemory:
    """Known-free reach per direction, frozen at the pose where the robot stopped.

    laserrgbd's free-space grid forgets floor seen longer ago than FreeSpaceTime, and cameras that see
    the floor only from ~1.4 m out never see it again from where the robot stands: a robot that waits
    (for a person, for patience) would lose all knowledge of its blind zone and could never move or turn
    again. So, while the robot stays within ``still_mm`` of where it stopped (it may turn), the
    navigator keeps, per direction (odometry frame), how far the floor was known free from the sensor's
    minimum range when it stopped, cut wherever an obstacle has been seen nearer since. It is the grid's
    own knowledge, frozen for as long as the robot does not move; what enters a blind sector unseen
    while it waits is the same risk the grid takes. Leaving the spot forgets it.
    """

    def __init__(self, *, still_mm: float = 30.0) -> None:
        self.still_mm = still_mm
        self.pose: Pose | None = None
        self.world_angle = np.zeros(0)
        self.reach = np.zeros(0)

    def reset(self) -> None:
        """Forget."""
        self.pose = None

    def apply(self, view: ScanView, pose: Pose) -> None:
        """Widen ``view``'s known free space (its grid reach) by what was known here, and learn this view.
        Call once per cycle with the scan's pose."""
        if self.pose is None or math.hypot(pose[0] - self.pose[0], pose[1] - self.pose[1]) > self.still_mm:
            self.pose = pose
            self.world_angle = view.angle + pose[2]
            self.reach = known_reach(view)
            return
        # this view's beams in the frozen directions (nearest frozen beam)
        rel = (view.angle + pose[2] - self.world_angle[0]) % (2 * math.pi)
        order = np.argsort((self.world_angle - self.world_angle[0]) % (2 * math.pi))
        frozen_a = ((self.world_angle - self.world_angle[0]) % (2 * math.pi))[order]
        k = np.clip(np.searchsorted(frozen_a, rel), 0, len(frozen_a) - 1)
        k0 = np.clip(k - 1, 0, len(frozen_a) - 1)
        near_k = np.where(np.abs(frozen_a[k] - rel) < np.abs(frozen_a[k0] - rel), k, k0)
        frozen = self.reach[order][near_k]
        obstacle = np.where((view.state == HIT) | (view.state == REMEMBERED), view.dist, np.inf)
        frozen = np.minimum(frozen, obstacle - 50.0)  # cut where something has been seen since
        view.grid_hi = np.maximum(view.grid_hi, np.where(frozen > view.band_to, frozen, -np.inf))
        # what is known now, in the frozen directions, joins what was (cut by obstacles seen since)
        now = known_reach(view)
        back = np.full(len(self.reach), -np.inf)
        np.maximum.at(back, order[near_k], now)
        cut = np.full(len(self.reach), np.inf)
        np.minimum.at(cut, order[near_k], obstacle - 50.0)
        self.reach = np.minimum(np.maximum(self.reach, back), cut)
