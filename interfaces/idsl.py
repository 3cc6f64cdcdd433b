"""The interfaces (RoboComp IDSL): methods with request/response messages, and streams.

A method is served as a Zenoh queryable at ``rc/<component>/<Interface>/<method>``
(request and reply payloads are the messages named here, ``Empty`` for no argument or
``void``); a stream is published at ``rc/<component>/<Interface>/<stream>``.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import messages as m


@dataclass(frozen=True)
class Method:
    """An RPC method: request message -> response message."""

    name: str
    request: type
    response: type


@dataclass(frozen=True)
class Interface:
    """An IDSL interface: its methods and its published streams (name -> message class)."""

    name: str
    methods: tuple[Method, ...]
    streams: tuple[tuple[str, type], ...] = ()

    def method(self, name: str) -> Method:
        """The method called ``name``; KeyError naming the interface otherwise."""
        for meth in self.methods:
            if meth.name == name:
                return meth
        raise KeyError(f"interface {self.name} has no method {name!r}")

    def stream(self, name: str) -> type:
        """The message class of stream ``name``; KeyError naming the interface otherwise."""
        for stream, cls in self.streams:
            if stream == name:
                return cls
        raise KeyError(f"interface {self.name} has no stream {name!r}")


LASER = Interface(
    "Laser",
    methods=(
        Method("getLaserData", m.Empty, m.TLaserData),
        Method("getLaserAndBStateData", m.Empty, m.TLaserAndBState),
        Method("getLaserConfData", m.Empty, m.LaserConfData),
    ),
    # pushLaserDataRemote: the same scans compact, for other hosts (a component's RemoteScan key)
    streams=(("pushLaserData", m.TLaserData), ("pushLaserDataRemote", m.TLaserDataCompact)),
)

GENERIC_BASE = Interface(
    "GenericBase",
    methods=(
        Method("getBaseState", m.Empty, m.TBaseState),
        Method("getBasePose", m.Empty, m.TBasePose),
    ),
    streams=(("pushBaseState", m.TBaseState),),
)

DIFFERENTIAL_ROBOT = Interface(
    "DifferentialRobot",
    methods=(
        *GENERIC_BASE.methods,
        Method("setSpeedBase", m.TSpeedBase, m.Empty),
        Method("stopBase", m.Empty, m.Empty),
        Method("resetOdometer", m.Empty, m.Empty),
        Method("setOdometer", m.TBaseState, m.Empty),
        Method("setOdometerPose", m.TBasePose, m.Empty),
        Method("correctOdometer", m.TBasePose, m.Empty),
    ),
    # a base publishes its state once, on GenericBase/pushBaseState, whatever its kind
)

CAMERA_RGBD_SIMPLE = Interface(
    "CameraRGBDSimple",
    methods=(
        Method("getImage", m.TCameraRequest, m.TImage),
        Method("getDepth", m.TCameraRequest, m.TDepth),
        Method("getPoints", m.TCameraRequest, m.TPoints),
        Method("getAll", m.TCameraRequest, m.TRGBD),
    ),
    # pushDepthRemote: the same frames compressed and/or decimated for subscribers on other hosts (a driver's
    # RemoteCodec / RemoteDecimation); pushDepth keeps the full frames (through shared memory on one host)
    streams=(("pushDepth", m.TDepth), ("pushImage", m.TImage), ("pushDepthRemote", m.TDepth)),
)

POINT_CLOUD = Interface(
    "PointCloud",
    methods=(Method("getPoints", m.TCameraRequest, m.TPoints),),
    # generic point sensors (sonar, IR, bumpers, 3D sensors): points in the sensor's node frame
    streams=(("pushPoints", m.TPoints),),
)

LASER_RGBD_DIAGNOSTICS = Interface(
    "LaserRGBDDiagnostics",
    methods=(),
    # per-camera overlay (header.nodeId = camera): BGR8, colour per pixel class
    streams=(("pushOverlay", m.TImage),),
)

#: laserrgbd's local map (this project's own): what the robot knows around itself, as columns of a grid
LOCAL_MAP = Interface(
    "LocalMap",
    methods=(Method("getLocalMap", m.Empty, m.TLocalMap),),
    # pushLocalMap at laserrgbd's LocalMapRate; on another host only where something subscribes (Zenoh routes by
    # interest: ~128 kB a map), or polled with getLocalMap
    streams=(("pushLocalMap", m.TLocalMap),),
)

JOINT_MOTOR = Interface(
    "JointMotor",
    methods=(
        Method("getAllMotorState", m.Empty, m.TMotorStateMap),
        Method("setPosition", m.TMotorGoalPosition, m.Empty),
    ),
    # every Period: the positions laserrgbd's UpdateJoint moves the InnerModel's joints to
    streams=(("pushMotorStates", m.TMotorStateMap),),
)

#: a software emergency stop served by every real base driver (setEmergencyStop), and the key every base
#: listens to whatever its .conf: the stream pushEmergencyStop of the component named ``estop``
#: (``rc/estop/EmergencyStop/pushEmergencyStop``). resumeSafe: put a base that fell to a passive state (a
#: Create 2 after a cliff or wheel drop) back under control, on request only.
EMERGENCY_STOP = Interface(
    "EmergencyStop",
    methods=(
        Method("setEmergencyStop", m.TEmergencyStop, m.Empty),
        Method("resumeSafe", m.Empty, m.Empty),
    ),
    streams=(("pushEmergencyStop", m.TEmergencyStop),),
)
#: the component name whose pushEmergencyStop every base obeys
ESTOP_COMPONENT = "estop"

SIMULATOR = Interface(
    "Simulator",
    methods=(Method("getGroundTruth", m.Empty, m.TGroundTruth),),
    # ground truth for evaluation and for the simulated sensors (camerargbd-sim renders from it)
    streams=(("pushGroundTruth", m.TGroundTruth), ("pushCollision", m.TCollision)),
)

TRAJECTORY_ROBOT_2D = Interface(
    "TrajectoryRobot2D",
    methods=(  # RoboComp's TrajectoryRobot2D.idsl, its methods in its order
        Method("go", m.TargetPose, m.TFloatResult),
        Method("goReferenced", m.TGoReferenced, m.TFloatResult),
        Method("goBackwards", m.TargetPose, m.TFloatResult),
        Method("changeTarget", m.TargetPose, m.TFloatResult),
        Method("getState", m.Empty, m.NavState),
        Method("stop", m.Empty, m.Empty),
        Method("mapBasedTarget", m.NavigationParameterMap, m.Empty),
    ),
)

NAVIGATION_CONTROL = Interface(
    "NavigationControl",
    methods=(Method("setMaxSpeed", m.TMaxSpeed, m.Empty),),
    # this project's own: what RoboComp's TrajectoryRobot2D lacks (speed limits, a state stream)
    streams=(("pushNavState", m.TNavStatus),),
)

COMMON_BEHAVIOR = Interface(
    "CommonBehavior",
    methods=(
        Method("getPeriod", m.Empty, m.TPeriod),
        Method("setPeriod", m.TPeriod, m.Empty),
        Method("timeAwake", m.Empty, m.TTimeAwake),
        Method("getParameterList", m.Empty, m.TParameterList),
        Method("setParameterList", m.TParameterList, m.Empty),
        Method("reloadConfig", m.Empty, m.Empty),
        Method("getState", m.Empty, m.TComponentState),
        Method("killYourSelf", m.Empty, m.Empty),
    ),
)

#: every interface, by name.
INTERFACES: dict[str, Interface] = {
    i.name: i for i in (LASER, GENERIC_BASE, DIFFERENTIAL_ROBOT, CAMERA_RGBD_SIMPLE, POINT_CLOUD,
                        LASER_RGBD_DIAGNOSTICS, LOCAL_MAP, JOINT_MOTOR, SIMULATOR, TRAJECTORY_ROBOT_2D,
                        NAVIGATION_CONTROL, EMERGENCY_STOP, COMMON_BEHAVIOR)
}
