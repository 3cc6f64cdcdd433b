"""The generic component runtime: the Worker contract, .conf keys, the Zenoh and in-process
runtimes, typed proxies, shared servants, deployments and the lockstep scheduler.

Import what a worker needs from here; ``zenoh_runtime`` (and ``session``) are the only
modules that import Zenoh, and they are loaded only by ``run_component``.
"""

from .api import Arrival, Publisher, Runtime, Subscription, Worker, current_caller
from .conf import Config, ConfigError, Param
from .foreign import ForeignKeys
from .proxies import (
    CameraRGBDSimplePrx,
    CommonBehaviorPrx,
    DifferentialRobotPrx,
    GenericBasePrx,
    JointMotorPrx,
    LaserPrx,
    LocalMapPrx,
    NavigationControlPrx,
    PointCloudPrx,
    ProxyUnavailable,
    Prx,
    RemoteError,
    SimulatorPrx,
    TrajectoryRobot2DPrx,
)


def run_component(worker_cls: type[Worker], argv: list[str] | None = None) -> int:
    """The component's command line (``main.run_component``; imports Zenoh only when called)."""
    from .main import run_component as run

    return run(worker_cls, argv)


__all__ = ["Arrival", "CameraRGBDSimplePrx", "CommonBehaviorPrx", "Config", "ConfigError", "DifferentialRobotPrx",
           "ForeignKeys", "GenericBasePrx", "JointMotorPrx", "LaserPrx", "LocalMapPrx", "NavigationControlPrx",
           "Param", "PointCloudPrx", "ProxyUnavailable", "Prx", "Publisher", "RemoteError", "Runtime", "SimulatorPrx",
           "Subscription", "TrajectoryRobot2DPrx", "Worker", "current_caller", "run_component"]
