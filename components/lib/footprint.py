"""The robot's footprint, its one owner (as nav2's footprint): a rectangle or a disc centred on the base origin, and
the geometry every user of it needs (its outline, its sweep radius, the distance to its edge, containment).

Frames and units: the base frame (x right, z forward, mm); angles in RoboComp's laser convention (rad, 0 ahead,
positive towards +X).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True)
class Footprint:
    """The robot's footprint centred on the base origin: a width (X) x depth (Z) rectangle, mm, or a
    disc of ``radius`` mm when radius > 0."""

    width: float = 500.0
    depth: float = 500.0
    radius: float = 0.0

    @property
    def sweep_radius(self) -> float:
        """The radius the footprint sweeps turning in place, mm (354 for 500 x 500)."""
        return self.radius if self.radius > 0 else math.hypot(self.width / 2, self.depth / 2)

    @property
    def half_width(self) -> float:
        """Half the footprint's width across its motion, mm (the radius for a disc)."""
        return self.radius if self.radius > 0 else self.width / 2

    @property
    def front(self) -> float:
        """The distance from the centre to the front edge, mm."""
        return self.radius if self.radius > 0 else self.depth / 2

    def outline(self, *, margin: float = 0.0, step: float = 40.0) -> np.ndarray:
        """(P, 2) points (x, z) mm on the footprint's edge grown by ``margin`` mm, at most ``step`` mm apart
        (computed once per footprint and margin; read-only)."""
        return _outline(self.width, self.depth, self.radius, float(margin), float(step))

    def contains(self, x: np.ndarray, z: np.ndarray, *, margin: float = 0.0) -> np.ndarray:
        """(N,) bool: points (x, z) mm inside the footprint grown by ``margin`` mm (base frame)."""
        if self.radius > 0:
            return np.hypot(x, z) <= self.radius + margin
        return (np.abs(x) <= self.width / 2 + margin) & (np.abs(z) <= self.depth / 2 + margin)

    def clearance(self, x: np.ndarray, z: np.ndarray) -> float:
        """mm from the footprint's edge to the nearest of the base-frame points (x, z) mm (inf: none)."""
        if not np.size(x):
            return math.inf
        return float(np.min(np.hypot(x, z) - self.edge_distance(np.arctan2(x, z))))

    def edge_distance(self, angle: np.ndarray) -> np.ndarray:
        """(N,) mm from the centre to the footprint's edge along each angle (rad, laser convention)."""
        if self.radius > 0:
            return np.full(np.shape(angle), self.radius)
        s, c = np.abs(np.sin(angle)), np.abs(np.cos(angle))
        with np.errstate(divide="ignore"):
            return np.minimum(np.where(s > 1e-9, self.width / 2 / s, np.inf),
                              np.where(c > 1e-9, self.depth / 2 / c, np.inf))


@functools.lru_cache(maxsize=64)
def _outline(width: float, depth: float, radius: float, margin: float, step: float) -> np.ndarray:
    if radius > 0:
        r = radius + margin
        n = max(12, int(math.ceil(2 * math.pi * r / step)))
        a = np.arange(n) * (2 * math.pi / n)
        out = np.stack([r * np.sin(a), r * np.cos(a)], axis=1)
    else:
        hx, hz = width / 2 + margin, depth / 2 + margin
        nx, nz = max(2, int(math.ceil(2 * hx / step)) + 1), max(2, int(math.ceil(2 * hz / step)) + 1)
        xs, zs = np.linspace(-hx, hx, nx), np.linspace(-hz, hz, nz)
        out = np.concatenate([np.stack([xs, np.full(nx, hz)], 1), np.stack([xs, np.full(nx, -hz)], 1),
                              np.stack([np.full(nz, hx), zs], 1), np.stack([np.full(nz, -hx), zs], 1)])
    out.setflags(write=False)
    return out
