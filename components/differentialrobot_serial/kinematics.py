"""Wheels and the base: RoboComp's (adv, rot) to wheel speeds and back, and wheel odometry from encoder counts.

RoboComp's convention (InnerModel ground plane: x right, z forward, mm; alpha rad about Y): adv mm/s forward,
rot rad/s positive clockwise seen from above -- so a positive rot drives the LEFT wheel forward and the
right wheel back: left = adv + rot * axle / 2, right = adv - rot * axle / 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rclaser.components.lib.pose import Pose, arc


@dataclass(frozen=True, kw_only=True)
class Mechanics:
    """Wheel radius and axle length (between the wheels' contact points) mm, encoder counts per wheel
    revolution (a float), gear ratio (wheel revolutions per encoder shaft revolution, 1 if on the wheel)."""

    wheel_radius: float
    axle_length: float
    ticks_per_rev: float
    gear_ratio: float = 1.0

    @property
    def mm_per_tick(self) -> float:
        """Distance a wheel rolls per encoder count, mm."""
        return 2 * math.pi * self.wheel_radius / (self.ticks_per_rev * self.gear_ratio)


def wheel_speeds(adv: float, rot: float, *, axle_length: float) -> tuple[float, float]:
    """(left, right) wheel speeds mm/s of (adv mm/s, rot rad/s clockwise)."""
    half = rot * axle_length / 2
    return adv + half, adv - half


def base_speeds(left: float, right: float, *, axle_length: float) -> tuple[float, float]:
    """(adv mm/s, rot rad/s clockwise) of wheel speeds."""
    return (left + right) / 2, (left - right) / axle_length


class WheelOdometry:
    """Encoder counts in, the base's motion out: each new (left, right) reading moves the pose by the arc its
    wheels rolled (counts differenced modulo the protocol's roll-over)."""

    def __init__(self, mechanics: Mechanics, *, modulo: int) -> None:
        self.mech, self.modulo = mechanics, modulo
        self.last: tuple[int, int] | None = None
        self.last_s: float | None = None
        self.adv = self.rot = 0.0  # measured, mm/s and rad/s
        self.left_speed = self.right_speed = 0.0  # measured wheel speeds, mm/s

    def _delta(self, new: int, old: int) -> int:
        if not self.modulo:
            return new - old
        d = (new - old) % self.modulo
        return d - self.modulo if d >= self.modulo // 2 else d

    def update(self, pose: Pose, left: int, right: int, *, now_s: float) -> Pose:
        """The pose after the wheels moved from the last reading to (left, right) counts at now_s."""
        if self.last is None or self.last_s is None:
            self.last, self.last_s = (left, right), now_s
            return pose
        k = self.mech.mm_per_tick
        dl, dr = self._delta(left, self.last[0]) * k, self._delta(right, self.last[1]) * k
        dt = max(now_s - self.last_s, 1e-3)
        self.last, self.last_s = (left, right), now_s
        dist, dalpha = (dl + dr) / 2, (dl - dr) / self.mech.axle_length
        self.left_speed, self.right_speed = dl / dt, dr / dt
        self.adv, self.rot = dist / dt, dalpha / dt
        return arc(pose, dist, dalpha, 1.0)

    def restart(self) -> None:
        """Forget the last counts (a reconnected base may report any counts)."""
        self.last = self.last_s = None
        self.adv = self.rot = self.left_speed = self.right_speed = 0.0
