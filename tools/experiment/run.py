"""One rc-experiment run: the robot (``robot.py``) in lockstep towards its goals, watched, and its figures.

Each 0.1 simulated s the run samples the commanded rotation (for nodding) and, every CLEARANCE_EVERY_S, the
footprint's clearance from the ground truth; at the end it reads the mission's goal outcomes and the simulator's
counters into one dict (every figure: tools/README.md, "rc-experiment"). mm, s, rad unless a key says otherwise.
"""

from __future__ import annotations

import csv
import math
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.world import load_world
from rclaser.components.lib.world.caster import Scene, cast_rays
from rclaser.components.lib.world.picture import top_down_png

from .robot import build, resolved_settings

#: footprint edge distances are sampled this often, simulated s
CLEARANCE_EVERY_S = 0.5
#: told after every step: (simulated s so far, the run's limit in simulated s, goals given so far, reached so far)
Progress = Callable[[float, float, int, int], None]


def path_ratio(path_mm: float, straight_mm: float, *, tolerance_mm: float) -> float:
    """A reached goal's path length over the straight line it had to cover: its start to the goal, less the
    goal's tolerance d_g (a goal is reached that far from it)."""
    return path_mm / max(straight_mm - tolerance_mm, 1.0)


def clearance_mm(scene: Scene, world_pose: tuple[float, float, float], people: np.ndarray,
                 footprint: tuple[float, float]) -> float:
    """The smallest distance (mm) from the footprint's edge to an obstacle or a person, by 72 rays at three
    heights (100, 400, 750 mm) from the robot's true pose."""
    x, z, a = world_pose
    ang = np.linspace(-math.pi, math.pi, 72, endpoint=False)
    wa = ang + a
    dirs = np.stack([np.sin(wa), np.zeros_like(wa), np.cos(wa)], axis=1)
    edge = Footprint(width=footprint[0], depth=footprint[1]).edge_distance(ang)
    best = math.inf
    for h in (100.0, 400.0, 750.0):
        d = cast_rays(scene, np.array([x, h, z]), dirs, people=people if len(people) else None)
        best = min(best, float(np.min(d - edge)))
    return best


def run(*, world: str = "arena5x5", navigator: str = "rorm", sensor: str = "rgbd", goals: int = 20,
        hours: float | None = None, seed: int = 0, nav_conf: str | None = None, out: str | None = None,
        progress: Progress | None = None, robot: str | None = None, unknown: str | None = None,
        overrides: dict[str, dict] | None = None, limit_s: float | None = None) -> dict:
    """Run one experiment; the figures as a dict. robot: an InnerModel (default the shipped robot's); unknown:
    the navigator's UnknownSpace (default its .conf's); overrides: more keys per component; limit_s: the most
    simulated time (default: t_out per goal and a margin); progress: told after every step (none: silent)."""
    w = load_world(world)
    scene = Scene(w)
    with tempfile.TemporaryDirectory(prefix="rc-experiment-") as tmp:
        ls = build(world=world, navigator=navigator, sensor=sensor, seed=seed, folder=Path(tmp),
                   goals=0 if hours else goals, nav_conf=nav_conf, robot=robot, unknown=unknown, overrides=overrides)
        ls.start()
        sim = ls.runtime("simulator").worker.sim
        mission = ls.runtime("mission").worker if navigator != "wander" else None
        if limit_s is None:
            limit_s = hours * 3600 if hours else goals * 60.0 + 30.0  # goals: at most t_out each, and a margin
        t0 = time.perf_counter()
        nod_sign, nods, min_clear = 0, 0, math.inf
        next_clear = 0.0
        step = 0.1
        while sim.time_s < limit_s:
            ls.run(step)
            rot = sim.base.target_rot
            if abs(rot) >= 0.05:
                sign = 1 if rot > 0 else -1
                nods += int(nod_sign != 0 and sign != nod_sign)
                nod_sign = sign
            if sim.time_s >= next_clear:
                min_clear = min(min_clear, clearance_mm(scene, sim.base.pose, sim.people_xz(), sim.footprint))
                next_clear = sim.time_s + CLEARANCE_EVERY_S
            if progress:
                done = mission.results if mission is not None else []
                progress(sim.time_s, limit_s, len(done), sum(r.reached for r in done))
            if mission is not None and not hours and mission.done:
                break
        wall = time.perf_counter() - t0
        results = mission.results if mission is not None else []
        traj = np.array(sim.trajectory)
        metres = float(np.sum(np.hypot(*np.diff(traj[:, :2], axis=0).T))) / 1000 if len(traj) > 1 else 0.0
        reached = [r for r in results if r.reached]
        settings = resolved_settings(ls, world=w, sensor=sensor, nav_conf=nav_conf, robot=robot)
        d_g = float(settings.get("goal_tolerance_mm") or 0.0)
        out_dict = {
            "world": world, "navigator": navigator, "sensor": sensor, "seed": seed,
            "goals": len(results), "reached": len(reached), "failed": len(results) - len(reached),
            "collisions": sim.counters.collisions, "people_bumps": sim.counters.person_contacts,
            "collisions_by": dict(sorted(sim.counters.collisions_by.items())),
            "success_rate": round(len(reached) / len(results), 4) if results else None,
            "mean_time_s": round(float(np.mean([r.time_s for r in reached])), 2) if reached else None,
            "path_length_ratio": round(float(np.mean([path_ratio(r.path_mm, r.straight_mm, tolerance_mm=d_g)
                                                      for r in reached])), 3) if reached else None,
            "nodding_per_m": round(nods / metres, 3) if metres > 0 else None,
            "min_clearance_mm": round(min_clear, 1) if math.isfinite(min_clear) else None,
            "distance_m": round(metres, 2),
            "failures": {k: sum(1 for r in results if r.reason == k)
                         for k in sorted({r.reason for r in results if not r.reached})},
            "sim_seconds": round(sim.time_s, 1), "wall_seconds": round(wall, 1),
            "settings": settings,
            "goal_results": [{"index": r.index, "reached": r.reached, "reason": r.reason, "time_s": round(r.time_s, 2)}
                             for r in results],
        }
        if out:
            folder = Path(out)
            folder.mkdir(parents=True, exist_ok=True)
            top_down_png(w, folder / "trajectory.png", trajectory=traj,
                         goals_reached=[(r.x, r.z) for r in reached],
                         goals_failed=[(r.x, r.z) for r in results if not r.reached], final_pose=sim.base.pose,
                         people_end=sim.people_xz(), footprint=sim.footprint)
            with open(folder / "goals.csv", "w", newline="") as f:
                wr = csv.writer(f)
                wr.writerow(["index", "x_mm", "z_mm", "start_x_mm", "start_z_mm", "reached", "reason", "time_s",
                             "path_mm", "straight_mm"])
                for r in results:
                    wr.writerow([r.index, round(r.x), round(r.z), round(r.start_x), round(r.start_z), int(r.reached),
                                 r.reason, round(r.time_s, 2), round(r.path_mm), round(r.straight_mm)])
            out_dict["out"] = str(folder)
        ls.close()
    return out_dict
