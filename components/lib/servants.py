"""Reusable servants, one per interface a family of components serves the same way.

A worker creates one in ``start()``, publishes through it, and returns it from
``servant(interface)``: the drivers (replayed, simulated, hardware) and the fusers then
answer the interface's methods identically.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rclaser.components.lib.camera import PinholeCamera, decimate_depth, decimated
from rclaser.components.runtime import Param, Runtime
from rclaser.interfaces import messages as m
from rclaser.interfaces.depthcodec import CODECS
from rclaser.interfaces.idsl import CAMERA_RGBD_SIMPLE, LASER


class LaserServant:
    """RoboComp Laser for a component that produces scans: publishes each scan on ``pushLaserData``,
    holds the latest for ``getLaserData``, and answers ``getLaserConfData`` with its configuration.

    conf: the LaserConfData (or a function giving it). base_state: a function giving the base state
    at the latest scan for ``getLaserAndBStateData`` (None: the component has no base: all zero).
    """

    def __init__(self, rt: Runtime, *, conf: m.LaserConfData | Callable[[], m.LaserConfData],
                 base_state: Callable[[], m.TBaseState] | None = None, remote: bool = False) -> None:
        self._pub = rt.publisher(LASER, "pushLaserData")
        self._remote = rt.publisher(LASER, "pushLaserDataRemote") if remote else None
        self._rt = rt
        self._conf, self._base_state = conf, base_state
        self.scan: m.TLaserData | None = None

    def publish(self, scan: m.TLaserData) -> None:
        """Publish a scan (and its compact copy, with ``remote``) and keep it as the latest."""
        self.scan = scan
        self._pub.put(scan)
        if self._remote is not None:
            try:
                self._remote.put(m.TLaserDataCompact.of(scan))
            except ValueError as exc:  # uneven angles: only the full stream carries such a scan
                self._rt.drop("remote-scan", exc)

    def getLaserData(self) -> m.TLaserData:
        """The latest scan."""
        if self.scan is None:
            raise RuntimeError("no scan yet")
        return self.scan

    def getLaserAndBStateData(self) -> m.TLaserAndBState:
        """The latest scan and the base state (all zero for a component with no base)."""
        state = self._base_state() if self._base_state is not None else m.TBaseState()
        return m.TLaserAndBState(laserData=self.getLaserData(), bState=state)

    def getLaserConfData(self) -> m.LaserConfData:
        """The scan's geometry: angleIni/angleRes rad, ranges mm, maxDegrees degrees."""
        return self._conf() if callable(self._conf) else self._conf


#: the .conf key of a laser component's compact stream for other hosts
REMOTE_SCAN_PARAM = Param("RemoteScan", "bool", False, "also publish pushLaserDataRemote: each scan compact "
                          "(TLaserDataCompact, ~7 bytes a beam) for a laserrgbd on another host")

#: the .conf keys of a camera driver's stream for other hosts (pushDepthRemote), shared by every driver
REMOTE_PARAMS: tuple[Param, ...] = (
    Param("RemoteCodec", "str", "", "also publish pushDepthRemote for subscribers on other hosts, losslessly "
          "compressed: rvl, zstd, lz4 or png (empty: no such stream unless RemoteDecimation > 1)", choices=CODECS),
    Param("RemoteDecimation", "int", 1, "pushDepthRemote at 1/N of the size (non-zero mean of N x N blocks, the "
          "intrinsics scaled to match)", min=1, max=4),
)


def remote_frame(depth: m.TDepth, *, codec: str, decimation: int) -> m.TDepth:
    """``depth`` decimated (its intrinsics scaled) and compressed for other hosts."""
    img = depth.array()
    fx, fy, cx, cy = depth.focalx, depth.focaly, depth.cx, depth.cy
    if decimation > 1:
        cam = decimated(PinholeCamera(width=depth.width, height=depth.height, fx=fx or 1.0, fy=fy or 1.0, cx=cx,
                                      cy=cy), decimation)
        img = decimate_depth(img, decimation)
        fx, fy = (cam.fx if depth.focalx else 0.0), (cam.fy if depth.focaly else 0.0)
        cx, cy = cam.cx, cam.cy
    return m.TDepth.from_array(img, depth_factor=depth.depthFactor, header=m.THeader(
        stampNs=depth.header.stampNs, nodeId=depth.header.nodeId), cameraID=depth.cameraID, focalx=fx, focaly=fy,
        cx=cx, cy=cy, alivetime=depth.alivetime, period=depth.period, codec=codec)


class CameraRGBDServant:
    """RoboComp CameraRGBDSimple for one camera (InnerModel node ``camera_id``): publishes each frame
    on ``pushDepth`` (and its colour image on ``pushImage``), holds the latest for getDepth,
    getImage, getPoints (its valid pixels back-projected in the camera frame, mm, computed once per
    frame when asked) and getAll. A request naming another camera is an error."""

    def __init__(self, rt: Runtime, *, camera_id: str, publish_image: bool = True, remote_codec: str = "",
                 remote_decimation: int = 1) -> None:
        if remote_codec not in CODECS:
            raise ValueError(f"RemoteCodec must be one of {', '.join(c for c in CODECS if c)} (or empty), got "
                             f"{remote_codec!r}")
        self.camera_id = camera_id
        self._depth_pub = rt.publisher(CAMERA_RGBD_SIMPLE, "pushDepth")
        self._image_pub = rt.publisher(CAMERA_RGBD_SIMPLE, "pushImage") if publish_image else None
        self.remote_codec, self.remote_decimation = remote_codec, max(1, int(remote_decimation))
        remote = bool(remote_codec) or self.remote_decimation > 1
        self._remote_pub = rt.publisher(CAMERA_RGBD_SIMPLE, "pushDepthRemote") if remote else None
        self.depth: m.TDepth | None = None
        self.image: m.TImage | None = None
        self._points: m.TPoints | None = None

    @classmethod
    def of_conf(cls, rt: Runtime, *, camera_id: str, publish_image: bool = True) -> CameraRGBDServant:
        """The servant of a driver whose PARAMS include REMOTE_PARAMS (its RemoteCodec, RemoteDecimation)."""
        return cls(rt, camera_id=camera_id, publish_image=publish_image, remote_codec=rt.cfg["RemoteCodec"],
                   remote_decimation=rt.cfg["RemoteDecimation"])

    def publish(self, depth: m.TDepth, image: m.TImage | None = None) -> None:
        """Publish a depth frame (and its colour image, if any and if images are published)."""
        self.depth, self._points = depth, None
        self._depth_pub.put(depth)
        if self._remote_pub is not None:
            self._remote_pub.put(remote_frame(depth, codec=self.remote_codec, decimation=self.remote_decimation))
        if image is not None:
            self.image = image
            if self._image_pub is not None:
                self._image_pub.put(image)

    def _latest(self, request: m.TCameraRequest) -> m.TDepth:
        if request.camera not in ("", self.camera_id):
            raise ValueError(f"no camera {request.camera!r} here: this is camera {self.camera_id!r}")
        if self.depth is None:
            raise RuntimeError("no frame yet")
        return self.depth

    def getDepth(self, request: m.TCameraRequest) -> m.TDepth:
        """The latest depth frame."""
        return self._latest(request)

    def getImage(self, request: m.TCameraRequest) -> m.TImage:
        """The latest colour image (an empty 0x0 one, with the depth's header, when there is none)."""
        depth = self._latest(request)
        if self.image is not None:
            return self.image
        return m.TImage(header=m.THeader(stampNs=depth.header.stampNs, seq=depth.header.seq,
                                         nodeId=depth.header.nodeId), cameraID=depth.cameraID, width=0, height=0,
                        focalx=depth.focalx, focaly=depth.focaly, cx=depth.cx, cy=depth.cy,
                        alivetime=depth.alivetime, period=depth.period)

    def getPoints(self, request: m.TCameraRequest) -> m.TPoints:
        """The latest frame's valid pixels back-projected: camera frame, mm, row-major pixel order."""
        depth = self._latest(request)
        if self._points is None:
            camera = PinholeCamera(width=depth.width, height=depth.height, fx=depth.focalx, fy=depth.focaly,
                                   cx=depth.cx, cy=depth.cy)
            pts = camera.back_project(depth.array(), depth_factor=depth.depthFactor)
            self._points = m.TPoints(header=m.THeader(stampNs=depth.header.stampNs, seq=depth.header.seq,
                                                      nodeId=depth.header.nodeId), cameraID=depth.cameraID,
                                     alivetime=depth.alivetime, period=depth.period,
                                     points=np.ascontiguousarray(pts).reshape(-1))
        return self._points

    def getAll(self, request: m.TCameraRequest) -> m.TRGBD:
        """Colour, depth and points of the latest frame."""
        return m.TRGBD(image=self.getImage(request), depth=self.getDepth(request), points=self.getPoints(request))
