"""A simulated differential base: speed limits, bounded acceleration, a command watchdog
and noisy wheel odometry. Pure: time comes in as arguments (real or lockstep clock).

Ground plane (InnerModel): x right, z forward, mm; alpha rad about Y, so the robot moves
along (sin alpha, cos alpha) and a positive rotation speed turns it clockwise seen from
above (RoboComp's DifferentialRobot convention).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.base_command import CommandLimits, CommandShaper, Odometer
from rclaser.components.lib.pose import Pose, arc
from rclaser.interfaces import messages as m


@dataclass(frozen=True, kw_only=True)
class BaseLimits(CommandLimits):
    """The command limits and watchdog (``CommandLimits``: max_adv mm/s, max_rot rad/s, max_acc mm/s^2,
    max_rot_acc rad/s^2, watchdog_s), and the odometry's noise: std of the relative error per step of
    its distance (odom_dist_noise) and rotation (odom_rot_noise)."""

    odom_dist_noise: float = 0.0
    odom_rot_noise: float = 0.0


class DifferentialBase:
    """The simulated base: true pose, the shared command shaping and odometer, noisy odometry."""

    def __init__(self, *, limits: BaseLimits = BaseLimits(), pose: Pose = (0.0, 0.0, 0.0),
                 seed: int = 0) -> None:
        self.limits = limits
        self.pose = pose  # ground truth
        self.shaper = CommandShaper(limits)
        self.odometer = Odometer()  # what the wheels report, from the start pose
        self.last_adv = self.last_rot = 0.0  # the mean speeds of the last step, mm/s and rad/s
        self._rng = np.random.default_rng(seed)

    # the shaper's state, as the simulator and its tests read it
    adv = property(lambda self: self.shaper.adv)
    rot = property(lambda self: self.shaper.rot)
    target_adv = property(lambda self: self.shaper.target_adv)
    target_rot = property(lambda self: self.shaper.target_rot)
    clamped = property(lambda self: self.shaper.clamped)
    last_command_s = property(lambda self: self.shaper.last_command_s)

    @property
    def odometry(self) -> Pose:
        """The odometry's pose."""
        return self.odometer.pose

    def command(self, adv: float, rot: float, *, now_s: float) -> tuple[float, float]:
        """setSpeedBase: adv mm/s, rot rad/s, clamped to the limits; returns what was kept."""
        return self.shaper.command(adv, rot, now_s=now_s)

    def stop(self, *, now_s: float) -> None:
        """stopBase: target speeds zero (the base still decelerates within its limits)."""
        self.command(0.0, 0.0, now_s=now_s)

    def step(self, dt: float, *, now_s: float) -> None:
        """Advance dt s ending at now_s: the watchdog, bounded acceleration, motion, odometry."""
        lim = self.limits
        adv, rot = self.shaper.step(dt, now_s=now_s)  # mean speed over the step
        self.last_adv, self.last_rot = adv, rot  # what moved it, even when a bumper undoes the step
        self.pose = arc(self.pose, adv, rot, dt)
        noisy_adv = adv * (1 + lim.odom_dist_noise * self._rng.standard_normal()) if lim.odom_dist_noise else adv
        noisy_rot = rot * (1 + lim.odom_rot_noise * self._rng.standard_normal()) if lim.odom_rot_noise else rot
        self.odometer.pose = arc(self.odometer.pose, noisy_adv, noisy_rot, dt)

    @property
    def is_moving(self) -> bool:
        """True while either speed is non-zero."""
        return self.adv != 0.0 or self.rot != 0.0

    def set_odometer(self, x: float, z: float, alpha: float) -> None:
        """setOdometerPose: the odometry now reads (x, z, alpha); ValueError if not finite."""
        self.odometer.set(x, z, alpha)

    def reset_odometer(self) -> None:
        """resetOdometer: the odometry reads zero."""
        self.odometer.reset()

    def correct_odometer(self, x: float, z: float, alpha: float) -> None:
        """correctOdometer: the corrected pose is (x, z, alpha) now and then moves with the odometry
        (reported in the corrected* fields); ValueError if not finite."""
        self.odometer.correct(x, z, alpha)

    @property
    def corrected(self) -> Pose:
        """The corrected pose: the odometry moved by the last correction (the odometry if none)."""
        return self.odometer.corrected

    def base_state(self, *, stamp_ns: int, node_id: str = "") -> m.TBaseState:
        """The odometry as RoboComp's TBaseState (advVz forward, advVx 0 for a differential base)."""
        x, z, a = self.odometry
        cx, cz, ca = self.corrected
        return m.TBaseState(header=m.THeader(stampNs=stamp_ns, nodeId=node_id), x=x, z=z, alpha=a,
                            correctedX=cx, correctedZ=cz, correctedAlpha=ca, advVx=0.0, advVz=self.adv,
                            rotV=self.rot, isMoving=self.is_moving)
