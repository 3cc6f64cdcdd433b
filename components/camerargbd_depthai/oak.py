"""The depthai v3 implementation of ``DepthDevice`` for the OAK-D family (``OakDevice``), the only module
that talks to depthai. Depth in mm, aligned to the colour camera (CAM_A); intrinsics from the device's own
calibration. Tested here without a device only as far as depthai allows (3.12: listing devices returns
none, a pipeline with Camera or StereoDepth nodes cannot be built without hardware): see the README.
"""

from __future__ import annotations

import time
from datetime import timedelta

from rclaser.components.lib.camera import PinholeCamera

from .device import DepthSettings, DeviceError, DeviceFrame, DeviceInfo, decimated, from_matrix


def _dai():  # noqa: ANN202 - the depthai module, imported when a device is used
    import depthai

    return depthai


def list_devices() -> list[DeviceInfo]:
    """The OAK devices connected to this host (an empty list when there are none)."""
    dai = _dai()
    return [DeviceInfo(d.getDeviceId(), str(getattr(d, "name", "")), str(getattr(d, "state", "")).split(".")[-1])
            for d in dai.Device.getAllAvailableDevices()]


class OakDevice:
    """One OAK device, by serial ('' : the first found)."""

    def __init__(self, serial: str, settings: DepthSettings) -> None:
        self.serial, self.settings = serial, settings
        self._device = self._pipeline = self._depth_q = self._colour_q = None
        self._clock_offset_ns = 0

    def open(self) -> PinholeCamera:
        """Connect, build and start the pipeline; the frames' intrinsics.

        Pipeline: the stereo pair (CAM_B, CAM_C) into ``StereoDepth`` with depth aligned to the colour
        camera (CAM_A) at the .conf's output size, the .conf's filters on the device (median, speckle,
        temporal, spatial, decimation), depth in mm; the colour camera's frames alongside when asked.
        Intrinsics are the device's own calibration of CAM_A at the output size
        (``CalibrationHandler.getCameraIntrinsics``), divided for the decimation (``device.decimated``)."""
        dai = _dai()
        s = self.settings
        try:
            info = next((d for d in dai.Device.getAllAvailableDevices()
                         if not self.serial or d.getDeviceId() == self.serial), None)
            if info is None:
                raise DeviceError(f"no OAK device {self.serial or ''} connected".replace("  ", " "))
            self._device = dai.Device(info)
            pipeline = dai.Pipeline(self._device)
            stereo = pipeline.create(dai.node.StereoDepth).build(autoCreateCameras=True)
            stereo.setDepthAlign(dai.CameraBoardSocket.CAM_A)
            stereo.setOutputSize(s.width, s.height)
            stereo.setLeftRightCheck(True)
            cfg = stereo.initialConfig
            if s.median:
                cfg.setMedianFilter(getattr(dai.MedianFilter, f"KERNEL_{s.median}x{s.median}"))
            else:
                cfg.setMedianFilter(dai.MedianFilter.MEDIAN_OFF)
            post = cfg.postProcessing
            post.speckleFilter.enable = s.speckle
            post.speckleFilter.speckleRange = s.speckle_range
            post.temporalFilter.enable = s.temporal
            post.spatialFilter.enable = s.spatial
            post.decimationFilter.decimationFactor = s.decimation
            post.decimationFilter.decimationMode = post.decimationFilter.DecimationMode.NON_ZERO_MEAN
            self._depth_q = stereo.depth.createOutputQueue(maxSize=4, blocking=False)
            if s.colour:
                cam = pipeline.create(dai.node.Camera).build(dai.CameraBoardSocket.CAM_A)
                out = cam.requestOutput(s.output_size, dai.ImgFrame.Type.BGR888i, fps=s.fps)
                self._colour_q = out.createOutputQueue(maxSize=4, blocking=False)
            calib = self._device.readCalibration()
            k = calib.getCameraIntrinsics(dai.CameraBoardSocket.CAM_A, s.width, s.height)
            pipeline.start()
            self._pipeline = pipeline
            # device timestamps (steady clock of the host side of XLink) -> wall clock
            self._clock_offset_ns = time.time_ns() - int(dai.Clock.now().total_seconds() * 1e9)
        except DeviceError:
            self.close()
            raise
        except Exception as exc:  # depthai raises RuntimeError for every device problem
            self.close()
            raise DeviceError(f"OAK {self.serial or '(first)'}: {exc}") from exc
        return decimated(from_matrix(k, width=s.width, height=s.height), s.decimation)

    def read(self, timeout_s: float) -> DeviceFrame | None:
        """The next aligned depth frame (and its colour image when asked)."""
        try:
            msg = self._depth_q.get(timedelta(seconds=timeout_s)) if self._depth_q is not None else None
        except Exception as exc:  # noqa: BLE001 - an unplugged device: X_LINK_ERROR
            raise DeviceError(f"OAK {self.serial}: {exc}") from exc
        if msg is None:
            return None
        colour = None
        if self._colour_q is not None:
            c = self._colour_q.tryGet()
            colour = c.getCvFrame() if c is not None else None
        stamp = int(msg.getTimestamp().total_seconds() * 1e9) + self._clock_offset_ns
        return DeviceFrame(msg.getFrame(), colour, stamp, int(msg.getSequenceNum()))

    def close(self) -> None:
        """Stop the pipeline and release the device."""
        for obj, method in ((self._pipeline, "stop"), (self._device, "close")):
            try:
                if obj is not None:
                    getattr(obj, method)()
            except Exception:  # noqa: BLE001, S110 - closing a device that is already gone
                pass
        self._device = self._pipeline = self._depth_q = self._colour_q = None
