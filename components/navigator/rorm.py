"""R-ORM: the Obstacle Restriction Method (Minguez 2005), relaxed so it does not halt between close
obstacles (after Chamorro & Vazquez-Martin 2009), with the paper's three changes (forget the sub-goal,
inertia, patience). Pure: no clock, no bus; time comes in the observation.

Frames and units: the base frame (mm, rad, 0 ahead, + towards +X); the kept sub-goal in the odometry
frame. One cycle, step by step: ``Rorm``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.pose import wrap

from .decision import Decision, Observation, heading_command

#: moved less than this (mm, or rad) since the last check: "has not moved" for patience
STILL_MM, STILL_RAD = 50.0, 0.15
#: two sub-goals closer than this (mm) are the same
SAME_SUBGOAL_MM = 300.0


@dataclass(frozen=True, kw_only=True)
class RormParams:
    """security_distance mm (ORM's Ds); relax: R-ORM's relaxation (False: plain ORM);
    min_clearance mm: the least security distance the relaxation goes down to; unknown_range mm: a
    virtual obstacle this far along unknown beams; tunnel_margin mm added to the half width for the
    reachability tunnel; speeds: slow_distance, goal_slow mm; rot_gain 1/s; turn_in_place rad;
    the paper's changes: forget_subgoal, inertia_ms (0 off), patience_ms (0 off), spin rad/s."""

    security_distance: float = 300.0
    relax: bool = True
    min_clearance: float = 40.0
    unknown_range: float = 800.0
    tunnel_margin: float = 40.0
    slow_distance: float = 800.0
    goal_slow: float = 800.0
    rot_gain: float = 1.2
    turn_in_place: float = 1.0
    forget_subgoal: bool = True
    inertia_ms: float = 1500.0
    patience_ms: float = 4000.0
    spin: float = 0.6


def tunnel_free(px: np.ndarray, pz: np.ndarray, tx: float, tz: float, *, half_width: float) -> bool:
    """Is the straight tunnel of ``half_width`` mm from the origin to (tx, tz) free of the points?"""
    length = math.hypot(tx, tz)
    if length < 1e-6 or px.size == 0:
        return True
    ux, uz = tx / length, tz / length
    along = px * ux + pz * uz
    across = np.abs(px * uz - pz * ux)
    inside = (along > 0) & (along < length) & (across < half_width)
    return not bool(inside.any())


def candidate_subgoals(angle: np.ndarray, ranges: np.ndarray, *, half_width: float, security: float,
                       full_circle: bool) -> np.ndarray:
    """(C, 2) candidate sub-goals (x, z) mm in the base frame: past the nearer edge of each gap
    between consecutive beams whose ranges (mm; inf: open) jump by more than the robot's width, and
    along open stretches. ``ranges`` sorted by ``angle``."""
    n = len(angle)
    if n < 2:
        return np.zeros((0, 2))
    cap = np.where(np.isfinite(ranges), ranges, np.inf)
    nxt = np.roll(np.arange(n), -1) if full_circle else np.arange(1, n)
    cur = np.arange(n) if full_circle else np.arange(n - 1)
    r0, r1 = cap[cur], cap[nxt]
    with np.errstate(invalid="ignore"):
        jump = np.abs(np.where(np.isinf(r0) & np.isinf(r1), 0.0, r1 - r0))
    gaps = np.flatnonzero(jump > 2 * half_width)
    out = []
    for g in gaps:
        i, j = cur[g], nxt[g]
        near, far = (i, j) if r0[g] < r1[g] else (j, i)
        d_near = cap[near]
        side = math.copysign(1.0, wrap(float(angle[far] - angle[near])))
        offset = math.asin(min(1.0, (half_width + security) / max(d_near, half_width + security)))
        a = float(angle[near]) + side * offset
        d = min(d_near + half_width, float(cap[far])) if np.isfinite(cap[far]) else d_near + half_width
        out.append((d * math.sin(a), d * math.cos(a)))
    open_beams = np.flatnonzero(np.isinf(cap))
    for k in open_beams[:: max(1, len(open_beams) // 24)] if open_beams.size else ():
        a = float(angle[k])
        out.append((1500.0 * math.sin(a), 1500.0 * math.cos(a)))
    return np.array(out, dtype=np.float64).reshape(-1, 2)


def _bounds(rel: np.ndarray, dist: np.ndarray, *, radius: float, security: float) -> tuple[float, float]:
    """(left bound, right bound), rad relative to the sub-goal direction: directions > right bound
    and < left bound are forbidden (+inf / -inf: that side is free)."""
    reach = radius + security
    alpha = np.where(dist > reach, np.arcsin(np.clip(reach / np.maximum(dist, 1e-6), 0.0, 1.0)), math.pi / 2)
    gamma = np.clip(math.pi / 2 * (1.0 - (dist - radius) / max(security, 1e-6)), 0.0, math.pi / 2)
    beta = alpha + gamma
    right = rel >= 0
    rb = float(np.min(rel[right] - beta[right])) if right.any() else math.inf
    lb = float(np.max(rel[~right] + beta[~right])) if (~right).any() else -math.inf
    return lb, rb


def orm_direction(px: np.ndarray, pz: np.ndarray, subgoal: tuple[float, float], *, radius: float, security: float,
                  relax: bool, min_clearance: float) -> tuple[float | None, str]:
    """The ORM direction (rad, base frame) towards ``subgoal`` among obstacle points (px, pz) mm, and
    which case decided it ('free', 'right', 'left', 'both', 'relaxed'); None with 'halted' when there
    is no direction (plain ORM in a narrow passage, or R-ORM below MinClearance)."""
    sx, sz = subgoal
    theta = math.atan2(sx, sz)
    d_sg = math.hypot(sx, sz)
    dist = np.hypot(px, pz)
    keep = dist < d_sg  # obstacles beyond the sub-goal do not constrain the way to it
    rel = (np.arctan2(px[keep], pz[keep]) - theta + math.pi) % (2 * math.pi) - math.pi
    dist = dist[keep]
    if rel.size == 0:
        return theta, "free"
    lb, rb = _bounds(rel, dist, radius=radius, security=security)
    if lb < 0 < rb:
        return theta, "free"
    if lb < rb:
        if math.isinf(lb):
            return wrap(theta + rb), "right"
        if math.isinf(rb):
            return wrap(theta + lb), "left"
        return wrap(theta + (rb if abs(rb) < abs(lb) else lb)), "both"
    if not relax:
        return None, "halted"
    lo, hi = min_clearance, security
    lb, rb = _bounds(rel, dist, radius=radius, security=lo)
    if lb >= rb:
        return None, "halted"
    for _ in range(10):  # the largest security distance that leaves room between the two bounds
        mid = 0.5 * (lo + hi)
        mlb, mrb = _bounds(rel, dist, radius=radius, security=mid)
        if mlb < mrb:
            lo, lb, rb = mid, mlb, mrb
        else:
            hi = mid
    if math.isinf(lb) or math.isinf(rb):
        return wrap(theta + (rb if math.isinf(lb) else lb)), "relaxed"
    return wrap(theta + 0.5 * (lb + rb)), "relaxed"


class Rorm:
    """The R-ORM core with the paper's three changes; state: the sub-goal (odometry frame) and the
    patience clock.

    Each cycle (``decide``), in the base frame:

    1. **Sub-goal.** The goal itself if it is *reachable*: the tunnel of the robot's width from the
       robot to it holds no obstacle (``tunnel_free``). Otherwise candidate sub-goals
       (``candidate_subgoals``): in each gap between two consecutive beams whose obstacle ranges jump
       by more than the robot's width (past the nearer edge, clear of it by the robot's half width plus
       the security distance), and along open beams; the reachable candidate nearest the goal wins.
       None reachable: blocked.
    2. **Motion constraints** (``_bounds``). Each obstacle point at distance d, angle t is on the right
       (t past the sub-goal direction towards +X) or on the left; it forbids the directions from its
       tangent bound towards it: ``beta = alpha + gamma``, ``alpha = asin((R + Ds) / d)`` (pi/2 within
       R + Ds), ``gamma = pi/2 * (1 - (d - R) / Ds)`` clipped to [0, pi/2] (inside the security zone the
       bound is pushed away further). Right obstacles forbid psi >= t - beta, left ones psi <= t + beta
       (psi relative to the sub-goal direction); obstacles farther than the sub-goal do not constrain.
    3. **Direction** (``orm_direction``). Nothing forbids the sub-goal direction: take it. One side
       constrains: its bound. Both sides, with room between their bounds: the nearer bound to the
       sub-goal. Both sides with *no* room (a passage narrower than 2 (R + Ds)): plain ORM has no
       direction and halts. **The relaxation** (R-ORM): the security distance is relaxed, per cycle and
       for this decision only, to the largest value in [MinClearance, Ds] that leaves room (bisection),
       and the robot takes the middle of the passage that leaves; it halts only when even MinClearance
       leaves none. (Chamorro & Vazquez-Martin relax ORM's constraints where both sides restrict the
       motion; this is this project's reading, stated so its behaviour can be checked.)
    4. **Speeds** (``decision.heading_command``): slower near obstacles and near the goal, slower while
       turning (a smaller turning radius without faster rotation), a turn in place when the direction
       is far off.

    The paper's three changes (each a switch): **forget the sub-goal** as soon as the final goal is
    reachable (otherwise a kept sub-goal is followed to its end); **inertia**: a new sub-goal is kept
    for Inertia ms (re-chosen only if it becomes unreachable or is reached); **patience**: a robot that
    has not moved for Patience ms spins in place until a different sub-goal is set (or it has turned a
    whole turn).
    """

    NAME = "rorm"

    def __init__(self, params: RormParams = RormParams()) -> None:
        self.p = params
        self.reset()

    def reset(self) -> None:
        """Forget the sub-goal and the patience clock."""
        self.subgoal: tuple[float, float] | None = None
        self.subgoal_since = -math.inf
        self.still_since: float | None = None
        self.still_pose: tuple[float, float, float] | None = None
        self.spinning = False
        self.spin_from: tuple[float, float] | None = None
        self.spun = self.last_heading = 0.0

    def _patience(self, obs: Observation) -> None:
        x, z, a = obs.pose
        if self.spinning:
            self.spun += abs(wrap(a - self.last_heading))
            self.last_heading = a
            if self.spun >= 2 * math.pi:  # a whole turn and nothing new: the patience clock starts again
                self.spinning, self.still_pose, self.still_since = False, obs.pose, obs.t_s
            return
        if self.still_pose is None or math.hypot(x - self.still_pose[0], z - self.still_pose[1]) > STILL_MM \
                or abs(wrap(a - self.still_pose[2])) > STILL_RAD:
            self.still_pose, self.still_since = obs.pose, obs.t_s
        if self.p.patience_ms > 0 and obs.t_s - self.still_since > self.p.patience_ms / 1000:
            self.spinning, self.spin_from, self.spun, self.last_heading = True, self.subgoal, 0.0, a

    def decide(self, obs: Observation) -> Decision:
        """One R-ORM decision."""
        p, fp = self.p, obs.footprint
        radius = fp.half_width
        view = obs.view
        px, pz = view.obstacle_points(unknown_range=p.unknown_range)
        gx, gz = obs.target_base
        # a sub-goal is reachable through a tunnel the robot passes with the relaxation's least clearance
        hw = radius + max(p.tunnel_margin, p.min_clearance if p.relax else p.security_distance)
        goal_ok = tunnel_free(px, pz, gx, gz, half_width=hw)
        self._patience(obs)
        # the sub-goal: the paper's forget / inertia rules over R-ORM's choice
        kept = None
        if self.subgoal is not None:
            sx, sz = obs.to_base(*self.subgoal)
            reached = math.hypot(sx, sz) < radius + p.security_distance
            young = obs.t_s - self.subgoal_since < p.inertia_ms / 1000
            if not reached and tunnel_free(px, pz, sx, sz, half_width=hw) and young \
                    and not (goal_ok and p.forget_subgoal):
                kept = (sx, sz)
        if kept is not None:
            steer, reason = kept, "subgoal-kept"
        elif goal_ok:
            self.subgoal, steer, reason = None, (gx, gz), "goal-reachable"
        else:
            cands = candidate_subgoals(view.angle, view.obstacle_ranges(unknown_range=p.unknown_range),
                                       half_width=radius, security=p.security_distance, full_circle=view.full_circle)
            best = None
            if len(cands):
                to_goal = np.hypot(cands[:, 0] - gx, cands[:, 1] - gz)
                order = np.argsort(to_goal + 0.3 * np.hypot(cands[:, 0], cands[:, 1]))
                for k in order[:40]:
                    if tunnel_free(px, pz, float(cands[k, 0]), float(cands[k, 1]), half_width=hw):
                        best = (float(cands[k, 0]), float(cands[k, 1]))
                        break
            if best is None:
                self.subgoal = None
                return self._spin_or_stop(obs, reason="blocked")
            new = obs.to_odometry(*best)
            if self.subgoal is None or math.hypot(new[0] - self.subgoal[0], new[1] - self.subgoal[1]) > SAME_SUBGOAL_MM:
                self.subgoal_since = obs.t_s
            self.subgoal, steer, reason = new, best, "subgoal"
        if self.spinning:
            fresh = self.subgoal is not None and (self.spin_from is None or math.hypot(
                self.subgoal[0] - self.spin_from[0], self.subgoal[1] - self.spin_from[1]) > SAME_SUBGOAL_MM)
            if fresh:
                self.spinning, self.still_pose, self.still_since = False, obs.pose, obs.t_s
            else:
                return self._spin_or_stop(obs, reason="patience-spin")
        direction, case = orm_direction(px, pz, steer, radius=radius, security=p.security_distance, relax=p.relax,
                                        min_clearance=p.min_clearance)
        if direction is None:
            return self._spin_or_stop(obs, reason="halted")
        adv, rot = heading_command(direction, distance=obs.target_distance, clearance=fp.clearance(px, pz),
                                   max_adv=obs.max_adv, max_rot=obs.max_rot, rot_gain=p.rot_gain,
                                   turn_in_place=p.turn_in_place, slow_distance=p.slow_distance, goal_slow=p.goal_slow)
        return Decision(adv=adv, rot=rot, direction=direction, subgoal=self.subgoal, reason=f"{reason}/{case}")

    def _spin_or_stop(self, obs: Observation, *, reason: str) -> Decision:
        """Patience's spin (towards the goal's side) while it lasts and turning is allowed, else stop."""
        if self.spinning and obs.can_rotate:
            gx, _ = obs.target_base
            rot = math.copysign(min(self.p.spin, obs.max_rot), gx if gx else 1.0)
            return Decision(adv=0.0, rot=rot, direction=None, subgoal=self.subgoal, reason="patience-spin")
        return Decision(adv=0.0, rot=0.0, direction=None, subgoal=self.subgoal, reason=reason)
