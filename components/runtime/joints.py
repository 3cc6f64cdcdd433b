"""Follow a JointMotor: its motor states move an InnerModel's joints (a sensor on a pan-tilt unit).

Used by every component whose sensors sit on joints: laserrgbd (``UpdateJoint``), and the
simulated cameras and lasers (so they render from where the joint has turned them).
"""

from __future__ import annotations

import numpy as np

from innermodel import InnerModel
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import JOINT_MOTOR

from .api import Arrival, Worker
from .conf import Param

JOINT_PARAMS = (
    Param("JointMotorProxy", "proxy", "", "a JointMotor whose pushMotorStates move the InnerModel's joints (a sensor "
          "on a pan-tilt unit); empty: the joints keep their InnerModel values"),
)


def follow_joints(worker: Worker, im: InnerModel, proxy: str) -> None:
    """Subscribe ``worker`` to ``proxy``'s motor states, moving ``im``'s joints (revolute rad, prismatic
    mm; counted as joints/updates; dropped and counted: motors that are not joints, non-finite positions).
    No proxy (''): nothing to follow."""
    if not proxy:
        return
    kinds = {n.id: n.type for n in (*im.nodes_of_type("joint"), *im.nodes_of_type("prismaticjoint"))}

    def on_motors(msg: m.TMotorStateMap, _arrival: Arrival) -> None:
        for name, pos in zip(msg.names, msg.pos, strict=True):
            kind = kinds.get(name)
            if kind is None or not np.isfinite(pos):
                worker.rt.drop("motor", f"motor {name!r} at {pos}: not a joint of the InnerModel, or not finite")
            elif kind == "joint":
                im.update_joint(name, float(pos))
            else:
                im.update_prismatic(name, float(pos))
        worker.rt.stats.count("joints/updates")

    worker.rt.subscribe(proxy, JOINT_MOTOR, "pushMotorStates", on_motors)
