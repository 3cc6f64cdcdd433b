"""RoboCompGenericBase, RoboCompDifferentialRobot and RoboCompEmergencyStop: a base's state and pose, its speed
command, and the software emergency stop every base obeys."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..fields import (
    Bool,
    Float32,
    String,
    StringList,
)
from .common import THeader
from .registry import message


@message("RoboCompGenericBase", version=2)
@dataclass(kw_only=True)
class TBaseState:
    """Odometry of a base, in the odometry (world) frame: x, z mm; alpha rad.

    correctedX/Z/Alpha: pose after external correction (correctOdometer).
    advVx, advVz: mm/s in the base frame; rotV: rad/s (positive clockwise from above).
    mode, flags: a real base's own state (see below).
    """

    MAX_BYTES = 64 * 1024  #: a subscriber's default cap, bytes

    header: THeader = field(default_factory=THeader)
    x: Float32 = 0.0
    correctedX: Float32 = 0.0
    z: Float32 = 0.0
    correctedZ: Float32 = 0.0
    alpha: Float32 = 0.0
    correctedAlpha: Float32 = 0.0
    advVx: Float32 = 0.0
    advVz: Float32 = 0.0
    rotV: Float32 = 0.0
    isMoving: Bool = False
    #: a real base's own state: its mode ('safe', 'passive' on a Create 2; 'running', 'watchdog', 'estop' on
    #: the line protocol; 'disconnected'; '' for a simulated base) and what it reports (wheel drops, cliffs,
    #: bumps, the driver's 'emergency-stop' and 'watchdog')
    mode: String = ""
    flags: StringList = field(default_factory=list)


@message("RoboCompEmergencyStop")
@dataclass(kw_only=True)
class TEmergencyStop:
    """A software emergency stop: ``engaged`` stops every base that hears it (latched until a message
    with engaged false); ``reason`` says who and why."""

    MAX_BYTES = 64 * 1024  #: a subscriber's default cap, bytes

    header: THeader = field(default_factory=THeader)
    engaged: Bool = False
    reason: String = ""


@message("RoboCompGenericBase")
@dataclass(kw_only=True)
class TBasePose:
    """getBasePose / setOdometerPose: x, z mm and alpha rad in the odometry frame."""

    x: Float32 = 0.0
    z: Float32 = 0.0
    alpha: Float32 = 0.0


@message("RoboCompDifferentialRobot")
@dataclass(kw_only=True)
class TSpeedBase:
    """setSpeedBase: adv mm/s forward (+Z), rot rad/s (positive clockwise from above)."""

    adv: Float32 = 0.0
    rot: Float32 = 0.0
