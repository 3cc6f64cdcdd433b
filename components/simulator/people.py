"""Moving people: upright cylinders walking between random waypoints, pausing, turning and
sometimes stepping into the robot's path (the paper's Fig. 9), in the ground plane of ``lib/world``
(shapes.py): (x, z) mm. Pure and seeded.
"""

from __future__ import annotations

import math

import numpy as np

from rclaser.components.lib.world import World, rect_corners

#: Chance that a new waypoint lies across the robot's path.
CROSS_PROBABILITY = 0.25
#: Tries to find a reachable waypoint before pausing again.
WAYPOINT_TRIES = 20
#: A person within this gap of the robot is in contact, mm (a walker stops within one stride of it).
CONTACT_MARGIN = 20.0


def circle_touches_rect(cx: float, cz: float, r: float, x: float, z: float, alpha: float,
                        width: float, depth: float) -> bool:
    """True if a circle (cx, cz, r) touches or overlaps a width x depth rectangle at (x, z, alpha)."""
    c, s = math.cos(alpha), math.sin(alpha)
    dx, dz = cx - x, cz - z
    lx, lz = dx * c - dz * s, dx * s + dz * c  # along the rectangle's local X (c, -s) and Z (s, c)
    gx = lx - max(-width / 2, min(width / 2, lx))
    gz = lz - max(-depth / 2, min(depth / 2, lz))
    return gx * gx + gz * gz <= r * r


class PeopleWalkers:
    """The people of a world: positions (P, 2) mm, each walking, pausing or blocked.

    A person walks straight to its waypoint at its own speed (drawn from the world's range, mm/s), pauses
    there, then picks another waypoint: one where it fits and whose straight path is clear of the static
    obstacles; with probability ``cross_probability`` a point just ahead of the robot instead. A person
    never walks through an obstacle, another person or the robot: blocked, it stops (within a stride: in
    contact when it was the robot) and picks a new waypoint.
    """

    def __init__(self, world: World, *, seed: int = 0, footprint: tuple[float, float] = (500.0, 500.0)) -> None:
        self.world = world
        self.footprint = footprint
        spec = world.people
        self.radius = spec.radius if spec else 0.0
        self.height = spec.height if spec else 0.0
        starts = world.people_starts(footprint=footprint)
        n = len(starts)
        self.rng = np.random.default_rng([spec.seed if spec else 0, seed])
        self.pos = np.array(starts, dtype=float).reshape(n, 2)
        self.target = self.pos.copy()
        lo, hi = spec.speed if spec else (0.0, 0.0)
        self.speed = self.rng.uniform(lo, hi, n) if n else np.zeros(0)
        self.pause_range = spec.pause if spec else (0.0, 0.0)
        self.resume_s = self.rng.uniform(*self.pause_range, n) if n else np.zeros(0)
        self.walking = np.zeros(n, dtype=bool)

    def __len__(self) -> int:
        return len(self.pos)

    def _clear_path(self, a: np.ndarray, b: np.ndarray) -> bool:
        steps = max(1, int(np.hypot(*(b - a)) // 100.0))
        return not any(self.world.circle_collides(*(a + (b - a) * k / steps), self.radius) for k in range(steps + 1))

    def _new_waypoint(self, i: int, robot: tuple[float, float, float]) -> None:
        x0, z0, x1, z1 = self.world.people_region()
        r = self.radius
        for _ in range(WAYPOINT_TRIES):
            if self.rng.random() < CROSS_PROBABILITY:  # a point 1-2 m ahead of the robot
                ahead = self.rng.uniform(1000.0, 2000.0)
                side = self.rng.uniform(-800.0, 800.0)
                rx, rz, ra = robot
                goal = np.array([rx + ahead * math.sin(ra) + side * math.cos(ra),
                                 rz + ahead * math.cos(ra) - side * math.sin(ra)])
            else:
                goal = np.array([self.rng.uniform(x0 + r, x1 - r), self.rng.uniform(z0 + r, z1 - r)])
            if not (x0 + r <= goal[0] <= x1 - r and z0 + r <= goal[1] <= z1 - r):
                continue
            if self._clear_path(self.pos[i], goal):
                self.target[i] = goal
                self.walking[i] = True
                return
        self.walking[i] = False

    def _blocked(self, i: int, p: np.ndarray, robot: tuple[float, float, float]) -> bool:
        if self.world.circle_collides(p[0], p[1], self.radius):
            return True
        others = np.delete(self.pos, i, axis=0)
        if len(others) and np.any(np.hypot(*(others - p).T) < 2 * self.radius):
            return True
        return circle_touches_rect(p[0], p[1], self.radius, *robot, *self.footprint)

    def step(self, dt: float, *, now_s: float, robot: tuple[float, float, float]) -> None:
        """Advance dt s (ending at now_s) with the robot at ``robot`` (x, z, alpha)."""
        for i in range(len(self.pos)):
            if not self.walking[i]:
                if now_s >= self.resume_s[i]:
                    self._new_waypoint(i, robot)
                    if not self.walking[i]:
                        self.resume_s[i] = now_s + 1.0
                continue
            delta = self.target[i] - self.pos[i]
            dist = float(np.hypot(*delta))
            stride = self.speed[i] * dt
            nxt = self.target[i].copy() if dist <= stride else self.pos[i] + delta * (stride / dist)
            if self._blocked(i, nxt, robot):
                self.walking[i] = False
                self.resume_s[i] = now_s + float(self.rng.uniform(0.5, 1.5))
                continue
            self.pos[i] = nxt
            if dist <= stride:  # arrived: pause, then a new waypoint
                self.walking[i] = False
                self.resume_s[i] = now_s + float(self.rng.uniform(*self.pause_range))

    def touching(self, robot: tuple[float, float, float]) -> list[int]:
        """Indices of the people in contact with the robot's footprint (within CONTACT_MARGIN)."""
        return [i for i, (px, pz) in enumerate(self.pos)
                if circle_touches_rect(px, pz, self.radius + CONTACT_MARGIN, *robot, *self.footprint)]

    def overlapping(self, robot: tuple[float, float, float]) -> bool:
        """True if any person overlaps the footprint (the robot may not move there)."""
        return any(circle_touches_rect(px, pz, self.radius, *robot, *self.footprint) for px, pz in self.pos)


__all__ = ["PeopleWalkers", "circle_touches_rect", "rect_corners"]
