"""camerargbd-replay: serves CameraRGBDSimple from recorded depth PNGs, one frame per Period."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ...interfaces import keys
from ...interfaces import messages as m
from ...interfaces.idsl import CAMERA_RGBD_SIMPLE, Interface
from ..runtime import Config, Param, Worker, run_component
from .recording import Recording, RecordingError, back_project, expand, load_recording


def recording_of(cfg: Config) -> Recording:
    """The checked frames a configuration names (loaded once per process; RecordingError)."""
    folder = cfg.conf.folder
    frames = expand("Frames", cfg["Frames"], folder)
    colors = expand("ColorFrames", cfg["ColorFrames"], folder) if cfg["ColorFrames"] else ()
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
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """Every frame must read as one-size uint16 depth matching the intrinsics."""
        try:
            keys.check_name(cfg["CameraID"], what="CameraID")
        except ValueError as exc:
            raise cfg.error("CameraID", str(exc)) from None
        try:
            recording_of(cfg)
        except RecordingError as exc:
            raise cfg.error(exc.key, str(exc)) from None

    def start(self) -> None:
        """Take the frames loaded by check() and declare the streams."""
        self.rec = recording_of(self.cfg)
        self.index = -1
        self.depth_pub = self.rt.publisher(CAMERA_RGBD_SIMPLE, "pushDepth")
        self.image_pub = self.rt.publisher(CAMERA_RGBD_SIMPLE, "pushImage") if self.rec.color else None
        self.depth: m.TDepth | None = None
        self.image: m.TImage | None = None
        self._points: tuple[int, np.ndarray] | None = None  # (frame index, cloud) of the latest getPoints
        i = self.rec.intrinsics
        self.log.info("%d frames %dx%d (fx %.2f fy %.2f cx %.2f cy %.2f px, %g units/m)%s as camera %s",
                      len(self.rec.depth), self.rec.width, self.rec.height, i.fx, i.fy, i.cx, i.cy,
                      i.units_per_meter, " with colour" if self.rec.color else "", self.cfg["CameraID"])

    def node_id(self, interface: Interface) -> str:
        """The camera's InnerModel node."""
        return self.cfg["CameraID"]

    def compute(self) -> None:
        """Publish the next frame (depth, and colour if any)."""
        if self.index + 1 >= len(self.rec.depth):
            if not self.cfg["Loop"]:
                return
            self.index = -1
        self.index += 1
        stamp = self.rt.clock.now_ns()
        self.depth = m.TDepth.from_array(
            self.rec.depth[self.index], depth_factor=self.rec.intrinsics.depth_factor,
            header=self._header(stamp), **self._camera_fields(stamp))
        self.depth_pub.put(self.depth)
        if self.image_pub is not None:
            self.image = self._image(self.rec.color[self.index], self._header(stamp), stamp)
            self.image_pub.put(self.image)

    # ----------------------------------------------------------------- helpers
    def _header(self, stamp: int) -> m.THeader:
        return m.THeader(stampNs=stamp, nodeId=self.cfg["CameraID"])

    def _camera_fields(self, stamp: int) -> dict:
        i = self.rec.intrinsics
        return dict(cameraID=self.cfg["CameraNumber"], focalx=i.fx, focaly=i.fy, cx=i.cx, cy=i.cy,
                    period=self.cfg["Period"], alivetime=stamp // 1_000_000)

    def _image(self, bgr: np.ndarray | None, header: m.THeader, stamp: int) -> m.TImage:
        """A BGR8 TImage (an empty 0x0 one when there is no colour)."""
        pixels = np.zeros(0, np.uint8) if bgr is None else bgr.reshape(-1)
        h, w = (0, 0) if bgr is None else bgr.shape[:2]
        return m.TImage(header=header, width=w, height=h, depth=3, image=pixels, **self._camera_fields(stamp))

    def _latest(self, request: m.TCameraRequest) -> m.TDepth:
        if request.camera not in ("", self.cfg["CameraID"]):
            raise ValueError(f"no camera {request.camera!r} here: this is camera {self.cfg['CameraID']!r}")
        if self.depth is None:
            raise RuntimeError("no frame yet")
        return self.depth

    # ----------------------------------------------------------------- CameraRGBDSimple
    def getDepth(self, request: m.TCameraRequest) -> m.TDepth:
        """The latest published depth frame."""
        return self._latest(request)

    def getImage(self, request: m.TCameraRequest) -> m.TImage:
        """The latest colour image (0x0 when the component has no ColorFrames)."""
        depth = self._latest(request)
        if self.image is not None:
            return self.image
        return self._image(None, dataclasses.replace(depth.header), depth.header.stampNs)

    def getPoints(self, request: m.TCameraRequest) -> m.TPoints:
        """The latest frame's valid pixels back-projected: camera frame, mm, row-major order."""
        depth = self._latest(request)
        if self._points is None or self._points[0] != self.index:
            self._points = (self.index, back_project(self.rec.depth[self.index], self.rec.intrinsics))
        return m.TPoints(header=dataclasses.replace(depth.header), cameraID=depth.cameraID,
                         alivetime=depth.alivetime, period=depth.period, points=self._points[1])

    def getAll(self, request: m.TCameraRequest) -> m.TRGBD:
        """Colour, depth and points of the latest frame."""
        return m.TRGBD(image=self.getImage(request), depth=self.getDepth(request), points=self.getPoints(request))


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(CameraRGBDReplay, argv)
