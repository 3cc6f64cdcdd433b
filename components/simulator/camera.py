"""camerargbd-sim: one simulated RGBD camera as a RoboComp CameraRGBDSimple component.

Every Period ms it ray-casts the world (``render.py``) at the camera's pose -- the robot's
true pose from the simulator's ground-truth stream composed with the InnerModel's
robot -> camera transform -- with the people where the ground truth puts them, and
publishes the depth (uint16 mm) and a simple colour image stamped with that ground
truth's time. Size and focal length are the InnerModel ``rgbd`` node's. Without fresh
ground truth (simulator gone) it publishes nothing: a stale world is never sent as new.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np

from ...interfaces import messages as m
from ...interfaces.idsl import CAMERA_RGBD_SIMPLE, Interface
from ..camerargbd_replay.recording import Intrinsics, back_project
from ..runtime import Config, Param, Worker, run_component
from ..runtime.joints import JOINT_PARAMS, follow_joints
from .render import DepthCameraModel, DepthCaster, DepthNoise, Scene, colour_image, to_depth16
from .truth import TRUTH_PARAMS, GroundTruthFollower, people_of, world_from_sensor
from .worker import WORLD_PARAMS, robot_of, world_of


def camera_of(cfg: Config) -> DepthCameraModel:
    """The camera model of the .conf's CameraID (an rgbd node of the InnerModel); ConfigError."""
    im, _ = robot_of(cfg)
    cams = {n.id: n for n in im.nodes_of_type("rgbd")}
    node = cams.get(cfg["CameraID"])
    if node is None:
        raise cfg.error("CameraID", f"{cfg['CameraID']!r} is not an rgbd node of {cfg['InnerModelPath']} "
                        f"(rgbd nodes: {sorted(cams)})")
    if cfg["MinDepth"] >= cfg["MaxDepth"]:
        raise cfg.error("MinDepth", f"MinDepth {cfg['MinDepth']} >= MaxDepth {cfg['MaxDepth']}")
    return DepthCameraModel.from_focal(width=int(node.width), height=int(node.height), focal=float(node.focal),
                                       min_depth=cfg["MinDepth"], max_depth=cfg["MaxDepth"])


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
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """World, robot and camera node must all exist."""
        world_of(cfg)
        camera_of(cfg)

    def node_id(self, interface: Interface) -> str:
        """The camera's InnerModel node."""
        return self.cfg["CameraID"]

    def start(self) -> None:
        """Build the scene and caster; follow the simulator's ground truth."""
        cfg = self.cfg
        self.scene = Scene(world_of(cfg))
        self.model = camera_of(cfg)
        self.im, self.robot_id = robot_of(cfg)
        follow_joints(self, self.im, cfg["JointMotorProxy"])
        self.caster = DepthCaster(self.model)
        self.caster.cast(self.scene, np.eye(4), with_ids=False)  # compile (or load) the loops now, not on frame 1
        self.noise = DepthNoise(sigma_per_m2=cfg["NoiseSigma"], edge_dropout=cfg["EdgeDropout"],
                                dropout=cfg["Dropout"]) if cfg["Noise"] else None
        self.rng = np.random.default_rng(cfg["Seed"])
        self.truth = GroundTruthFollower(self)
        self.depth: m.TDepth | None = None
        self.image: m.TImage | None = None
        self.depth16: np.ndarray | None = None
        self.depth_pub = self.rt.publisher(CAMERA_RGBD_SIMPLE, "pushDepth")
        self.image_pub = self.rt.publisher(CAMERA_RGBD_SIMPLE, "pushImage")
        mdl = self.model
        self.log.info("camera %s %dx%d focal %.1f px, depth %g-%g mm, every %d ms, following %s", cfg["CameraID"],
                      mdl.width, mdl.height, mdl.fx, mdl.min_depth, mdl.max_depth, cfg["Period"],
                      cfg["SimulatorProxy"])

    def compute(self) -> None:
        """Render and publish one frame from the newest ground truth (nothing if it is stale)."""
        truth = self.truth.fresh()
        if truth is None:
            return
        robot_from_camera = self.im.transformation_matrix(self.robot_id, self.cfg["CameraID"])  # joints may move
        depth, ids = self.caster.cast(self.scene, world_from_sensor(truth, robot_from_camera), **people_of(truth),
                                      with_ids=self.cfg["PublishImage"])
        if self.noise is not None:
            depth = self.noise.apply(depth, self.rng)
        self.depth16 = to_depth16(depth)
        stamp = truth.header.stampNs
        header = m.THeader(stampNs=stamp, nodeId=self.cfg["CameraID"])
        self.depth = m.TDepth.from_array(self.depth16, depth_factor=1.0, header=header, **self._fields(stamp))
        self.depth_pub.put(self.depth)
        if ids is not None:
            bgr = colour_image(depth, ids, max_depth=self.model.max_depth)
            self.image = m.TImage(header=m.THeader(stampNs=stamp, nodeId=self.cfg["CameraID"]),
                                  width=self.model.width, height=self.model.height, depth=3,
                                  image=bgr.reshape(-1), **self._fields(stamp))
            self.image_pub.put(self.image)

    def _fields(self, stamp: int) -> dict:
        mdl = self.model
        return dict(focalx=mdl.fx, focaly=mdl.fy, cx=mdl.cx, cy=mdl.cy, period=self.cfg["Period"],
                    alivetime=stamp // 1_000_000)

    def _latest(self, request: m.TCameraRequest) -> m.TDepth:
        if request.camera not in ("", self.cfg["CameraID"]):
            raise ValueError(f"no camera {request.camera!r} here: this is camera {self.cfg['CameraID']!r}")
        if self.depth is None:
            raise RuntimeError("no frame yet (waiting for the simulator's ground truth)")
        return self.depth

    # ----------------------------------------------------------------- CameraRGBDSimple
    def getDepth(self, request: m.TCameraRequest) -> m.TDepth:
        """The latest depth frame."""
        return self._latest(request)

    def getImage(self, request: m.TCameraRequest) -> m.TImage:
        """The latest colour image (0x0 with PublishImage = false)."""
        depth = self._latest(request)
        return self.image or m.TImage(header=m.THeader(stampNs=depth.header.stampNs, nodeId=depth.header.nodeId))

    def getPoints(self, request: m.TCameraRequest) -> m.TPoints:
        """The latest frame's valid pixels back-projected: camera frame, mm."""
        depth = self._latest(request)
        mdl = self.model
        pts = back_project(self.depth16, Intrinsics(fx=mdl.fx, fy=mdl.fy, cx=mdl.cx, cy=mdl.cy,
                                                    units_per_meter=1000.0))
        return m.TPoints(header=m.THeader(stampNs=depth.header.stampNs, nodeId=depth.header.nodeId),
                         alivetime=depth.alivetime, period=depth.period, points=pts)

    def getAll(self, request: m.TCameraRequest) -> m.TRGBD:
        """Colour, depth and points of the latest frame."""
        return m.TRGBD(image=self.getImage(request), depth=self.getDepth(request), points=self.getPoints(request))


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(CameraRGBDSim, argv)


if __name__ == "__main__":
    sys.exit(main())
