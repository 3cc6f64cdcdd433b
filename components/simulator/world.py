"""Simulator worlds: a documented YAML format, checked against its schema at load, and the
ground-plane geometry the simulator and the checks need.

Units and frames as RoboComp's InnerModel: millimetres and radians; the ground plane is X
(right) / Z (forward), Y up. An angle ``alpha`` is a rotation about Y (``p_parent =
Ry(alpha)·p``, ``Ry(a) = [[c, 0, s], [0, 1, 0], [-s, 0, c]]``), so a heading alpha points
along ``(x, z) = (sin alpha, cos alpha)``: positive is clockwise seen from above. A shape's
local X axis (its ``width``) is ``(cos alpha, -sin alpha)``, its local Z axis (its
``depth``) ``(sin alpha, cos alpha)``.

The YAML format (every key is checked; unknown keys are errors)::

    name: arena5x5                      # str (default: the file's stem)
    arena: {width: 5000, depth: 5000}   # mm, centred at (x, z) (default 0, 0); walls: true
    robot: {x: 0, z: -1500, alpha: 0}   # start pose, mm / rad
    shapes:                             # optional list
      - {type: box, x: 0, z: 1500, alpha: 0, width: 1400, depth: 200, height: 800, y: 0}
      - {type: cylinder, x: 1700, z: -300, radius: 100, height: 1500}
      - {type: table, x: -1500, z: -1200, alpha: 0.3, width: 1200, depth: 700,
         top_height: 740, top_thickness: 40, leg: 40}
      - {type: pit, x: 1500, z: 1500, alpha: 0, width: 800, depth: 600, pit_depth: 300}
      - {type: wall, points: [[-2000, 0], [0, 0], [0, 1000]], thickness: 100, height: 2000}
    people: {count: 2, speed: [500, 1200], region: [-2000, -2000, 2000, 2000],
             radius: 250, height: 1700, pause: [0, 3], seed: 0}       # optional
    goals: {count: 10, min_distance: 1500, region: [x0, z0, x1, z1], seed: 0}   # optional
    # or goals: [[x, z], [x, z], ...]

Errors are ``WorldError`` (a ``ValueError``) naming the file and the key path, e.g.
``arena5x5.yaml: shapes[2].width: must be > 0, got -3``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import yaml

#: Folder of the shipped worlds (``load_world("arena5x5")``).
WORLDS_DIR = Path(__file__).resolve().parent / "worlds"
#: The BARN benchmark's worlds: ``../shared/data/barn/barn_worlds.json`` next to the repository.
DEFAULT_BARN = Path(__file__).resolve().parents[3] / "shared" / "data" / "barn" / "barn_worlds.json"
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


# ----------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True, kw_only=True)
class Arena:
    """The floor rectangle centred at (x, z): X in [x - width/2, x + width/2], Z likewise."""

    width: float
    depth: float
    walls: bool = True
    x: float = 0.0
    z: float = 0.0

    @property
    def bounds(self) -> Region:
        """(x0, z0, x1, z1) of the floor."""
        return (self.x - self.width / 2, self.z - self.depth / 2, self.x + self.width / 2, self.z + self.depth / 2)


@dataclass(frozen=True, kw_only=True)
class Pose:
    """A ground-plane pose: position mm, heading alpha rad (facing (sin alpha, cos alpha))."""

    x: float
    z: float
    alpha: float = 0.0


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


@dataclass(frozen=True, kw_only=True)
class People:
    """Moving people: ``count`` upright cylinders walking in ``region`` (x0, z0, x1, z1)."""

    count: int
    speed: tuple[float, float] = (500.0, 1200.0)
    region: Region | None = None
    radius: float = 250.0
    height: float = 1700.0
    pause: tuple[float, float] = (0.0, 3.0)
    seed: int = 0


@dataclass(frozen=True, kw_only=True)
class GoalRules:
    """Random goals: ``count`` goals in ``region`` (default the arena), each at least ``min_distance``
    from the previous one (the first from the robot start), where the robot fits; seeded."""

    count: int
    min_distance: float = 0.0
    region: Region | None = None
    seed: int = 0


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


Footprint = Polygon | Circle


def rect_corners(x: float, z: float, alpha: float, width: float, depth: float) -> np.ndarray:
    """The 4 corners (x, z) of a width × depth rectangle centred at (x, z) with heading alpha."""
    c, s = math.cos(alpha), math.sin(alpha)
    ux, uz = np.array([c, -s]), np.array([s, c])
    hw, hd = width / 2.0, depth / 2.0
    centre = np.array([x, z], dtype=float)
    return np.array([centre + sx * hw * ux + sz * hd * uz for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))])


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


class _Geometry:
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


def _inside(region: Region, points: np.ndarray) -> bool:
    x0, z0, x1, z1 = region
    return bool(np.all((points[:, 0] >= x0 - CONTACT_EPS) & (points[:, 0] <= x1 + CONTACT_EPS)
                       & (points[:, 1] >= z0 - CONTACT_EPS) & (points[:, 1] <= z1 + CONTACT_EPS)))


@dataclass(frozen=True, kw_only=True)
class World:
    """A simulated world: the arena, static shapes, moving people, the robot's start and its goals.

    ``goals`` is a tuple of explicit (x, z) goals or ``GoalRules`` (see ``goal_points``). ``meta`` holds
    extra facts (BARN: index, reference path length in mm, rules). ``source`` is the file it came from.
    """

    name: str
    arena: Arena
    robot: Pose
    shapes: tuple[Shape, ...] = ()
    people: People | None = None
    goals: tuple[Point, ...] | GoalRules = ()
    meta: dict[str, Any] = field(default_factory=dict, compare=False)
    source: str = ""

    @cached_property
    def _geometry(self) -> _Geometry:
        return _Geometry(self.shapes)

    def obstacle_footprints(self) -> list[Footprint]:
        """Every static obstacle's footprint in the ground plane: boxes, table tops AND table legs, cylinders,
        walls (one rectangle per segment, a circle at each bend) and pits (kind ``pit``). Arena walls are not
        included (they are the outside of ``arena.bounds``)."""
        geo = self._geometry
        polys: list[Footprint] = [Polygon(points=rect_corners(o.x, o.z, o.alpha, o.width, o.depth), kind=o.kind,
                                          y0=o.y0, y1=o.y1) for o in geo.rects]
        return polys + list(geo.circles)

    def collides(self, x: float, z: float, alpha: float, *, footprint: tuple[float, float] = DEFAULT_FOOTPRINT,
                 walls: bool = True) -> bool:
        """True if a width × depth rectangle centred at (x, z) with heading alpha touches or overlaps any
        static obstacle (pits included) or, when the arena has walls (and ``walls``), touches or crosses them.
        Exact: separating axis test against rectangles, closest point against circles."""
        width, depth = footprint
        if walls and self.arena.walls:  # the walls' inner faces are the arena's edges: touching is a collision
            x0, z0, x1, z1 = self.arena.bounds
            corners = rect_corners(x, z, alpha, *footprint)
            if (corners[:, 0].min() <= x0 + CONTACT_EPS or corners[:, 0].max() >= x1 - CONTACT_EPS
                    or corners[:, 1].min() <= z0 + CONTACT_EPS or corners[:, 1].max() >= z1 - CONTACT_EPS):
                return True
        return bool(np.any(self._geometry.rect_hits(x, z, alpha, width, depth)))

    def outside_arena(self, x: float, z: float, alpha: float, *,
                      footprint: tuple[float, float] = DEFAULT_FOOTPRINT) -> bool:
        """True if any corner of the footprint lies outside the arena's floor rectangle (touching is inside)."""
        return not _inside(self.arena.bounds, rect_corners(x, z, alpha, *footprint))

    def circle_collides(self, x: float, z: float, radius: float) -> bool:
        """True if a circle (a person) at (x, z) touches an obstacle or sticks out of the arena."""
        x0, z0, x1, z1 = self.arena.bounds
        if not (x0 + radius <= x <= x1 - radius and z0 + radius <= z <= z1 - radius):
            return True
        return bool(np.any(self._geometry.circle_hits(x, z, radius)))

    def goal_fits(self, x: float, z: float, *, footprint: tuple[float, float] = DEFAULT_FOOTPRINT) -> bool:
        """True if the robot fits at (x, z) at some heading (8 headings over [0, π) are tried)."""
        return any(not self.collides(x, z, k * math.pi / 8, footprint=footprint)
                   and not self.outside_arena(x, z, k * math.pi / 8, footprint=footprint) for k in range(8))

    def people_region(self) -> Region:
        """Where the people walk: their region, or the whole arena."""
        if self.people is not None and self.people.region is not None:
            return self.people.region
        return self.arena.bounds

    def people_starts(self, *, footprint: tuple[float, float] = DEFAULT_FOOTPRINT) -> list[Point]:
        """Deterministic start positions of the people (seeded): inside their region, clear of obstacles, of
        the robot's start footprint and of each other. WorldError if they cannot be placed."""
        people = self.people
        if people is None or people.count == 0:
            return []
        rng = np.random.default_rng(people.seed)
        x0, z0, x1, z1 = self.people_region()
        r = people.radius
        robot = _Geometry([Box(x=self.robot.x, z=self.robot.z, alpha=self.robot.alpha, width=footprint[0],
                               depth=footprint[1], height=1.0)])
        starts: list[Point] = []
        for _ in range(2000 * people.count):
            if len(starts) == people.count:
                break
            if x1 - x0 < 2 * r or z1 - z0 < 2 * r:
                break
            x, z = float(rng.uniform(x0 + r, x1 - r)), float(rng.uniform(z0 + r, z1 - r))
            if self.circle_collides(x, z, r) or np.any(robot.circle_hits(x, z, r)):
                continue
            if any(math.hypot(x - px, z - pz) < 2 * r + 100.0 for px, pz in starts):
                continue
            starts.append((x, z))
        if len(starts) < people.count:
            raise WorldError(f"cannot place {people.count} people of radius {r:g} in the region clear of "
                             f"obstacles (placed {len(starts)})", path=self.source or self.name, key="people")
        return starts

    def goal_points(self, *, footprint: tuple[float, float] = DEFAULT_FOOTPRINT) -> list[Point]:
        """The goals: the explicit list, or drawn by the ``GoalRules`` (seeded, deterministic): uniform in the
        region, where the robot fits, each at least min_distance from the previous goal (the first from the
        robot start). WorldError if the rules cannot be met."""
        if not isinstance(self.goals, GoalRules):
            return [(float(x), float(z)) for x, z in self.goals]
        rules = self.goals
        rng = np.random.default_rng(rules.seed)
        x0, z0, x1, z1 = rules.region if rules.region is not None else self.arena.bounds
        goals: list[Point] = []
        previous = (self.robot.x, self.robot.z)
        for _ in range(5000 * rules.count):
            if len(goals) == rules.count:
                break
            x, z = float(rng.uniform(x0, x1)), float(rng.uniform(z0, z1))
            if math.hypot(x - previous[0], z - previous[1]) < rules.min_distance:
                continue
            if not self.goal_fits(x, z, footprint=footprint):
                continue
            goals.append((x, z))
            previous = (x, z)
        if len(goals) < rules.count:
            raise WorldError(f"cannot draw {rules.count} goals min_distance {rules.min_distance:g} apart where the "
                             f"robot fits (drew {len(goals)})", path=self.source or self.name, key="goals")
        return goals


def check_world(world: World, *, footprint: tuple[float, float] = DEFAULT_FOOTPRINT) -> list[str]:
    """Problems of a world, one sentence each (an empty list: valid): a robot starting outside the arena or
    inside an obstacle, goals outside the arena or where the robot cannot fit, goal rules that cannot be met,
    a people region outside the arena, people that cannot be placed."""
    problems: list[str] = []
    r = world.robot
    if world.outside_arena(r.x, r.z, r.alpha, footprint=footprint):
        problems.append(f"robot start ({r.x:g}, {r.z:g}) is (partly) outside the arena")
    if world.collides(r.x, r.z, r.alpha, footprint=footprint, walls=False):
        problems.append(f"robot start ({r.x:g}, {r.z:g}, alpha {r.alpha:g}) is inside an obstacle")
    bounds = np.array(world.arena.bounds).reshape(2, 2)
    rules = world.goals if isinstance(world.goals, GoalRules) else None
    if rules is not None and rules.region is not None and not _inside(world.arena.bounds,
                                                                      np.array(rules.region).reshape(2, 2)):
        problems.append(f"goal region {list(rules.region)} is outside the arena")
    try:
        goals = world.goal_points(footprint=footprint)
    except WorldError as exc:
        problems.append(str(exc))
        goals = []
    for i, (x, z) in enumerate(goals):
        if not _inside(world.arena.bounds, np.array([[x, z]])):
            problems.append(f"goal {i} ({x:g}, {z:g}) is outside the arena")
        elif not world.goal_fits(x, z, footprint=footprint):
            problems.append(f"goal {i} ({x:g}, {z:g}) is inside an obstacle (the robot does not fit there)")
    if world.people is not None:
        region = world.people.region
        if region is not None and not _inside(world.arena.bounds, np.array(region).reshape(2, 2)):
            problems.append(f"people region {list(region)} is outside the arena {list(bounds.ravel())}")
        else:
            try:
                world.people_starts(footprint=footprint)
            except WorldError as exc:
                problems.append(str(exc))
    return problems


# ----------------------------------------------------------------------------- YAML schema


class _Reader:
    """Checks values of one file, raising WorldError naming the file and the key path."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, key: str, message: str) -> WorldError:
        return WorldError(message, path=self.path, key=key)

    def mapping(self, value: Any, key: str, *, required: Sequence[str], optional: Sequence[str]) -> dict[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(key, f"expected a mapping, got {_show(value)}")
        known = set(required) | set(optional)
        for k in value:
            if k not in known:
                raise self.fail(_join(key, str(k)), f"unknown key (known: {', '.join(sorted(known))})")
        for k in required:
            if k not in value:
                raise self.fail(_join(key, k), "missing required key")
        return dict(value)

    def number(self, value: Any, key: str, *, positive: bool = False, nonneg: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"expected a number, got {_show(value)}")
        number = float(value)
        if not math.isfinite(number):
            raise self.fail(key, f"expected a finite number, got {value}")
        if positive and number <= 0:
            raise self.fail(key, f"must be > 0, got {value:g}")
        if nonneg and number < 0:
            raise self.fail(key, f"must be >= 0, got {value:g}")
        return number

    def integer(self, value: Any, key: str, *, minimum: int = 0) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"expected a whole number, got {_show(value)}")
        if value < minimum:
            raise self.fail(key, f"must be >= {minimum}, got {value}")
        return int(value)

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f"expected true or false, got {_show(value)}")
        return value

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, got {_show(value)}")
        return value

    def numbers(self, value: Any, key: str, n: int, *, nonneg: bool = False) -> tuple[float, ...]:
        if not isinstance(value, list | tuple) or len(value) != n:
            raise self.fail(key, f"expected a list of {n} numbers, got {_show(value)}")
        return tuple(self.number(v, f"{key}[{i}]", nonneg=nonneg) for i, v in enumerate(value))

    def interval(self, value: Any, key: str) -> tuple[float, float]:
        lo, hi = self.numbers(value, key, 2, nonneg=True)
        if lo > hi:
            raise self.fail(key, f"min must be <= max, got [{lo:g}, {hi:g}]")
        return lo, hi

    def region(self, value: Any, key: str) -> Region:
        x0, z0, x1, z1 = self.numbers(value, key, 4)
        if x0 >= x1 or z0 >= z1:
            raise self.fail(key, f"expected [x0, z0, x1, z1] with x0 < x1 and z0 < z1, got {list(value)}")
        return x0, z0, x1, z1


def _join(key: str, sub: str) -> str:
    return f"{key}.{sub}" if key else sub


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


#: Per shape type: required keys, optional keys with defaults, keys that must be > 0 / >= 0.
_SHAPES: dict[str, tuple[type, tuple[str, ...], dict[str, float], set[str]]] = {
    "box": (Box, ("x", "z", "width", "depth", "height"), {"alpha": 0.0, "y": 0.0}, {"width", "depth", "height"}),
    "cylinder": (Cylinder, ("x", "z", "radius", "height"), {}, {"radius", "height"}),
    "table": (Table, ("x", "z", "width", "depth"),
              {"alpha": 0.0, "top_height": 740.0, "top_thickness": 40.0, "leg": 40.0},
              {"width", "depth", "top_height", "top_thickness", "leg"}),
    "pit": (Pit, ("x", "z", "width", "depth"), {"alpha": 0.0, "pit_depth": 300.0}, {"width", "depth", "pit_depth"}),
}


def _shape(rd: _Reader, raw: Any, key: str) -> Shape:
    if not isinstance(raw, Mapping):
        raise rd.fail(key, f"expected a mapping with a 'type', got {_show(raw)}")
    if "type" not in raw:
        raise rd.fail(_join(key, "type"), "missing required key (one of box, cylinder, table, pit, wall)")
    kind = raw["type"]
    if kind == "wall":
        d = rd.mapping(raw, key, required=("type", "points"), optional=("thickness", "height"))
        pts = d["points"]
        if not isinstance(pts, list) or len(pts) < 2:
            raise rd.fail(_join(key, "points"), f"expected a list of at least 2 [x, z] points, got {_show(pts)}")
        points = tuple(rd.numbers(p, f"{key}.points[{i}]", 2) for i, p in enumerate(pts))
        return Wall(points=points,  # type: ignore[arg-type]
                    thickness=rd.number(d.get("thickness", 100.0), _join(key, "thickness"), positive=True),
                    height=rd.number(d.get("height", 2000.0), _join(key, "height"), positive=True))
    if kind not in _SHAPES:
        raise rd.fail(_join(key, "type"), f"unknown shape type {_show(kind)} (known: box, cylinder, table, pit, wall)")
    cls, required, defaults, positive = _SHAPES[kind]
    d = rd.mapping(raw, key, required=("type", *required), optional=tuple(defaults))
    values = {k: rd.number(d.get(k, defaults.get(k)), _join(key, k), positive=k in positive,
                           nonneg=k == "y") for k in (*required, *defaults)}
    if kind == "table":
        if values["top_thickness"] >= values["top_height"]:
            raise rd.fail(_join(key, "top_thickness"), f"must be < top_height {values['top_height']:g}, "
                                                         f"got {values['top_thickness']:g}")
        if 2 * values["leg"] > min(values["width"], values["depth"]):
            raise rd.fail(_join(key, "leg"), f"two legs must fit across the top, got {values['leg']:g}")
    return cls(**values)


def parse_world(data: Any, *, path: str = "<world>") -> World:
    """Check a parsed YAML document against the schema and build the World; WorldError naming file and key."""
    rd = _Reader(path)
    d = rd.mapping(data, "", required=("arena", "robot"), optional=("name", "shapes", "people", "goals"))
    name = rd.string(d["name"], "name") if "name" in d else Path(path).stem
    a = rd.mapping(d["arena"], "arena", required=("width", "depth"), optional=("walls", "x", "z"))
    arena = Arena(width=rd.number(a["width"], "arena.width", positive=True),
                  depth=rd.number(a["depth"], "arena.depth", positive=True),
                  walls=rd.boolean(a.get("walls", True), "arena.walls"),
                  x=rd.number(a.get("x", 0.0), "arena.x"), z=rd.number(a.get("z", 0.0), "arena.z"))
    r = rd.mapping(d["robot"], "robot", required=("x", "z"), optional=("alpha",))
    robot = Pose(x=rd.number(r["x"], "robot.x"), z=rd.number(r["z"], "robot.z"),
                 alpha=rd.number(r.get("alpha", 0.0), "robot.alpha"))
    raw_shapes = d.get("shapes") or []
    if not isinstance(raw_shapes, list):
        raise rd.fail("shapes", f"expected a list, got {_show(raw_shapes)}")
    shapes = tuple(_shape(rd, s, f"shapes[{i}]") for i, s in enumerate(raw_shapes))
    people = None
    if d.get("people") is not None:
        p = rd.mapping(d["people"], "people", required=("count",),
                       optional=("speed", "region", "radius", "height", "pause", "seed"))
        people = People(count=rd.integer(p["count"], "people.count"),
                        speed=rd.interval(p.get("speed", [500.0, 1200.0]), "people.speed"),
                        region=rd.region(p["region"], "people.region") if "region" in p else None,
                        radius=rd.number(p.get("radius", 250.0), "people.radius", positive=True),
                        height=rd.number(p.get("height", 1700.0), "people.height", positive=True),
                        pause=rd.interval(p.get("pause", [0.0, 3.0]), "people.pause"),
                        seed=rd.integer(p.get("seed", 0), "people.seed"))
    goals: tuple[Point, ...] | GoalRules = ()
    raw_goals = d.get("goals")
    if isinstance(raw_goals, list):
        goals = tuple(rd.numbers(g, f"goals[{i}]", 2) for i, g in enumerate(raw_goals))  # type: ignore[misc]
    elif raw_goals is not None:
        g = rd.mapping(raw_goals, "goals", required=("count",), optional=("min_distance", "region", "seed"))
        goals = GoalRules(count=rd.integer(g["count"], "goals.count", minimum=1),
                          min_distance=rd.number(g.get("min_distance", 0.0), "goals.min_distance", nonneg=True),
                          region=rd.region(g["region"], "goals.region") if "region" in g else None,
                          seed=rd.integer(g.get("seed", 0), "goals.seed"))
    return World(name=name, arena=arena, robot=robot, shapes=shapes, people=people, goals=goals, source=path)


def read_world_file(path: str | Path) -> World:
    """Read, parse and check one YAML world file; WorldError for a missing file or malformed YAML (with its line)."""
    where = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise WorldError(f"cannot read the world file: {exc.strerror or exc}", path=where) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise WorldError(f"malformed YAML: {problem}", path=where,
                         line=mark.line + 1 if mark is not None else None) from None
    return parse_world(data, path=where)


def shipped_worlds() -> list[str]:
    """Names of the worlds shipped in ``worlds/`` (``load_world(name)`` loads one)."""
    return sorted(p.stem for p in WORLDS_DIR.glob("*.yaml"))


def load_world(spec: str | Path) -> World:
    """Load a world: a path to a .yaml file, a shipped name (``arena5x5``), ``barn:N`` (N in 0..299, from
    DEFAULT_BARN) or ``barn:PATH#N``. WorldError naming the file and key/index on any problem."""
    text = str(spec)
    if text.startswith("barn:"):
        from .barn import load_barn

        rest = text[len("barn:"):]
        barn_path: str | Path = DEFAULT_BARN
        if "#" in rest:
            barn_path, _, rest = rest.rpartition("#")
        try:
            index = int(rest)
        except ValueError:
            raise WorldError(f"expected barn:N or barn:PATH#N with a whole number N, got {text!r}",
                             path=str(barn_path)) from None
        return load_barn(index, path=barn_path)
    path = Path(text)
    if path.suffix not in (".yaml", ".yml") and not path.exists() and "/" not in text:
        shipped = WORLDS_DIR / f"{text}.yaml"
        if not shipped.exists():
            raise WorldError(f"no such shipped world (shipped: {', '.join(shipped_worlds())})", path=text)
        path = shipped
    return read_world_file(path)
