"""jointmotor-sim: the InnerModel's joints as a simulated RoboComp JointMotor.

Every revolute (``joint``) and prismatic (``prismaticjoint``) node of the InnerModel is a
motor named after its node id, starting at the node's value. ``setPosition`` sends a motor
towards a goal (clamped to the node's min/max) at ``maxSpeed`` (or MaxSpeed / MaxLinearSpeed);
every Period ms the positions advance and ``pushMotorStates`` publishes them -- what a pan-tilt
unit carrying a camera does, and what laserrgbd's ``UpdateJoint`` follows.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np

from innermodel import InnerModel
from rclaser.components.lib.innermodel_conf import innermodel_of
from rclaser.components.runtime import Config, Param, Worker, run_component
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import JOINT_MOTOR


def motors_of(cfg: Config) -> tuple[InnerModel, dict[str, str]]:
    """The InnerModel and its joints {id: 'joint' | 'prismaticjoint'}; ConfigError if none."""
    im = innermodel_of(cfg)
    joints = {n.id: n.type for n in (*im.nodes_of_type("joint"), *im.nodes_of_type("prismaticjoint"))}
    if not joints:
        raise cfg.error("InnerModelPath", f"{cfg['InnerModelPath']} has no joint or prismaticjoint node")
    return im, joints


class JointMotorSim(Worker):
    """Simulated motors for the InnerModel's joints."""

    NAME = "jointmotor-sim"
    HELP = "Simulated JointMotor: every joint of an InnerModel, moved by setPosition, published every Period."
    DEFAULT_PERIOD_MS = 50
    IMPLEMENTS = ((JOINT_MOTOR, "JointMotor"),)
    PARAMS = (
        Param("InnerModelPath", "path", required=True, help="the InnerModel whose joints are the motors"),
        Param("MaxSpeed", "float", 1.0, "a revolute motor's top speed, rad/s", min=1e-6),
        Param("MaxLinearSpeed", "float", 200.0, "a prismatic motor's top speed, mm/s", min=1e-6),
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """The InnerModel loads and has joints."""
        motors_of(cfg)

    def start(self) -> None:
        """Motors at the InnerModel's values; declare the stream."""
        self.im, self.kinds = motors_of(self.cfg)
        self.names = sorted(self.kinds)
        self.pos = np.array([self._value(n) for n in self.names], dtype=np.float64)
        self.goal = self.pos.copy()
        self.speed = np.array([self._top(n) for n in self.names])
        self.vel = np.zeros(len(self.names))
        self.last_s: float | None = None
        self.pub = self.rt.publisher(JOINT_MOTOR, "pushMotorStates")
        self.log.info("motors %s", ", ".join(f"{n} ({self.kinds[n]})" for n in self.names))

    def _value(self, name: str) -> float:
        node = self.im.node(name)
        return float(node.values.get("angle" if self.kinds[name] == "joint" else "position", 0.0))

    def _top(self, name: str) -> float:
        return self.cfg["MaxSpeed"] if self.kinds[name] == "joint" else self.cfg["MaxLinearSpeed"]

    def compute(self) -> None:
        """Advance every motor towards its goal, then publish the states."""
        now = self.rt.clock.monotonic()
        dt = 0.0 if self.last_s is None else now - self.last_s
        self.last_s = now
        step = np.clip(self.goal - self.pos, -self.speed * dt, self.speed * dt)
        self.vel = step / dt if dt > 0 else np.zeros_like(step)
        self.pos += step
        self.pub.put(self.getAllMotorState())

    # ----------------------------------------------------------------- JointMotor
    def getAllMotorState(self) -> m.TMotorStateMap:
        """Every motor's position, speed and whether it is moving."""
        return m.TMotorStateMap(header=m.THeader(stampNs=self.rt.clock.now_ns()), names=list(self.names),
                                pos=self.pos.astype(np.float32), vel=self.vel.astype(np.float32),
                                isMoving=self.pos != self.goal)

    def setPosition(self, request: m.TMotorGoalPosition) -> None:
        """Send one motor towards a goal (clamped to its node's limits)."""
        if request.name not in self.kinds:
            raise ValueError(f"no motor {request.name!r} (motors: {', '.join(self.names)})")
        if not np.isfinite(request.position):
            raise ValueError(f"position must be finite, got {request.position}")
        node = self.im.node(request.name)
        i = self.names.index(request.name)
        lo, hi = float(node.values.get("min", -np.inf)), float(node.values.get("max", np.inf))
        self.goal[i] = min(max(float(request.position), lo), hi)
        self.speed[i] = float(request.maxSpeed) if request.maxSpeed > 0 else self._top(request.name)


WORKER = JointMotorSim


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(JointMotorSim, argv)


if __name__ == "__main__":
    sys.exit(main())
