"""Typed proxies, one per IDSL interface (RoboComp's ``LaserPrx``, ``DifferentialRobotPrx``, ...).

A proxy method builds the request message of its interface method from typed arguments and
hands it to a ``Caller``, the transport's carrier (a Zenoh query, or a direct call in
process). Every proxy raises ``ProxyUnavailable`` when nobody answered within the timeout,
``RemoteError`` when the servant failed, and ``DecodeError`` on a malformed reply.
``tests/runtime/test_runtime.py`` keeps each class equal to its interface.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

import numpy as np

from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import (
    CAMERA_RGBD_SIMPLE,
    COMMON_BEHAVIOR,
    DIFFERENTIAL_ROBOT,
    EMERGENCY_STOP,
    GENERIC_BASE,
    JOINT_MOTOR,
    LASER,
    LOCAL_MAP,
    NAVIGATION_CONTROL,
    POINT_CLOUD,
    SIMULATOR,
    TRAJECTORY_ROBOT_2D,
    Interface,
    Method,
)


class RemoteError(RuntimeError):
    """The servant of a remote method raised; the message is its error text."""


class ProxyUnavailable(RuntimeError):
    """Nobody answered a proxy call within its timeout (component absent, dead or busy)."""


class Caller(abc.ABC):
    """Carries checked requests of one interface to one component."""

    def __init__(self, interface: Interface, component: str, *, sender: str = "") -> None:
        self.interface, self.component = interface, component
        self.sender = sender  # who calls: the calling component's (or tool's) name, '' for nobody in particular

    def call(self, method_name: str, request: object | None = None) -> Any:
        """Call a method by name with its request message (None: the method's default request);
        the response message, None for an Empty one."""
        method = self.interface.method(method_name)
        request = method.request() if request is None else request
        if not isinstance(request, method.request):
            raise TypeError(f"{method_name} takes {method.request.__name__}, got {type(request).__name__}")
        response = self.invoke(method, request)
        return None if isinstance(response, m.Empty) else response

    @abc.abstractmethod
    def invoke(self, method: Method, request: object) -> object:
        """Carry a checked request to the servant; the response message."""


class Prx:
    """A typed proxy: subclasses declare INTERFACE and one method per interface method."""

    INTERFACE: ClassVar[Interface]

    def __init__(self, caller: Caller) -> None:
        self._caller = caller

    @property
    def component(self) -> str:
        """The component this proxy calls."""
        return self._caller.component

    def call(self, method_name: str, request: object | None = None) -> Any:
        """Call any method of the interface by name (for tools that relay requests)."""
        return self._caller.call(method_name, request)


class LocalMapPrx(Prx):
    """RclaserLocalMap::LocalMap: laserrgbd's local map."""

    INTERFACE = LOCAL_MAP

    def getLocalMap(self) -> m.TLocalMap:
        """The latest local map."""
        return self.call("getLocalMap")


class LaserPrx(Prx):
    """RoboCompLaser::Laser."""

    INTERFACE = LASER

    def getLaserData(self) -> m.TLaserData:
        """The latest scan."""
        return self.call("getLaserData")

    def getLaserAndBStateData(self) -> m.TLaserAndBState:
        """The latest scan with the base state at its time."""
        return self.call("getLaserAndBStateData")

    def getLaserConfData(self) -> m.LaserConfData:
        """The scan's geometry."""
        return self.call("getLaserConfData")


class GenericBasePrx(Prx):
    """RoboCompGenericBase::GenericBase."""

    INTERFACE = GENERIC_BASE

    def getBaseState(self) -> m.TBaseState:
        """The odometry: pose (x, z mm, alpha rad), speeds, isMoving."""
        return self.call("getBaseState")

    def getBasePose(self) -> m.TBasePose:
        """The odometry pose."""
        return self.call("getBasePose")


class DifferentialRobotPrx(GenericBasePrx):
    """RoboCompDifferentialRobot::DifferentialRobot."""

    INTERFACE = DIFFERENTIAL_ROBOT

    def setSpeedBase(self, adv: float, rot: float) -> None:
        """Command speeds: adv mm/s forward, rot rad/s (positive clockwise from above)."""
        self.call("setSpeedBase", m.TSpeedBase(adv=adv, rot=rot))

    def stopBase(self) -> None:
        """Stop the base."""
        self.call("stopBase")

    def resetOdometer(self) -> None:
        """The odometry reads zero."""
        self.call("resetOdometer")

    def setOdometer(self, state: m.TBaseState) -> None:
        """The odometry reads the given state's x, z, alpha."""
        self.call("setOdometer", state)

    def setOdometerPose(self, x: float, z: float, alpha: float) -> None:
        """The odometry reads (x, z mm, alpha rad)."""
        self.call("setOdometerPose", m.TBasePose(x=x, z=z, alpha=alpha))

    def correctOdometer(self, x: float, z: float, alpha: float) -> None:
        """An external correction of the pose (reported in the corrected* fields)."""
        self.call("correctOdometer", m.TBasePose(x=x, z=z, alpha=alpha))


class CameraRGBDSimplePrx(Prx):
    """RoboCompCameraRGBDSimple::CameraRGBDSimple."""

    INTERFACE = CAMERA_RGBD_SIMPLE

    def getImage(self, camera: str = "") -> m.TImage:
        """The latest colour image of ``camera`` ('' = the only one)."""
        return self.call("getImage", m.TCameraRequest(camera=camera))

    def getDepth(self, camera: str = "") -> m.TDepth:
        """The latest depth frame."""
        return self.call("getDepth", m.TCameraRequest(camera=camera))

    def getPoints(self, camera: str = "") -> m.TPoints:
        """The latest frame's valid pixels back-projected: camera frame, mm."""
        return self.call("getPoints", m.TCameraRequest(camera=camera))

    def getAll(self, camera: str = "") -> m.TRGBD:
        """Colour, depth and points of the latest frame."""
        return self.call("getAll", m.TCameraRequest(camera=camera))


class PointCloudPrx(Prx):
    """A generic point sensor."""

    INTERFACE = POINT_CLOUD

    def getPoints(self, camera: str = "") -> m.TPoints:
        """The latest points in the sensor's node frame, mm."""
        return self.call("getPoints", m.TCameraRequest(camera=camera))


class JointMotorPrx(Prx):
    """RoboCompJointMotor::JointMotor (the methods this project uses)."""

    INTERFACE = JOINT_MOTOR

    def getAllMotorState(self) -> m.TMotorStateMap:
        """Every motor's position, speed and moving flag."""
        return self.call("getAllMotorState")

    def setPosition(self, name: str, position: float, maxSpeed: float = 0.0) -> None:  # noqa: N803 - IDSL name
        """Send motor ``name`` to ``position`` (rad or mm) at most ``maxSpeed`` (0: its own maximum)."""
        self.call("setPosition", m.TMotorGoalPosition(name=name, position=position, maxSpeed=maxSpeed))


class SimulatorPrx(Prx):
    """The simulator's ground truth."""

    INTERFACE = SIMULATOR

    def getGroundTruth(self) -> m.TGroundTruth:
        """The true state now."""
        return self.call("getGroundTruth")


class TrajectoryRobot2DPrx(Prx):
    """RoboCompTrajectoryRobot2D::TrajectoryRobot2D (a navigator)."""

    INTERFACE = TRAJECTORY_ROBOT_2D

    def go(self, target: m.TargetPose) -> float:
        """Navigate to target (x, z mm in the odometry frame); the distance to it, mm."""
        return float(self.call("go", target).value)

    def goReferenced(self, target: m.TargetPose, xRef: float, zRef: float, threshold: float) -> float:  # noqa: N803
        """Bring the robot point (xRef, zRef) mm within threshold mm of target."""
        return float(self.call("goReferenced", m.TGoReferenced(target=target, xRef=xRef, zRef=zRef,
                                                                 threshold=threshold)).value)

    def goBackwards(self, target: m.TargetPose) -> float:
        """Navigate to target driving backwards."""
        return float(self.call("goBackwards", target).value)

    def changeTarget(self, target: m.TargetPose) -> float:
        """Replace the current target."""
        return float(self.call("changeTarget", target).value)

    def getState(self) -> m.NavState:
        """Pose, speeds, distance to the target, times, state."""
        return self.call("getState")

    def stop(self) -> None:
        """Abandon the target and stop the base."""
        self.call("stop")

    def mapBasedTarget(self, parameters: dict[str, str]) -> None:
        """A target named in a map (RoboComp's NavigationParameterMap)."""
        self.call("mapBasedTarget", m.NavigationParameterMap(names=list(parameters), values=list(parameters.values())))


class NavigationControlPrx(Prx):
    """This project's NavigationControl: what TrajectoryRobot2D lacks."""

    INTERFACE = NAVIGATION_CONTROL

    def setMaxSpeed(self, adv: float, rot: float) -> None:
        """Speed limits from now on, mm/s and rad/s (0: the .conf's)."""
        self.call("setMaxSpeed", m.TMaxSpeed(adv=adv, rot=rot))


class CommonBehaviorPrx(Prx):
    """RoboCompCommonBehavior::CommonBehavior, served by every component."""

    INTERFACE = COMMON_BEHAVIOR

    def getPeriod(self) -> m.TPeriod:
        """The compute period, ms."""
        return self.call("getPeriod")

    def setPeriod(self, period: int) -> None:
        """Change the compute period, ms."""
        self.call("setPeriod", m.TPeriod(period=period))

    def timeAwake(self) -> m.TTimeAwake:
        """Seconds since the component started."""
        return self.call("timeAwake")

    def getParameterList(self) -> m.TParameterList:
        """Every .conf key with its value, kind and editability."""
        return self.call("getParameterList")

    def setParameterList(self, values: dict[str, str]) -> None:
        """Set editable parameters (values as .conf text)."""
        n = len(values)
        self.call("setParameterList", m.TParameterList(names=list(values), values=list(values.values()),
                                                       types=[""] * n, editable=np.ones(n, bool)))

    def reloadConfig(self) -> None:
        """Re-read the .conf; editable changes are applied."""
        self.call("reloadConfig")

    def getState(self) -> m.TComponentState:
        """State, counters with rates, gauges."""
        return self.call("getState")

    def killYourSelf(self) -> None:
        """Stop the component cleanly."""
        self.call("killYourSelf")


class EmergencyStopPrx(Prx):
    """A base's software emergency stop (rclaser's EmergencyStop)."""

    INTERFACE = EMERGENCY_STOP

    def setEmergencyStop(self, engaged: bool, reason: str = "") -> None:
        """Engage (latched) or release the emergency stop."""
        self.call("setEmergencyStop", m.TEmergencyStop(engaged=bool(engaged), reason=reason))

    def resumeSafe(self) -> None:
        """Put a base that fell to a passive state back under control."""
        self.call("resumeSafe")


#: the typed proxy of every interface that has methods, by interface name
PROXIES: dict[str, type[Prx]] = {cls.INTERFACE.name: cls for cls in (
    LaserPrx, LocalMapPrx, GenericBasePrx, DifferentialRobotPrx, CameraRGBDSimplePrx, PointCloudPrx, JointMotorPrx,
    SimulatorPrx, TrajectoryRobot2DPrx, NavigationControlPrx, EmergencyStopPrx, CommonBehaviorPrx)}
