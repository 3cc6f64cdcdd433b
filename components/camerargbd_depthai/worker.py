"""camerargbd-depthai: a CameraRGBDSimple driver for one OAK-D camera (depthai v3), by serial.

A device thread opens the camera (``oak.OakDevice``; ``DeviceId = fake``: ``fake.FakeDevice``), checks its
intrinsics against the InnerModel node once, and publishes every frame through the shared camera servant;
a failing camera is closed and retried with back-off, and nothing it does ends the process but a stop (or
intrinsics that do not fit the node: exit 2). The start-up check and the failures, in full: README.md.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence

from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.depthfiles import DepthFileError, expand
from rclaser.components.lib.extras import MissingExtra, require, require_or_exit
from rclaser.components.lib.frame_checks import FrameRejected, plausible_camera
from rclaser.components.lib.innermodel_conf import sensor_node
from rclaser.components.lib.servants import REMOTE_PARAMS, CameraRGBDServant
from rclaser.components.runtime import Config, Param, Worker, run_component
from rclaser.components.runtime.api import Served
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import CAMERA_RGBD_SIMPLE

from .device import MEDIAN_KERNELS, DepthDevice, DepthSettings, DeviceError
from .fake import FakeDevice, load_frames


def settings_of(cfg: Config) -> DepthSettings:
    """The device settings of a configuration; ValueError naming the key."""
    return DepthSettings(width=cfg["Width"], height=cfg["Height"], fps=cfg["Fps"], median=cfg["MedianFilter"],
                         speckle=cfg["SpeckleFilter"], speckle_range=cfg["SpeckleRange"],
                         temporal=cfg["TemporalFilter"], spatial=cfg["SpatialFilter"], decimation=cfg["Decimation"],
                         colour=cfg["PublishImage"])


def device_of(cfg: Config) -> DepthDevice:
    """The device a configuration names (the fake one for ``DeviceId = fake``); DepthFileError for bad
    fake frames."""
    settings = settings_of(cfg)
    if cfg["DeviceId"] == "fake":
        paths = expand("FakeFrames", cfg["FakeFrames"], cfg.conf.folder_of("FakeFrames"))
        frames, camera = load_frames(paths, cfg["FakeIntrinsics"])
        return FakeDevice(frames=frames, camera=camera, settings=settings,
                          fail_after=cfg["FakeFailAfter"], down_s=cfg["FakeDownS"], absent_s=cfg["FakeAbsentS"])
    from .oak import OakDevice

    return OakDevice(cfg["DeviceId"], settings)


def check_intrinsics(camera: PinholeCamera, node: object) -> None:
    """FrameRejected naming what laserrgbd would refuse in frames with these intrinsics from this node."""
    probe = m.TDepth(width=camera.width, height=camera.height, focalx=camera.fx, focaly=camera.fy, cx=camera.cx,
                     cy=camera.cy, depthFactor=1.0)
    plausible_camera(probe, node)


class CameraRGBDDepthai(Worker):
    """One OAK camera as RoboComp's CameraRGBDSimple."""

    NAME = "camerargbd-depthai"
    HELP = ("Serve CameraRGBDSimple from an OAK-D camera (depthai v3): stereo depth aligned to the colour camera, "
            "the device's own intrinsics. --list lists the connected devices.")
    DEFAULT_PERIOD_MS = 1000
    IMPLEMENTS = ()  # served by the device thread while the camera is there
    PARAMS = (
        Param("CameraID", "str", required=True, help="InnerModel rgbd node id this camera publishes as"),
        Param("InnerModelPath", "path", required=True, help="the robot's InnerModel (its CameraID node is checked)"),
        Param("DeviceId", "str", "", "the device's serial (camerargbd-depthai --list); empty: the first found; "
              "'fake': recorded frames (FakeFrames), for tests"),
        Param("Width", "int", 640, "aligned depth output width, px (before Decimation)", min=16, max=4056),
        Param("Height", "int", 400, "aligned depth output height, px (before Decimation)", min=16, max=3040),
        Param("Fps", "float", 30.0, "frames per second", min=1, max=120),
        Param("MedianFilter", "int", 7, f"on-device median kernel, one of {MEDIAN_KERNELS} (0: off)", min=0, max=7),
        Param("SpeckleFilter", "bool", True, "on-device speckle filter"),
        Param("SpeckleRange", "int", 50, "speckle filter's search range, px", min=0, max=240),
        Param("TemporalFilter", "bool", False, "on-device temporal filter"),
        Param("SpatialFilter", "bool", False, "on-device spatial (edge-preserving) filter"),
        Param("Decimation", "int", 1, "on-device decimation (1..4): output Width/D x Height/D", min=1, max=4),
        Param("PublishImage", "bool", False, "publish the colour image (pushImage) too"),
        Param("FrameTimeoutMs", "int", 1000, "no frame this long: the device is taken as failed", min=50, max=60000),
        Param("RetryMinMs", "int", 500, "first retry after a failure, ms (doubling)", min=10, max=60000),
        Param("RetryMaxMs", "int", 30000, "longest wait between retries, ms", min=10, max=600000),
        Param("FakeFrames", "list", [], "DeviceId = fake: depth PNGs (globs) it yields, relative to this .conf"),
        Param("FakeIntrinsics", "path", "", "DeviceId = fake: their intrinsics JSON (FILE or FILE#KEY)"),
        Param("FakeFailAfter", "int", 0, "DeviceId = fake: fail (as unplugged) after this many frames (0: never)",
              min=0),
        Param("FakeDownS", "float", 0.0, "DeviceId = fake: absent this long after failing, s", min=0),
        Param("FakeAbsentS", "float", 0.0, "DeviceId = fake: absent this long from start-up, s", min=0),
        *REMOTE_PARAMS,
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """The node is an rgbd node of the InnerModel, the settings are possible, fake frames read (a real
        device: depthai installed, the oakd extra)."""
        sensor_node(cfg, key="CameraID", kind="rgbd")
        try:
            settings_of(cfg)
        except ValueError as exc:
            raise cfg.error("Decimation" if "Decimation" in str(exc) else "MedianFilter", str(exc)) from None
        if cfg["RetryMaxMs"] < cfg["RetryMinMs"]:
            raise cfg.error("RetryMaxMs", "must be >= RetryMinMs")
        if cfg["DeviceId"] == "fake":
            try:
                device = device_of(cfg)
            except DepthFileError as exc:
                raise cfg.error("Fake" + exc.key if exc.key in ("Frames", "Intrinsics") else exc.key,
                                str(exc)) from None
            if (device.camera.width, device.camera.height) != (cfg["Width"], cfg["Height"]):
                raise cfg.error("Width", f"the fake frames are {device.camera.width}x{device.camera.height}, "
                                f"Width x Height is {cfg['Width']}x{cfg['Height']}")
        else:
            try:
                require("camerargbd-depthai")  # a real device: depthai, the oakd extra
            except MissingExtra as exc:
                raise cfg.error("DeviceId", f"{exc} (DeviceId = fake needs none)") from None

    def node_id(self) -> str:
        """The camera's InnerModel node."""
        return self.cfg["CameraID"]

    def start(self) -> None:
        """Start the device thread."""
        self.node = sensor_node(self.cfg, key="CameraID", kind="rgbd")
        self.camera = CameraRGBDServant.of_conf(self.rt, camera_id=self.cfg["CameraID"],
                                                publish_image=self.cfg["PublishImage"])
        self.device = device_of(self.cfg)
        self.served: Served | None = None
        self.checked = False
        self.stopping = threading.Event()
        self.thread = threading.Thread(target=self._run, name="depthai device", daemon=True)
        self.thread.start()

    def stop(self) -> None:
        """Stop the device thread, close the device."""
        self.stopping.set()
        self.thread.join(5.0)
        self.device.close()

    def update_gauges(self) -> None:
        """device/connected: 1 while frames flow."""
        self.rt.stats.gauge("device/connected", float(self.served is not None and self.served.active))

    # ------------------------------------------------------------ the device thread
    def _run(self) -> None:
        wait = self.cfg["RetryMinMs"] / 1000
        said_absent = False
        while not self.stopping.is_set():
            try:
                camera = self.device.open()
            except DeviceError as exc:
                if not said_absent:
                    self.log.warning("camera %s: %s; retrying (every %.1f s at most)", self.cfg["CameraID"], exc,
                                     self.cfg["RetryMaxMs"] / 1000)
                    said_absent = True
                self.rt.stats.count("device/open_failed")
                self.stopping.wait(wait)
                wait = min(wait * 2, self.cfg["RetryMaxMs"] / 1000)
                continue
            if not self._intrinsics_ok(camera):
                return
            said_absent = False
            wait = self.cfg["RetryMinMs"] / 1000
            self._stream(camera)
            self.device.close()

    def _intrinsics_ok(self, camera: PinholeCamera) -> bool:
        try:
            check_intrinsics(camera, self.node)
        except FrameRejected as exc:
            self.log.error("camera %s: its intrinsics (%dx%d px, fx %.1f fy %.1f cx %.1f cy %.1f) do not fit "
                           "InnerModel node %s (%gx%g px, focal %g): %s -- laserrgbd would drop every frame; fix "
                           "Width/Height/Decimation or the node", self.cfg["CameraID"], camera.width, camera.height,
                           camera.fx, camera.fy, camera.cx, camera.cy, self.node.id, self.node.width,
                           self.node.height, self.node.focal, exc)
            self.device.close()
            self.rt.request_stop(exit_status=2)
            return False
        if not self.checked:
            self.log.info("camera %s (%s): %dx%d px, fx %.2f fy %.2f cx %.2f cy %.2f", self.cfg["CameraID"],
                          self.device.serial or "first device", camera.width, camera.height, camera.fx, camera.fy,
                          camera.cx, camera.cy)
            self.checked = True
        return True

    def _under_runtime_lock(self, fn: object) -> object:
        """fn() under the runtime's lock (its registries), or None when stopping: the runtime holds that lock
        while it calls stop(), which waits for this thread."""
        while not self.stopping.is_set():
            if self.rt.lock.acquire(timeout=0.1):
                try:
                    return fn()
                finally:
                    self.rt.lock.release()
        return None

    def _stream(self, camera: PinholeCamera) -> None:
        """Serve and publish until the device fails or the component stops."""
        self.served = self._under_runtime_lock(
            lambda: self.rt.serve(CAMERA_RGBD_SIMPLE, self.camera, node_id=self.cfg["CameraID"]))
        if self.served is None:
            return  # stopping
        self.rt.stats.count("device/connected")
        timeout = self.cfg["FrameTimeoutMs"] / 1000
        last = time.monotonic()
        try:
            while not self.stopping.is_set():
                frame = self.device.read(min(timeout, 0.2))
                if frame is None:
                    if time.monotonic() - last > timeout:
                        raise DeviceError(f"no frame for {timeout:.1f} s")
                    continue
                last = time.monotonic()
                self._publish(frame, camera)
        except DeviceError as exc:
            self.log.warning("camera %s lost: %s; token withdrawn, retrying", self.cfg["CameraID"], exc)
            self.rt.stats.count("device/lost")
        except Exception as exc:  # noqa: BLE001 - a driver bug must not end the process: treated as a failure
            self.log.exception("camera %s: unexpected %s; token withdrawn, retrying", self.cfg["CameraID"], exc)
            self.rt.stats.count("device/lost")
        finally:
            self._under_runtime_lock(self.served.withdraw)

    def _publish(self, frame: object, camera: PinholeCamera) -> None:
        depth = frame.depth
        if depth.shape != (camera.height, camera.width):
            self.rt.drop("size", f"frame {depth.shape[1]}x{depth.shape[0]}, expected {camera.width}x{camera.height}")
            return
        header = m.THeader(stampNs=frame.stamp_ns, nodeId=self.cfg["CameraID"])
        fields = dict(focalx=camera.fx, focaly=camera.fy, cx=camera.cx, cy=camera.cy,
                      period=int(round(1000 / self.cfg["Fps"])), alivetime=frame.stamp_ns // 1_000_000)
        msg = m.TDepth.from_array(depth, depth_factor=1.0, header=header, **fields)
        image = None
        if frame.colour is not None:
            bgr = frame.colour
            image = m.TImage(header=m.THeader(stampNs=frame.stamp_ns, nodeId=self.cfg["CameraID"]),
                             width=bgr.shape[1], height=bgr.shape[0], depth=3, image=bgr.reshape(-1), **fields)
        self.camera.publish(msg, image)  # only this thread publishes (the runtime's lock is not needed)


WORKER = CameraRGBDDepthai


def list_main() -> int:
    """--list: the connected devices, or a plain sentence when there are none (exit 0)."""
    require_or_exit("camerargbd-depthai")
    from .oak import list_devices

    devices = list_devices()
    if not devices:
        print("camerargbd-depthai: no OAK device is connected to this host (checked over USB and the network)")
        return 0
    for d in devices:
        print(f"{d.serial}\t{d.name}\t{d.state}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point (``--list``: the connected devices)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv == ["--list"]:
        return list_main()
    return run_component(CameraRGBDDepthai, argv)


if __name__ == "__main__":
    sys.exit(main())
