"""camerargbd-sim: one simulated RGBD camera as a RoboComp CameraRGBDSimple component.

Every Period ms it ray-casts the world (``lib/world/caster.py``) at the camera's pose (the robot's true pose from
the simulator's ground truth composed with the InnerModel's robot -> camera transform), with the people where the
ground truth puts them and the robot's own body (its collide planes, ``lib/robot_body.py``) where the robot stands,
and publishes the depth (uint16 mm) and a simple colour image stamped with that ground truth's time. Without fresh
ground truth it publishes nothing: a stale world is never sent as new.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np

from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.groundtruth import TRUTH_PARAMS, GroundTruthFollower, people_of, world_from_sensor
from rclaser.components.lib.innermodel_conf import sensor_node
from rclaser.components.lib.robot_body import robot_body
from rclaser.components.lib.servants import REMOTE_PARAMS, CameraRGBDServant
from rclaser.components.lib.world.caster import DepthCaster, DepthNoise, Scene, body_rows, colour_image, to_depth16
from rclaser.components.lib.world.conf import WORLD_PARAMS, robot_of, world_of
from rclaser.components.runtime import Config, Param, Worker, run_component
from rclaser.components.runtime.joints import JOINT_PARAMS, follow_joints
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import CAMERA_RGBD_SIMPLE, Interface


def camera_of(cfg: Config) -> PinholeCamera:
    """The camera of the .conf's CameraID (an rgbd node of the InnerModel); ConfigError."""
    im, _ = robot_of(cfg)
    node = sensor_node(cfg, key="CameraID", kind="rgbd", im=im)
    if cfg["MinDepth"] >= cfg["MaxDepth"]:
        raise cfg.error("MinDepth", f"MinDepth {cfg['MinDepth']} >= MaxDepth {cfg['MaxDepth']}")
    return PinholeCamera.from_focal(width=int(node.width), height=int(node.height), focal=float(node.focal))


class CameraRGBDSim(Worker):
    """A simulated depth camera following the simulated robot."""

    NAME = "camerargbd-sim"
    HELP = "Simulated RGBD camera: ray-casts the simulator's world at an InnerModel rgbd node's pose."
    DEFAULT_PERIOD_MS = 66
    IMPLEMENTS = ((CAMERA_RGBD_SIMPLE, "CameraRGBDSimple"),)
    PARAMS = (
        *WORLD_PARAMS,
        Param("CameraID", "str", required=True, help="the rgbd node of the InnerModel this camera is"),
        Param("MinDepth", "float", 300.0, "nearest return, mm (nearer: no data, as a Kinect)", min=0),
        Param("MaxDepth", "float", 8000.0, "farthest return, mm (farther: no data)", min=1),
        Param("Noise", "bool", False, "Kinect-like noise: std growing with depth^2, dropout at edges"),
        Param("NoiseSigma", "float", 1.4, "depth noise std per m^2 of depth, mm (sigma = k z^2)", min=0),
        Param("EdgeDropout", "float", 0.5, "probability a pixel next to a depth edge goes missing", min=0, max=1),
        Param("Dropout", "float", 0.0, "probability any pixel goes missing", min=0, max=1),
        Param("Seed", "int", 0, "noise seed"),
        Param("PublishImage", "bool", True, "publish a simple colour image with each depth frame"),
        *TRUTH_PARAMS,
        *JOINT_PARAMS,
        *REMOTE_PARAMS,
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """World, robot and camera node must all exist."""
        world_of(cfg)
        camera_of(cfg)

    def node_id(self) -> str:
        """The camera's InnerModel node."""
        return self.cfg["CameraID"]

    def servant(self, interface: Interface) -> object:
        """CameraRGBDSimple is the shared camera servant."""
        return self.camera

    def start(self) -> None:
        """Build the scene and caster; follow the simulator's ground truth."""
        cfg = self.cfg
        self.scene = Scene(world_of(cfg))
        self.model = camera_of(cfg)
        self.im, self.robot_id = robot_of(cfg)
        follow_joints(self, self.im, cfg["JointMotorProxy"])
        self.body = robot_body(self.im, self.robot_id)
        self.body_boxes = [(b.x0, b.x1, b.y0, b.y1, b.z0, b.z1) for b in self.body.boxes]
        self.caster = DepthCaster(self.model, min_depth=cfg["MinDepth"], max_depth=cfg["MaxDepth"])
        self.caster.cast(self.scene, np.eye(4), with_ids=False)  # compile (or load) the loops now, not on frame 1
        self.noise = DepthNoise(sigma_per_m2=cfg["NoiseSigma"], edge_dropout=cfg["EdgeDropout"],
                                dropout=cfg["Dropout"]) if cfg["Noise"] else None
        self.rng = np.random.default_rng(cfg["Seed"])
        self.truth = GroundTruthFollower(self)
        self.camera = CameraRGBDServant.of_conf(self.rt, camera_id=cfg["CameraID"], publish_image=cfg["PublishImage"])
        mdl = self.model
        self.log.info("camera %s %dx%d focal %.1f px, depth %g-%g mm, every %d ms, following %s; the robot's %s",
                      cfg["CameraID"], mdl.width, mdl.height, mdl.fx, cfg["MinDepth"], cfg["MaxDepth"], cfg["Period"],
                      cfg["SimulatorProxy"], self.body.describe())

    def compute(self) -> None:
        """Render and publish one frame from the newest ground truth (nothing if it is stale)."""
        truth = self.truth.fresh()
        if truth is None:
            return
        robot_from_camera = self.im.transformation_matrix(self.robot_id, self.cfg["CameraID"])  # joints may move
        body = body_rows(self.body_boxes, (truth.robotX, truth.robotZ, truth.robotAlpha))
        depth, ids = self.caster.cast(self.scene, world_from_sensor(truth, robot_from_camera), **people_of(truth),
                                      with_ids=self.cfg["PublishImage"], body=body)
        if self.noise is not None:
            depth = self.noise.apply(depth, self.rng)
        stamp = truth.header.stampNs
        fields = self._fields(stamp)
        frame = m.TDepth.from_array(to_depth16(depth), depth_factor=1.0, header=self._header(stamp), **fields)
        image = None
        if ids is not None:
            bgr = colour_image(depth, ids, max_depth=self.cfg["MaxDepth"])
            image = m.TImage(header=self._header(stamp), width=self.model.width, height=self.model.height, depth=3,
                             image=bgr.reshape(-1), **fields)
        self.camera.publish(frame, image)

    def _header(self, stamp: int) -> m.THeader:
        return m.THeader(stampNs=stamp, nodeId=self.cfg["CameraID"])

    def _fields(self, stamp: int) -> dict:
        mdl = self.model
        return dict(focalx=mdl.fx, focaly=mdl.fy, cx=mdl.cx, cy=mdl.cy, period=self.cfg["Period"],
                    alivetime=stamp // 1_000_000)


WORKER = CameraRGBDSim


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(CameraRGBDSim, argv)


if __name__ == "__main__":
    sys.exit(main())
