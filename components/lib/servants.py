"""Reusable servants, one per interface a family of components serves the same way.

A worker creates one in ``start()``, publishes through it, and returns it from
``servant(interface)``: the drivers (replayed, simulated, hardware) and the fusers then
answer the interface's methods identically.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.runtime import Runtime
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import CAMERA_RGBD_SIMPLE, LASER


class LaserServant:
    """RoboComp Laser for a component that produces scans: publishes each scan on ``pushLaserData``,
    holds the latest for ``getLaserData``, and answers ``getLaserConfData`` with its configuration.

    conf: the LaserConfData (or a function giving it). base_state: a function giving the base state
    at the latest scan for ``getLaserAndBStateData`` (None: the component has no base: all zero).
    """

    def __init__(self, rt: Runtime, *, conf: m.LaserConfData | Callable[[], m.LaserConfData],
                 base_state: Callable[[], m.TBaseState] | None = None) -> None:
        self._pub = rt.publisher(LASER, "pushLaserData")
        self._conf, self._base_state = conf, base_state
        self.scan: m.TLaserData | None = None

    def publish(self, scan: m.TLaserData) -> None:
        """Publish a scan and keep it as the latest."""
        self.scan = scan
        self._pub.put(scan)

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


class CameraRGBDServant:
    """RoboComp CameraRGBDSimple for one camera (InnerModel node ``camera_id``): publishes each frame
    on ``pushDepth`` (and its colour image on ``pushImage``), holds the latest for getDepth,
    getImage, getPoints (its valid pixels back-projected in the camera frame, mm, computed once per
    frame when asked) and getAll. A request naming another camera is an error."""

    def __init__(self, rt: Runtime, *, camera_id: str, publish_image: bool = True) -> None:
        self.camera_id = camera_id
        self._depth_pub = rt.publisher(CAMERA_RGBD_SIMPLE, "pushDepth")
        self._image_pub = rt.publisher(CAMERA_RGBD_SIMPLE, "pushImage") if publish_image else None
        self.depth: m.TDepth | None = None
        self.image: m.TImage | None = None
        self._points: m.TPoints | None = None

    def publish(self, depth: m.TDepth, image: m.TImage | None = None) -> None:
        """Publish a depth frame (and its colour image, if any and if images are published)."""
        self.depth, self._points = depth, None
        self._depth_pub.put(depth)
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
