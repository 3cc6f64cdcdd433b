"""rc-experiment: the whole simulated robot in lockstep towards random goals; the paper's figures.

    rc-experiment WORLD [--navigator rorm|vfhstar|wander] [--sensor rgbd|laser]
                  [--goals N | --hours H] [--seed S] [--conf NAV.conf] [--out DIR] [--json]

WORLD: a world file or a shipped name (arena5x5, people, office). Goals are drawn where the footprint grown by
the navigator's SafetyDistance on each side fits and can get to. Prints a summary, or with ``--json``
one JSON object (goals, reached, failed, collisions, success_rate, ...). What a run holds, when a goal
is reached or fails, and every figure: tools/README.md, "rc-experiment".
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import math
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.world import World, WorldError, load_world
from rclaser.components.lib.world.caster import Scene, cast_rays
from rclaser.components.lib.world.picture import top_down_png
from rclaser.components.runtime import ConfigError
from rclaser.components.runtime.conf import load_conf
from rclaser.components.runtime.deployment import DeploymentError
from rclaser.components.runtime.lockstep import Lockstep

REPO = Path(__file__).resolve().parents[1]
DEPLOYMENT = REPO / "deploy" / "sim" / "robot.yaml"
WANDER = REPO / "deploy" / "wander.yaml"
NAV_CONF = REPO / "deploy" / "conf" / "sim-navigator.conf"
LASER_INNERMODEL = REPO / "deploy" / "innermodel" / "robot3cams.xml"
DEFAULT_ROBOT = REPO / "deploy" / "innermodel" / "sim_robot.xml"
#: footprint edge distances are sampled this often, simulated s
CLEARANCE_EVERY_S = 0.5


def build(*, world: str, navigator: str, sensor: str, seed: int, folder: Path, goals: int, nav_conf: str | None,
          width: int = 160, height: int = 160, rate: float = 10.0, robot: str | None = None,
          unknown: str | None = None, overrides: dict[str, dict] | None = None) -> Lockstep:
    """The lockstep robot of an experiment. ``robot``: an InnerModel instead of the shipped robot's (its rgbd nodes
    are the cameras, each its own camerargbd-sim); ``unknown``: the navigator's UnknownSpace; ``overrides``: more keys
    per component (name or glob), over everything else (BARN's rules)."""
    period = max(1, int(round(1000 / rate)))
    comps: dict[str, dict] = {
        "simulator": {"Seed": seed, "PicturePath": "", "OdometryNoise": 0.01, "OdometryRotNoise": 0.01,
                      "GoalTimeout": 1e6},
        "camera-*": {"Period": period, "Noise": False, "PublishImage": False},
        "mission": {"Seed": seed, "Goals": goals},
    }
    if navigator in ("rorm", "vfhstar"):
        extra = {k: e.value for k, e in load_conf(nav_conf).entries.items()} if nav_conf else {}
        comps["navigator"] = {**extra, "Algorithm": navigator}
        if unknown:
            comps["navigator"]["UnknownSpace"] = unknown
        # goals where the robot fits with the navigator's own SafetyDistance to spare (--conf's, else the file's)
        safety = extra.get("SafetyDistance") or load_conf(NAV_CONF).entries["SafetyDistance"].value
        comps["mission"]["GoalClearance"] = float(safety)
    for name, values in (overrides or {}).items():
        comps[name] = {**comps.get(name, {}), **values}
    exclude: list[str] = []
    settings: dict[str, object] = {"World": world}
    deployment = WANDER if navigator == "wander" else DEPLOYMENT
    if robot and sensor == "rgbd":
        settings["InnerModelPath"] = str(Path(robot).resolve())
        exclude = ["camera-*"]  # the robot's own cameras instead, below
    if sensor == "laser":
        exclude = ["camera-*"]
        settings["InnerModelPath"] = str(LASER_INNERMODEL)
        comps["laserrgbd"] = {"RGBDProxies": "", "LaserProxy1": "laser-sim", "LaserID1": "laser", "MinRange": 100}
    ls = Lockstep.from_deployment(deployment, folder=folder, settings=settings,
                                  camera_size=(width, height) if sensor == "rgbd" else None, components=comps,
                                  exclude=exclude)
    if robot and sensor == "rgbd":
        add_cameras(ls, robot, world=world, size=(width, height), period=period, seed=seed)
    if sensor == "laser":
        from rclaser.components.laser_sim.worker import LaserSim

        ls.add(LaserSim, {"World": world, "InnerModelPath": str(LASER_INNERMODEL), "LaserID": "laser",
                          "Period": 100}, name="laser-sim", after="simulator")  # before the fuser
    return ls


def add_cameras(ls: Lockstep, robot: str, *, world: str, size: tuple[int, int], period: int, seed: int) -> None:
    """One camerargbd-sim per rgbd node of InnerModel ``robot``, rendered at ``size`` every ``period`` ms, stepped
    after the simulator (laserrgbd finds them by discovery: its RGBDProxies is camera-*)."""
    from innermodel import InnerModel
    from rclaser.components.camerargbd_sim.worker import CameraRGBDSim

    resized = ls.resized_innermodel(robot, size)
    after = "simulator"
    for k, node in enumerate(InnerModel.load(resized).nodes_of_type("rgbd")):
        name = f"camera-{node.id}"
        ls.add(CameraRGBDSim, {"Name": name, "World": world, "CameraID": node.id, "InnerModelPath": resized,
                               "Seed": seed + k + 1,
                               "Period": period, "Noise": False, "PublishImage": False}, name=name, after=after)
        after = name


def resolved_settings(ls: Lockstep, *, world: World, sensor: str, nav_conf: str | None,
                      robot: str | None = None) -> dict[str, object]:
    """What ran, read from the run's resolved configuration (each component's ``.conf`` as merged for it) and
    its world: the cameras (how many, their rendered size and rate), the goals' rules, the odometry's noise and
    localisation, the navigator's algorithm and SafetyDistance, the people."""
    from innermodel import InnerModel

    names = [rt.name for rt in ls.runtimes]
    cams = [ls.runtime(n) for n in names if n.startswith("camera-")] if sensor == "rgbd" else []
    sizes, rates = set(), set()
    for rt in cams:
        node = InnerModel.load(rt.cfg["InnerModelPath"]).node(rt.cfg["CameraID"])
        sizes.add(f"{int(node.width)}x{int(node.height)}")
        rates.add(round(1000.0 / rt.cfg["Period"], 2))
    mission = ls.runtime("mission").cfg if "mission" in names else None
    sim = ls.runtime("simulator").cfg
    nav = ls.runtime("navigator").cfg if "navigator" in names else None
    people = world.people
    out: dict[str, object] = {
        "cameras": len(cams), "camera_size": "/".join(sorted(sizes)) or None,
        "camera_hz": rates.pop() if len(rates) == 1 else sorted(rates) or None,
        "robot": (robot or str(DEFAULT_ROBOT.relative_to(REPO))) if sensor == "rgbd"
        else str(LASER_INNERMODEL.relative_to(REPO)),
        "odometry_noise": sim["OdometryNoise"], "odometry_rot_noise": sim["OdometryRotNoise"],
        "people": people.count if people else 0, "careless_people": people.careless if people else 0,
        "personal_distance_mm": people.personal_distance if people else None,
    }
    if mission is not None:
        out.update(goal_tolerance_mm=mission["GoalTolerance"], timeout_s=mission["Timeout"],
                   goal_clearance_mm=mission["GoalClearance"], localised_every_s=mission["LocaliseEvery"] / 1000.0)
    if nav is not None:
        out.update(algorithm=nav["Algorithm"], safety_distance_mm=nav["SafetyDistance"],
                   unknown_space=nav["UnknownSpace"],
                   nav_conf=nav_conf or "deploy/conf/sim-navigator.conf")
    return out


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
        progress: bool = True, robot: str | None = None, unknown: str | None = None,
        overrides: dict[str, dict] | None = None, limit_s: float | None = None) -> dict:
    """Run one experiment; the figures as a dict. robot: an InnerModel (default the shipped robot's); unknown:
    the navigator's UnknownSpace (default its .conf's); overrides: more keys per component; limit_s: the most
    simulated time (default: t_out per goal and a margin)."""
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
        bar = _Bar(limit_s, enabled=progress)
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
            bar.update(sim.time_s, mission)
            if mission is not None and not hours and mission.done:
                break
        bar.close()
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


class _Bar:
    """A one-line progress bar on stderr (simulated time, goals so far)."""

    def __init__(self, total_s: float, *, enabled: bool) -> None:
        self.total, self.enabled, self.shown = total_s, enabled, -1
        self.t0 = time.perf_counter()

    def update(self, t: float, mission: object | None) -> None:
        pct = int(100 * min(t / self.total, 1.0))
        if not self.enabled or pct == self.shown:
            return
        self.shown = pct
        res = getattr(mission, "results", [])
        done = sum(r.reached for r in res)
        bar = "#" * (pct // 4) + "." * (25 - pct // 4)
        print(f"\rrc-experiment [{bar}] {pct:3d}%  {t:7.0f} sim s  {len(res)} goals, {done} reached  "
              f"{time.perf_counter() - self.t0:6.0f} s", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled:
            print(file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog="rc-experiment", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("world", help="a world file or a shipped name (arena5x5, people, office)")
    parser.add_argument("--navigator", default="rorm", choices=["rorm", "vfhstar", "wander"], help="(default rorm)")
    parser.add_argument("--sensor", default="rgbd", choices=["rgbd", "laser"],
                        help="three RGBD cameras through laserrgbd (default), or one 180-degree 2D laser")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--goals", type=int, default=20, help="goals to give (default 20)")
    group.add_argument("--hours", type=float, help="simulated hours to run instead")
    parser.add_argument("--seed", type=int, default=0, help="(default 0)")
    parser.add_argument("--conf", help="a navigator .conf over deploy/conf/sim-navigator.conf's keys")
    parser.add_argument("--robot", metavar="INNERMODEL",
                        help="the robot's InnerModel (default deploy/innermodel/sim_robot.xml): its body and its "
                             "rgbd nodes, each a simulated camera (e.g. deploy/gualzru/sim_robot.xml)")
    parser.add_argument("--unknown", choices=["blocked", "free"],
                        help="the navigator's UnknownSpace (default its .conf's: blocked)")
    parser.add_argument("--out", help="write trajectory.png and goals.csv here")
    parser.add_argument("--jobs", type=int, default=1, help="barn:all: worlds run at a time (default 1)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if (args.goals is not None and args.goals <= 0) or (args.hours is not None and args.hours <= 0):
        parser.error("--goals and --hours must be > 0")
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)
    if args.world.startswith("barn:"):
        return _barn(args)
    try:
        out = run(world=args.world, navigator=args.navigator, sensor=args.sensor, goals=args.goals,
                  hours=args.hours, seed=args.seed, nav_conf=args.conf, out=args.out, progress=not args.quiet,
                  robot=args.robot, unknown=args.unknown)
    except (WorldError, ConfigError, DeploymentError, OSError, ValueError) as exc:
        print(f"rc-experiment: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{out['world']}, {out['navigator']} on {out['sensor']}: {out['reached']}/{out['goals']} goals reached "
          f"({out['success_rate']}), {out['collisions']} at-fault collisions"
          f"{' ' + str(out['collisions_by']) if out['collisions_by'] else ''}, "
          f"{out['people_bumps']} people bumps, "
          f"{out['distance_m']} m in {out['sim_seconds']} simulated s ({out['wall_seconds']} wall s)")
    print(f"  mean time {out['mean_time_s']} s, path ratio {out['path_length_ratio']}, nodding "
          f"{out['nodding_per_m']}/m, min clearance {out['min_clearance_mm']} mm, failures {out['failures']}")
    return 0


def _barn(args: argparse.Namespace) -> int:
    """barn:N, barn:PATH#N or barn:all, by BARN's rules (tools/experiment_barn.py)."""
    from .experiment_barn import run_all, run_barn

    if args.sensor != "rgbd" or args.navigator == "wander":
        print("rc-experiment: BARN runs the cameras robot with rorm or vfhstar", file=sys.stderr)
        return 2
    try:
        if args.world == "barn:all":
            out = run_all(navigator=args.navigator, seed=args.seed, unknown=args.unknown, nav_conf=args.conf,
                          jobs=args.jobs, progress=not args.quiet)
        else:
            out = run_barn(args.world, navigator=args.navigator, seed=args.seed, robot=args.robot,
                           unknown=args.unknown, nav_conf=args.conf, out=args.out, progress=not args.quiet)
    except (WorldError, ConfigError, DeploymentError, OSError, ValueError) as exc:
        print(f"rc-experiment: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(out))
    elif args.world == "barn:all":
        print(f"barn:all, {out['navigator']}: {out['worlds']} worlds, success {out['success_rate']}, collisions "
              f"{out['collision_rate']}, timeouts {out['timeout_rate']}, mean time {out['mean_time_s']} s, mean "
              f"BARN score {out['mean_barn_score']} ({out['wall_seconds']} wall s)")
    else:
        what = "reached" if out["success"] else ("COLLISION" if out["collision"] else "TIMEOUT")
        print(f"{out['world']}, {out['navigator']}: {what} in {out['time_s']} s (t_opt {out['t_opt_s']} s), BARN score "
              f"{out['barn_score']}, {out['distance_m']} m, min clearance {out['min_clearance_mm']} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
