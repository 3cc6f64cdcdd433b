"""What every differential base does with its commands and its odometer, simulated or real: speed limits
(commands beyond them clamped and counted), a ramp bounded by acceleration and deceleration, the command
watchdog, and RoboComp's odometer calls (set, reset, correct). Pure: time comes in as arguments.

Ground plane (InnerModel): x right, z forward, mm; alpha rad about Y; a positive rotation speed turns
the base clockwise seen from above (RoboComp's DifferentialRobot convention).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .pose import Pose, compose, inverse, wrap


@dataclass(frozen=True, kw_only=True)
class CommandLimits:
    """max_adv mm/s, max_rot rad/s; max_acc mm/s^2 and max_rot_acc rad/s^2 when speeding up, max_dec mm/s^2
    when slowing down (None: max_acc); watchdog_s: with no command for this long the base stops."""

    max_adv: float = 600.0
    max_rot: float = 1.2
    max_acc: float = 800.0
    max_rot_acc: float = 3.0
    max_dec: float | None = None
    watchdog_s: float = 0.5

    @property
    def deceleration(self) -> float:
        """mm/s^2 when slowing down."""
        return self.max_acc if self.max_dec is None else self.max_dec


def towards(value: float, target: float, step: float) -> float:
    """``value`` moved towards ``target`` by at most ``step``."""
    return min(value + step, target) if target > value else max(value - step, target)


class CommandShaper:
    """setSpeedBase's commands clamped to the limits (``clamped`` counts those that were), the watchdog,
    and the ramped speeds ``adv`` mm/s, ``rot`` rad/s that ``step`` advances."""

    def __init__(self, limits: CommandLimits) -> None:
        self.limits = limits
        self.adv = self.rot = 0.0
        self.target_adv = self.target_rot = 0.0
        self.last_command_s = -math.inf
        self.clamped = 0

    def command(self, adv: float, rot: float, *, now_s: float) -> tuple[float, float]:
        """setSpeedBase: adv mm/s, rot rad/s, clamped; what was kept. ValueError if not finite."""
        lim = self.limits
        if not (math.isfinite(adv) and math.isfinite(rot)):
            raise ValueError(f"speeds must be finite, got adv={adv}, rot={rot}")
        kept = (max(-lim.max_adv, min(lim.max_adv, adv)), max(-lim.max_rot, min(lim.max_rot, rot)))
        if kept != (adv, rot):
            self.clamped += 1
        self.target_adv, self.target_rot = kept
        self.last_command_s = now_s
        return kept

    def expired(self, now_s: float) -> bool:
        """No command for longer than the watchdog."""
        return now_s - self.last_command_s > self.limits.watchdog_s

    def halt(self) -> None:
        """Targets and ramped speeds zero at once (the watchdog, an emergency stop: the braking is the base's)."""
        self.target_adv = self.target_rot = self.adv = self.rot = 0.0

    def step(self, dt: float, *, now_s: float) -> tuple[float, float]:
        """Advance the ramp by dt s ending at now_s (targets zeroed first if the watchdog expired); the mean
        (adv, rot) over the step."""
        lim = self.limits
        if self.expired(now_s):
            self.target_adv = self.target_rot = 0.0
        adv0, rot0 = self.adv, self.rot
        slowing = abs(self.target_adv) < abs(self.adv) or self.target_adv * self.adv < 0
        self.adv = towards(self.adv, self.target_adv, (lim.deceleration if slowing else lim.max_acc) * dt)
        self.rot = towards(self.rot, self.target_rot, lim.max_rot_acc * dt)
        return (adv0 + self.adv) / 2, (rot0 + self.rot) / 2


def finite_pose(x: float, z: float, alpha: float) -> Pose:
    """(x, z, alpha) as floats; ValueError if any is not finite."""
    pose = (float(x), float(z), float(alpha))
    if not all(math.isfinite(v) for v in pose):
        raise ValueError(f"pose must be finite, got x={x}, z={z}, alpha={alpha}")
    return pose


class Odometer:
    """The odometry (``pose``, mm and rad in the odometry frame) and RoboComp's odometer calls; the
    corrected pose moves with the odometry from the last correctOdometer."""

    def __init__(self) -> None:
        self.pose: Pose = (0.0, 0.0, 0.0)
        self.correction: Pose | None = None

    def set(self, x: float, z: float, alpha: float) -> None:
        """setOdometerPose: the odometry now reads (x, z, alpha)."""
        self.pose = finite_pose(x, z, alpha)

    def reset(self) -> None:
        """resetOdometer: the odometry reads zero."""
        self.set(0.0, 0.0, 0.0)

    def correct(self, x: float, z: float, alpha: float) -> None:
        """correctOdometer: the corrected pose is (x, z, alpha) now."""
        self.correction = compose(finite_pose(x, z, alpha), inverse(self.pose))

    @property
    def corrected(self) -> Pose:
        """The corrected pose (the odometry if never corrected)."""
        if self.correction is None:
            return self.pose
        x, z, a = compose(self.correction, self.pose)
        return (x, z, wrap(a))
