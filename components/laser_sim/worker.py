"""laser-sim: a simulated 2D laser (an InnerModel ``laser`` node) as a RoboComp Laser component.

Every Period ms it casts the node's beams in the node's plane from its pose on the robot at the
simulator's true pose, and publishes the ranges (mm; beam angle 0 forward, positive towards +X). Like
the cameras it publishes nothing without fresh ground truth. Beam states and keys: README.md.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np

from innermodel import LaserNode
from rclaser.components.lib.groundtruth import TRUTH_PARAMS, GroundTruthFollower, people_of, world_from_sensor
from rclaser.components.lib.innermodel_conf import sensor_node
from rclaser.components.lib.scan import spread_angles
from rclaser.components.lib.servants import LaserServant
from rclaser.components.lib.world.caster import Scene, cast_rays
from rclaser.components.lib.world.conf import WORLD_PARAMS, robot_of, world_of
from rclaser.components.runtime import Config, Param, Worker, run_component
from rclaser.components.runtime.joints import JOINT_PARAMS, follow_joints
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import LASER, Interface


def laser_node(cfg: Config) -> LaserNode:
    """The .conf's LaserID node of the InnerModel; ConfigError if it is not a laser node."""
    im, _ = robot_of(cfg)
    node = sensor_node(cfg, key="LaserID", kind="laser", im=im)
    for key in ("measures", "angle", "max"):
        if key not in node.values:
            raise cfg.error("LaserID", f"laser node {node.id!r} has no {key!r} attribute")
    return node


class LaserSim(Worker):
    """A simulated planar laser following the simulated robot."""

    NAME = "laser-sim"
    HELP = "Simulated 2D laser: casts an InnerModel laser node's beams in the simulator's world."
    DEFAULT_PERIOD_MS = 100
    IMPLEMENTS = ((LASER, "laserComp"),)
    PARAMS = (
        *WORLD_PARAMS,
        Param("LaserID", "str", "laser", "the laser node of the InnerModel"),
        Param("NoiseSigma", "float", 0.0, "std of the range noise, mm", min=0),
        Param("Seed", "int", 0, "noise seed"),
        *TRUTH_PARAMS,
        *JOINT_PARAMS,
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """World, robot and laser node must exist."""
        world_of(cfg)
        laser_node(cfg)

    def node_id(self) -> str:
        """The laser's InnerModel node."""
        return self.cfg["LaserID"]

    def servant(self, interface: Interface) -> object:
        """Laser is the shared laser servant."""
        return self.laser

    def start(self) -> None:
        """Build the scene and the beams; follow the ground truth."""
        cfg = self.cfg
        self.scene = Scene(world_of(cfg))
        node = laser_node(cfg)
        self.im, self.robot_id = robot_of(cfg)
        follow_joints(self, self.im, cfg["JointMotorProxy"])
        self.min_range = float(node.values.get("min", 0.0))
        self.max_range = node.max
        self.angles = spread_angles(node.measures, node.angle)
        a = self.angles.astype(np.float64)
        self.local_dirs = np.stack([np.sin(a), np.zeros_like(a), np.cos(a)], axis=1)  # x = sin a, z = cos a
        self.rng = np.random.default_rng(cfg["Seed"])
        self.truth = GroundTruthFollower(self)
        self.laser = LaserServant(self.rt, conf=self._conf())
        self.log.info("laser %s: %d beams over %.1f deg, %g-%g mm", cfg["LaserID"], len(a), np.degrees(node.angle),
                      self.min_range, self.max_range)

    def scan_at(self, truth: m.TGroundTruth) -> m.TLaserData:
        """The scan the laser sees with the world as ``truth`` says."""
        robot_from_laser = self.im.transformation_matrix(self.robot_id, self.cfg["LaserID"])  # joints may move
        world_from_laser = world_from_sensor(truth, robot_from_laser)
        dirs = self.local_dirs @ world_from_laser[:3, :3].T
        rng = cast_rays(self.scene, world_from_laser[:3, 3], dirs, **people_of(truth))
        if self.cfg["NoiseSigma"]:
            rng = rng + self.rng.standard_normal(rng.shape) * self.cfg["NoiseSigma"]
        state = np.full(rng.shape, m.BeamState.HIT, np.uint8)
        far = rng > self.max_range  # nothing within range (inf): a no-return, free up to max
        state[far] = m.BeamState.FREE
        unknown = (rng < self.min_range) | np.isnan(rng)  # blinded, or not computable: never free
        state[unknown] = m.BeamState.UNKNOWN
        dist = np.where(far | unknown, self.max_range, rng).astype(np.float32)  # RoboComp: an empty beam at max
        return m.TLaserData.laser(header=m.THeader(stampNs=truth.header.stampNs, nodeId=self.cfg["LaserID"]),
                                  angle=self.angles, dist=dist, state=state, min_range=self.min_range)

    def compute(self) -> None:
        """Publish one scan from the newest ground truth (nothing if it is stale)."""
        truth = self.truth.fresh()
        if truth is None:
            return
        self.laser.publish(self.scan_at(truth))

    def _conf(self) -> m.LaserConfData:
        """Beams, field of view and range of the node."""
        n = len(self.angles)
        res = float(self.angles[1] - self.angles[0]) if n > 1 else 0.0
        return m.LaserConfData(driver="laser-sim", device=self.cfg["LaserID"], staticConf=1, maxMeasures=n,
                               maxDegrees=round(float(np.degrees(self.angles[-1] - self.angles[0]))),
                               maxRange=int(self.max_range), minRange=int(self.min_range), iniRange=0,
                               endRange=n - 1, cluster=1, sampleRate=round(1000 / max(self.cfg["Period"], 1)),
                               angleRes=res, angleIni=float(self.angles[0]))


WORKER = LaserSim


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(LaserSim, argv)


if __name__ == "__main__":
    sys.exit(main())
