"""Every wire message, declared once, as a dataclass (RoboComp IDSL names and units), one module per
RoboComp module: ``common`` (THeader, Empty), ``laser``, ``camera_rgbd``, ``base`` (GenericBase,
DifferentialRobot, EmergencyStop), ``joint_motor``, ``trajectory`` (TrajectoryRobot2D),
``common_behavior``, and the project's own: ``rclaser`` (the simulator's and the navigator's) and ``localmap``.

Units are RoboComp's: millimetres, radians, milliseconds unless a field says otherwise. Frames are
InnerModel's: X right, Y up, Z forward. Each class is registered (``registry.message``) under a wire
name ``<Module>/<Type>`` and a version; the codec (``codec.py``) derives the CDR layout from the field
annotations, so nothing else restates a message's shape. Streamed messages carry a ``THeader``
(capture time, sequence number, InnerModel node id) -- what RoboComp's IDSL lacks and a real system
needs. Every message that can be inconsistent has ``validate()`` (ValueError), run by the codec on
every decoded payload.

Import the messages from here (``from rclaser.interfaces import messages as m``; ``m.TLaserData``).
"""

from __future__ import annotations

from ..depthbounds import MAX_DEPTH_PIXELS, MAX_DEPTH_SIDE
from .base import TBasePose, TBaseState, TEmergencyStop, TSpeedBase
from .camera_rgbd import TRGBD, TCameraRequest, TDepth, TImage, TPoints
from .common import Empty, THeader
from .common_behavior import TComponentState, TParameterList, TPeriod, TTimeAwake
from .joint_motor import TMotorGoalPosition, TMotorStateMap
from .laser import (
    COMPACT_MAX_MM,
    BeamState,
    LaserConfData,
    TLaserAndBState,
    TLaserData,
    TLaserDataCompact,
    known_free,
    obstacle_range,
)
from .localmap import TLocalMap
from .rclaser import TCollision, TGroundTruth, TMaxSpeed, TNavStatus
from .registry import REGISTRY, message
from .trajectory import NavigationParameterMap, NavState, NavStateName, TargetPose, TFloatResult, TGoReferenced

#: the wire modules in the order the wire tables list them
MODULE_ORDER = ("RoboCompCommon", "RoboCompLaser", "RoboCompGenericBase", "RoboCompDifferentialRobot",
                "RoboCompEmergencyStop", "RoboCompCameraRGBDSimple", "RoboCompJointMotor", "RoboCompSimulator",
                "RoboCompTrajectoryRobot2D", "RclaserNavigation", "RclaserLocalMap", "RoboCompCommonBehavior")
#: every message class, by module (MODULE_ORDER), then in declaration order
ALL_MESSAGES: tuple[type, ...] = tuple(sorted(REGISTRY.values(),
                                              key=lambda c: MODULE_ORDER.index(c.WIRE_NAME.split("/")[0])))

__all__ = [
    "ALL_MESSAGES", "COMPACT_MAX_MM", "MAX_DEPTH_PIXELS", "MAX_DEPTH_SIDE", "REGISTRY", "BeamState", "Empty",
    "LaserConfData", "NavState", "NavStateName", "NavigationParameterMap", "TBasePose", "TBaseState", "TCameraRequest",
    "TCollision", "TComponentState", "TDepth", "TEmergencyStop", "TFloatResult", "TGoReferenced",
    "TGroundTruth", "TImage", "TLaserAndBState", "TLaserData", "TLaserDataCompact", "TLocalMap", "TMaxSpeed",
    "TMotorGoalPosition", "TMotorStateMap", "TNavStatus", "TParameterList", "TPeriod", "TPoints", "TRGBD",
    "TSpeedBase", "TTimeAwake", "TargetPose", "THeader", "known_free", "message", "obstacle_range",
]
