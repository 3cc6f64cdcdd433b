"""rc-experiment on BARN (``barn:N``, ``barn:PATH#N``, ``barn:all``): the BARN navigation benchmark's rules on this
project's simulated robot.

BARN's rules: the start and the goal from the dataset, success within 1 m of the goal, any collision ends the run,
100 s timeout; ``barn_score = success * t_opt / clip(t, 2 t_opt, 8 t_opt)``, t_opt = the reference path's length /
2 m/s. The robot is Jackal-sized (``deploy/innermodel/jackal.xml``: 508 x 430 mm, three wide cameras on a mast)
driven by ``deploy/conf/barn-navigator.conf``; the local map at 25 mm. This simulator is kinematic with exact
ray-cast sensing, not BARN's Gazebo: comparisons with BARN's published baselines are indicative.
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import time
from collections.abc import Callable

from rclaser.components.lib.world import load_world
from rclaser.components.lib.world.barn import BARN_SUCCESS_RADIUS, BARN_TIMEOUT, barn_file

from .robot import REPO
from .run import Progress, run

BARN_ROBOT = REPO / "deploy" / "innermodel" / "jackal.xml"
BARN_NAV = REPO / "deploy" / "conf" / "barn-navigator.conf"
#: the Jackal's base limits (Clearpath's datasheet: 2.0 m/s), rad/s and mm/s^2 as the simulator takes them
JACKAL_BASE = {"MaxAdvance": 2000.0, "MaxRotation": 2.0, "MaxAcceleration": 2000.0, "MaxRotAcceleration": 4.0}
#: BARN's worlds
BARN_WORLDS = 300
#: told after each world of ``run_all``: (worlds done, worlds in all, worlds reached)
WorldsProgress = Callable[[int, int, int], None]


def barn_score(*, success: bool, time_s: float, t_opt_s: float) -> float:
    """BARN's score of one run: success * t_opt / clip(t, 2 t_opt, 8 t_opt) (0 on failure)."""
    if not success or not t_opt_s > 0:
        return 0.0
    return t_opt_s / min(max(time_s, 2 * t_opt_s), 8 * t_opt_s)


def barn_overrides() -> dict[str, dict]:
    """The components' keys BARN's rules set: one goal (the world's), reached within 1 m, 100 s; the Jackal's base
    limits; the local map at 25 mm over 6 m, invaded from unseen space at 300 mm/s (the worlds are static)."""
    return {
        "simulator": dict(JACKAL_BASE),
        "mission": {"WorldGoals": True, "Goals": 1, "GoalTolerance": BARN_SUCCESS_RADIUS, "Timeout": BARN_TIMEOUT,
                    "MinGoalDistance": 0.0},
        "navigator": {"Timeout": BARN_TIMEOUT},
        # BARN's worlds are static: what hides behind an obstacle can only be another obstacle, so unseen space
        # invades what is known free slowly (a stated assumption of these runs, not of the shipped robot's 2 m/s)
        "laserrgbd": {"LocalMapResolution": 25, "LocalMapSize": 6000, "MaxObstacleSpeed": 300},
    }


def run_barn(world: str, *, navigator: str = "rorm", seed: int = 0, robot: str | None = None,
             unknown: str | None = None, nav_conf: str | None = None, out: str | None = None,
             progress: Progress | None = None) -> dict:
    """One BARN world (``barn:N`` / ``barn:PATH#N``) by BARN's rules; rc-experiment's figures plus ``success``,
    ``collision``, ``timeout``, ``time_s``, ``t_opt_s`` and ``barn_score``. progress: as ``run.run``'s."""
    w = load_world(world)
    res = run(world=world, navigator=navigator, sensor="rgbd", goals=1, seed=seed, nav_conf=nav_conf or str(BARN_NAV),
              out=out, progress=progress, robot=robot or str(BARN_ROBOT), unknown=unknown,
              overrides=barn_overrides(), limit_s=BARN_TIMEOUT + 10.0)
    goal = res.get("goal_results", [{}])[0] if res.get("goal_results") else {}
    reason = goal.get("reason", "timeout")
    success = bool(goal.get("reached", False))
    time_s = float(goal.get("time_s", BARN_TIMEOUT))
    length = w.meta.get("reference_path_length_mm")
    t_opt = (length / 2000.0) if length else math.nan
    res.update(success=success, collision=reason == "collision", timeout=not success and reason != "collision",
               time_s=round(time_s, 2), t_opt_s=round(t_opt, 3) if math.isfinite(t_opt) else None,
               barn_score=round(barn_score(success=success, time_s=time_s, t_opt_s=t_opt), 4),
               barn_index=w.meta.get("barn_index"))
    return res


def _one(args: tuple[int, str, str, int, str | None, str | None]) -> dict:
    index, path, navigator, seed, unknown, nav_conf = args
    logging.disable(logging.WARNING)  # 300 runs: their start-up notes would bury the summary
    try:
        r = run_barn(f"barn:{path}#{index}", navigator=navigator, seed=seed, unknown=unknown, nav_conf=nav_conf)
    except Exception as exc:  # noqa: BLE001 - one broken world is reported, the others go on
        return {"barn_index": index, "error": f"{type(exc).__name__}: {exc}"}
    return {k: r[k] for k in ("barn_index", "success", "collision", "timeout", "time_s", "t_opt_s", "barn_score",
                              "distance_m", "min_clearance_mm", "wall_seconds")}


def run_all(*, navigator: str = "rorm", seed: int = 0, unknown: str | None = None, nav_conf: str | None = None,
            jobs: int = 1, worlds: range | list[int] = range(BARN_WORLDS),
            progress: WorldsProgress | None = None) -> dict:
    """Every BARN world (or ``worlds``), ``jobs`` at a time; the rates and means BARN reports, and each world's
    figures. progress: told after each world (none: silent)."""
    path = str(barn_file())
    todo = [(i, path, navigator, seed, unknown, nav_conf) for i in worlds]
    t0 = time.perf_counter()
    rows: list[dict] = []
    with multiprocessing.get_context("spawn").Pool(max(1, jobs)) as pool:
        for row in pool.imap_unordered(_one, todo):
            rows.append(row)
            if progress:
                progress(len(rows), len(todo), sum(1 for r in rows if r.get("success")))
    rows.sort(key=lambda r: r["barn_index"])
    done = [r for r in rows if "error" not in r]
    n = max(len(done), 1)
    reached = [r for r in done if r["success"]]
    return {
        "world": "barn:all", "navigator": navigator, "seed": seed, "worlds": len(rows), "errors": len(rows) - len(done),
        "success_rate": round(len(reached) / n, 4),
        "collision_rate": round(sum(r["collision"] for r in done) / n, 4),
        "timeout_rate": round(sum(r["timeout"] for r in done) / n, 4),
        "mean_time_s": round(sum(r["time_s"] for r in reached) / len(reached), 2) if reached else None,
        "mean_barn_score": round(sum(r["barn_score"] for r in done) / n, 4),
        "wall_seconds": round(time.perf_counter() - t0, 1),
        "runs": rows,
    }
