"""The shapes of a simulator world and their ground-plane footprints.

Units and frames as RoboComp's InnerModel: millimetres and radians; the ground plane is X
(right) / Z (forward), Y up. An angle ``alpha`` is a rotation about Y (``p_parent =
Ry(alpha)·p``, ``Ry(a) = [[c, 0, s], [0, 1, 0], [-s, 0, c]]``), so a heading alpha points
along ``(x, z) = (sin alpha, cos alpha)``: positive is clockwise seen from above. A shape's
local X axis (its ``width``) is ``(cos alpha, -sin alpha)``, its local Z axis (its
``depth``) ``(sin alpha, cos alpha)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Default robot footprint, width × depth in mm.
DEFAULT_FOOTPRINT = (500.0, 500.0)
#: Touching counts as a collision: a gap below this (mm) is contact.
CONTACT_EPS = 1e-6

Point = tuple[float, float]
Region = tuple[float, float, float, float]


class WorldError(ValueError):
    """A bad world: unreadable or malformed file, schema violation, BARN index out of range."""

    def __init__(self, message: str, *, path: str | None = None, key: str | None = None,
                 line: int | None = None) -> None:
        where = path or "<world>"
        if line:
            where += f":{line}"
        super().__init__(f"{where}: {key + ': ' if key else ''}{message}")
        self.path, self.key, self.line = path, key, line



@dataclass(frozen=True, kw_only=True)
class Box:
    """A box standing on the floor (base at height y), width along its local X, depth along Z."""

    x: float
    z: float
    alpha: float = 0.0
    width: float
    depth: float
    height: float
    y: float = 0.0


@dataclass(frozen=True, kw_only=True)
class Cylinder:
    """An upright cylinder on the floor."""

    x: float
    z: float
    radius: float
    height: float


@dataclass(frozen=True, kw_only=True)
class Table:
    """A slab (top at top_height, top_thickness thick) on four square legs of side ``leg`` at its corners."""

    x: float
    z: float
    alpha: float = 0.0
    width: float
    depth: float
    top_height: float = 740.0
    top_thickness: float = 40.0
    leg: float = 40.0


@dataclass(frozen=True, kw_only=True)
class Pit:
    """A rectangular hole in the floor, pit_depth deep: a negative obstacle."""

    x: float
    z: float
    alpha: float = 0.0
    width: float
    depth: float
    pit_depth: float = 300.0


@dataclass(frozen=True, kw_only=True)
class Wall:
    """A polyline wall on the floor, ``thickness`` wide, centred on the polyline."""

    points: tuple[Point, ...]
    thickness: float = 100.0
    height: float = 2000.0


Shape = Box | Cylinder | Table | Pit | Wall


@dataclass(frozen=True, kw_only=True, eq=False)
class Polygon:
    """A convex obstacle footprint in the ground plane: ``points`` (N, 2) as (x, z), counter-clockwise
    or clockwise; spans heights [y0, y1] (a pit: [-pit_depth, 0]). kind: box, table_top, table_leg,
    wall, pit."""

    points: np.ndarray
    kind: str
    y0: float
    y1: float


@dataclass(frozen=True, kw_only=True)
class Circle:
    """A circular obstacle footprint (a cylinder, a wall joint), spanning heights [y0, y1]."""

    x: float
    z: float
    radius: float
    kind: str
    y0: float
    y1: float


Outline = Polygon | Circle


def rect_corners(x: float, z: float, alpha: float, width: float, depth: float) -> np.ndarray:
    """The 4 corners (x, z) of a width × depth rectangle centred at (x, z) with heading alpha."""
    c, s = math.cos(alpha), math.sin(alpha)
    ux, uz = np.array([c, -s]), np.array([s, c])
    hw, hd = width / 2.0, depth / 2.0
    centre = np.array([x, z], dtype=float)
    return np.array([centre + sx * hw * ux + sz * hd * uz for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))])

