"""RoboCompJointMotor: the state of a component's motors and a position goal for one."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..fields import (
    BoolArray,
    Float32,
    Float32Array,
    String,
    StringList,
)
from .common import THeader
from .registry import f32 as _f32
from .registry import message


@message("RoboCompJointMotor")
@dataclass(kw_only=True)
class TMotorStateMap:
    """The state of a component's motors at header.stampNs: per motor (InnerModel joint id in
    ``names``) its position (rad for a revolute joint, mm for a prismatic one), its speed
    (rad/s or mm/s) and whether it is moving; (M,) arrays in the order of ``names``."""

    MAX_BYTES = 1024 * 1024  #: a subscriber's default cap, bytes

    header: THeader = field(default_factory=THeader)
    names: StringList = field(default_factory=list)
    pos: Float32Array = field(default_factory=_f32)
    vel: Float32Array = field(default_factory=_f32)
    isMoving: BoolArray = field(default_factory=lambda: np.zeros(0, np.bool_))

    def validate(self) -> None:
        """One position, speed and moving flag per name."""
        n = len(self.names)
        if not (len(self.pos) == len(self.vel) == len(self.isMoving) == n):
            raise ValueError(f"{n} names but {len(self.pos)} pos, {len(self.vel)} vel, {len(self.isMoving)} isMoving")


@message("RoboCompJointMotor")
@dataclass(kw_only=True)
class TMotorGoalPosition:
    """setPosition: move motor ``name`` to ``position`` (rad or mm) at most ``maxSpeed`` (rad/s or
    mm/s; 0: the motor's own maximum)."""

    name: String = ""
    position: Float32 = 0.0
    maxSpeed: Float32 = 0.0
