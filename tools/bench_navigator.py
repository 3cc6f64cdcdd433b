"""rc-bench navigator: the cost of one navigator cycle with 360 beams, per algorithm.

Scans are cast first (not timed) from a kinematic robot driven by R-ORM through a world
(arena5x5 by default: the U trap, a pole, a table) towards a series of goals, the last 2 m of
each beam free; then every recorded cycle (the scan, the pose, the target) is replayed through
each algorithm alone and through the whole navigator cycle (the algorithm, the safety rule on the
swept footprint, the ramps). Medians and p99 in ms; targets: R-ORM <= 1 ms, VFH* (n_g = 3) <= 5 ms.
"""

from __future__ import annotations

import math
import time

import numpy as np

from rclaser.components.lib.robot import KinematicRobot, RobotState, Scan
from rclaser.components.lib.world import load_world
from rclaser.components.navigator.core import Navigator, NavParams
from rclaser.components.navigator.decision import Observation
from rclaser.components.navigator.geometry import ScanView
from rclaser.components.navigator.rorm import Rorm
from rclaser.components.navigator.safety import SafetyLimits, turn_clear
from rclaser.components.navigator.vfhstar import VfhParams, VfhStar

GOALS = ((1800.0, 1800.0), (-1800.0, 1500.0), (0.0, 1100.0), (1500.0, -1800.0), (-1500.0, -1500.0))


class _Replay:
    """A ``Robot`` that hands out one recorded cycle."""

    def __init__(self) -> None:
        self.t, self.st, self.sc = 0.0, None, None

    def now_s(self) -> float:
        return self.t

    def state(self) -> RobotState | None:
        return self.st

    def scan(self) -> Scan | None:
        return self.sc

    def local_map(self) -> None:
        return None

    def change_speeds(self, adv: float, rot: float) -> bool:
        return True

    def stop(self) -> bool:
        return True


def record(*, world: str = "arena5x5", seconds_per_goal: float = 25.0) -> list[tuple[float, RobotState, Scan,
                                                                                      tuple[float, float]]]:
    """(t_s, state, scan, target) of every 100 ms cycle of an R-ORM run through ``world``."""
    w = load_world(world)
    robot = KinematicRobot(world=w, pose=(w.robot.x, w.robot.z, w.robot.alpha))
    nav = Navigator(Rorm(), NavParams())
    out = []
    for goal in GOALS:
        nav.go(*goal, now_s=robot.t_s)
        end = robot.t_s + seconds_per_goal
        while nav.target is not None and robot.t_s < end:
            scan = robot.scan()
            out.append((robot.t_s, robot.state(), scan, goal))
            nav.step(robot)
            for _ in range(5):
                old = robot.pose
                robot.step(0.02)
                if w.collides(*robot.pose):
                    robot.pose = old
    return out


def _ms(xs: list[float], q: float) -> float:
    return round(float(np.percentile(xs, q)) * 1e3, 4)


def bench_navigator(*, world: str = "arena5x5", repeat: int = 3) -> dict:
    """The figures as a dict."""
    cycles = record(world=world)
    nav_params = NavParams()
    algos = {"rorm": lambda: Rorm(), "vfhstar_ng3": lambda: VfhStar(VfhParams(depth=3)),
             "vfhplus_ng0": lambda: VfhStar(VfhParams(depth=0))}
    out: dict = {"world": world, "cycles": len(cycles), "beams": 360, "repeat": repeat}
    for name, make in algos.items():
        alone, whole = [], []
        for _ in range(repeat):
            alg = make()
            for t, st, scan, goal in cycles:
                view = ScanView.of(scan)
                obs = Observation(t_s=t, pose=st.pose, adv=st.adv, rot=st.rot, view=view, target=goal,
                                  footprint=nav_params.footprint, max_adv=nav_params.max_adv,
                                  max_rot=nav_params.max_rot,
                                  turn_ok=lambda rot, v=view: turn_clear(v, nav_params.footprint, rot=rot,
                                                                         limits=SafetyLimits()))
                t0 = time.perf_counter()
                alg.decide(obs)
                alone.append(time.perf_counter() - t0)
            nav = Navigator(make(), nav_params)
            replay = _Replay()
            last_goal = None
            for t, st, scan, goal in cycles:
                if goal != last_goal:
                    nav.go(*goal, now_s=t)
                    last_goal = goal
                replay.t, replay.st, replay.sc = t, st, scan
                t0 = time.perf_counter()
                nav.step(replay)
                whole.append(time.perf_counter() - t0)
        out[name] = {"decide_ms_p50": _ms(alone, 50), "decide_ms_p99": _ms(alone, 99),
                     "cycle_ms_p50": _ms(whole, 50), "cycle_ms_p99": _ms(whole, 99)}
    out["rorm"]["target_cycle_ms_p50"] = 1.0
    out["vfhstar_ng3"]["target_cycle_ms_p50"] = 5.0
    out["rorm_cycle_within_target"] = out["rorm"]["cycle_ms_p50"] <= 1.0
    out["vfhstar_cycle_within_target"] = out["vfhstar_ng3"]["cycle_ms_p50"] <= 5.0
    if not math.isfinite(out["rorm"]["cycle_ms_p50"]):
        raise RuntimeError("no cycles")
    return out
