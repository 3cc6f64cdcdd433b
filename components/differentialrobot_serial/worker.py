"""differentialrobot-serial: a real differential base over a serial line, as RoboComp's DifferentialRobot.

A serial thread owns the port (``DifferentialRobotSerial._run``); the servants and the watchdog are
here, the protocols in ``create2.py`` and ``line.py``, the wheel odometry in ``kinematics.py``. When it
stops the base, and why: README.md.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

from rclaser.components.lib.base_command import CommandLimits, CommandShaper, Odometer
from rclaser.components.lib.base_guard import GUARD_PARAMS, guard_of
from rclaser.components.lib.extras import require_or_exit
from rclaser.components.runtime import Arrival, Config, Param, Worker, current_caller, run_component
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import DIFFERENTIAL_ROBOT, EMERGENCY_STOP, ESTOP_COMPONENT, GENERIC_BASE, Interface

from . import create2
from .create2 import Create2
from .kinematics import Mechanics, WheelOdometry, wheel_speeds
from .line import LineProtocol
from .protocol import BaseProtocol

if TYPE_CHECKING:
    import serial

#: a wheel slower than this is stopped, mm/s
STOPPED_MM_S = 10.0
#: a port that yields no report for this long is taken as lost, s
REPORT_TIMEOUT_S = 1.0


def protocol_of(cfg: Config) -> BaseProtocol:
    """The protocol a configuration names."""
    return Create2() if cfg["Protocol"] == "create2" else LineProtocol(watchdog_ms=cfg["FirmwareWatchdogMs"])


def mechanics_of(cfg: Config) -> Mechanics:
    """Wheel radius, axle and encoder of a configuration (the Create 2's when not given and Protocol = create2)."""
    c2 = cfg["Protocol"] == "create2"

    def value(key: str, create2_default: float) -> float:
        v = cfg[key]
        if v is None:
            if not c2:
                raise cfg.error(key, f"{key} is needed with Protocol = line (the base's own mechanics)")
            return create2_default
        return float(v)

    return Mechanics(wheel_radius=value("WheelRadius", create2.WHEEL_RADIUS),
                     axle_length=value("AxleLength", create2.AXLE_LENGTH),
                     ticks_per_rev=value("EncoderTicks", create2.TICKS_PER_REV), gear_ratio=float(cfg["GearRatio"]))


class DifferentialRobotSerial(Worker):
    """A serial differential base as RoboComp's DifferentialRobot (and GenericBase)."""

    NAME = "differentialrobot-serial"
    HELP = ("Drive a real differential base over a serial line (iRobot Create 2 Open Interface, or the line "
            "protocol of components/differentialrobot_serial/PROTOCOL.md) as DifferentialRobot, with a watchdog.")
    DEFAULT_PERIOD_MS = 50
    IMPLEMENTS = ((DIFFERENTIAL_ROBOT, "DifferentialRobot"), (EMERGENCY_STOP, "EmergencyStop"))
    PARAMS = (
        Param("Device", "str", required=True, help="serial port path (/dev/ttyUSB0) or pyserial URL (loop://, "
              "socket://host:port)"),
        Param("Protocol", "str", "create2", "create2 (iRobot Create 2 Open Interface) or line (PROTOCOL.md)",
              choices=("create2", "line")),
        Param("Baudrate", "int", 115200, "serial speed, baud", min=300, max=4000000),
        Param("WatchdogMs", "int", 500, "no setSpeedBase for this long: stopped at once, ms", min=20, max=10000),
        Param("FirmwareWatchdogMs", "int", 300, "line protocol: the firmware's own watchdog, sent at connection, ms",
              min=20, max=10000),
        Param("WheelRadius", "float", None, "wheel radius, mm (create2: 36)", min=1),
        Param("AxleLength", "float", None, "distance between the wheels, mm (create2: 235)", min=1),
        Param("EncoderTicks", "float", None, "encoder counts per wheel revolution (create2: 508.8)", min=1),
        Param("GearRatio", "float", 1.0, "encoder revolutions per wheel revolution (N for an encoder on the motor "
              "shaft of an N:1 gearbox; 1 on the wheel)", min=1e-6),
        Param("MaxAdvance", "float", 500.0, "max advance speed, mm/s", min=1),
        Param("MaxRotation", "float", 2.0, "max rotation speed, rad/s", min=0.01),
        Param("MaxAcceleration", "float", 500.0, "max acceleration, mm/s^2", min=1),
        Param("MaxRotAcceleration", "float", 3.0, "max rotational acceleration, rad/s^2", min=0.01),
        Param("MaxDeceleration", "float", 1000.0, "max deceleration of the ramp, mm/s^2 (a stop skips it)", min=1),
        Param("CommandHz", "float", 20.0, "wheel commands per second", min=1, max=200),
        Param("RobotID", "str", "robot", "the InnerModel node of the base (header.nodeId of its state)"),
        Param("RetryMinMs", "int", 200, "first reopen after the line failed, ms (doubling)", min=10),
        Param("RetryMaxMs", "int", 5000, "longest wait between reopens, ms", min=10),
        *GUARD_PARAMS,
    )
    #: RoboComp's spellings of the keys
    ALIASES = {f"DifferentialRobot.{k}": k for k in ("Device", "Baudrate", "WatchdogMs", "WheelRadius", "AxleLength",
                                                       "EncoderTicks", "GearRatio", "MaxAdvance", "MaxRotation",
                                                       "MaxAcceleration", "MaxRotAcceleration", "MaxDeceleration")}

    @classmethod
    def check(cls, cfg: Config) -> None:
        """Mechanics known (or the Create 2's), back-off sane."""
        mechanics_of(cfg)
        if cfg["RetryMaxMs"] < cfg["RetryMinMs"]:
            raise cfg.error("RetryMaxMs", "must be >= RetryMinMs")

    def node_id(self) -> str:
        """The base's node."""
        return self.cfg["RobotID"]

    def servant(self, interface: Interface) -> object:
        """Both interfaces are this worker."""
        return self

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Open nothing yet: the serial thread does, and keeps doing."""
        cfg = self.cfg
        self.mech = mechanics_of(cfg)
        self.protocol = protocol_of(cfg)
        self.shaper = CommandShaper(CommandLimits(max_adv=cfg["MaxAdvance"], max_rot=cfg["MaxRotation"],
                                                  max_acc=cfg["MaxAcceleration"], max_rot_acc=cfg["MaxRotAcceleration"],
                                                  max_dec=cfg["MaxDeceleration"], watchdog_s=cfg["WatchdogMs"] / 1000))
        self.odometer = Odometer()
        #: the command and odometry state, shared by the serial thread and the methods (not the runtime's lock:
        #: the runtime holds that while it calls stop(), which waits for the serial thread)
        self.mutex = threading.RLock()
        self.wheels = WheelOdometry(self.mech, modulo=self.protocol.counts_modulo)
        self.mode, self.flags = "disconnected", ()
        self.guard = guard_of(cfg, name=self.rt.name, log=self.log, count=self.rt.stats.count)
        self.estop = self.guard.estop  # latched: a restarted driver comes back stopped
        self.halted = True  # the watchdog's stop was sent (nothing commanded yet)
        self.stop_now = threading.Event()  # a stop to send at once
        self.resume = False
        self.errors_logged: set[str] = set()
        self.state_pub = self.rt.publisher(GENERIC_BASE, "pushBaseState")
        self.rt.subscribe(ESTOP_COMPONENT, EMERGENCY_STOP, "pushEmergencyStop", self._on_estop)
        self.stopping = threading.Event()
        self.thread = threading.Thread(target=self._run, name="serial base", daemon=True)
        self.thread.start()

    def stop(self) -> None:
        """Stop the base (zero speeds, several times), close the port."""
        with self.mutex:
            self.shaper.halt()
        self.stop_now.set()
        self.stopping.set()
        self.thread.join(3.0)

    def compute(self) -> None:
        """Publish the base state."""
        self.state_pub.put(self.getBaseState())

    def update_gauges(self) -> None:
        """The base's mode as a gauge (1 when driveable)."""
        self.rt.stats.gauge("base/driveable", float(self.mode in ("safe", "full", "running")))
        self.guard.update_gauges(self.rt.stats.gauge)

    # ------------------------------------------------------------------ the serial thread
    def _run(self) -> None:
        """The serial thread, which owns the port: it opens ``Device`` (a path or any pyserial URL), sends
        the protocol's start bytes, then every 1/CommandHz s sends the wheel speeds of the shaped command
        (the shared ``CommandShaper``: limits with clamping counted, acceleration/deceleration ramp) and
        reads the base's reports into the wheel odometry. A lost port is reopened with back-off (RetryMinMs
        doubling to RetryMaxMs), after a last zero command; garbage and bad checksums are skipped, counted
        and logged, never a crash."""
        import serial  # pyserial, the serial extra (main checked it is there)

        wait = self.cfg["RetryMinMs"] / 1000
        while not self.stopping.is_set():
            try:
                port = serial.serial_for_url(self.cfg["Device"], baudrate=self.cfg["Baudrate"], timeout=0,
                                             write_timeout=0.5)
            except (serial.SerialException, OSError, ValueError) as exc:
                self._once("open", f"cannot open {self.cfg['Device']}: {exc}; retrying")
                self.rt.stats.count("serial/open_failed")
                self.stopping.wait(wait)
                wait = min(wait * 2, self.cfg["RetryMaxMs"] / 1000)
                continue
            self.errors_logged.discard("open")
            self.log.info("%s open (%s protocol)", self.cfg["Device"], self.cfg["Protocol"])
            wait = self.cfg["RetryMinMs"] / 1000
            try:
                self._session(port)
            except (serial.SerialException, OSError) as exc:
                self.log.warning("serial line failed: %s; the base is told to stop, reopening", exc)
                self.rt.stats.count("serial/lost")
            finally:
                try:
                    port.write(self.protocol.drive(0, 0))  # a last stop, if the line still carries it
                except (serial.SerialException, OSError):
                    pass
                port.close()
                with self.mutex:
                    self.shaper.halt()
                    self.mode = "disconnected"
                    self.wheels.restart()

    def _session(self, port: serial.SerialBase) -> None:
        import serial

        port.write(self.protocol.start())
        period = 1.0 / self.cfg["CommandHz"]
        next_at = time.monotonic()
        last_report = time.monotonic()
        while not self.stopping.is_set():
            data = port.read(4096)
            now = time.monotonic()
            if data and self._feed(data, now):
                last_report = now
            if now - last_report > REPORT_TIMEOUT_S:
                raise serial.SerialException(f"no report from the base for {REPORT_TIMEOUT_S:.1f} s")
            if self.stop_now.is_set() or now >= next_at:
                port.write(self._command(now, period))
                next_at = now + period
            if self.resume:
                self.resume = False
                port.write(self.protocol.resume_safe())
            self.stopping.wait(0.005)
        for _ in range(3):
            port.write(self.protocol.drive(0, 0))
            time.sleep(0.02)

    def _command(self, now: float, period: float) -> bytes:
        with self.mutex:
            stop = self.stop_now.is_set()
            self.stop_now.clear()
            if self.estop or (self.shaper.expired(now) and not self.halted) or stop:
                if not self.halted and not self.estop and not stop:
                    self.rt.stats.count("watchdog/stops")
                    self.log.info("watchdog: no setSpeedBase for %d ms: stopped", self.cfg["WatchdogMs"])
                self.shaper.halt()
                self.halted = True
                return self.protocol.drive(0, 0)
            self.shaper.step(period, now_s=now)
            adv, rot = self.shaper.adv, self.shaper.rot
        left, right = wheel_speeds(adv, rot, axle_length=self.mech.axle_length)
        return self.protocol.drive(left, right)

    def _feed(self, data: bytes, now: float) -> int:
        """Parse what arrived into the odometry and the base's status; how many reports it held."""
        before = (self.protocol.errors.skipped_bytes, self.protocol.errors.bad_checksum, self.protocol.errors.malformed)
        readings = self.protocol.feed(data)
        after = (self.protocol.errors.skipped_bytes, self.protocol.errors.bad_checksum, self.protocol.errors.malformed)
        for name, a, b in zip(("skipped_bytes", "bad_checksum", "malformed"), before, after, strict=True):
            if b > a:
                self.rt.stats.count(f"serial/{name}", b - a)
                self._once(name, f"serial: {b - a} {name.replace('_', ' ')} (resynchronised)")
        with self.mutex:
            for r in readings:
                self.odometer.pose = self.wheels.update(self.odometer.pose, r.left, r.right, now_s=now)
                if r.mode != self.mode:
                    self.log.warning("base mode: %s -> %s%s", self.mode, r.mode,
                                     " (drive commands are ignored until resumeSafe)" if r.mode == "passive" else "")
                self.mode, self.flags = r.mode, r.flags
        return len(readings)

    def _once(self, kind: str, text: str) -> None:
        if kind not in self.errors_logged:
            self.errors_logged.add(kind)
            self.log.warning(text)

    def _on_estop(self, msg: m.TEmergencyStop, _arrival: Arrival) -> None:
        self.setEmergencyStop(msg)

    # ------------------------------------------------------------------ DifferentialRobot
    def getBaseState(self) -> m.TBaseState:
        """Wheel odometry, measured speeds, the base's mode and flags."""
        with self.mutex:
            x, z, a = self.odometer.pose
            cx, cz, ca = self.odometer.corrected
            w = self.wheels
            moving = abs(w.left_speed) > STOPPED_MM_S or abs(w.right_speed) > STOPPED_MM_S
            flags = list(self.flags) + (["emergency-stop"] if self.estop else [])
        return m.TBaseState(header=m.THeader(stampNs=self.rt.clock.now_ns(), nodeId=self.cfg["RobotID"]), x=x, z=z,
                            alpha=a, correctedX=cx, correctedZ=cz, correctedAlpha=ca, advVx=0.0, advVz=w.adv,
                            rotV=w.rot, isMoving=moving, mode=self.mode, flags=flags)

    def getBasePose(self) -> m.TBasePose:
        """The odometry pose."""
        x, z, a = self.odometer.pose
        return m.TBasePose(x=x, z=z, alpha=a)

    def setSpeedBase(self, request: m.TSpeedBase) -> None:
        """Command speeds (mm/s, rad/s clockwise), clamped (counted) and ramped; feeds the watchdog. Refused
        while the emergency stop is engaged, and from a commander other than the one holding the base
        (components/lib/base_guard.py)."""
        with self.mutex:
            self.guard.admit(current_caller(), now_s=time.monotonic())
            kept = self.shaper.command(float(request.adv), float(request.rot), now_s=time.monotonic())
            self.halted = False
        if kept != (request.adv, request.rot):
            self.rt.stats.count("base/clamped")

    def stopBase(self) -> None:
        """Stop at once (a zero-speed command, no ramp); from a commander not holding the base: ignored."""
        with self.mutex:
            if not self.guard.stop_from(current_caller(), now_s=time.monotonic()):
                return
            self.shaper.halt()
        self.stop_now.set()

    def resetOdometer(self) -> None:
        """The odometry reads zero."""
        with self.mutex:
            self.odometer.reset()

    def setOdometer(self, request: m.TBaseState) -> None:
        """The odometry reads the given x, z, alpha."""
        with self.mutex:
            self.odometer.set(request.x, request.z, request.alpha)

    def setOdometerPose(self, request: m.TBasePose) -> None:
        """The odometry reads the given pose."""
        with self.mutex:
            self.odometer.set(request.x, request.z, request.alpha)

    def correctOdometer(self, request: m.TBasePose) -> None:
        """An external correction (reported in the corrected* fields)."""
        with self.mutex:
            self.odometer.correct(request.x, request.z, request.alpha)

    # ------------------------------------------------------------------ EmergencyStop
    def setEmergencyStop(self, request: m.TEmergencyStop) -> None:
        """Engage (latched on disk: stopped at once, commands refused, still engaged after a restart) or
        release (nothing resumes: the base waits for a fresh command)."""
        with self.mutex:
            self.guard.set_estop(bool(request.engaged), reason=request.reason, caller=current_caller())
            self.estop = self.guard.estop
            if self.estop:
                self.shaper.halt()
        if self.estop:
            self.stop_now.set()

    def resumeSafe(self) -> None:
        """Put a base that fell to a passive state back under control (Create 2: Safe)."""
        self.resume = True


WORKER = DifferentialRobotSerial


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point (exit 2 with one line when the serial extra is missing)."""
    require_or_exit("differentialrobot-serial")
    return run_component(DifferentialRobotSerial, argv)


if __name__ == "__main__":
    sys.exit(main())
