"""Moving people: upright cylinders walking between random waypoints, pausing, turning and sometimes heading
for the robot's path (the paper's Fig. 9), in the ground plane of ``lib/world`` (shapes.py): (x, z) mm, mm/s.
Pure and seeded.

Each person is steered by a social force (Helbing & Molnar's model, small and vectorised): a pull toward their
waypoint at their own speed, a push away from each other person, and, for all but the world's ``careless``
ones, a push away from the robot's footprint that grows inside their personal distance, with a sideways part,
so that they walk around the robot rather than into it. Static obstacles block them: they slide along
them (a blocked step turned by up to 1.5 rad), and where even that is blocked they stop and pick another
waypoint; nobody ever walks through the robot: a careless walker blocked by it stops within a stride,
in contact.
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
#: How fast a person's velocity relaxes to the one they want, s.
TAU_S = 0.5
#: The robot's push at a person's personal distance, mm/s^2, and how it grows closer in (x e per this many mm).
ROBOT_PUSH, ROBOT_RANGE = 3000.0, 150.0
#: The share of the robot's push that turns a person sideways, around it.
AROUND = 0.7
#: Another person's push at PEOPLE_GAP mm between their edges, mm/s^2, and its range, mm.
PEOPLE_PUSH, PEOPLE_RANGE, PEOPLE_GAP = 2000.0, 100.0, 100.0
#: A person walks at most this much faster than their own speed (pushed), and gives up a waypoint they came no
#: nearer to by PROGRESS_MM in PROGRESS_S (someone, the robot say, stands in the way).
MAX_SPEED_FACTOR, PROGRESS_MM, PROGRESS_S = 1.3, 100.0, 4.0
#: A blocked step is tried turned by these angles, rad, to slide along what blocks it.
SLIDE_ANGLES = (0.5, -0.5, 1.0, -1.0, 1.5, -1.5)


def circle_touches_rect(cx: float, cz: float, r: float, x: float, z: float, alpha: float,
                        width: float, depth: float) -> bool:
    """True if a circle (cx, cz, r) touches or overlaps a width x depth rectangle at (x, z, alpha)."""
    c, s = math.cos(alpha), math.sin(alpha)
    dx, dz = cx - x, cz - z
    lx, lz = dx * c - dz * s, dx * s + dz * c  # along the rectangle's local X (c, -s) and Z (s, c)
    gx = lx - max(-width / 2, min(width / 2, lx))
    gz = lz - max(-depth / 2, min(depth / 2, lz))
    return gx * gx + gz * gz <= r * r


def rect_gap(points: np.ndarray, x: float, z: float, alpha: float, width: float,
             depth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For points (P, 2) mm: (distance (P,) mm from each to a width x depth rectangle at (x, z, alpha), 0 inside;
    the rectangle's nearest point (P, 2); the unit normal (P, 2) from that point toward the point -- from the
    rectangle's centre where the point is inside)."""
    c, s = math.cos(alpha), math.sin(alpha)
    dx, dz = points[:, 0] - x, points[:, 1] - z
    lx, lz = dx * c - dz * s, dx * s + dz * c
    nx_, nz_ = np.clip(lx, -width / 2, width / 2), np.clip(lz, -depth / 2, depth / 2)
    near = np.stack([x + nx_ * c + nz_ * s, z - nx_ * s + nz_ * c], axis=1)
    out = points - near
    dist = np.hypot(out[:, 0], out[:, 1])
    centre = np.hypot(dx, dz)
    inside = dist < 1e-9
    normal = np.where(inside[:, None], np.stack([dx, dz], axis=1) / np.maximum(centre, 1e-9)[:, None],
                      out / np.maximum(dist, 1e-9)[:, None])
    return dist, near, normal


class PeopleWalkers:
    """The people of a world: positions (P, 2) mm and velocities (P, 2) mm/s, each walking, pausing or blocked.

    A person heads for their waypoint at their own speed (drawn from the world's range, mm/s), pauses there,
    then picks another: one where they fit, whose straight path is clear of the static obstacles and, for a
    careful walker, outside their personal distance of the robot; with probability ``cross_probability`` a
    point just ahead of the robot instead (the paper's Fig. 9: blocking its way, not touching it). The social
    forces (module docstring) bend the path; a step into an obstacle or another person stops them (a new
    waypoint after a moment), and so does one into the robot (careless walkers: in contact). A careful walker
    never steps nearer the robot inside their personal distance: pushed there by the robot coming at them, they
    back away or slide along it.
    """

    def __init__(self, world: World, *, seed: int = 0, footprint: tuple[float, float] = (500.0, 500.0)) -> None:
        self.world = world
        self.footprint = footprint
        spec = world.people
        self.radius = spec.radius if spec else 0.0
        self.height = spec.height if spec else 0.0
        self.personal = spec.personal_distance if spec else 0.0
        starts = world.people_starts(footprint=footprint)
        n = len(starts)
        self.rng = np.random.default_rng([spec.seed if spec else 0, seed])
        self.pos = np.array(starts, dtype=float).reshape(n, 2)
        self.vel = np.zeros((n, 2))
        self.target = self.pos.copy()
        lo, hi = spec.speed if spec else (0.0, 0.0)
        self.speed = self.rng.uniform(lo, hi, n) if n else np.zeros(0)
        self.pause_range = spec.pause if spec else (0.0, 0.0)
        self.resume_s = self.rng.uniform(*self.pause_range, n) if n else np.zeros(0)
        self.walking = np.zeros(n, dtype=bool)
        #: the first ``careless`` people do not avoid the robot
        self.careless = np.arange(n) < (spec.careless if spec else 0)
        self.best = np.full(n, np.inf)  # the nearest each came to their waypoint, mm, and when
        self.best_s = np.zeros(n)

    def __len__(self) -> int:
        return len(self.pos)

    def _clear_path(self, a: np.ndarray, b: np.ndarray) -> bool:
        steps = max(1, int(np.hypot(*(b - a)) // 100.0))
        return not any(self.world.circle_collides(*(a + (b - a) * k / steps), self.radius) for k in range(steps + 1))

    def _new_waypoint(self, i: int, robot: tuple[float, float, float], now_s: float) -> None:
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
            if not self.careless[i] and rect_gap(goal[None], *robot, *self.footprint)[0][0] < r + self.personal:
                continue  # a careful walker does not aim inside their personal distance of the robot
            if self._clear_path(self.pos[i], goal):
                self.target[i] = goal
                self.walking[i] = True
                self.best[i], self.best_s[i] = np.inf, now_s
                return
        self.walking[i] = False

    def _forces(self, robot: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, 2) mm/s^2 each person's social force; their edge's gap to the robot (P,) mm and its normal (P, 2)."""
        n = len(self.pos)
        delta = self.target - self.pos
        dist = np.hypot(delta[:, 0], delta[:, 1])
        want = np.where((self.walking & (dist > 1e-9))[:, None],
                        delta * (self.speed / np.maximum(dist, 1e-9))[:, None], 0.0)
        force = (want - self.vel) / TAU_S
        if n > 1:  # each other person pushes, along the line between centres
            d = self.pos[:, None, :] - self.pos[None, :, :]
            r = np.hypot(d[..., 0], d[..., 1])
            np.fill_diagonal(r, np.inf)
            push = PEOPLE_PUSH * np.exp((2 * self.radius + PEOPLE_GAP - r) / PEOPLE_RANGE)
            force += np.sum(push[..., None] * d / np.maximum(r, 1e-9)[..., None], axis=1)
        gap, _, normal = rect_gap(self.pos, *robot, *self.footprint)
        gap = gap - self.radius
        careful = ~self.careless
        push = np.where(careful, ROBOT_PUSH * np.exp(np.minimum((self.personal - gap) / ROBOT_RANGE, 20.0)), 0.0)
        side = np.stack([-normal[:, 1], normal[:, 0]], axis=1)  # the normal turned a quarter
        # around it the shorter way toward their waypoint (seen from the robot's centre); straight across, or
        # with no waypoint, always the same way
        rel, aim = self.pos - robot[:2], self.target - robot[:2]
        way = np.sign(rel[:, 0] * aim[:, 1] - rel[:, 1] * aim[:, 0])
        way = np.where(way == 0, 1.0, way)
        force += push[:, None] * (normal + AROUND * way[:, None] * side)
        return force, gap, normal

    def _blocked(self, i: int, p: np.ndarray, robot: tuple[float, float, float]) -> bool:
        if self.world.circle_collides(p[0], p[1], self.radius):
            return True
        others = np.delete(self.pos, i, axis=0)
        if len(others) and np.any(np.hypot(*(others - p).T) < 2 * self.radius):
            return True
        return circle_touches_rect(p[0], p[1], self.radius, *robot, *self.footprint)

    def _slide(self, i: int, v: np.ndarray, dt: float, robot: tuple[float, float, float], *,
               gap: float) -> np.ndarray | None:
        """A blocked step's velocity turned by up to SLIDE_ANGLES (those nearer their waypoint's direction
        first) so it slides along what blocks it: the first that is not blocked and (careful walkers) does not
        take them nearer the robot inside their personal distance; None when every one is blocked (a person
        pinned between the robot's personal distance and a table would otherwise stand there for good)."""
        to = self.target[i] - self.pos[i]
        turned = {a: np.array([math.cos(a) * v[0] - math.sin(a) * v[1], math.sin(a) * v[0] + math.cos(a) * v[1]])
                  for a in SLIDE_ANGLES}
        for a in sorted(turned, key=lambda a: (-float(turned[a] @ to), a)):  # ties: by angle
            w = turned[a]
            q = self.pos[i] + w * dt
            if self._blocked(i, q, robot):
                continue
            if not self.careless[i]:
                g = float(rect_gap(q[None], *robot, *self.footprint)[0][0]) - self.radius
                if g < self.personal and g < gap:
                    continue
            return w
        return None

    def step(self, dt: float, *, now_s: float, robot: tuple[float, float, float]) -> None:
        """Advance dt s (ending at now_s) with the robot at ``robot`` (x, z, alpha)."""
        for i in range(len(self.pos)):
            if not self.walking[i] and now_s >= self.resume_s[i]:
                self._new_waypoint(i, robot, now_s)
                if not self.walking[i]:
                    self.resume_s[i] = now_s + 1.0
        if not len(self.pos):
            return
        force, gap, normal = self._forces(robot)
        vel = self.vel + force * dt
        top = np.maximum(self.speed, 1.0) * MAX_SPEED_FACTOR
        fast = np.hypot(vel[:, 0], vel[:, 1])
        vel *= np.minimum(1.0, top / np.maximum(fast, 1e-9))[:, None]
        for i in range(len(self.pos)):
            v = vel[i]
            toward = float(v @ normal[i])
            if not self.careless[i] and gap[i] < self.personal and toward < 0:
                v = v - toward * normal[i]  # inside their personal distance: never nearer, slide along it
            delta = self.target[i] - self.pos[i]
            dist = float(np.hypot(*delta))
            stride = float(np.hypot(*v)) * dt
            arrive = self.walking[i] and dist <= max(stride, 1e-9)
            nxt = self.target[i].copy() if arrive else self.pos[i] + v * dt
            if stride > 0 and self._blocked(i, nxt, robot):
                slid = None if arrive else self._slide(i, v, dt, robot, gap=float(gap[i]))
                if slid is not None:  # along what blocks them, as people do, rather than stopping dead
                    self.pos[i], self.vel[i] = self.pos[i] + slid * dt, slid
                    continue
                self.vel[i] = 0.0
                if self.walking[i]:
                    self.walking[i] = False
                    self.resume_s[i] = now_s + float(self.rng.uniform(0.5, 1.5))
                continue
            self.pos[i], self.vel[i] = nxt, v
            if not self.walking[i]:
                continue
            if arrive:  # arrived: pause, then a new waypoint
                self.walking[i] = False
                self.vel[i] = 0.0
                self.resume_s[i] = now_s + float(self.rng.uniform(*self.pause_range))
            elif dist < self.best[i] - PROGRESS_MM:
                self.best[i], self.best_s[i] = dist, now_s
            elif now_s - self.best_s[i] > PROGRESS_S:  # no nearer for a while: someone is in the way
                self.walking[i] = False
                self.resume_s[i] = now_s + float(self.rng.uniform(0.5, 1.5))

    def touching(self, robot: tuple[float, float, float]) -> list[int]:
        """Indices of the people in contact with the robot's footprint (within CONTACT_MARGIN)."""
        return [i for i, (px, pz) in enumerate(self.pos)
                if circle_touches_rect(px, pz, self.radius + CONTACT_MARGIN, *robot, *self.footprint)]

    def overlapping(self, robot: tuple[float, float, float]) -> bool:
        """True if any person overlaps the footprint (the robot may not move there)."""
        return any(circle_touches_rect(px, pz, self.radius, *robot, *self.footprint) for px, pz in self.pos)


__all__ = ["PeopleWalkers", "circle_touches_rect", "rect_corners", "rect_gap"]
