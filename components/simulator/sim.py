"""The simulation core: a world, its people, the differential base, collisions and goals (``Simulation``).

Pure: ``step(dt)`` advances simulated time; nothing here reads a clock or touches the bus.
Frames and units of ``lib/world`` (shapes.py) (mm, rad; ground plane X right / Z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rclaser.components.lib.world import DEFAULT_FOOTPRINT, World

from .base import BaseLimits, DifferentialBase
from .people import CONTACT_MARGIN, PeopleWalkers, rect_gap

#: The trajectory keeps one pose per this many seconds of simulated time.
TRAJECTORY_EVERY_S = 0.1
#: The most a physics sub-step moves the base at its top speed, mm (thinner than any pole).
MAX_TRAVEL = 20.0
#: Below both of these the robot is at rest: a person touching it then walked into it (mm/s, rad/s).
REST_ADV, REST_ROT = 10.0, 0.05


def at_rest(adv: float, rot: float) -> bool:
    """True if a base moving at adv mm/s and rot rad/s counts as standing still."""
    return abs(adv) < REST_ADV and abs(rot) < REST_ROT


def moving_away(pose: tuple[float, float, float], adv: float, rot: float, person: tuple[float, float], *,
                footprint: tuple[float, float]) -> bool:
    """True if the footprint's point nearest ``person`` (x, z) mm moves away from them: its velocity (the
    base's advance along its heading plus its turn about its centre, mm/s) against the direction from the
    point to the person. Frames: ``lib/world``'s (alpha positive clockwise from above, forward (sin, cos))."""
    x, z, a = pose
    _, near, _ = rect_gap(np.array([person], float), x, z, a, *footprint)
    px, pz = near[0]
    # d/dalpha of a body point's world position is (z - zc, -(x - xc))
    vx = adv * math.sin(a) + rot * (pz - z)
    vz = adv * math.cos(a) - rot * (px - x)
    return vx * (person[0] - px) + vz * (person[1] - pz) < 0.0


@dataclass(frozen=True, kw_only=True)
class Collision:
    """A contact event: simulated time s, kind, what was touched, the robot pose, whether it moved."""

    time_s: float
    kind: str
    what: str
    pose: tuple[float, float, float]
    moving: bool


@dataclass
class GoalResult:
    """One goal's outcome: (x, z) mm, reached or not, time taken s."""

    x: float
    z: float
    reached: bool
    time_s: float


@dataclass
class Counters:
    """What happened so far."""

    collisions: int = 0
    person_contacts: int = 0
    blocked_steps: int = 0
    collisions_by: dict[str, int] = field(default_factory=dict)  # at-fault contacts by what was hit
    goals: list[GoalResult] = field(default_factory=list)


class Simulation:
    """The simulated world state, advanced by ``step``.

    Collisions: the footprint may not overlap an obstacle, a wall or a person -- a step that would is
    undone and the base stops (a bumper; its odometry does not count the step either). A contact is an
    event once, when it starts (a bumped obstacle or a touching person; it ends when they are
    CONTACT_MARGIN apart again). At fault (``collisions``): every ``obstacle`` contact, and a ``person`` one
    unless, in the physics sub-step it started in (the speeds that moved the base, read before the bumper
    halts it), the robot was at rest (``at_rest``) or its footprint's velocity at the point nearest the person
    pointed away from them (``moving_away``): those are ``person-bump`` (a person walked into it: counted as
    ``person_contacts``, the run's people bumps). ``collisions_by`` counts the at-fault ones by what was hit
    (``World.touched``'s kinds, such as ``table_top`` or ``wall``, and ``person``).
    Goals: the world's goals one after another; reached within ``goal_tolerance`` mm of the robot's
    centre, failed after ``goal_timeout_s`` s.
    """

    def __init__(self, world: World, *, limits: BaseLimits | None = None, seed: int = 0,
                 footprint: tuple[float, float] = DEFAULT_FOOTPRINT, goal_tolerance: float = 300.0,
                 goal_timeout_s: float = 120.0) -> None:
        self.world = world
        self.footprint = footprint
        start = (world.robot.x, world.robot.z, world.robot.alpha)
        self.base = DifferentialBase(limits=limits or BaseLimits(), pose=start, seed=seed)
        self.people = PeopleWalkers(world, seed=seed, footprint=footprint)
        self.goals = world.goal_points(footprint=footprint)
        self.goal_index = 0 if self.goals else -1
        self.goal_started_s = 0.0
        self.goal_tolerance, self.goal_timeout_s = goal_tolerance, goal_timeout_s
        self.time_s = 0.0
        self.counters = Counters()
        self.trajectory: list[tuple[float, float, float]] = [self.base.pose]
        self._last_sample_s = 0.0
        self._in_contact: set[str] = set()
        self._near_footprint = (footprint[0] + 2 * CONTACT_MARGIN, footprint[1] + 2 * CONTACT_MARGIN)
        self._near_obstacle = False
        self._hit = ""  # what the last step the bumper undid touched (World.touched's kinds)

    def command(self, adv: float, rot: float) -> tuple[float, float]:
        """setSpeedBase now (mm/s, rad/s), clamped; returns what was kept."""
        return self.base.command(adv, rot, now_s=self.time_s)

    def _blocked_by(self, pose: tuple[float, float, float]) -> str:
        x, z, a = pose
        self._near_obstacle = self.world.collides(x, z, a, footprint=self._near_footprint)
        if self._near_obstacle and self.world.collides(x, z, a, footprint=self.footprint):
            self._hit = " ".join(self.world.touched(x, z, a, footprint=self.footprint))
            return "obstacle"
        if self.people.overlapping(pose):
            return "person"
        return ""

    def step(self, dt: float) -> list[Collision]:
        """Advance dt s: base (watchdog, limits, motion), people, collisions, goals; the new contacts.
        A long step is cut into sub-steps of at most MAX_TRAVEL mm at the base's top speed, so the
        footprint cannot jump over a thin obstacle."""
        n = max(1, math.ceil(self.base.limits.max_adv * dt / MAX_TRAVEL))
        events: list[Collision] = []
        for _ in range(n):
            events += self._step(dt / n)
        return events

    def _step(self, dt: float) -> list[Collision]:
        self.time_s += dt
        before, odometry_before = self.base.pose, self.base.odometry
        self.base.step(dt, now_s=self.time_s)
        speeds = (self.base.last_adv, self.base.last_rot)  # before the bumper halts it
        blocked = self._blocked_by(self.base.pose)
        if blocked:  # the bumper: undo the step (the wheels did not turn either) and stop
            self.base.pose, self.base.odometer.pose = before, odometry_before
            self.base.shaper.halt()
            self.counters.blocked_steps += 1
        self.people.step(dt, now_s=self.time_s, robot=self.base.pose)
        events = self._contacts(blocked, speeds)
        self._goals()
        if self.time_s - self._last_sample_s >= TRAJECTORY_EVERY_S - 1e-9:
            self.trajectory.append(self.base.pose)
            self._last_sample_s = self.time_s
        return events

    def _contacts(self, blocked: str, speeds: tuple[float, float]) -> list[Collision]:
        now: set[str] = set()
        # an obstacle contact starts when the bumper stops a step, and lasts while within CONTACT_MARGIN
        if blocked == "obstacle" or ("obstacle" in self._in_contact and self._near_obstacle):
            now.add("obstacle")
        for i in self.people.touching(self.base.pose):
            now.add(f"person {i}")
        events = []
        adv, rot = speeds
        moving = not at_rest(adv, rot)
        for what in sorted(now - self._in_contact):
            if what == "obstacle":
                kind = "obstacle"
            else:
                person = tuple(self.people.pos[int(what.split()[1])])
                innocent = not moving or moving_away(self.base.pose, adv, rot, person, footprint=self.footprint)
                kind = "person-bump" if innocent else "person"
            if kind == "person-bump":
                self.counters.person_contacts += 1
            else:
                self.counters.collisions += 1
                for hit in (self._hit or "obstacle").split() if kind == "obstacle" else ["person"]:
                    self.counters.collisions_by[hit] = self.counters.collisions_by.get(hit, 0) + 1
            told = f"obstacle: {self._hit}" if kind == "obstacle" and self._hit else what
            events.append(Collision(time_s=self.time_s, kind=kind, what=told, pose=self.base.pose, moving=moving))
        self._in_contact = now  # a contact lasts while within CONTACT_MARGIN
        return events

    def _goals(self) -> None:
        if self.goal_index < 0:
            return
        gx, gz = self.goals[self.goal_index]
        x, z, _ = self.base.pose
        elapsed = self.time_s - self.goal_started_s
        reached = math.hypot(gx - x, gz - z) <= self.goal_tolerance
        if reached or elapsed >= self.goal_timeout_s:
            self.counters.goals.append(GoalResult(gx, gz, reached, elapsed))
            self.goal_index = self.goal_index + 1 if self.goal_index + 1 < len(self.goals) else -1
            self.goal_started_s = self.time_s

    @property
    def goal(self) -> tuple[float, float] | None:
        """The current goal (x, z) mm, None when all are done."""
        return None if self.goal_index < 0 else self.goals[self.goal_index]

    def people_xz(self) -> np.ndarray:
        """(P, 2) person centres, mm."""
        return self.people.pos
