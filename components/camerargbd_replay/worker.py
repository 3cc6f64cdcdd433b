"""camerargbd-replay: serves CameraRGBDSimple from recorded depth PNGs, one frame per Period."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rclaser.components.lib.depthfiles import DepthFileError, expand
from rclaser.components.lib.innermodel_conf import node_id_of
from rclaser.components.lib.servants import REMOTE_PARAMS, CameraRGBDServant
from rclaser.components.runtime import Config, Param, Worker, run_component
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import CAMERA_RGBD_SIMPLE, Interface

from .recording import Recording, load_recording


def recording_of(cfg: Config) -> Recording:
    """The checked frames a configuration names (loaded once per process; DepthFileError)."""
    frames = expand("Frames", cfg["Frames"], cfg.conf.folder_of("Frames"))
    colors = expand("ColorFrames", cfg["ColorFrames"], cfg.conf.folder_of("ColorFrames")) if cfg["ColorFrames"] \
        else ()
    return load_recording(frames, colors, cfg["Intrinsics"], float(cfg["Focal"]), cfg["DepthUnitsPerMeter"])


class CameraRGBDReplay(Worker):
    """Replays recorded depth (and colour) frames as a RoboComp CameraRGBDSimple driver."""

    NAME = "camerargbd-replay"
    HELP = "Serve CameraRGBDSimple from recorded 16-bit depth PNGs (and colour images), one frame per Period."
    DEFAULT_PERIOD_MS = 33
    IMPLEMENTS = ((CAMERA_RGBD_SIMPLE, "CameraRGBDSimple"),)
    PARAMS = (
        Param("CameraID", "str", "rgbd", "InnerModel rgbd node id of this camera (frames' header.nodeId)"),
        Param("Frames", "list", required=True,
              help="depth PNGs and/or glob patterns (sorted), relative to this .conf, in replay order"),
        Param("Intrinsics", "path", "", "intrinsics JSON (fx, fy, cx, cy px, depth_units_per_meter), or FILE#KEY"),
        Param("Focal", "float", 525.0, "focal length, px, when no Intrinsics (cx, cy = image centre)", min=1),
        Param("DepthUnitsPerMeter", "float", None, "depth units per metre (default: the JSON's, else 1000)",
              min=1, max=1e6),
        Param("ColorFrames", "list", [], "colour images for pushImage, one per depth frame (optional)"),
        Param("Loop", "bool", True, "start again after the last frame (false: stop publishing)"),
        Param("CameraNumber", "int", 0, "cameraID field of every frame", min=0),
        *REMOTE_PARAMS,
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """Every frame must read as one-size uint16 depth matching the intrinsics."""
        node_id_of(cfg, key="CameraID")
        try:
            recording_of(cfg)
        except DepthFileError as exc:
            raise cfg.error(exc.key, str(exc)) from None

    def start(self) -> None:
        """Take the frames loaded by check() and declare the streams."""
        self.rec = recording_of(self.cfg)
        self.index = -1
        self.camera = CameraRGBDServant.of_conf(self.rt, camera_id=self.cfg["CameraID"],
                                                publish_image=bool(self.rec.color))
        c = self.rec.camera
        self.log.info("%d frames %dx%d (fx %.2f fy %.2f cx %.2f cy %.2f px, %g units/m)%s as camera %s",
                      len(self.rec.depth), c.width, c.height, c.fx, c.fy, c.cx, c.cy, self.rec.units_per_meter,
                      " with colour" if self.rec.color else "", self.cfg["CameraID"])

    def node_id(self) -> str:
        """The camera's InnerModel node."""
        return self.cfg["CameraID"]

    def servant(self, interface: Interface) -> object:
        """CameraRGBDSimple is the shared camera servant."""
        return self.camera

    def compute(self) -> None:
        """Publish the next frame (depth, and colour if any)."""
        if self.index + 1 >= len(self.rec.depth):
            if not self.cfg["Loop"]:
                return
            self.index = -1
        self.index += 1
        stamp = self.rt.clock.now_ns()
        fields = self._camera_fields(stamp)
        depth = m.TDepth.from_array(self.rec.depth[self.index], depth_factor=self.rec.depth_factor,
                                    header=self._header(stamp), **fields)
        image = None
        if self.rec.color:
            bgr = self.rec.color[self.index]
            image = m.TImage(header=self._header(stamp), width=bgr.shape[1], height=bgr.shape[0], depth=3,
                             image=np.ascontiguousarray(bgr).reshape(-1), **fields)
        self.camera.publish(depth, image)

    def _header(self, stamp: int) -> m.THeader:
        return m.THeader(stampNs=stamp, nodeId=self.cfg["CameraID"])

    def _camera_fields(self, stamp: int) -> dict:
        c = self.rec.camera
        return dict(cameraID=self.cfg["CameraNumber"], focalx=c.fx, focaly=c.fy, cx=c.cx, cy=c.cy,
                    period=self.cfg["Period"], alivetime=stamp // 1_000_000)


WORKER = CameraRGBDReplay


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(CameraRGBDReplay, argv)
