"""The project's own messages: the simulator's ground truth and contacts (RoboCompSimulator), and what RoboComp's
TrajectoryRobot2D lacks (RclaserNavigation: speed limits, the navigator's state stream)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..fields import (
    Bool,
    Float32,
    Float32Array,
    Int32,
    String,
)
from .common import THeader
from .registry import f32 as _f32
from .registry import message
from .trajectory import NavState


@message("RoboCompSimulator")
@dataclass(kw_only=True)
class TGroundTruth:
    """The simulated world's true state at header.stampNs (simulated time): the robot's pose
    (x, z mm, alpha rad, world frame) and speeds, every person's centre (peopleX/peopleZ,
    mm, (P,) float32) and radius, the current goal, and the counts so far: collisions that
    count against the navigator (the robot moving into an obstacle or a person), people
    walking into the stopped robot, goals reached and failed. simTime: s since the start."""

    MAX_BYTES = 1024 * 1024  #: a subscriber's default cap, bytes

    header: THeader = field(default_factory=THeader)
    simTime: Float32 = 0.0
    robotX: Float32 = 0.0
    robotZ: Float32 = 0.0
    robotAlpha: Float32 = 0.0
    adv: Float32 = 0.0
    rot: Float32 = 0.0
    peopleX: Float32Array = field(default_factory=_f32)
    peopleZ: Float32Array = field(default_factory=_f32)
    peopleRadius: Float32 = 0.0
    peopleHeight: Float32 = 0.0
    goalX: Float32 = 0.0
    goalZ: Float32 = 0.0
    goalIndex: Int32 = -1
    collisions: Int32 = 0
    personContacts: Int32 = 0
    goalsReached: Int32 = 0
    goalsFailed: Int32 = 0

    def validate(self) -> None:
        """peopleX and peopleZ have one entry per person."""
        if len(self.peopleX) != len(self.peopleZ):
            raise ValueError(f"{len(self.peopleX)} peopleX but {len(self.peopleZ)} peopleZ")


@message("RoboCompSimulator")
@dataclass(kw_only=True)
class TCollision:
    """A contact event at header.stampNs: kind 'obstacle' (the footprint touched a static obstacle
    or a wall: at fault), 'person' (the robot moved into a person: at fault) or 'person-bump' (a
    person walked into the robot while it stood, or while the footprint's point they touched moved
    away from them: not the navigator's fault); the robot's pose (mm, rad) and whether it was moving
    (not at rest: 10 mm/s, 0.05 rad/s); what it touched (shape kind or 'person N')."""

    MAX_BYTES = 64 * 1024  #: a subscriber's default cap, bytes

    header: THeader = field(default_factory=THeader)
    kind: String = ""
    what: String = ""
    x: Float32 = 0.0
    z: Float32 = 0.0
    alpha: Float32 = 0.0
    moving: Bool = False


@message("RclaserNavigation")
@dataclass(kw_only=True)
class TMaxSpeed:
    """setMaxSpeed: the navigator's speed limits from now on, adv mm/s and rot rad/s (0: its .conf's)."""

    adv: Float32 = 0.0
    rot: Float32 = 0.0


@message("RclaserNavigation")
@dataclass(kw_only=True)
class TNavStatus:
    """pushNavState, once per navigator cycle: the RoboComp NavState, the algorithm, the target
    (targetX/Z mm, odometry frame; hasTarget), the sub-goal it steers to (subgoalX/Z mm, odometry
    frame; hasSubgoal: R-ORM's, else the carrot of the path over the local map), the chosen direction
    (rad, base frame, 0 ahead, + towards +X), the speeds it wanted (wantedAdv mm/s, wantedRot rad/s) and
    the speed the safety rule allowed (allowedAdv mm/s), and why it did what it did (reason: e.g.
    'goal-reachable', 'subgoal', 'yield-to-moving', 'backing-up', 'collision-monitor-stop', 'no-scan',
    'blocked')."""

    MAX_BYTES = 64 * 1024  #: a subscriber's default cap, bytes

    header: THeader = field(default_factory=THeader)
    nav: NavState = field(default_factory=NavState)
    algorithm: String = ""
    hasTarget: Bool = False
    targetX: Float32 = 0.0
    targetZ: Float32 = 0.0
    hasSubgoal: Bool = False
    subgoalX: Float32 = 0.0
    subgoalZ: Float32 = 0.0
    direction: Float32 = 0.0
    wantedAdv: Float32 = 0.0
    wantedRot: Float32 = 0.0
    allowedAdv: Float32 = 0.0
    reason: String = ""
