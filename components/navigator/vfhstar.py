"""VFH* (Ulrich & Borenstein 2000) on VFH+ (1998): a polar histogram, its binary and masked forms,
candidate directions from its valleys, a three-term cost, and an A* look-ahead. Pure: no clock,
no bus.

Frames and units: the base frame (mm, rad, 0 ahead, + towards +X). The steps of one cycle: ``VfhStar``.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from .decision import Decision, Observation, heading_command


@dataclass(frozen=True, kw_only=True)
class VfhParams:
    """sectors per turn; window mm; safety mm (enlargement beyond the half width); t_low, t_high
    thresholds; wide: a valley of more sectors is wide; mu1..mu3 cost weights; depth n_g; step mm
    (projection); discount per level; max_nodes: A* expansions at most; unknown_range mm; speeds:
    slow_distance, goal_slow mm, rot_gain 1/s, turn_in_place rad."""

    sectors: int = 72
    window: float = 2000.0
    safety: float = 200.0
    t_low: float = 0.4
    t_high: float = 0.6
    wide: int = 16
    mu1: float = 5.0
    mu2: float = 2.0
    mu3: float = 2.0
    depth: int = 3
    step: float = 500.0
    discount: float = 0.8
    max_nodes: int = 40
    unknown_range: float = 800.0
    slow_distance: float = 800.0
    goal_slow: float = 800.0
    rot_gain: float = 1.2
    turn_in_place: float = 1.0


def _delta(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    return np.abs((np.asarray(a) - b + math.pi) % (2 * math.pi) - math.pi)


def sector_centres(sectors: int) -> np.ndarray:
    """(K,) centre angle of each sector, rad, ascending from -pi."""
    return -math.pi + (np.arange(sectors) + 0.5) * (2 * math.pi / sectors)


def primary_histogram(px: np.ndarray, pz: np.ndarray, *, sectors: int, window: float, reach: float) -> np.ndarray:
    """(K,) largest enlarged magnitude per sector of the points (px, pz) mm; reach = R + safety mm."""
    d = np.hypot(px, pz)
    keep = d < window
    if not keep.any():
        return np.zeros(sectors)
    d, beta = d[keep], np.arctan2(px[keep], pz[keep])
    mag = 1.0 - (d / window) ** 2
    gamma = np.where(d > reach, np.arcsin(np.clip(reach / np.maximum(d, 1e-6), 0, 1)), math.pi / 2)
    cover = _delta(sector_centres(sectors)[None, :], beta[:, None]) <= gamma[:, None] + math.pi / sectors
    return np.where(cover, mag[:, None], 0.0).max(axis=0)


def binary_histogram(hist: np.ndarray, previous: np.ndarray | None, *, t_low: float, t_high: float) -> np.ndarray:
    """(K,) bool blocked: above t_high, free below t_low, else as ``previous`` (None: blocked)."""
    between = previous if previous is not None else np.ones(len(hist), bool)
    return np.where(hist > t_high, True, np.where(hist < t_low, False, between))


def masked_histogram(blocked: np.ndarray, px: np.ndarray, pz: np.ndarray, *, speed: float, max_rot: float,
                     reach: float) -> np.ndarray:
    """(K,) bool blocked after VFH+'s turning-circle mask at ``speed`` mm/s (radius speed / max_rot)."""
    sectors = len(blocked)
    r = max(speed, 0.0) / max(max_rot, 1e-6)
    centres = sector_centres(sectors)
    phi_r, phi_l = math.pi, -math.pi
    if r > 0 and px.size:
        beta = np.arctan2(px, pz)
        right = (beta > 0) & (np.hypot(px - r, pz) < r + reach)
        left = (beta < 0) & (np.hypot(px + r, pz) < r + reach)
        if right.any():
            phi_r = float(beta[right].min())
        if left.any():
            phi_l = float(beta[left].max())
    return blocked | (centres > phi_r) | (centres < phi_l)


def candidates(masked: np.ndarray, goal_dir: float, *, wide: int) -> np.ndarray:
    """(C,) candidate directions (rad) from the valleys of a masked histogram."""
    sectors = len(masked)
    centres = sector_centres(sectors)
    free = ~masked
    if free.all():
        return np.array([goal_dir])
    if not free.any():
        return np.zeros(0)
    start = int(np.flatnonzero(masked)[0])  # walk the circle from a blocked sector
    order = (np.arange(sectors) + start) % sectors
    out, run = [], []
    goal_k = int(np.argmin(_delta(centres, goal_dir)))
    for k in [*order, order[0]]:
        if free[k]:
            run.append(k)
            continue
        if run:
            w = len(run)
            if w > wide:
                out += [centres[run[wide // 2]], centres[run[-1 - wide // 2]]]
                if goal_k in run:
                    out.append(goal_dir)
            else:
                mid = run[w // 2] if w % 2 else None
                out.append(centres[mid] if mid is not None else
                           float(np.angle(np.exp(1j * centres[run[w // 2 - 1]]) + np.exp(1j * centres[run[w // 2]]))))
            run = []
    return np.array(out, dtype=np.float64)


def cost(c: np.ndarray, *, goal_dir: float, previous: float, p: VfhParams) -> np.ndarray:
    """VFH+'s three-term cost of candidate directions c (rad; the heading is 0)."""
    return p.mu1 * _delta(c, goal_dir) + p.mu2 * _delta(c, 0.0) + p.mu3 * _delta(c, previous)


class VfhStar:
    """The VFH* core; state: the previous binary histogram and the previous direction.

    Each cycle (``decide``), in the base frame, over ``sectors`` equal sectors:

    1. **Primary histogram.** Each obstacle point within ``window`` mm (hit and remembered beams, and a
       virtual point ``unknown_range`` along unknown beams) has magnitude ``1 - (d / window)**2`` (it
       grows as the obstacle gets closer) and is enlarged by ``asin((R + safety) / d)`` for the
       footprint and the safety distance (pi/2 within them). A sector takes the *largest* magnitude
       over it, not VFH's sum: with one beam per degree a sum counts beams, so a thin table leg would
       weigh less than a wall.
    2. **Binary histogram**, with two thresholds: blocked above ``t_high``, free below ``t_low``, and
       between them as in the previous cycle (hysteresis).
    3. **Masked histogram**: at the current speed the robot turns on circles of radius v / max_rot;
       an obstacle inside the right (left) circle, grown by R + safety, blocks every direction right
       (left) of it.
    4. **Candidates** from each valley (a run of free sectors): a narrow one (at most ``wide``
       sectors) gives its centre; a wide one its two sides ``wide / 2`` in, and the goal's direction
       when it lies inside. Obstacles farther than the goal (plus R + safety) are left out, so a goal
       in front of a wall can be approached.
    5. **Cost** ``mu1 * |c - goal| + mu2 * |c - heading| + mu3 * |c - previous|`` (angles, rad).
    6. **Look-ahead** (VFH*): each candidate is projected ``step`` mm ahead; at the projected pose the
       histogram is built again from the same points, its candidates projected in turn, to depth
       ``depth`` (n_g); costs are discounted by ``discount`` per level, and A* with a goal-direction
       heuristic finds the cheapest branch. Only its first direction is executed. ``depth = 0`` is
       plain VFH+.
    """

    NAME = "vfhstar"

    def __init__(self, params: VfhParams = VfhParams()) -> None:
        self.p = params
        self.reset()

    def reset(self) -> None:
        """Forget the hysteresis and the previous direction."""
        self.previous_binary: np.ndarray | None = None
        self.previous_dir = 0.0
        self.expanded, self.dead_ended, self.near = 0, False, False

    def _node_candidates(self, px: np.ndarray, pz: np.ndarray, gx: float, gz: float, *, speed: float,
                         max_rot: float, reach: float, previous: np.ndarray | None,
                         window: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        p = self.p
        hist = primary_histogram(px, pz, sectors=p.sectors, window=window or p.window, reach=reach)
        blocked = binary_histogram(hist, previous, t_low=p.t_low, t_high=p.t_high)
        masked = masked_histogram(blocked, px, pz, speed=speed, max_rot=max_rot, reach=reach)
        return candidates(masked, math.atan2(gx, gz), wide=p.wide), (hist, blocked)

    def choose(self, px: np.ndarray, pz: np.ndarray, gx: float, gz: float, *, speed: float, max_rot: float,
               reach: float) -> tuple[float | None, np.ndarray]:
        """The first direction (rad) of the cheapest branch to depth n_g, and the root's primary
        histogram; None when the root has no candidate, within ``window`` or, failing that, half of it
        (``near``: in a cramped place only the nearer obstacles decide; the magnitudes still slow it).
        When every branch dead-ends before depth n_g (in a small room, projections ``step`` mm ahead
        soon meet a wall), the root's cheapest candidate, as plain VFH+ would choose (``dead_ended``):
        the look-ahead found no proof of a way on, not a proof that there is none."""
        p = self.p
        cands, (hist, blocked) = self._node_candidates(px, pz, gx, gz, speed=speed, max_rot=max_rot, reach=reach,
                                                       previous=self.previous_binary)
        self.expanded, self.dead_ended, self.near = 1, False, False
        if cands.size == 0:  # no valley within the window: within half of it, only the nearer obstacles decide
            cands, (hist, blocked) = self._node_candidates(px, pz, gx, gz, speed=speed, max_rot=max_rot, reach=reach,
                                                           previous=None, window=p.window / 2)
            self.near = cands.size > 0
        self.previous_binary = blocked
        if cands.size == 0:
            return None, hist
        goal_dir = math.atan2(gx, gz)
        root_cost = cost(cands, goal_dir=goal_dir, previous=self.previous_dir, p=p)
        if p.depth <= 0 or cands.size == 1:
            return float(cands[int(np.argmin(root_cost))]), hist
        heap: list[tuple[float, int, int, float, float, float, float, float]] = []
        tie = 0
        for c, g in zip(cands, root_cost, strict=True):
            nx, nz, na = self._pose(0.0, 0.0, 0.0, float(c))
            tie += 1
            heapq.heappush(heap, (float(g) + self._heuristic(nx, nz, na, gx, gz, 1), tie, 1, float(c), nx, nz, na,
                                  float(g)))
        while heap:
            _, _, depth, first, x, z, a, g = heapq.heappop(heap)
            if depth >= p.depth or math.hypot(gx - x, gz - z) < p.step or self.expanded >= p.max_nodes:
                return first, hist
            # the points and the goal seen from the projected pose
            c_, s_ = math.cos(a), math.sin(a)
            qx, qz = c_ * (px - x) - s_ * (pz - z), s_ * (px - x) + c_ * (pz - z)
            lgx, lgz = c_ * (gx - x) - s_ * (gz - z), s_ * (gx - x) + c_ * (gz - z)
            sub, _ = self._node_candidates(qx, qz, lgx, lgz, speed=speed, max_rot=max_rot, reach=reach, previous=None)
            self.expanded += 1
            if sub.size == 0:
                continue  # a dead end: this branch is dropped
            sub_cost = cost(sub, goal_dir=math.atan2(lgx, lgz), previous=0.0, p=p) * p.discount ** depth
            for c, cc in zip(sub, sub_cost, strict=True):
                nx, nz, na = self._pose(x, z, a, float(c))
                tie += 1
                heapq.heappush(heap, (g + float(cc) + self._heuristic(nx, nz, na, gx, gz, depth + 1), tie, depth + 1,
                                      first, nx, nz, na, g + float(cc)))
        self.dead_ended = True  # every branch dead-ended within n_g steps: VFH+'s choice at the root
        return float(cands[int(np.argmin(root_cost))]), hist

    def _pose(self, x: float, z: float, a: float, c: float) -> tuple[float, float, float]:
        h = a + c
        return x + self.p.step * math.sin(h), z + self.p.step * math.cos(h), h

    def _heuristic(self, x: float, z: float, a: float, gx: float, gz: float, depth: int) -> float:
        rel = math.atan2(gx - x, gz - z) - a
        return self.p.discount ** depth * self.p.mu1 * float(_delta(rel, 0.0))

    def decide(self, obs: Observation) -> Decision:
        """One VFH* decision."""
        p, fp = self.p, obs.footprint
        px, pz = obs.view.obstacle_points(unknown_range=p.unknown_range)
        gx, gz = obs.target_base
        reach = fp.half_width + p.safety
        beyond = np.hypot(px, pz) > math.hypot(gx, gz) + reach  # obstacles past the goal do not matter
        px, pz = px[~beyond], pz[~beyond]
        direction, hist = self.choose(px, pz, gx, gz, speed=abs(obs.adv), max_rot=obs.max_rot, reach=reach)
        if direction is None:
            return Decision(adv=0.0, rot=0.0, direction=None, subgoal=None, reason="no-valley")
        self.previous_dir = direction
        k = int(np.argmin(_delta(sector_centres(p.sectors), direction)))
        adv, rot = heading_command(direction, distance=obs.target_distance, clearance=fp.clearance(px, pz),
                                   max_adv=obs.max_adv, max_rot=obs.max_rot, rot_gain=p.rot_gain,
                                   turn_in_place=p.turn_in_place, slow_distance=p.slow_distance, goal_slow=p.goal_slow)
        adv *= max(0.2, 1.0 - min(float(hist[k]), p.t_high) / p.t_high)
        reason = "vfh+-dead-ends" if self.dead_ended else f"vfh*-depth{p.depth}"
        reason += "/near" if self.near else ""
        return Decision(adv=adv, rot=rot, direction=direction, subgoal=None, reason=reason)
