"""One navigator cycle's data (pure): what it is given (``Inputs``), what it asks of the base (``Command``) and what
it records (``NavRecord``: ``pushNavState``'s content, one per cycle, enough to follow the cycle offline, as MRPT's
navigation log does), with the stage that set the command (``Stage``).

Frames and units: the odometry frame (the base's corrected pose), mm, rad, s; speeds mm/s and rad/s.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from rclaser.components.lib.robot import LocalMapSnapshot, RobotState, Scan
from rclaser.interfaces.messages import NavStateName

from .decision import Decision


class Stage(enum.StrEnum):
    """The cycle's stages, in order; a record names the one that set its command."""

    SENSE = "sense"  #: the inputs: a target, fresh odometry and scan, free space (the local map or the beams)
    ARRIVE = "arrive"  #: within the goal tolerance (and aligning to the target's heading)
    DECIDE = "decide"  #: the path's carrot, the algorithm, the way round; a recovery when it stood still too long
    YIELD = "yield"  #: the prediction among the movers
    GOVERN = "govern"  #: the safety rule on the wanted arc (and its fallbacks); the collision monitor
    RAMP = "ramp"  #: the accelerations; the ramped arc checked again


@dataclass(frozen=True, kw_only=True)
class Inputs:
    """One cycle's observation: the time (s, the robot's clock), the newest odometry, the newest fresh scan and
    local map (None: none, or too old)."""

    now_s: float
    state: RobotState | None
    scan: Scan | None
    local_map: LocalMapSnapshot | None = None


@dataclass(frozen=True)
class Command:
    """What the base is asked: ``kind`` "speeds" (adv mm/s, rot rad/s), "stop", or "none" (nothing to send)."""

    kind: str
    adv: float = 0.0
    rot: float = 0.0


NOTHING = Command("none")
STOP = Command("stop")


@dataclass(frozen=True, kw_only=True)
class NavRecord:
    """One cycle: the state, the commanded speeds (adv mm/s, rot rad/s), the decision (None when it did not decide),
    the speed the safety rule allowed (mm/s), the distance to the target (mm), the elapsed time (s), why, the stage
    that set the command, what the safety rule read ("map", "scan", "none"), the carrot steered to (odometry
    frame mm; None: the target itself, or no decision) and, when BLOCKED, what blocks it in words
    (``blocked.what_blocks``)."""

    state: NavStateName
    adv: float
    rot: float
    decision: Decision | None
    allowed_adv: float
    distance: float
    elapsed_s: float
    reason: str
    stage: Stage = Stage.SENSE
    free_source: str = "none"
    carrot: tuple[float, float] | None = None
    detail: str = ""
