"""rc-sim-bench: how much faster than real time the lockstep simulation runs.

The simulated robot of the deployment file (default ``deploy/wander.yaml``) in one process on the
simulated clock, with the benchmark's own settings so figures stay comparable across versions. Prints a
summary, or one JSON object with ``--json`` (``realtime_factor``: simulated seconds per wall second).
What runs, with which settings, and what is timed: tools/README.md, "rc-sim-bench".
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rclaser.components.lib.world import WorldError
from rclaser.components.runtime import ConfigError
from rclaser.components.runtime.deployment import DeploymentError
from rclaser.components.runtime.lockstep import Lockstep

#: the simulated robot of ``bash deploy/main``, the wander driving
DEFAULT_DEPLOYMENT = Path(__file__).resolve().parents[2] / "deploy" / "wander.yaml"


def bench_robot(*, folder: str | Path, deployment: str | Path = DEFAULT_DEPLOYMENT, width: int = 160,
                height: int = 160, rate: float = 10.0, world: str = "arena5x5", seed: int = 0,
                use_codec: bool = False) -> Lockstep:
    """The deployment's robot in lockstep with the benchmark's settings (see the module docstring)."""
    period = max(1, int(round(1000 / rate)))
    return Lockstep.from_deployment(
        deployment, folder=folder, settings={"World": world}, camera_size=(width, height),
        components={"simulator": {"Seed": seed, "Period": 20, "PicturePath": ""},
                    "camera-*": {"Period": period, "Noise": False, "PublishImage": False},
                    "laserrgbd": {"MotionCompensation": False, "MaxFrameAge": max(400, 3 * period)},
                    "wander": {"Period": 100}}, use_codec=use_codec)


def bench_sim(*, width: int = 160, height: int = 160, rate: float = 10.0, seconds: float = 60.0,
              world: str = "arena5x5", seed: int = 0, warmup: float = 2.0,
              deployment: str | Path = DEFAULT_DEPLOYMENT, use_codec: bool = False) -> dict:
    """Run the lockstep robot for ``seconds`` simulated s after ``warmup`` s; the figures as a dict."""
    with tempfile.TemporaryDirectory(prefix="rc-sim-bench-") as folder:
        ls = bench_robot(folder=folder, deployment=deployment, width=width, height=height, rate=rate, world=world,
                         seed=seed, use_codec=use_codec)
        ls.start()
        ls.run(warmup)
        ls.spent_s.clear()
        t0 = time.perf_counter()
        cpu0 = time.process_time()
        ls.run(seconds)
        wall = time.perf_counter() - t0
        cpu = time.process_time() - cpu0
        sim = ls.runtime("simulator").worker.sim
        traj = np.array(sim.trajectory)
        scans = ls.runtime("laserrgbd").stats.get("published/Laser/pushLaserData")
        result = {
            "realtime_factor": round(seconds / wall, 2),
            "settings": {"deployment": str(deployment), "width": width, "height": height, "rate_hz": rate,
                         "cameras": 3, "world": world, "seed": seed, "sim_seconds": seconds, "physics_step_ms": 20,
                         "wander_hz": 10, "laser_beams": 360, "camera_noise": False, "motion_compensation": False,
                         "laser_memory": False, "through_the_codec": use_codec},
            "wall_seconds": round(wall, 3),
            "cpu_seconds": round(cpu, 3),
            "ms_per_sim_second": {k: round(v / seconds * 1000, 2) for k, v in ls.spent_s.items()},
            "scans_published": scans,
            "distance_m": round(float(np.sum(np.hypot(*np.diff(traj[:, :2], axis=0).T))) / 1000, 2),
            "collisions": sim.counters.collisions,
        }
        ls.close()
    return result


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog="rc-sim-bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--width", type=int, default=160, help="camera image width, px (default 160)")
    parser.add_argument("--height", type=int, default=160,
                        help="camera image height, px (default 160: the shipped cameras are square)")
    parser.add_argument("--rate", type=float, default=10.0, help="camera frame rate, Hz (default 10)")
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated seconds to time (default 60)")
    parser.add_argument("--world", default="arena5x5", help="world: shipped name, YAML file or barn:N")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--deployment", default=str(DEFAULT_DEPLOYMENT), help="the deployment file of the robot")
    parser.add_argument("--codec", action="store_true",
                        help="hand every message over through the CDR codec, as on the wire (slower)")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    args = parser.parse_args(argv)
    if args.width <= 0 or args.height <= 0 or args.rate <= 0 or args.seconds <= 0:
        parser.error("--width, --height, --rate and --seconds must be > 0")
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)
    try:
        out = bench_sim(width=args.width, height=args.height, rate=args.rate, seconds=args.seconds,
                        world=args.world, seed=args.seed, deployment=args.deployment, use_codec=args.codec)
    except (WorldError, ConfigError, DeploymentError, ValueError) as exc:
        print(f"rc-sim-bench: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(out))
        return 0
    st = out["settings"]
    print(f"{out['realtime_factor']:.1f}x real time: {st['sim_seconds']:g} simulated s in {out['wall_seconds']:.1f} "
          f"wall s ({st['cameras']} cameras {st['width']}x{st['height']} at {st['rate_hz']:g} Hz, {st['world']})")
    for name, ms in sorted(out["ms_per_sim_second"].items(), key=lambda kv: -kv[1]):
        print(f"  {name:<24} {ms:8.1f} ms per simulated s")
    print(f"  {out['scans_published']} scans, {out['distance_m']} m driven, {out['collisions']} collisions")
    return 0


if __name__ == "__main__":
    sys.exit(main())
