"""A simulated differential base: speed limits, bounded acceleration, a command watchdog
and noisy wheel odometry. Pure: time comes in as arguments (real or lockstep clock).

Ground plane (InnerModel): x right, z forward, mm; alpha rad about Y, so the robot moves
along (sin alpha, cos alpha) and a positive rotation speed turns it clockwise seen from
above (RoboComp's DifferentialRobot convention).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.pose import Pose, arc, compose, inverse, wrap
from rclaser.interfaces import messages as m


@dataclass(frozen=True, kw_only=True)
class BaseLimits:
    """max_adv mm/s, max_rot rad/s, max_acc mm/s^2, max_rot_acc rad/s^2, watchdog_s: a base
    with no command for this long stops; noise: std of the relative error per step of the
    odometry's distance (odom_dist_noise) and rotation (odom_rot_noise)."""

    max_adv: float = 600.0
    max_rot: float = 1.2
    max_acc: float = 800.0
    max_rot_acc: float = 3.0
    watchdog_s: float = 0.5
    odom_dist_noise: float = 0.0
    odom_rot_noise: float = 0.0


def _towards(value: float, target: float, step: float) -> float:
    return min(value + step, target) if target > value else max(value - step, target)


def _finite_pose(x: float, z: float, alpha: float) -> Pose:
    pose = (float(x), float(z), float(alpha))
    if not all(math.isfinite(v) for v in pose):
        raise ValueError(f"pose must be finite, got x={x}, z={z}, alpha={alpha}")
    return pose


class DifferentialBase:
    """The simulated base: true pose, commanded and actual speeds, odometry."""

    def __init__(self, *, limits: BaseLimits = BaseLimits(), pose: Pose = (0.0, 0.0, 0.0),
                 seed: int = 0) -> None:
        self.limits = limits
        self.pose = pose  # ground truth
        self.odometry = (0.0, 0.0, 0.0)  # what the wheels report, from the start pose
        self.correction: Pose | None = None  # corrected = correction * odometry
        self.adv = self.rot = 0.0
        self.target_adv = self.target_rot = 0.0
        self.last_command_s = -math.inf
        self.clamped = 0  # commands beyond the limits, counted
        self._rng = np.random.default_rng(seed)

    def command(self, adv: float, rot: float, *, now_s: float) -> tuple[float, float]:
        """setSpeedBase: adv mm/s, rot rad/s, clamped to the limits; returns what was kept."""
        lim = self.limits
        if not (math.isfinite(adv) and math.isfinite(rot)):
            raise ValueError(f"speeds must be finite, got adv={adv}, rot={rot}")
        kept = (max(-lim.max_adv, min(lim.max_adv, adv)), max(-lim.max_rot, min(lim.max_rot, rot)))
        if kept != (adv, rot):
            self.clamped += 1
        self.target_adv, self.target_rot = kept
        self.last_command_s = now_s
        return kept

    def stop(self, *, now_s: float) -> None:
        """stopBase: target speeds zero (the base still decelerates within its limits)."""
        self.command(0.0, 0.0, now_s=now_s)

    def step(self, dt: float, *, now_s: float) -> None:
        """Advance dt s ending at now_s: the watchdog, bounded acceleration, motion, odometry."""
        lim = self.limits
        if now_s - self.last_command_s > lim.watchdog_s:
            self.target_adv = self.target_rot = 0.0
        adv0, rot0 = self.adv, self.rot
        self.adv = _towards(self.adv, self.target_adv, lim.max_acc * dt)
        self.rot = _towards(self.rot, self.target_rot, lim.max_rot_acc * dt)
        adv, rot = (adv0 + self.adv) / 2, (rot0 + self.rot) / 2  # mean speed over the step
        self.pose = arc(self.pose, adv, rot, dt)
        noisy_adv = adv * (1 + lim.odom_dist_noise * self._rng.standard_normal()) if lim.odom_dist_noise else adv
        noisy_rot = rot * (1 + lim.odom_rot_noise * self._rng.standard_normal()) if lim.odom_rot_noise else rot
        self.odometry = arc(self.odometry, noisy_adv, noisy_rot, dt)

    @property
    def is_moving(self) -> bool:
        """True while either speed is non-zero."""
        return self.adv != 0.0 or self.rot != 0.0

    def set_odometer(self, x: float, z: float, alpha: float) -> None:
        """setOdometerPose: the odometry now reads (x, z, alpha); ValueError if not finite."""
        self.odometry = _finite_pose(x, z, alpha)

    def reset_odometer(self) -> None:
        """resetOdometer: the odometry reads zero."""
        self.set_odometer(0.0, 0.0, 0.0)

    def correct_odometer(self, x: float, z: float, alpha: float) -> None:
        """correctOdometer: the corrected pose is (x, z, alpha) now and then moves with the odometry
        (reported in the corrected* fields); ValueError if not finite."""
        self.correction = compose(_finite_pose(x, z, alpha), inverse(self.odometry))

    @property
    def corrected(self) -> Pose:
        """The corrected pose: the odometry moved by the last correction (the odometry if none)."""
        if self.correction is None:
            return self.odometry
        x, z, a = compose(self.correction, self.odometry)
        return (x, z, wrap(a))

    def base_state(self, *, stamp_ns: int, node_id: str = "") -> m.TBaseState:
        """The odometry as RoboComp's TBaseState (advVz forward, advVx 0 for a differential base)."""
        x, z, a = self.odometry
        cx, cz, ca = self.corrected
        return m.TBaseState(header=m.THeader(stampNs=stamp_ns, nodeId=node_id), x=x, z=z, alpha=a,
                            correctedX=cx, correctedZ=cz, correctedAlpha=ca, advVx=0.0, advVz=self.adv,
                            rotV=self.rot, isMoving=self.is_moving)
