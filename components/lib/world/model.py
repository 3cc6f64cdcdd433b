"""A simulator world: the arena, static shapes, moving people, the robot's start and its goals,
with the queries the simulator and the checks need (collisions, goals, people's starts).
Frames and units of ``shapes.py``; the YAML format in ``loader.py``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .geometry import Geometry, inside
from .shapes import (
    CONTACT_EPS,
    DEFAULT_FOOTPRINT,
    Box,
    Outline,
    Point,
    Polygon,
    Region,
    Shape,
    WorldError,
    rect_corners,
)

#: random draws for each person's start and each goal before a world's rules are found impossible (a budget for each,
#: not for all of them: 10^9 goals that cannot be met failed after 5 * 10^12 draws, that is never)
PLACE_DRAWS = 2000
GOAL_DRAWS = 5000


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
class People:
    """Moving people: ``count`` upright cylinders walking in ``region`` (x0, z0, x1, z1); each keeps
    ``personal_distance`` mm from the robot's footprint and walks around it, except the first ``careless`` of
    them, who do not avoid the robot (they still never walk through it)."""

    count: int
    speed: tuple[float, float] = (500.0, 1200.0)
    region: Region | None = None
    radius: float = 250.0
    height: float = 1700.0
    pause: tuple[float, float] = (0.0, 3.0)
    seed: int = 0
    personal_distance: float = 400.0
    careless: int = 0


@dataclass(frozen=True, kw_only=True)
class GoalRules:
    """Random goals: ``count`` goals in ``region`` (default the arena), each at least ``min_distance``
    from the previous one (the first from the robot start), where the robot fits; seeded."""

    count: int
    min_distance: float = 0.0
    region: Region | None = None
    seed: int = 0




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
    def _geometry(self) -> Geometry:
        return Geometry(self.shapes)

    def obstacle_outlines(self) -> list[Outline]:
        """Every static obstacle's footprint in the ground plane: boxes, table tops AND table legs, cylinders,
        walls (one rectangle per segment, a circle at each bend) and pits (kind ``pit``). Arena walls are not
        included (they are the outside of ``arena.bounds``)."""
        geo = self._geometry
        polys: list[Outline] = [Polygon(points=rect_corners(o.x, o.z, o.alpha, o.width, o.depth), kind=o.kind,
                                          y0=o.y0, y1=o.y1) for o in geo.rects]
        return polys + list(geo.circles)

    def collides(self, x: float, z: float, alpha: float, *, footprint: tuple[float, float] = DEFAULT_FOOTPRINT,
                 walls: bool = True) -> bool:
        """True if a width × depth rectangle centred at (x, z) with heading alpha touches or overlaps any
        static obstacle (pits included) or, when the arena has walls (and ``walls``), touches or crosses them.
        Exact: separating axis test against rectangles, closest point against circles."""
        width, depth = footprint
        if walls and self._touches_arena_walls(x, z, alpha, footprint):
            return True
        return bool(np.any(self._geometry.rect_hits(x, z, alpha, width, depth)))

    def _touches_arena_walls(self, x: float, z: float, alpha: float, footprint: tuple[float, float]) -> bool:
        """The walls' inner faces are the arena's edges: touching one is a collision."""
        if not self.arena.walls:
            return False
        x0, z0, x1, z1 = self.arena.bounds
        corners = rect_corners(x, z, alpha, *footprint)
        return bool(corners[:, 0].min() <= x0 + CONTACT_EPS or corners[:, 0].max() >= x1 - CONTACT_EPS
                    or corners[:, 1].min() <= z0 + CONTACT_EPS or corners[:, 1].max() >= z1 - CONTACT_EPS)

    def touched(self, x: float, z: float, alpha: float, *,
                footprint: tuple[float, float] = DEFAULT_FOOTPRINT) -> list[str]:
        """What a footprint at (x, z, alpha) touches, as sorted kinds: ``arena_wall``, ``box``, ``cylinder``,
        ``pit``, ``table_top``, ``table_leg``, ``wall`` (empty when it touches nothing). A table top counts
        as ``collides`` counts it, whatever its height."""
        kinds = set()
        if self._touches_arena_walls(x, z, alpha, footprint):
            kinds.add("arena_wall")
        geo = self._geometry
        hits = geo.rect_hits(x, z, alpha, *footprint)
        parts = [o.kind for o in geo.rects] + [c.kind for c in geo.circles]
        kinds.update(k for k, hit in zip(parts, hits, strict=True) if hit)
        return sorted(kinds)

    def outside_arena(self, x: float, z: float, alpha: float, *,
                      footprint: tuple[float, float] = DEFAULT_FOOTPRINT) -> bool:
        """True if any corner of the footprint lies outside the arena's floor rectangle (touching is inside)."""
        return not inside(self.arena.bounds, rect_corners(x, z, alpha, *footprint))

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
        robot = Geometry([Box(x=self.robot.x, z=self.robot.z, alpha=self.robot.alpha, width=footprint[0],
                               depth=footprint[1], height=1.0)])
        starts: list[Point] = []
        draws = 0  # since the last person placed: up to PLACE_DRAWS for each
        while len(starts) < people.count and draws < PLACE_DRAWS and x1 - x0 >= 2 * r and z1 - z0 >= 2 * r:
            draws += 1
            x, z = float(rng.uniform(x0 + r, x1 - r)), float(rng.uniform(z0 + r, z1 - r))
            # the cheap test first (the draws, and so the starts, are the same whatever the order)
            if any(math.hypot(x - px, z - pz) < 2 * r + 100.0 for px, pz in starts):
                continue
            if self.circle_collides(x, z, r) or np.any(robot.circle_hits(x, z, r)):
                continue
            starts.append((x, z))
            draws = 0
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
        draws = 0  # since the last goal drawn: up to GOAL_DRAWS for each
        while len(goals) < rules.count and draws < GOAL_DRAWS:
            draws += 1
            x, z = float(rng.uniform(x0, x1)), float(rng.uniform(z0, z1))
            if math.hypot(x - previous[0], z - previous[1]) < rules.min_distance:
                continue
            if not self.goal_fits(x, z, footprint=footprint):
                continue
            goals.append((x, z))
            previous = (x, z)
            draws = 0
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
    if rules is not None and rules.region is not None and not inside(world.arena.bounds,
                                                                      np.array(rules.region).reshape(2, 2)):
        problems.append(f"goal region {list(rules.region)} is outside the arena")
    try:
        goals = world.goal_points(footprint=footprint)
    except WorldError as exc:
        problems.append(str(exc))
        goals = []
    for i, (x, z) in enumerate(goals):
        if not inside(world.arena.bounds, np.array([[x, z]])):
            problems.append(f"goal {i} ({x:g}, {z:g}) is outside the arena")
        elif not world.goal_fits(x, z, footprint=footprint):
            problems.append(f"goal {i} ({x:g}, {z:g}) is inside an obstacle (the robot does not fit there)")
    if world.people is not None:
        region = world.people.region
        if region is not None and not inside(world.arena.bounds, np.array(region).reshape(2, 2)):
            problems.append(f"people region {list(region)} is outside the arena {list(bounds.ravel())}")
        else:
            try:
                world.people_starts(footprint=footprint)
            except WorldError as exc:
                problems.append(str(exc))
    return problems

