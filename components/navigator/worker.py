"""navigator: R-ORM or VFH* driving a DifferentialRobot by a Laser scan, as RoboComp's TrajectoryRobot2D.

A thin shell over the pure cores (``core.py``: targets, the safety rule, the ramps; ``rorm.py``,
``vfhstar.py``: the algorithms): every Period ms the newest scan and the base's odometry in,
``setSpeedBase`` and ``NavigationControl/pushNavState`` out. Its interfaces and keys: README.md.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Sequence

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.robot import BusRobot
from rclaser.components.runtime import Config, Param, Worker, run_component
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import NAVIGATION_CONTROL, TRAJECTORY_ROBOT_2D, Interface

from . import planner
from .algorithms import REGISTRY, algorithm_params
from .core import EXECUTING, Navigator, NavParams, NavRecord
from .monitor import MonitorParams
from .moving import YieldParams
from .planner import PlanParams
from .recovery import RecoveryParams

PARAMS = (
    Param("LaserProxy", "proxy", "laserrgbd", "the Laser component whose scan stream it follows"),
    Param("DifferentialRobotProxy", "proxy", "simulator", "the base it drives (and whose odometry it reads)"),
    Param("Algorithm", "str", "rorm", "the navigation core", choices=tuple(REGISTRY)),
    Param("InnerModelPath", "path", "", "the robot's InnerModel: its body (collide planes under RobotID) is the "
          "footprint, its cameras' blind sectors are where the robot turns to look (empty: Footprint* keys, no look)"),
    Param("RobotID", "str", "", "the differentialrobot node of the InnerModel (default: the first one)"),
    Param("FootprintWidth", "float", 500.0, "robot footprint across (X), mm, without an InnerModel", min=1),
    Param("FootprintDepth", "float", 500.0, "robot footprint along (Z), mm, without an InnerModel", min=1),
    Param("FootprintRadius", "float", 0.0, "a round robot's radius, mm (0: the width x depth rectangle), without "
          "an InnerModel", min=0),
    Param("SafetyDistance", "float", 100.0, "never stop closer than this to anything not known free, mm", min=0,
          max=2000),
    Param("MaxAdvance", "float", 500.0, "advance speed limit, mm/s", min=1, editable=True),
    Param("MaxRotation", "float", 0.8, "rotation speed limit, rad/s", min=0.01, editable=True),
    Param("MaxAcceleration", "float", 500.0, "it never speeds up faster, mm/s^2", min=1),
    Param("MaxDeceleration", "float", 700.0, "its braking ramp and, with BaseDeceleration, the safety rule's "
          "deceleration, mm/s^2", min=1),
    Param("MaxRotAcceleration", "float", 2.0, "rotation acceleration limit, rad/s^2", min=0.01),
    Param("BaseDeceleration", "float", 800.0, "the base's own braking, mm/s^2 (the safety rule takes the weaker)",
          min=1),
    Param("GoalTolerance", "float", 300.0, "a target is reached within this distance of the robot's centre, mm "
          "(the paper's d_g)", min=1),
    Param("Timeout", "float", 120.0, "a target not reached within this fails, s (the paper's t_out; 0: never)",
          min=0),
    Param("MaxScanAge", "int", 500, "stop the base when the newest scan is older, ms", min=1),
    Param("TransportLatency", "int", 50, "bus latency the safety rule counts, ms", min=0),
    Param("CorrectedPose", "bool", True, "use the base's corrected pose (a localiser's correctOdometer), not the "
          "raw odometry"),
    Param("LocalMapProxy", "str", "", "the LocalMap whose pushLocalMap the safety rule reads (default: LaserProxy; "
          "'none': the scan's beams only)"),
    Param("MaxMapAge", "int", 1000, "a local map older than this is not read (the scan's beams are), ms", min=1),
    Param("UnknownSpace", "str", "blocked", "blocked: never drive or turn into unknown space (needs a layout without "
          "blind sectors); free: unknown space beyond the body counts as free, as the paper's navigator and nav2's "
          "track_unknown_space: false (obstacles still count; the risk: navigator README)",
          choices=("blocked", "free")),
    Param("YieldHorizon", "int", 2000, "yielding: movers' and the robot's paths are predicted this far ahead, ms "
          "(0: no yielding)", min=0, max=10000),
    Param("YieldStop", "int", 1000, "yielding: a predicted conflict sooner than this stops the robot (later ones "
          "slow it), ms", min=0),
    Param("YieldPass", "float", 150.0, "yielding: the least gap kept from a mover's edge, mm", min=0),
    Param("MonitorStop", "float", 60.0, "collision monitor: a current hit within this of the footprint, on the "
          "side it moves to, stops it, mm (at most SafetyDistance; 0: off)", min=0),
    Param("MonitorSlow", "float", 300.0, "collision monitor: a current hit within this ahead caps the advance at "
          "MonitorSlowSpeed, mm (0: off)", min=0),
    Param("MonitorSlowSpeed", "float", 150.0, "collision monitor: the advance allowed in the slow zone, mm/s",
          min=0),
    Param("PlanLookahead", "float", 1200.0, "the algorithm steers to the point this far along the cheapest path over "
          "the local map to the target, mm (0: to the target itself, purely reactive)", min=0),
    Param("PlanEvery", "int", 500, "the path over the local map is replanned this often, ms", min=100),
    Param("UnknownRange", "float", 800.0, "the algorithms steer away from unknown beams as from an obstacle this "
          "far, mm (the safety rule never lets the robot into unknown space)", min=0),
    Param("MapSlack", "float", 60.0, "R-ORM and VFH*: kept beyond SafetyDistance in passages, mm: the local map's "
          "cells lie up to a cell nearer than the beams' hits (its LocalMapResolution plus a little)", min=0),
    Param("Patience", "int", 4000, "no progress for this long with a target: look (turn a blind sector into view), "
          "else arc out, else back up, else BLOCKED, ms (0: off)", min=0),
    Param("BackUpDistance", "float", 300.0, "recovery: back up at most this far over known-free space, mm (0: "
          "never)", min=0, max=2000),
    Param("BackUpSpeed", "float", 120.0, "recovery: backing-up speed, mm/s", min=10, max=500),
    Param("BackUps", "int", 3, "recovery: at most this many back-ups (and as many arcs out) per target", min=0),
    Param("ArcOutDistance", "float", 300.0, "recovery: where no turn in place is allowed, a slow forward arc towards "
          "the goal's side at most this far, mm (0: never)", min=0, max=2000),
    Param("ArcOutRotation", "float", 0.4, "recovery: the arc out's rotation, rad/s (at 120 mm/s: a 300 mm radius)",
          min=0.05, max=2),
)

PARAMS = (*PARAMS, *algorithm_params())


#: the reasons that are a manoeuvre of their own, logged when they start and end
MANOEUVRES = {"looking": "looking", "arcing-out": "arcing out", "backing-up": "backing up",
              "yield-to-moving": "yielding"}


def behaviour(record: NavRecord) -> str:
    """What the navigator is doing, in one word, for the log: its state (IDLE, EXECUTING, BLOCKED, REACHED, FAILED,
    STOPPED), or the manoeuvre it is in (``MANOEUVRES``), or "waiting" for a scan or odometry."""
    if record.reason in ("no-scan", "no-odometry", "bad-scan") and record.state == EXECUTING:
        return "waiting"
    if record.state == EXECUTING and record.reason in MANOEUVRES:
        return MANOEUVRES[record.reason]
    return str(record.state)


def footprint_of(cfg: Config) -> Footprint:
    """The .conf's footprint."""
    return Footprint(width=cfg["FootprintWidth"], depth=cfg["FootprintDepth"], radius=cfg["FootprintRadius"])


def navigator_of(cfg: Config) -> Navigator:
    """The core a .conf describes (its algorithm with its parameters, the limits)."""
    algorithm = REGISTRY[cfg["Algorithm"]].build(cfg)
    footprint, blind = body_of(cfg)
    return Navigator(algorithm, NavParams(
        footprint=footprint, safety_distance=cfg["SafetyDistance"], max_adv=cfg["MaxAdvance"],
        max_rot=cfg["MaxRotation"], acceleration=cfg["MaxAcceleration"], deceleration=cfg["MaxDeceleration"],
        rot_acceleration=cfg["MaxRotAcceleration"], base_deceleration=cfg["BaseDeceleration"],
        goal_tolerance=cfg["GoalTolerance"], timeout_s=cfg["Timeout"], period_s=max(cfg["Period"], 1) / 1000,
        transport_s=cfg["TransportLatency"] / 1000, use_map=local_map_of(cfg) != "",
        unknown_free=cfg["UnknownSpace"] == "free", yield_to_moving=cfg["YieldHorizon"] > 0,
        yield_params=YieldParams(horizon_s=cfg["YieldHorizon"] / 1000, stop_s=cfg["YieldStop"] / 1000,
                                 pass_mm=cfg["YieldPass"]),
        monitor_params=MonitorParams(stop_mm=cfg["MonitorStop"], slow_mm=cfg["MonitorSlow"],
                                     slow_adv=cfg["MonitorSlowSpeed"]),
        recovery=RecoveryParams(patience_s=cfg["Patience"] / 1000, backup_mm=cfg["BackUpDistance"],
                                backup_speed=cfg["BackUpSpeed"], backups=cfg["BackUps"], blind=blind,
                                arc_mm=cfg["ArcOutDistance"], arc_rot=cfg["ArcOutRotation"]),
        planner=PlanParams(half_width=footprint.half_width, sweep_radius=footprint.sweep_radius,
                           safety_mm=cfg["SafetyDistance"],
                           lookahead=cfg["PlanLookahead"], every_s=cfg["PlanEvery"] / 1000)
        if cfg["PlanLookahead"] > 0 and local_map_of(cfg) else None))


def body_of(cfg: Config) -> tuple[Footprint, tuple[tuple[float, float], ...]]:
    """The footprint (the InnerModel's body, the one description every component reads; else the Footprint* keys)
    and the cameras' blind sectors (rad, base frame; none without an InnerModel), by the coverage model
    (``lib/coverage.py``)."""
    if not cfg["InnerModelPath"]:
        return footprint_of(cfg), ()
    from innermodel import InnerModelError
    from rclaser.components.lib.coverage import camera_views, coverage
    from rclaser.components.lib.robot_body import robot_body
    from rclaser.components.lib.world.conf import robot_of

    im, robot_id = robot_of(cfg)
    try:
        body = robot_body(im, robot_id)
    except InnerModelError as exc:
        raise cfg.error("InnerModelPath", str(exc)) from None
    views = camera_views(im, robot_id)
    sectors = coverage(views, body, azimuth_step_deg=2.0, range_step=50.0).blind_sectors if views else []
    return body.footprint, tuple((math.radians(a), math.radians(b)) for a, b in sectors)


def local_map_of(cfg: Config) -> str:
    """The component whose local map the navigator reads ("" for none)."""
    name = cfg["LocalMapProxy"] or cfg["LaserProxy"]
    return "" if name == "none" else name


class TrajectoryServant:
    """RoboComp's TrajectoryRobot2D over the navigator core."""

    def __init__(self, worker: NavigatorWorker) -> None:
        self.w = worker

    def _target(self, target: m.TargetPose, *, keep_state: bool) -> m.TFloatResult:
        w = self.w
        heading = float(target.ry) if target.doRotation else None
        w.nav.go(float(target.x), float(target.z), now_s=w.robot.now_s(), heading=heading, keep_state=keep_state)
        w.log.info("target (%.0f, %.0f)%s", target.x, target.z,
                   f", heading {heading:.2f} rad" if heading is not None else "")
        state = w.robot.state()
        dist = -1.0 if state is None else math.hypot(target.x - state.pose[0], target.z - state.pose[1])
        return m.TFloatResult(value=dist)

    def go(self, request: m.TargetPose) -> m.TFloatResult:
        """Navigate to the target (x, z mm, odometry frame; ry rad with doRotation); the distance to it,
        mm (-1: no odometry yet)."""
        return self._target(request, keep_state=False)

    def changeTarget(self, request: m.TargetPose) -> m.TFloatResult:
        """Replace the target; while executing, the algorithm keeps its memory (sub-goal, hysteresis)."""
        return self._target(request, keep_state=self.w.nav.state == EXECUTING)

    def goReferenced(self, request: m.TGoReferenced) -> m.TFloatResult:
        """Not done by a reactive navigator."""
        raise NotImplementedError("goReferenced is not supported: placing a point of the robot other than its centre "
                                  "needs a planned final pose; use go() with the target of the robot's centre")

    def goBackwards(self, request: m.TargetPose) -> m.TFloatResult:
        """Not done: the navigator reverses only to recover (a bounded back-up over known-free space)."""
        raise NotImplementedError("goBackwards is not supported: the navigator drives forwards to its targets and "
                                  "backs up only to recover, a bounded distance over space its local map knows "
                                  "free (BackUpDistance); use go()")

    def mapBasedTarget(self, request: m.NavigationParameterMap) -> None:
        """Not done: no global map (only the robot's local one)."""
        raise NotImplementedError("mapBasedTarget is not supported: the navigator has no global map (it plans only "
                                  "over the robot's local map); send the target's coordinates with go()")

    def getState(self) -> m.NavState:
        """The robot's pose, the commanded speeds, distance to the target, times, state."""
        return self.w.nav_state()

    def stop(self) -> None:
        """Abandon the target; the base is stopped at the next cycle."""
        self.w.nav.abandon()
        self.w.log.info("stopped by request")


class ControlServant:
    """This project's NavigationControl."""

    def __init__(self, worker: NavigatorWorker) -> None:
        self.w = worker

    def setMaxSpeed(self, request: m.TMaxSpeed) -> None:
        """Speed limits from now on (mm/s, rad/s; 0: the .conf's; never above the .conf's)."""
        self.w.nav.set_max_speed(float(request.adv), float(request.rot))


class NavigatorWorker(Worker):
    """R-ORM / VFH* local navigation on a Laser scan, driving a DifferentialRobot."""

    NAME = "navigator"
    HELP = "Local navigation (R-ORM or VFH*) by a Laser scan, driving a DifferentialRobot: RoboComp TrajectoryRobot2D."
    DEFAULT_PERIOD_MS = 100
    IMPLEMENTS = ((TRAJECTORY_ROBOT_2D, "TrajectoryRobot2D"), (NAVIGATION_CONTROL, "NavigationControl"))
    PARAMS = PARAMS

    @classmethod
    def check(cls, cfg: Config) -> None:
        """The hysteresis thresholds are ordered; the monitor's stop zone is within the safety distance."""
        if cfg["VfhLow"] > cfg["VfhHigh"]:
            raise cfg.error("VfhLow", f"{cfg['VfhLow']} is above VfhHigh = {cfg['VfhHigh']}")
        if cfg["MonitorStop"] > cfg["SafetyDistance"]:
            raise cfg.error("MonitorStop", f"{cfg['MonitorStop']} mm is beyond SafetyDistance = "
                                           f"{cfg['SafetyDistance']} mm: the stop zone is at most the rule's margin")

    def start(self) -> None:
        """The robot on the bus, the core, the servants and the stream."""
        cfg = self.cfg
        self.robot = BusRobot(self.rt, laser=cfg["LaserProxy"], base=cfg["DifferentialRobotProxy"],
                              max_scan_age_s=cfg["MaxScanAge"] / 1000, corrected=cfg["CorrectedPose"],
                              local_map=local_map_of(cfg), max_map_age_s=cfg["MaxMapAge"] / 1000)
        self.nav = navigator_of(cfg)
        planner.warm_up()
        self.trajectory, self.control = TrajectoryServant(self), ControlServant(self)
        self.pub = self.rt.publisher(NAVIGATION_CONTROL, "pushNavState")
        self.planning_ms = 0.0
        self.said = ""
        self.doing, self.doing_target = "IDLE", None  # what the navigator does (``behaviour``), for which target
        self.log.info("%s on %s's scan, driving %s", cfg["Algorithm"], cfg["LaserProxy"], cfg["DifferentialRobotProxy"])

    def servant(self, interface: Interface) -> object:
        """The TrajectoryRobot2D and NavigationControl servants."""
        return self.trajectory if interface is TRAJECTORY_ROBOT_2D else self.control

    def on_parameters(self, changed: dict) -> None:
        """MaxAdvance / MaxRotation edited: the new limits (a setMaxSpeed in force is dropped)."""
        if {"MaxAdvance", "MaxRotation"} & set(changed):
            self.nav.p = dataclasses.replace(self.nav.p, max_adv=self.cfg["MaxAdvance"],
                                             max_rot=self.cfg["MaxRotation"])
            self.nav.set_max_speed(0.0, 0.0)

    def compute(self) -> None:
        """One cycle: decide, command, publish."""
        t0 = time.perf_counter()
        before = dict(self.nav.counts)
        status = self.nav.step(self.robot)
        self.planning_ms = (time.perf_counter() - t0) * 1000
        for k, v in self.nav.counts.items():
            for _ in range(v - before.get(k, 0)):
                self.rt.stats.count(f"nav/{k}")
        if status.reason in ("no-scan", "no-odometry", "bad-scan") and self.said != status.reason:
            self.log.warning("%s: the base is stopped", {"no-scan": f"no scan from {self.cfg['LaserProxy']} newer "
                                                          f"than {self.cfg['MaxScanAge']} ms",
                                                          "no-odometry": "no odometry yet",
                                                          "bad-scan": "a malformed scan"}[status.reason])
        if status.reason in ("reached", "timeout") and self.said != status.reason:
            self.log.info("target %s after %.1f s", "reached" if status.reason == "reached" else "FAILED (timeout)",
                          status.elapsed_s)
        self.said = status.reason
        self._log_change(status)
        self.pub.put(self.nav_status())

    def _log_change(self, status: NavRecord) -> None:
        """Log every change of what the navigator does (``behaviour``) once, with its reason: BLOCKED by what and
        where, a recovery's manoeuvre, yielding, waiting for data, and what ended each."""
        now, target = behaviour(status), self.nav.target
        before, new_target = self.doing, target != self.doing_target
        self.doing, self.doing_target = now, target
        if now == before:
            if now == "BLOCKED" and new_target and target is not None:
                self.log.warning("state BLOCKED, for the new target (%.0f, %.0f) too: %s", *target, status.detail)
            return
        if now in ("REACHED", "FAILED"):  # logged as "target reached / FAILED after ..."
            return
        st = self.robot.state()
        where = f" at ({st.pose[0]:.0f}, {st.pose[1]:.0f}, {st.pose[2]:.2f} rad)" if st is not None else ""
        if now == "BLOCKED":
            why = status.detail
        elif new_target and target is not None:
            why = f"a new target ({target[0]:.0f}, {target[1]:.0f})"
        elif now in MANOEUVRES.values() or now == "waiting":
            why = status.reason
        elif before == "BLOCKED":
            why = "the way cleared"
        elif before == "yielding":
            why = "no mover predicted across its way"
        elif before in MANOEUVRES.values():
            why = f"{before} done"
        else:
            why = status.reason
        (self.log.warning if now == "BLOCKED" else self.log.info)("state %s -> %s%s: %s", before, now, where, why)

    def nav_state(self) -> m.NavState:
        """RoboComp's NavState now."""
        nav, st = self.nav, self.robot.state()
        s = nav.last
        x, z, a = st.pose if st is not None else (0.0, 0.0, 0.0)
        dist = s.distance if math.isfinite(s.distance) else 0.0
        return m.NavState(x=x, z=z, ang=a, advV=s.adv, rotV=s.rot, distanceToTarget=dist,
                          elapsedTime=int(s.elapsed_s * 1000), planningTime=int(round(self.planning_ms)),
                          estimatedTime=int(dist / max(nav.max_adv, 1.0) * 1000) if nav.target else 0,
                          state=nav.state)

    def nav_status(self) -> m.TNavStatus:
        """The pushNavState message of the last cycle."""
        nav, s = self.nav, self.nav.last
        d = s.decision
        target, sub = nav.target, d.subgoal if d is not None and d.subgoal is not None else s.carrot
        return m.TNavStatus(nav=self.nav_state(), algorithm=self.cfg["Algorithm"], hasTarget=target is not None,
                            targetX=target[0] if target else 0.0, targetZ=target[1] if target else 0.0,
                            hasSubgoal=sub is not None, subgoalX=sub[0] if sub else 0.0,
                            subgoalZ=sub[1] if sub else 0.0,
                            direction=d.direction if d is not None and d.direction is not None else math.nan,
                            wantedAdv=d.adv if d is not None else 0.0, wantedRot=d.rot if d is not None else 0.0,
                            allowedAdv=s.allowed_adv, reason=s.reason)

    def update_gauges(self) -> None:
        """State, speeds, planning time."""
        g = self.rt.stats.gauge
        s = self.nav.last
        g("nav/adv", s.adv)
        g("nav/rot", s.rot)
        g("nav/planning_ms", self.planning_ms)
        g("nav/distance_mm", s.distance if math.isfinite(s.distance) else -1.0)
        g("nav/executing", float(self.nav.state == EXECUTING))

    def stop(self) -> None:
        """Leave the base stopped (best effort: the base's watchdog stops it anyway)."""
        if not self.robot.stop():
            self.log.info("could not stop the base on exit (%s did not answer)", self.cfg["DifferentialRobotProxy"])


WORKER = NavigatorWorker


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(NavigatorWorker, argv)


if __name__ == "__main__":
    sys.exit(main())
