"""Exact ground-plane collision tests of a world's obstacles: every footprint as oriented rectangles
and circles, tested against a rectangle (the robot) by separating axes and against a circle (a person)
by closest points, vectorised over the obstacles with a bounding-circle broad phase. Frames and units
of ``shapes.py``."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .shapes import CONTACT_EPS, Box, Circle, Cylinder, Pit, Region, Shape, Table, Wall


@dataclass(frozen=True)
class _Obb:
    """An oriented rectangle, the internal form of every polygon footprint (for the vectorised tests)."""

    x: float
    z: float
    alpha: float
    width: float
    depth: float
    kind: str
    y0: float
    y1: float


def _shape_parts(shape: Shape) -> tuple[list[_Obb], list[Circle]]:
    """A shape's footprint as oriented rectangles and circles."""
    if isinstance(shape, Box):
        return [_Obb(shape.x, shape.z, shape.alpha, shape.width, shape.depth, "box", shape.y,
                     shape.y + shape.height)], []
    if isinstance(shape, Cylinder):
        return [], [Circle(x=shape.x, z=shape.z, radius=shape.radius, kind="cylinder", y0=0.0, y1=shape.height)]
    if isinstance(shape, Pit):
        return [_Obb(shape.x, shape.z, shape.alpha, shape.width, shape.depth, "pit", -shape.pit_depth, 0.0)], []
    if isinstance(shape, Table):
        c, s = math.cos(shape.alpha), math.sin(shape.alpha)
        under = shape.top_height - shape.top_thickness
        rects = [_Obb(shape.x, shape.z, shape.alpha, shape.width, shape.depth, "table_top", under, shape.top_height)]
        ox, oz = (shape.width - shape.leg) / 2.0, (shape.depth - shape.leg) / 2.0
        for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            lx, lz = sx * ox, sz * oz
            rects.append(_Obb(shape.x + c * lx + s * lz, shape.z - s * lx + c * lz, shape.alpha, shape.leg, shape.leg,
                              "table_leg", 0.0, under))
        return rects, []
    if isinstance(shape, Wall):
        rects, circles = [], []
        pts = shape.points
        for (x0, z0), (x1, z1) in zip(pts[:-1], pts[1:], strict=True):
            length = math.hypot(x1 - x0, z1 - z0)
            if length == 0.0:
                continue
            rects.append(_Obb((x0 + x1) / 2, (z0 + z1) / 2, math.atan2(x1 - x0, z1 - z0), shape.thickness, length,
                              "wall", 0.0, shape.height))
        for x, z in pts[1:-1]:  # round joints so a bend leaves no gap
            circles.append(Circle(x=x, z=z, radius=shape.thickness / 2, kind="wall", y0=0.0, y1=shape.height))
        return rects, circles
    raise TypeError(f"not a shape: {shape!r}")


class Geometry:
    """Every static obstacle as arrays: oriented rectangles (centre, axes, half sizes) and circles."""

    def __init__(self, shapes: Iterable[Shape]) -> None:
        self.rects: list[_Obb] = []
        self.circles: list[Circle] = []
        for shape in shapes:
            rects, circles = _shape_parts(shape)
            self.rects += rects
            self.circles += circles
        r = self.rects
        self.rc = np.array([[o.x, o.z] for o in r], dtype=float).reshape(-1, 2)
        a = np.array([o.alpha for o in r], dtype=float)
        self.rux = np.stack([np.cos(a), -np.sin(a)], axis=1).reshape(-1, 2)
        self.ruz = np.stack([np.sin(a), np.cos(a)], axis=1).reshape(-1, 2)
        self.rh = np.array([[o.width / 2, o.depth / 2] for o in r], dtype=float).reshape(-1, 2)
        self.cc = np.array([[c.x, c.z] for c in self.circles], dtype=float).reshape(-1, 2)
        self.cr = np.array([c.radius for c in self.circles], dtype=float)
        self._centres = np.concatenate([self.rc, self.cc])  # broad phase: bounding circles
        self._bound = np.concatenate([np.hypot(self.rh[:, 0], self.rh[:, 1]), self.cr])

    def rect_hits(self, x: float, z: float, alpha: float, width: float, depth: float) -> np.ndarray:
        """Per obstacle, True where a width × depth rectangle at (x, z, alpha) touches or overlaps it."""
        c, s = math.cos(alpha), math.sin(alpha)
        ax, az = np.array([c, -s]), np.array([s, c])
        hx, hz = width / 2.0, depth / 2.0
        reach = math.hypot(hx, hz) + CONTACT_EPS
        if not self._near(x, z, reach).any():  # broad phase: nothing within the bounding circles
            return np.zeros(len(self.rc) + len(self.cc), dtype=bool)
        rect_hit = np.zeros(0, dtype=bool)
        if len(self.rc):
            t = self.rc - np.array([x, z])
            separated = np.zeros(len(self.rc), dtype=bool)
            axes = [np.broadcast_to(ax, self.rc.shape), np.broadcast_to(az, self.rc.shape), self.rux, self.ruz]
            for axis in axes:  # separating axis test: the 4 edge normals of the two rectangles
                dist = np.abs(np.sum(t * axis, axis=1))
                radius = (hx * np.abs(axis @ ax) + hz * np.abs(axis @ az)
                          + self.rh[:, 0] * np.abs(np.sum(self.rux * axis, axis=1))
                          + self.rh[:, 1] * np.abs(np.sum(self.ruz * axis, axis=1)))
                separated |= dist > radius + CONTACT_EPS
            rect_hit = ~separated
        circle_hit = np.zeros(0, dtype=bool)
        if len(self.cc):
            d = self.cc - np.array([x, z])
            lx, lz = d @ ax, d @ az
            gx, gz = lx - np.clip(lx, -hx, hx), lz - np.clip(lz, -hz, hz)
            circle_hit = gx * gx + gz * gz <= (self.cr + CONTACT_EPS) ** 2
        return np.concatenate([rect_hit, circle_hit])

    def _near(self, x: float, z: float, reach: float) -> np.ndarray:
        """Per obstacle, True where its bounding circle comes within ``reach`` of (x, z)."""
        if self._centres.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        d2 = (self._centres[:, 0] - x) ** 2 + (self._centres[:, 1] - z) ** 2
        return d2 <= (self._bound + reach) ** 2

    def circle_hits(self, x: float, z: float, radius: float) -> np.ndarray:
        """Per obstacle, True where a circle of ``radius`` at (x, z) touches or overlaps it."""
        if not self._near(x, z, radius + CONTACT_EPS).any():
            return np.zeros(len(self.rc) + len(self.cc), dtype=bool)
        rect_hit = np.zeros(0, dtype=bool)
        if len(self.rc):
            d = np.array([x, z]) - self.rc
            lx, lz = np.sum(d * self.rux, axis=1), np.sum(d * self.ruz, axis=1)
            gx = lx - np.clip(lx, -self.rh[:, 0], self.rh[:, 0])
            gz = lz - np.clip(lz, -self.rh[:, 1], self.rh[:, 1])
            rect_hit = gx * gx + gz * gz <= (radius + CONTACT_EPS) ** 2
        circle_hit = np.zeros(0, dtype=bool)
        if len(self.cc):
            circle_hit = np.hypot(*(self.cc - np.array([x, z])).T) <= self.cr + radius + CONTACT_EPS
        return np.concatenate([rect_hit, circle_hit])


def inside(region: Region, points: np.ndarray) -> bool:
    x0, z0, x1, z1 = region
    return bool(np.all((points[:, 0] >= x0 - CONTACT_EPS) & (points[:, 0] <= x1 + CONTACT_EPS)
                       & (points[:, 1] >= z0 - CONTACT_EPS) & (points[:, 1] <= z1 + CONTACT_EPS)))

