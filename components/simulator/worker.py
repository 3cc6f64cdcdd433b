"""simulator: the simulated world and differential base as a RoboComp component.

Serves DifferentialRobot exactly as a real base driver (setSpeedBase, stopBase,
getBaseState, the odometry stream on GenericBase/pushBaseState), stopping when no command
arrives within WatchdogMs, and Simulator (ground truth: the robot's true pose, the people,
collisions, goals). compute() is one physics step every Period ms of the clock it is given:
real time live, the simulated clock in lockstep. The cameras are separate components
(``camerargbd-sim``) that render from the ground truth stream.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rclaser.components.lib.base_guard import GUARD_PARAMS, guard_of
from rclaser.components.lib.world import DEFAULT_FOOTPRINT, WorldError, check_world, load_world
from rclaser.components.lib.world.conf import WORLD_PARAMS, footprint_of, robot_of, world_of
from rclaser.components.lib.world.picture import top_down_png
from rclaser.components.runtime import Config, Param, Worker, current_caller, run_component
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import DIFFERENTIAL_ROBOT, EMERGENCY_STOP, ESTOP_COMPONENT, GENERIC_BASE, SIMULATOR

from .base import BaseLimits
from .sim import Simulation

#: A real-time step longer than this (a stalled process) is cut to it, and counted.
MAX_STEP_S = 0.1

class SimulatorWorker(Worker):
    """The simulated world, people and differential base (DifferentialRobot + Simulator)."""

    NAME = "simulator"
    HELP = ("Simulate a world with moving people and a differential robot (DifferentialRobot, ground truth). "
            "`simulator --check WORLD` validates a world file, shipped name or barn:N and exits 0 or 2.")
    DEFAULT_PERIOD_MS = 20
    IMPLEMENTS = ((DIFFERENTIAL_ROBOT, "DifferentialRobot"), (SIMULATOR, "Simulator"),
                  (EMERGENCY_STOP, "EmergencyStop"))
    PARAMS = (
        *WORLD_PARAMS,
        Param("Seed", "int", 0, "random seed (people, odometry noise); a lockstep run depends only on it"),
        Param("MaxAdvance", "float", 600.0, "max advance speed, mm/s", min=1),
        Param("MaxRotation", "float", 1.2, "max rotation speed, rad/s", min=0.01),
        Param("MaxAcceleration", "float", 800.0, "max advance acceleration, mm/s^2", min=1),
        Param("MaxRotAcceleration", "float", 3.0, "max rotation acceleration, rad/s^2", min=0.01),
        Param("WatchdogMs", "int", 500, "the base stops when no command came for this long, ms", min=1),
        Param("OdometryNoise", "float", 0.0, "std of the odometry's relative error per step (distance)", min=0),
        Param("OdometryRotNoise", "float", 0.0, "std of the odometry's relative error per step (rotation)", min=0),
        Param("GoalTolerance", "float", 300.0, "a goal is reached within this distance, mm", min=1),
        Param("GoalTimeout", "float", 120.0, "a goal not reached within this time failed, s", min=1),
        Param("PicturePath", "path", "", "write a top-down PNG of the world, path and goals here at exit"),
        *GUARD_PARAMS,
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """The world loads and is valid for this footprint; the InnerModel has the robot."""
        world = world_of(cfg)
        robot_of(cfg)
        problems = check_world(world, footprint=footprint_of(cfg))
        if problems:
            raise cfg.error("World", "; ".join(problems))

    def node_id(self) -> str:
        """The robot's node."""
        return self.robot_id

    def __init__(self, rt: object) -> None:
        super().__init__(rt)
        self.im, self.robot_id = robot_of(self.cfg)

    def start(self) -> None:
        """Build the simulation; declare the streams."""
        cfg = self.cfg
        self.world = world_of(cfg)
        limits = BaseLimits(max_adv=cfg["MaxAdvance"], max_rot=cfg["MaxRotation"], max_acc=cfg["MaxAcceleration"],
                            max_rot_acc=cfg["MaxRotAcceleration"], watchdog_s=cfg["WatchdogMs"] / 1000,
                            odom_dist_noise=cfg["OdometryNoise"], odom_rot_noise=cfg["OdometryRotNoise"])
        self.sim = Simulation(self.world, limits=limits, seed=cfg["Seed"],
                              footprint=footprint_of(cfg),
                              goal_tolerance=cfg["GoalTolerance"], goal_timeout_s=cfg["GoalTimeout"])
        self.base_pub = self.rt.publisher(GENERIC_BASE, "pushBaseState")
        self.truth_pub = self.rt.publisher(SIMULATOR, "pushGroundTruth")
        self.collision_pub = self.rt.publisher(SIMULATOR, "pushCollision")
        self.guard = guard_of(cfg, name=self.rt.name, log=self.log, count=self.rt.stats.count)
        self.rt.subscribe(ESTOP_COMPONENT, EMERGENCY_STOP, "pushEmergencyStop",
                          lambda msg, _arrival: self.setEmergencyStop(msg))
        self.last_s: float | None = None
        self.log.info("world %s: %d shapes, %d people, %d goals; robot %s at (%.0f, %.0f, %.2f)", self.world.name,
                      len(self.world.shapes), len(self.sim.people), len(self.sim.goals), self.robot_id,
                      *self.sim.base.pose)

    def compute(self) -> None:
        """One physics step (the time since the last one), then base state, ground truth, contacts."""
        now = self.rt.clock.monotonic()
        if self.last_s is None:
            self.last_s = now
            dt = 0.0
        else:
            dt, self.last_s = now - self.last_s, now
        if dt > MAX_STEP_S:
            self.rt.stats.count("lag/steps-cut")
            dt = MAX_STEP_S
        stamp = self.rt.clock.now_ns()
        events = self.sim.step(dt) if dt > 0 else []
        self.base_pub.put(self.getBaseState(stamp))
        self.truth_pub.put(self.getGroundTruth(stamp))
        for ev in events:
            x, z, a = ev.pose
            self.log.info("contact at %.1f s: %s (%s) at (%.0f, %.0f)", ev.time_s, ev.kind, ev.what, x, z)
            self.collision_pub.put(m.TCollision(header=m.THeader(stampNs=stamp, nodeId=self.robot_id), kind=ev.kind,
                                                what=ev.what, x=x, z=z, alpha=a, moving=ev.moving))

    def update_gauges(self) -> None:
        """Simulated time, collisions, goals."""
        c = self.sim.counters
        g = self.rt.stats.gauge
        g("sim/time_s", self.sim.time_s)
        g("sim/collisions", c.collisions)
        g("sim/person_contacts", c.person_contacts)
        g("sim/goals_reached", sum(r.reached for r in c.goals))
        g("sim/goals_failed", sum(not r.reached for r in c.goals))
        g("base/clamped_commands", self.sim.base.clamped)
        self.guard.update_gauges(g)

    def stop(self) -> None:
        """Write the picture, if asked."""
        if self.cfg["PicturePath"]:
            path = Path(self.cfg["PicturePath"])
            self.write_picture(path)
            self.log.info("picture of the run: %s", path)

    def write_picture(self, path: Path) -> None:
        """Top-down PNG: the world, the path so far, the goals (reached green, failed red, pending rings)."""
        results = self.sim.counters.goals
        top_down_png(self.world, path, trajectory=np.array(self.sim.trajectory),
                     goals_reached=[(r.x, r.z) for r in results if r.reached],
                     goals_failed=[(r.x, r.z) for r in results if not r.reached],
                     final_pose=self.sim.base.pose, people_end=self.sim.people_xz(), footprint=self.sim.footprint)

    # ----------------------------------------------------------------- Simulator
    def getGroundTruth(self, stamp: int | None = None) -> m.TGroundTruth:
        """The true state now."""
        s, c = self.sim, self.sim.counters
        x, z, a = s.base.pose
        goal = s.goal
        ppl = s.people_xz().astype(np.float32)
        return m.TGroundTruth(
            header=m.THeader(stampNs=stamp or self.rt.clock.now_ns(), nodeId=self.robot_id), simTime=s.time_s,
            robotX=x, robotZ=z, robotAlpha=a, adv=s.base.adv, rot=s.base.rot,
            peopleX=np.ascontiguousarray(ppl[:, 0]), peopleZ=np.ascontiguousarray(ppl[:, 1]),
            peopleRadius=s.people.radius, peopleHeight=s.people.height,
            goalX=goal[0] if goal else 0.0, goalZ=goal[1] if goal else 0.0, goalIndex=s.goal_index,
            collisions=c.collisions, personContacts=c.person_contacts,
            goalsReached=sum(r.reached for r in c.goals), goalsFailed=sum(not r.reached for r in c.goals))

    # ----------------------------------------------------------------- DifferentialRobot
    def getBaseState(self, stamp: int | None = None) -> m.TBaseState:
        """The odometry (not the true pose); flag ``emergency-stop`` while it is engaged."""
        state = self.sim.base.base_state(stamp_ns=stamp or self.rt.clock.now_ns(), node_id=self.robot_id)
        state.mode = "estop" if self.guard.estop else "running"
        state.flags = ["emergency-stop"] if self.guard.estop else []
        return state

    def getBasePose(self) -> m.TBasePose:
        """The odometry pose."""
        x, z, a = self.sim.base.odometry
        return m.TBasePose(x=x, z=z, alpha=a)

    def setSpeedBase(self, request: m.TSpeedBase) -> None:
        """Command speeds (mm/s, rad/s); clamped to the limits; feeds the watchdog. Refused while the emergency
        stop is engaged and from a commander other than the one holding the base (lib/base_guard.py)."""
        self.guard.admit(current_caller(), now_s=self.sim.time_s)
        kept = self.sim.command(float(request.adv), float(request.rot))
        if kept != (request.adv, request.rot):
            self.rt.stats.count("base/clamped")

    def stopBase(self) -> None:
        """Stop (decelerating within the limits); from a commander not holding the base: ignored."""
        if self.guard.stop_from(current_caller(), now_s=self.sim.time_s):
            self.sim.base.stop(now_s=self.sim.time_s)

    def resetOdometer(self) -> None:
        """The odometry reads zero."""
        self.sim.base.reset_odometer()

    def setOdometer(self, request: m.TBaseState) -> None:
        """The odometry reads the given x, z, alpha."""
        self.sim.base.set_odometer(request.x, request.z, request.alpha)

    def setOdometerPose(self, request: m.TBasePose) -> None:
        """The odometry reads the given pose."""
        self.sim.base.set_odometer(request.x, request.z, request.alpha)

    def correctOdometer(self, request: m.TBasePose) -> None:
        """An external correction (reported in the corrected* fields)."""
        self.sim.base.correct_odometer(request.x, request.z, request.alpha)


    # ----------------------------------------------------------------- EmergencyStop
    def setEmergencyStop(self, request: m.TEmergencyStop) -> None:
        """Engage (the simulated base stops at once, commands refused; latched on disk, so a restarted
        simulator comes back engaged) or release (nothing resumes)."""
        if self.guard.set_estop(bool(request.engaged), reason=request.reason, caller=current_caller()) \
                and self.guard.estop:
            self.sim.base.shaper.halt()

    def resumeSafe(self) -> None:
        """Nothing to resume: a simulated base never falls passive."""


WORKER = SimulatorWorker


def check_main(spec: str, *, footprint: tuple[float, float] = DEFAULT_FOOTPRINT) -> int:
    """``simulator --check WORLD``: 0 if valid, 2 with the problems on stderr."""
    try:
        world = load_world(spec)
    except WorldError as exc:
        print(f"simulator: {exc}", file=sys.stderr)
        return 2
    problems = check_world(world, footprint=footprint)
    for p in problems:
        print(f"simulator: {spec}: {p}", file=sys.stderr)
    if not problems:
        print(f"{spec}: ok ({world.name}: {len(world.shapes)} shapes, "
              f"{_people(world.people.count if world.people else 0)})")
    return 2 if problems else 0


def _people(n: int) -> str:
    return "1 person" if n == 1 else f"{n} people"


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point: ``simulator CONF`` or ``simulator --check WORLD``."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "--check":
        parser = argparse.ArgumentParser(prog="simulator --check", description="validate a world and exit 0 or 2")
        parser.add_argument("world", help="a world file, a shipped name (arena5x5) or barn:N")
        ns = parser.parse_args(args[1:])
        return check_main(ns.world)
    return run_component(SimulatorWorker, args)


if __name__ == "__main__":
    sys.exit(main())
