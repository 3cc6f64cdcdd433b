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
import json
import logging
import sys
import time
from collections.abc import Sequence

from rclaser.components.lib.world import WorldError
from rclaser.components.runtime import ConfigError
from rclaser.components.runtime.deployment import DeploymentError

from .barn import run_all, run_barn
from .run import run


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
    if args.world.startswith("barn:") and (args.sensor != "rgbd" or args.navigator == "wander"):
        print("rc-experiment: BARN runs the cameras robot with rorm or vfhstar", file=sys.stderr)
        return 2
    bar = None if args.quiet else (_WorldsBar() if args.world == "barn:all" else _Bar())
    try:
        out = _experiment(args, progress=bar)
    except (WorldError, ConfigError, DeploymentError, OSError, ValueError) as exc:
        print(f"rc-experiment: {exc}", file=sys.stderr)
        return 2
    finally:
        _close(bar)
    print(json.dumps(out) if args.json else _summary(out))
    return 0


def _experiment(args: argparse.Namespace, *, progress: _Bar | _WorldsBar | None) -> dict:
    """The run the command line asks for: every BARN world (barn:all), one by BARN's rules (barn:N, barn:PATH#N:
    tools/experiment/barn.py), or one experiment; its figures."""
    if args.world == "barn:all":
        return run_all(navigator=args.navigator, seed=args.seed, unknown=args.unknown, nav_conf=args.conf,
                       jobs=args.jobs, progress=progress)
    if args.world.startswith("barn:"):
        return run_barn(args.world, navigator=args.navigator, seed=args.seed, robot=args.robot,
                        unknown=args.unknown, nav_conf=args.conf, out=args.out, progress=progress)
    return run(world=args.world, navigator=args.navigator, sensor=args.sensor, goals=args.goals,
               hours=args.hours, seed=args.seed, nav_conf=args.conf, out=args.out, progress=progress,
               robot=args.robot, unknown=args.unknown)


def _summary(out: dict) -> str:
    """The figures of ``_experiment`` for a reader: a line for BARN, two for an experiment."""
    if out["world"] == "barn:all":
        return (f"barn:all, {out['navigator']}: {out['worlds']} worlds, success {out['success_rate']}, collisions "
                f"{out['collision_rate']}, timeouts {out['timeout_rate']}, mean time {out['mean_time_s']} s, mean "
                f"BARN score {out['mean_barn_score']} ({out['wall_seconds']} wall s)")
    if "barn_score" in out:
        what = "reached" if out["success"] else ("COLLISION" if out["collision"] else "TIMEOUT")
        return (f"{out['world']}, {out['navigator']}: {what} in {out['time_s']} s (t_opt {out['t_opt_s']} s), BARN "
                f"score {out['barn_score']}, {out['distance_m']} m, min clearance {out['min_clearance_mm']} mm")
    return (f"{out['world']}, {out['navigator']} on {out['sensor']}: {out['reached']}/{out['goals']} goals reached "
            f"({out['success_rate']}), {out['collisions']} at-fault collisions"
            f"{' ' + str(out['collisions_by']) if out['collisions_by'] else ''}, "
            f"{out['people_bumps']} people bumps, "
            f"{out['distance_m']} m in {out['sim_seconds']} simulated s ({out['wall_seconds']} wall s)\n"
            f"  mean time {out['mean_time_s']} s, path ratio {out['path_length_ratio']}, nodding "
            f"{out['nodding_per_m']}/m, min clearance {out['min_clearance_mm']} mm, failures {out['failures']}")


class _Bar:
    """A one-line progress bar on stderr (simulated time, goals so far): a ``run.Progress``."""

    def __init__(self) -> None:
        self.shown, self.t0 = -1, time.perf_counter()

    def __call__(self, t: float, total: float, goals: int, reached: int) -> None:
        pct = int(100 * min(t / total, 1.0))
        if pct == self.shown:
            return
        if self.shown < 0:
            self.t0 = time.perf_counter()  # the first step: wall seconds of the run itself, not of its start-up
        self.shown = pct
        bar = "#" * (pct // 4) + "." * (25 - pct // 4)
        print(f"\rrc-experiment [{bar}] {pct:3d}%  {t:7.0f} sim s  {goals} goals, {reached} reached  "
              f"{time.perf_counter() - self.t0:6.0f} s", end="", file=sys.stderr, flush=True)


class _WorldsBar:
    """barn:all's line on stderr (worlds done, reached, wall seconds): a ``barn.WorldsProgress``."""

    def __init__(self) -> None:
        self.shown, self.t0 = -1, time.perf_counter()

    def __call__(self, done: int, total: int, reached: int) -> None:
        self.shown = done
        print(f"\rbarn:all {done}/{total} worlds, {reached} reached, {time.perf_counter() - self.t0:.0f} s", end="",
              file=sys.stderr, flush=True)


def _close(bar: _Bar | _WorldsBar | None) -> None:
    """Ends a bar's line on stderr, when it drew one."""
    if bar is not None and bar.shown >= 0:
        print(file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
