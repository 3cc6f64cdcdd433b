"""What the robot does when it has stood still too long with a target (pure; no clock, no bus), instead of
spinning in place for nothing:

1. **Look**: turn only when the scan holds unknown beams towards the goal *and* the goal's direction lies in a
   blind sector of the robot's cameras (the coverage model's, from the InnerModel, fixed to the robot): the turn,
   out of the sector by its nearer edge, brings that direction into a camera's view. Unknown for any other reason
   (out of range, behind an obstacle) is not helped by turning.
2. **Arc out**: a slow forward arc towards the side the goal lies on (else the other), a bounded distance, when
   the safety rule allows it: out of a corner where neither turn in place is allowed and straight back runs
   along what blocks the turn (a table's edge beside the robot).
3. **Back up** a bounded distance straight back (nav2's BackUp), only over space known free: the footprint swept
   backwards, grown by the safety distance, over the stopping distance.
4. Else **BLOCKED**, reported; the algorithm keeps deciding every cycle and the robot goes on as soon as it can;
   every ``patience_s`` in BLOCKED the steps above are tried again (within their budgets per target), since what
   blocked them may have gone; a new target starts afresh.

Frames and units: the base frame (mm, rad; laser convention); speeds mm/s, rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.pose import Pose, wrap

from .geometry import UNKNOWN, FreeSpace, ScanView
from .safety import SafetyLimits, _swept_ok, stopping_distance

#: moved less than this (mm, or rad) since the last check: "has not moved"
STILL_MM, STILL_RAD = 50.0, 0.15
#: unknown beams within this of the needed direction are the ones looked for, rad
LOOK_HALF_RAD = 0.4
#: the arc out: its advance, and the least the safety rule must allow on it to be taken, mm/s
ARC_ADV, ARC_MIN_ADV = 120.0, 40.0


@dataclass(frozen=True, kw_only=True)
class RecoveryParams:
    """patience_s: standing still this long with a target starts a recovery (0: never); backup_mm, backup_speed
    mm/s: how far and how fast it backs up (0 mm: never); backups: at most this many per target; blind: the
    cameras' blind sectors ((from, to) rad, base frame) where a turn brings unknown space into view; look_rot
    rad/s; arc_mm, arc_rot rad/s: the forward arc out of a spot where no turn in place is allowed (0 mm: never),
    at most ``backups`` per target."""

    patience_s: float = 4.0
    backup_mm: float = 300.0
    backup_speed: float = 120.0
    backups: int = 3
    blind: tuple[tuple[float, float], ...] = ()
    look_rot: float = 0.5
    arc_mm: float = 300.0
    arc_rot: float = 0.4


def in_sectors(angle: float, sectors: tuple[tuple[float, float], ...]) -> bool:
    """Does ``angle`` (rad) lie in one of ``sectors`` ((from, to) rad, counter-clockwise from ``from``)?"""
    a = wrap(angle)
    for lo, hi in sectors:
        if (wrap(a - lo)) % (2 * math.pi) <= (hi - lo) % (2 * math.pi) + 1e-9:
            return True
    return False


def back_clear(free: FreeSpace, footprint: Footprint, *, speed: float, limits: SafetyLimits) -> bool:
    """May it back up straight at ``speed`` mm/s: the footprint swept backwards over its stopping distance (and
    one step more), grown by the safety distance, known free."""
    need = stopping_distance(speed, latency_s=limits.latency_s, deceleration=limits.deceleration) + limits.step
    s = np.arange(limits.step, need + limits.step / 2, limits.step)
    zeros = np.zeros_like(s)
    return bool(_swept_ok(free, footprint, zeros, -s, zeros, margin=limits.safety_distance).all())


class Recovery:
    """The patience clock and the recovery in progress (``mode``: "", "look", "back-up", "blocked": nothing to do; the
    navigator reports BLOCKED while the algorithm's commands stay refused)."""

    def __init__(self, params: RecoveryParams = RecoveryParams()) -> None:
        self.p = params
        self.reset()

    def reset(self) -> None:
        """A new target: the clock restarts, no recovery, no backups made."""
        self.mode = ""
        self.still_pose: Pose | None = None
        self.still_since = 0.0
        self.heading, self.last_heading = 0.0, 0.0  # rad turned since the still pose (unwrapped), the last heading
        self.swing = (0.0, 0.0)  # the least and most of ``heading`` so far, rad
        self.backup_from: Pose | None = None
        self.backups, self.arcs, self.arc_sign = 0, 0, 1.0
        self.blocked_s = -math.inf  # when BLOCKED was last decided

    def moved(self, pose: Pose, t_s: float) -> bool:
        """Track the pose (odometry frame); True once it has made no progress for patience_s. Progress: moving more
        than STILL_MM from where the clock started, or turning STILL_RAD beyond any heading reached since then
        (so swinging back and forth between two refused turns, or spinning a full turn on the spot, is not
        progress). Progress ends a BLOCKED."""
        if self.still_pose is None or math.hypot(pose[0] - self.still_pose[0], pose[1] - self.still_pose[1]) \
                > STILL_MM:
            self.still_pose, self.heading, self.last_heading, self.swing = pose, 0.0, pose[2], (0.0, 0.0)
            self._progress(t_s)
        else:
            self.heading += wrap(pose[2] - self.last_heading)
            self.last_heading = pose[2]
            lo, hi = self.swing
            if hi - lo < 2 * math.pi and (self.heading > hi + STILL_RAD or self.heading < lo - STILL_RAD):
                self.swing = (min(lo, self.heading), max(hi, self.heading))
                self._progress(t_s)
        return self.p.patience_s > 0 and t_s - self.still_since >= self.p.patience_s

    def _end(self, pose: Pose, t_s: float) -> None:
        """A manoeuvre is over: decide again, with the patience clock restarted from here."""
        self.mode, self.still_pose = "", None
        self.moved(pose, t_s)

    def _progress(self, t_s: float) -> None:
        self.still_since = t_s
        if self.mode == "blocked":
            self.mode = ""

    def act(self, *, pose: Pose, t_s: float, view: ScanView, free: FreeSpace, footprint: Footprint,
            limits: SafetyLimits, need: float | None, turn_ok: object,
            arc_ok: object = lambda adv, rot: 0.0) -> tuple[float, float, str] | None:
        """This cycle's recovery command (adv, rot, reason) or None (no recovery, or BLOCKED: the algorithm drives,
        ``mode`` says whether it is blocked). ``need``:
        the direction (rad, base frame) the robot needs; ``turn_ok(rot)``: the safety rule's verdict on a turn;
        ``arc_ok(adv, rot)``: the advance (mm/s) the safety rule allows on an arc."""
        stuck = self.moved(pose, t_s)
        if self.mode == "back-up":
            assert self.backup_from is not None
            gone = math.hypot(pose[0] - self.backup_from[0], pose[1] - self.backup_from[1])
            if gone < self.p.backup_mm and back_clear(free, footprint, speed=self.p.backup_speed, limits=limits):
                return -self.p.backup_speed, 0.0, "backing-up"
            return self._end(pose, t_s)  # done (or no longer clear): decide again
        if self.mode == "arc-out":  # a forward arc towards the needed side, a bounded distance
            assert self.backup_from is not None
            gone = math.hypot(pose[0] - self.backup_from[0], pose[1] - self.backup_from[1])
            rot = math.copysign(self.p.arc_rot, self.arc_sign)
            if gone < self.p.arc_mm and arc_ok(ARC_ADV, rot) >= ARC_MIN_ADV:  # type: ignore[operator]
                return ARC_ADV, rot, "arcing-out"
            return self._end(pose, t_s)
        if self.mode == "look":  # turn until the needed direction is out of the blind sectors, or the turn is refused
            rot = self._look_rot(need)
            if rot and turn_ok(rot):  # type: ignore[operator]
                return 0.0, rot, "looking"
            return self._end(pose, t_s)
        if not stuck or (self.mode == "blocked" and t_s - self.blocked_s < self.p.patience_s):
            return None  # BLOCKED: the algorithm goes on deciding; any motion ends it; patience_s on, try again
        # stuck: look, else back up, else BLOCKED
        if need is not None and self._unknown_towards(view, need):
            rot = self._look_rot(need)
            if rot and turn_ok(rot):  # type: ignore[operator]
                self.mode = "look"
                return 0.0, rot, "looking"
        if self.p.arc_mm > 0 and self.arcs < self.p.backups and need is not None:
            sign = 1.0 if need >= 0 else -1.0
            for side in (sign, -sign):  # the needed side first
                if arc_ok(ARC_ADV, side * self.p.arc_rot) >= ARC_MIN_ADV:  # type: ignore[operator]
                    self.mode, self.backup_from, self.arc_sign = "arc-out", pose, side
                    self.arcs += 1
                    return ARC_ADV, side * self.p.arc_rot, "arcing-out"
        if self.p.backup_mm > 0 and self.backups < self.p.backups \
                and back_clear(free, footprint, speed=self.p.backup_speed, limits=limits):
            self.mode, self.backup_from = "back-up", pose
            self.backups += 1
            return -self.p.backup_speed, 0.0, "backing-up"
        self.mode, self.blocked_s = "blocked", t_s
        return None

    def _look_rot(self, need: float | None) -> float:
        """The turn (rad/s) that takes direction ``need`` (rad, base frame) out of the blind sector it lies in by
        the nearer edge (a turn by +d moves a direction by -d in the base frame); 0 when it lies in none."""
        if need is None:
            return 0.0
        for lo, hi in self.p.blind:
            if in_sectors(need, ((lo, hi),)):
                to_lo = wrap(need - lo) % (2 * math.pi)  # turning towards +X this much puts it at lo
                to_hi = wrap(hi - need) % (2 * math.pi)
                return self.p.look_rot if to_lo <= to_hi else -self.p.look_rot
        return 0.0

    @staticmethod
    def _unknown_towards(view: ScanView, need: float) -> bool:
        """Unknown beams within LOOK_HALF_RAD of the direction ``need``."""
        d = np.abs((view.angle - need + math.pi) % (2 * math.pi) - math.pi)
        return bool(((d <= LOOK_HALF_RAD) & (view.state == UNKNOWN)).any())
