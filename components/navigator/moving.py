"""Moving obstacles, told from consecutive scans, so the robot yields to people (pure; no clock).

The safety rule (``safety.py``) assumes the world stands still while the robot stops; a person
walking at 1.2 m/s covers a metre in the time a robot takes to notice and brake. So the navigator
stops for what moves: each scan's hit points are put in the odometry frame and compared with the
previous scan's; a point farther than ``still_mm`` from every previous point has moved (a static
surface's points reappear where they were, to the beam spacing; the robot's own motion is taken
out by the odometry). When a moved point lies within ``yield_mm`` of the footprint's edge ahead of
the robot (within ``front`` rad of its heading), or within ``close_mm`` anywhere, the robot yields:
it stops and waits (a person walking into a stopped robot is not the navigator's fault).

Frames and units: base and odometry frames, mm, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.pose import Pose, to_parent

from .geometry import HIT, Footprint, ScanView


@dataclass(frozen=True, kw_only=True)
class YieldParams:
    """still_mm: a point that moved less is static; yield_mm ahead (within front rad), close_mm anywhere
    (from the footprint's edge); window_mm: points farther from the robot are not compared."""

    still_mm: float = 80.0
    yield_mm: float = 900.0
    close_mm: float = 400.0
    front: float = 1.2
    window_mm: float = 2500.0


class MovingObstacles:
    """Remembers the previous scan's hit points (odometry frame) and tells which current ones moved."""

    def __init__(self, params: YieldParams = YieldParams()) -> None:
        self.p = params
        self.previous: np.ndarray | None = None  # (P, 2) odometry frame

    def reset(self) -> None:
        """Forget the previous scan."""
        self.previous = None

    def update(self, view: ScanView, pose: Pose, footprint: Footprint) -> tuple[bool, float]:
        """Learn this scan (taken at ``pose``); whether to yield, and the nearest moving point's distance
        from the footprint's edge (mm; inf: none)."""
        hit = (view.state == HIT) & (view.dist < self.p.window_mm)
        a, d = view.angle[hit], view.dist[hit]
        bx, bz = d * np.sin(a), d * np.cos(a)
        ox, oz = to_parent(pose, bx, bz)
        now = np.stack([ox, oz], axis=1)
        before, self.previous = self.previous, now
        if before is None or now.size == 0:
            return False, math.inf
        if before.size == 0:
            moved = np.ones(len(now), bool)
        else:
            d2 = ((now[:, None, :] - before[None, :, :]) ** 2).sum(axis=2)
            moved = d2.min(axis=1) > self.p.still_mm ** 2
        if not moved.any():
            return False, math.inf
        gap = d[moved] - footprint.edge_distance(a[moved])
        ahead = np.abs(a[moved]) <= self.p.front
        nearest = float(gap.min())
        return bool(((gap < self.p.yield_mm) & ahead).any() or (gap < self.p.close_mm).any()), nearest
