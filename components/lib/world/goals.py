"""Random goals a robot can reach, for missions and experiments (pure; seeded): ``GoalSampler``.
People are not considered (they move).

Frames and units: the world frame, mm.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .model import World


class GoalSampler:
    """Draws reachable goals in ``world`` for a footprint (width, depth mm).

    A goal is drawn as the paper draws them, uniformly over the arena, and kept only where the robot
    can get to with ``clearance`` mm to spare on every side (the navigator's SafetyDistance: it stops
    that far from anything): on a grid of ``cell`` mm, a cell is *open* when a disc of the footprint's
    sweep radius (the robot may have to turn there) plus the clearance, centred on it, touches no
    static obstacle and stays inside the arena; goals are drawn among the open cells connected
    (4-neighbours) to the robot's cell, at least ``min_distance`` mm from the robot, and where the
    footprint grown by the clearance on each side fits. (A 500 x 500 mm robot with 100 mm: passages of
    908 mm and more.)
    """

    def __init__(self, world: World, *, footprint: tuple[float, float] = (500.0, 500.0), cell: float = 100.0,
                 seed: int = 0, clearance: float = 0.0) -> None:
        self.world, self.cell = world, cell
        self.footprint = (footprint[0] + 2 * clearance, footprint[1] + 2 * clearance)  # where a goal must fit
        self.rng = np.random.default_rng(seed)
        radius = math.hypot(footprint[0] / 2, footprint[1] / 2) + clearance
        x0, z0, x1, z1 = world.arena.bounds
        self.x0, self.z0 = x0, z0
        self.nx, self.nz = max(1, int((x1 - x0) // cell)), max(1, int((z1 - z0) // cell))
        xs = x0 + (np.arange(self.nx) + 0.5) * cell
        zs = z0 + (np.arange(self.nz) + 0.5) * cell
        self.centres = (xs, zs)
        self.open = np.array([[not world.circle_collides(float(x), float(z), radius) for z in zs] for x in xs])

    def _cell(self, x: float, z: float) -> tuple[int, int]:
        return (min(self.nx - 1, max(0, int((x - self.x0) // self.cell))),
                min(self.nz - 1, max(0, int((z - self.z0) // self.cell))))

    def reachable(self, x: float, z: float) -> np.ndarray:
        """(nx, nz) bool: the open cells connected to the open cell nearest (x, z) mm."""
        i, k = self._cell(x, z)
        if not self.open[i, k]:
            opened = np.argwhere(self.open)
            if opened.size == 0:
                return np.zeros_like(self.open)
            i, k = (int(v) for v in opened[np.argmin(np.hypot(opened[:, 0] - i, opened[:, 1] - k))])
        seen = np.zeros_like(self.open)
        seen[i, k] = True
        todo = deque([(i, k)])
        while todo:
            a, b = todo.popleft()
            for c, d in ((a + 1, b), (a - 1, b), (a, b + 1), (a, b - 1)):
                if 0 <= c < self.nx and 0 <= d < self.nz and self.open[c, d] and not seen[c, d]:
                    seen[c, d] = True
                    todo.append((c, d))
        return seen

    def draw(self, x: float, z: float, *, min_distance: float = 1500.0) -> tuple[float, float] | None:
        """A goal (x, z) mm reachable from (x, z), at least min_distance away (None: there is none)."""
        cells = np.argwhere(self.reachable(x, z))
        if cells.size == 0:
            return None
        xs, zs = self.centres
        for _ in range(200):
            a, b = cells[self.rng.integers(len(cells))]
            gx = float(xs[a] + self.rng.uniform(-0.5, 0.5) * self.cell)
            gz = float(zs[b] + self.rng.uniform(-0.5, 0.5) * self.cell)
            if math.hypot(gx - x, gz - z) >= min_distance and self.world.goal_fits(gx, gz, footprint=self.footprint):
                return gx, gz
        return None
