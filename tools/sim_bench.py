"""rc-sim-bench: how much faster than real time the lockstep simulation runs.

The whole robot in one process on the simulated clock: the simulator (20 ms physics steps),
three simulated cameras (the paper's layout) at WIDTH x HEIGHT and RATE Hz, laserrgbd fusing
them into 360 beams, and the scripted wander driving the base at 10 Hz. Prints one JSON
object: ``realtime_factor`` (simulated seconds per wall second), the settings it used, and
the wall time per simulated second spent in each component (what it published is delivered
inside its compute, so a camera's figure includes the fusion of its frames).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import time
from collections.abc import Sequence

import numpy as np

from ..components.simulator.lockstep import simulated_robot
from ..components.simulator.world import WorldError


def bench_sim(*, width: int = 160, height: int = 120, rate: float = 10.0, seconds: float = 60.0,
              world: str = "arena5x5", seed: int = 0, warmup: float = 2.0) -> dict:
    """Run the lockstep robot for ``seconds`` simulated s after ``warmup`` s; the figures as a dict."""
    with tempfile.TemporaryDirectory(prefix="rc-sim-bench-") as folder:
        ls = simulated_robot(folder=folder, world=world, width=width, height=height, rate_hz=rate, seed=seed)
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
            "settings": {"width": width, "height": height, "rate_hz": rate, "cameras": 3, "world": world,
                         "seed": seed, "sim_seconds": seconds, "physics_step_ms": 20, "wander_hz": 10,
                         "laser_beams": 360},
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
    parser.add_argument("--height", type=int, default=120, help="camera image height, px (default 120)")
    parser.add_argument("--rate", type=float, default=10.0, help="camera frame rate, Hz (default 10)")
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated seconds to time (default 60)")
    parser.add_argument("--world", default="arena5x5", help="world: shipped name, YAML file or barn:N")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print JSON only (the default output is JSON too)")
    args = parser.parse_args(argv)
    if args.width <= 0 or args.height <= 0 or args.rate <= 0 or args.seconds <= 0:
        parser.error("--width, --height, --rate and --seconds must be > 0")
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)
    try:
        out = bench_sim(width=args.width, height=args.height, rate=args.rate, seconds=args.seconds,
                        world=args.world, seed=args.seed)
    except (WorldError, ValueError) as exc:
        print(f"rc-sim-bench: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(out, indent=None if args.json else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
