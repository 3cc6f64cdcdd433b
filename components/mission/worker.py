"""mission: mission planner and localiser for the simulated robot -- random goals sent to a navigator.

Every LocaliseEvery ms it corrects the base's odometry from the simulator's ground truth, and it gives
the navigator (TrajectoryRobot2D ``go``) one goal after another (``lib/world/goals.py``), judging each
reached or failed by the ground truth. Each outcome is kept (``results``) for ``rc-experiment``. When a
goal is reached or fails, and the keys: README.md.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass

from rclaser.components.lib.world.conf import footprint_of, world_of
from rclaser.components.lib.world.goals import GoalSampler
from rclaser.components.runtime import (
    Arrival,
    Config,
    DifferentialRobotPrx,
    Param,
    ProxyUnavailable,
    RemoteError,
    TrajectoryRobot2DPrx,
    Worker,
    run_component,
)
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import NAVIGATION_CONTROL, SIMULATOR

from .judge import Verdict, judge


@dataclass
class GoalOutcome:
    """One goal: where (x, z mm, world frame), from where, the outcome, when (simulated s) and how far the
    robot went (path mm, along the ground truth)."""

    index: int
    x: float
    z: float
    start_x: float
    start_z: float
    started_s: float
    reached: bool = False
    reason: str = ""
    time_s: float = 0.0
    path_mm: float = 0.0

    @property
    def straight_mm(self) -> float:
        """Straight-line distance from the start to the goal, mm."""
        return math.hypot(self.x - self.start_x, self.z - self.start_z)


class Mission(Worker):
    """Random goals for a navigator, and the odometry corrected from the ground truth."""

    NAME = "mission"
    HELP = "Mission planner and localiser for the simulated robot: random reachable goals sent to a navigator."
    DEFAULT_PERIOD_MS = 100
    PARAMS = (
        Param("World", "str", required=True, help="the simulator's world (goals are drawn in it)"),
        Param("NavigatorProxy", "proxy", "navigator", "the TrajectoryRobot2D component the goals go to"),
        Param("SimulatorProxy", "proxy", "simulator", "ground truth and collisions"),
        Param("DifferentialRobotProxy", "proxy", "simulator", "the base whose odometry is corrected"),
        Param("Goals", "int", 0, "goals to give, then stop (0: forever)", min=0),
        Param("MinGoalDistance", "float", 1500.0, "a goal is at least this far from the robot, mm", min=0),
        Param("GoalTolerance", "float", 300.0, "reached within this distance of the robot's true centre, mm", min=1),
        Param("Timeout", "float", 60.0, "a goal not reached within this failed, s", min=1),
        Param("LocaliseEvery", "int", 1000, "correct the odometry from the ground truth this often, ms (0: never)",
              min=0),
        Param("InnerModelPath", "path", required=True, help="the robot's InnerModel: its body is the footprint goals "
              "are drawn for (the one description every component reads)"),
        Param("RobotID", "str", "", "the differentialrobot node of the InnerModel (default: the first one)"),
        Param("GoalClearance", "float", 100.0, "the navigator's SafetyDistance: goals only where the footprint "
              "grown by it on each side fits and can get to, mm", min=0),
        Param("WorldGoals", "bool", False, "give the world's own goals in order (BARN's single goal), then stop, "
              "instead of drawing random ones"),
        Param("Seed", "int", 0, "goal seed"),
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """The world and the robot's body load."""
        world_of(cfg)
        footprint_of(cfg)

    def start(self) -> None:
        """The goal sampler, the proxies, the streams."""
        cfg = self.cfg
        self.world = world_of(cfg)
        fp = footprint_of(cfg)
        self.sampler = GoalSampler(self.world, footprint=fp,
                                   seed=cfg["Seed"], clearance=cfg["GoalClearance"])
        self.fixed = list(self.world.goal_points(footprint=fp)) if cfg["WorldGoals"] else None
        if self.fixed is not None and not self.fixed:
            raise cfg.error("WorldGoals", f"the world {self.world.name} states no goals")
        self.nav = self.rt.proxy(TrajectoryRobot2DPrx, cfg["NavigatorProxy"])
        self.base = self.rt.proxy(DifferentialRobotPrx, cfg["DifferentialRobotProxy"])
        self.truth: m.TGroundTruth | None = None
        self.nav_state = ""
        self.results: list[GoalOutcome] = []
        self.current: GoalOutcome | None = None
        self.collisions_seen = 0
        self.localised_s = -math.inf
        self.last_xz: tuple[float, float] | None = None
        self.done = False
        self.rt.subscribe(cfg["SimulatorProxy"], SIMULATOR, "pushGroundTruth", self._on_truth)
        self.rt.subscribe(cfg["NavigatorProxy"], NAVIGATION_CONTROL, "pushNavState", self._on_nav)

    def _on_truth(self, msg: m.TGroundTruth, _arrival: Arrival) -> None:
        self.truth = msg
        xz = (float(msg.robotX), float(msg.robotZ))
        if self.current is not None and self.last_xz is not None:
            self.current.path_mm += math.hypot(xz[0] - self.last_xz[0], xz[1] - self.last_xz[1])
        self.last_xz = xz

    def _on_nav(self, msg: m.TNavStatus, _arrival: Arrival) -> None:
        self.nav_state = msg.nav.state

    def _call(self, what: str, fn, *args) -> bool:  # noqa: ANN001 - a proxy method
        try:
            fn(*args)
            return True
        except (ProxyUnavailable, RemoteError) as exc:
            self.rt.drop(f"{what}-unavailable", exc)
            return False

    def compute(self) -> None:
        """Localise, judge the current goal, give the next."""
        t = self.truth
        if t is None or self.done:
            return
        now = float(t.simTime)
        every = self.cfg["LocaliseEvery"] / 1000
        if every > 0 and now - self.localised_s >= every:
            if self._call("base", self.base.correctOdometer, float(t.robotX), float(t.robotZ), float(t.robotAlpha)):
                self.localised_s = now
        if self.localised_s == -math.inf and every > 0:
            return  # goals are in the world frame: not before the first correction
        at_fault = int(t.collisions) > self.collisions_seen
        self.collisions_seen = int(t.collisions)
        cur = self.current
        if cur is not None:
            verdict = judge(distance_mm=math.hypot(cur.x - t.robotX, cur.z - t.robotZ), elapsed_s=now - cur.started_s,
                            tolerance_mm=self.cfg["GoalTolerance"], timeout_s=self.cfg["Timeout"],
                            collided=at_fault, nav_state=self.nav_state)
            if verdict.finished:
                self._finish(cur, verdict is Verdict.REACHED, verdict.value, now)
            elif verdict is Verdict.RESEND:  # the odometry says so, the truth not yet: again
                self._go(cur)
            else:
                return
        if (self.cfg["Goals"] and len(self.results) >= self.cfg["Goals"]) or \
                (self.fixed is not None and len(self.results) >= len(self.fixed)):
            self.done = True
            self._call("navigator", self.nav.stop)
            self.log.info("mission done: %d of %d goals reached", sum(r.reached for r in self.results),
                          len(self.results))
            return
        goal = self.fixed[len(self.results)] if self.fixed is not None else \
            self.sampler.draw(float(t.robotX), float(t.robotZ), min_distance=self.cfg["MinGoalDistance"])
        if goal is None:
            self.rt.drop("no-goal", "no reachable goal far enough from the robot")
            return
        self.current = GoalOutcome(index=len(self.results), x=goal[0], z=goal[1], start_x=float(t.robotX),
                                   start_z=float(t.robotZ), started_s=now)
        self._go(self.current)

    def _go(self, goal: GoalOutcome) -> None:
        self.nav_state = m.NavStateName.EXECUTING
        if self._call("navigator", self.nav.go, m.TargetPose(x=goal.x, z=goal.z)):
            self.log.info("goal %d: (%.0f, %.0f)", goal.index, goal.x, goal.z)

    def _finish(self, goal: GoalOutcome, reached: bool, reason: str, now: float) -> None:
        goal.reached, goal.reason, goal.time_s = reached, reason, now - goal.started_s
        self.results.append(goal)
        self.current = None
        self.rt.stats.count(f"mission/{reason}")
        self.log.info("goal %d %s after %.1f s", goal.index, "reached" if reached else f"FAILED ({reason})",
                      goal.time_s)
        if not reached:
            self._call("navigator", self.nav.stop)

    def update_gauges(self) -> None:
        """Goals reached and failed."""
        g = self.rt.stats.gauge
        g("mission/reached", sum(r.reached for r in self.results))
        g("mission/failed", sum(not r.reached for r in self.results))


WORKER = Mission


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(Mission, argv)


if __name__ == "__main__":
    sys.exit(main())
