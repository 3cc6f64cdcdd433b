"""What an algorithm core is given each cycle and what it answers (pure data; no clock, no bus).

Frames and units: poses and targets in the odometry frame (x, z mm; alpha rad, positive
clockwise from above, a heading alpha faces (sin alpha, cos alpha)); directions in the base
frame (rad, 0 ahead, + towards +X); speeds adv mm/s, rot rad/s (positive turns towards +X).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.pose import Pose, to_base, to_parent

from .geometry import ScanView


@dataclass(frozen=True, kw_only=True)
class Observation:
    """One cycle's input: the time (s, the robot's clock), the pose and speeds, the scan (base frame),
    the target (odometry frame), the footprint, the speed limits in force and whether turning in
    place is allowed now (``turn_ok(rot)``: the safety rule's verdict for a turn at rot rad/s)."""

    t_s: float
    pose: Pose
    adv: float
    rot: float
    view: ScanView
    target: tuple[float, float]
    footprint: Footprint
    max_adv: float
    max_rot: float
    turn_ok: Callable[[float], bool] = field(default=lambda rot: True)

    @property
    def can_turn_right(self) -> bool:
        """May it turn in place towards +X at max_rot (the safety rule's verdict, computed when asked)."""
        return self.turn_ok(self.max_rot)

    @property
    def can_turn_left(self) -> bool:
        """May it turn in place towards -X at max_rot."""
        return self.turn_ok(-self.max_rot)

    @property
    def can_rotate(self) -> bool:
        """May it turn in place either way."""
        return self.can_turn_right or self.can_turn_left

    def to_base(self, x: float, z: float) -> tuple[float, float]:
        """An odometry-frame point in the base frame, mm."""
        bx, bz = to_base(self.pose, x, z)
        return float(bx), float(bz)

    def to_odometry(self, x: float, z: float) -> tuple[float, float]:
        """A base-frame point in the odometry frame, mm."""
        ox, oz = to_parent(self.pose, x, z)
        return float(ox), float(oz)

    @property
    def target_base(self) -> tuple[float, float]:
        """The target in the base frame, mm."""
        return self.to_base(*self.target)

    @property
    def target_distance(self) -> float:
        """mm from the robot's centre to the target."""
        return math.hypot(self.target[0] - self.pose[0], self.target[1] - self.pose[1])


@dataclass(frozen=True, kw_only=True)
class Decision:
    """One cycle's answer: the wanted speeds (adv mm/s, rot rad/s, before the safety rule), the
    chosen direction (rad, base frame; None: no way found), the sub-goal steered to (odometry
    frame; None: the goal itself) and why (a short word for logs and pushNavState)."""

    adv: float
    rot: float
    direction: float | None
    subgoal: tuple[float, float] | None
    reason: str


class Algorithm(Protocol):
    """A navigation core: one decision per cycle, from an observation; state kept between cycles."""

    NAME: str

    def decide(self, obs: Observation) -> Decision:
        """The wanted command."""

    def reset(self) -> None:
        """Forget everything about the previous target."""


def heading_command(direction: float, *, distance: float, clearance: float, max_adv: float, max_rot: float,
                    rot_gain: float, turn_in_place: float, slow_distance: float, goal_slow: float,
                    min_factor: float = 0.15) -> tuple[float, float]:
    """The speed law shared by the cores: (adv mm/s, rot rad/s) to follow ``direction`` (rad, base
    frame). Slower near obstacles (``clearance`` mm from the footprint's edge: full speed from
    ``slow_distance``) and near the goal (``distance`` mm: full speed from ``goal_slow``), slower when
    turning (by the cosine of the direction, so the turning radius shrinks without rotating faster),
    and a turn in place when the direction is more than ``turn_in_place`` rad off."""
    rot = max(-max_rot, min(max_rot, rot_gain * direction))
    if abs(direction) >= turn_in_place:
        return 0.0, rot
    near_obstacle = max(min_factor, min(1.0, clearance / slow_distance)) if slow_distance > 0 else 1.0
    near_goal = max(min_factor, min(1.0, distance / goal_slow)) if goal_slow > 0 else 1.0
    turning = max(0.0, math.cos(direction)) * max(0.0, 1.0 - abs(direction) / turn_in_place)
    return max_adv * near_obstacle * near_goal * turning, rot
