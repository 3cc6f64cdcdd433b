"""RoboCompTrajectoryRobot2D, verbatim: a navigator's target, its state, and its methods' arguments."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from ..fields import (
    Bool,
    Float32,
    Int64,
    String,
    StringList,
)
from .registry import message


class NavStateName(enum.StrEnum):
    """``NavState.state``'s values, RoboComp's, the one list the navigator, the mission and the viewer read: IDLE (no
    target yet), EXECUTING (driving to one, or yielding, or recovering), BLOCKED (standing still, a recovery found
    nothing to do: it goes on as soon as it can), REACHED, FAILED (its timeout), STOPPED (``stop()``)."""

    IDLE = "IDLE"
    EXECUTING = "EXECUTING"
    BLOCKED = "BLOCKED"
    REACHED = "REACHED"
    FAILED = "FAILED"
    STOPPED = "STOPPED"


@message("RoboCompTrajectoryRobot2D")
@dataclass(kw_only=True)
class TargetPose:
    """RoboComp's TargetPose, verbatim: a target in the odometry frame (x, y, z mm; rx, ry, rz rad).
    A ground robot uses x, z (and ry, the final heading, when doRotation)."""

    doRotation: Bool = False
    x: Float32 = 0.0
    y: Float32 = 0.0
    z: Float32 = 0.0
    rx: Float32 = 0.0
    ry: Float32 = 0.0
    rz: Float32 = 0.0


@message("RoboCompTrajectoryRobot2D")
@dataclass(kw_only=True)
class NavState:
    """RoboComp's NavState, verbatim: the robot's pose (x, z mm, ang rad, odometry frame), its
    commanded speeds (advV mm/s, rotV rad/s), distanceToTarget mm, elapsedTime, estimatedTime and
    planningTime ms, and state (``NavStateName``: IDLE, EXECUTING, BLOCKED, REACHED, FAILED, STOPPED)."""

    x: Float32 = 0.0
    z: Float32 = 0.0
    ang: Float32 = 0.0
    advV: Float32 = 0.0
    rotV: Float32 = 0.0
    distanceToTarget: Float32 = 0.0
    elapsedTime: Int64 = 0
    estimatedTime: Int64 = 0
    planningTime: Int64 = 0
    state: String = "IDLE"


@message("RoboCompTrajectoryRobot2D")
@dataclass(kw_only=True)
class TGoReferenced:
    """goReferenced's arguments (target, xRef, zRef mm: a point of the robot, threshold mm)."""

    target: TargetPose = field(default_factory=TargetPose)
    xRef: Float32 = 0.0
    zRef: Float32 = 0.0
    threshold: Float32 = 0.0


@message("RoboCompTrajectoryRobot2D")
@dataclass(kw_only=True)
class TFloatResult:
    """A method's float result (go, changeTarget: the distance to the target, mm)."""

    value: Float32 = 0.0


@message("RoboCompTrajectoryRobot2D")
@dataclass(kw_only=True)
class NavigationParameterMap:
    """RoboComp's NavigationParameterMap (dictionary<string, string>) as parallel columns."""

    names: StringList = field(default_factory=list)
    values: StringList = field(default_factory=list)

    def validate(self) -> None:
        """Raise ValueError unless names and values have one length."""
        if len(self.names) != len(self.values):
            raise ValueError("names/values lengths differ")
