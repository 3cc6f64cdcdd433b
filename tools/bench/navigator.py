"""rc-bench navigator: the cost of one navigator cycle with 360 beams, per algorithm, on real cycles.

The cycles are recorded first (not timed) from the whole simulated robot in lockstep (``rc-experiment``'s, arena5x5
with its people, R-ORM driving towards random goals): each navigator cycle's scan, odometry, target and the local
map it had. Then every recorded cycle is replayed through each algorithm's whole navigator cycle (the path over the
local map, the algorithm, the safety rule on the map, yielding, the collision monitor, the ramps), and through the
algorithm's decision alone. Medians and p99 in ms; targets: R-ORM <= 1 ms, VFH* (n_g = 3) <= 5 ms (cycle median).

``--against CHECKOUT`` replays the same cycles through another checkout's navigator too (its own ``.venv``; e.g. the
commit before a change: ``git worktree add ../old COMMIT``), alternately with this one's, ``--rounds`` times: each
side's medians per round and their ratio. An older navigator that reads no local map gets the same scans.
"""

from __future__ import annotations

import json
import math
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

#: simulated seconds recorded
RECORD_S = 90.0

#: the replay, run by this interpreter or another checkout's: only what every version of the navigator has
REPLAY = r'''
import json, pickle, sys, time
import numpy as np
from rclaser.components.lib.robot import RobotState, Scan
from rclaser.components.navigator.core import Navigator, NavParams
from rclaser.components.navigator.rorm import Rorm
from rclaser.components.navigator.vfhstar import VfhParams, VfhStar
try:
    from rclaser.components.lib.robot import LocalMapSnapshot
except ImportError:  # a navigator from before the local map
    LocalMapSnapshot = None
try:
    from rclaser.components.navigator import planner
    planner.warm_up()
except ImportError:
    pass

cycles = pickle.load(open(sys.argv[1], "rb"))
repeat = int(sys.argv[2])

class Replay:
    def __init__(self):
        self.c = None
    def now_s(self):
        return self.c["t"]
    def state(self):
        return RobotState(t_s=self.c["state_t"], pose=tuple(self.c["pose"]), adv=self.c["adv"], rot=self.c["rot"])
    def scan(self):
        s = self.c["scan"]
        return Scan(t_s=s["t"], angle=s["angle"], dist=s["dist"], state=s["state"], near=s["near"])
    def local_map(self):
        m = self.c["map"]
        if m is None or LocalMapSnapshot is None:
            return None
        return LocalMapSnapshot(t_s=m["t"], pose=tuple(m["pose"]), origin=tuple(m["origin"]), resolution=m["res"],
                                state=m["state"], free_for_ms=m["free_for"], movers=m["movers"])
    def change_speeds(self, adv, rot):
        return True
    def stop(self):
        return True

def ms(xs, q):
    return round(float(np.percentile(xs, q)) * 1e3, 4)

algos = {"rorm": lambda: Rorm(), "vfhstar_ng3": lambda: VfhStar(VfhParams(depth=3)),
         "vfhplus_ng0": lambda: VfhStar(VfhParams(depth=0))}
out = {}
for name, make in algos.items():
    whole = []
    for _ in range(repeat):
        nav = Navigator(make(), NavParams())
        robot, last = Replay(), None
        for c in cycles:
            if c["target"] != last:
                nav.go(*c["target"], now_s=c["t"])
                last = c["target"]
            robot.c = c
            t0 = time.perf_counter()
            nav.step(robot)
            whole.append(time.perf_counter() - t0)
    out[name] = {"cycle_ms_p50": ms(whole, 50), "cycle_ms_p99": ms(whole, 99)}
print(json.dumps(out))
'''


def record(*, world: str = "arena5x5", seconds: float = RECORD_S, seed: int = 5) -> list[dict]:
    """Every navigator cycle of a lockstep run: time, odometry, scan, target and local map (plain arrays)."""
    from ..experiment.robot import build

    cycles: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="rc-bench-nav-") as tmp:
        ls = build(world=world, navigator="rorm", sensor="rgbd", seed=seed, folder=Path(tmp), goals=50, nav_conf=None)
        ls.start()
        sim = ls.runtime("simulator").worker.sim
        w = ls.runtime("navigator").worker
        while sim.time_s < seconds:
            ls.run(0.1)
            st, sc, mp, target = w.robot.state(), w.robot.scan(), w.robot.local_map(), w.nav.target
            if st is None or sc is None or target is None:
                continue
            cycles.append({
                "t": w.robot.now_s(), "state_t": st.t_s, "pose": st.pose, "adv": st.adv, "rot": st.rot,
                "target": target,
                "scan": {"t": sc.t_s, "angle": sc.angle.copy(), "dist": sc.dist.copy(), "state": sc.state.copy(),
                         "near": sc.near.copy()},
                "map": None if mp is None else {"t": mp.t_s, "pose": mp.pose, "origin": mp.origin,
                                                "res": mp.resolution, "state": mp.state, "free_for": mp.free_for_ms,
                                                "movers": mp.movers}})
        ls.close()
    return cycles


def _replay(python: str, path: Path, repeat: int) -> dict:
    done = subprocess.run([python, "-c", REPLAY, str(path), str(repeat)], capture_output=True, text=True, check=False,
                          timeout=1800)
    if done.returncode != 0:
        raise RuntimeError(f"{python}: the replay failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def bench_navigator(*, world: str = "arena5x5", repeat: int = 3, against: Path | None = None,
                    rounds: int = 2) -> dict:
    """The figures as a dict (``against``: another checkout, replayed alternately with this one)."""
    cycles = record(world=world)
    if not cycles:
        raise RuntimeError("no navigator cycles were recorded")
    with tempfile.TemporaryDirectory(prefix="rc-bench-nav-") as tmp:
        path = Path(tmp) / "cycles.pickle"
        path.write_bytes(pickle.dumps(cycles))
        sides = {"this": sys.executable}
        if against is not None:
            other = against / ".venv" / "bin" / "python"
            if not other.is_file():
                raise SystemExit(f"rc-bench navigator --against {against}: no {other} (make it: cd {against} && "
                                 "bash -c 'source deploy/env.sh')")
            sides["other"] = str(other)
        runs: dict[str, list[dict]] = {s: [] for s in sides}
        for _ in range(rounds if against is not None else 1):
            for side, python in sides.items():
                runs[side].append(_replay(python, path, repeat))
    with_map = sum(c["map"] is not None for c in cycles)
    out: dict = {"world": world, "cycles": len(cycles), "cycles_with_local_map": with_map, "beams": 360,
                 "repeat": repeat, "recorded_s": RECORD_S}
    for name in ("rorm", "vfhstar_ng3", "vfhplus_ng0"):
        entry: dict = {}
        for side in runs:
            for key in ("cycle_ms_p50", "cycle_ms_p99"):
                vals = [r[name][key] for r in runs[side]]
                entry[key if side == "this" else f"{key}_other"] = round(float(np.median(vals)), 4)
        if against is not None:
            entry["cycle_p50_ratio_rounds"] = [round(a[name]["cycle_ms_p50"] / max(b[name]["cycle_ms_p50"], 1e-9), 3)
                                               for a, b in zip(runs["this"], runs["other"], strict=True)]
        out[name] = entry
    out["rorm"]["target_cycle_ms_p50"] = 1.0
    out["vfhstar_ng3"]["target_cycle_ms_p50"] = 5.0
    out["rorm_cycle_within_target"] = out["rorm"]["cycle_ms_p50"] <= 1.0
    out["vfhstar_cycle_within_target"] = out["vfhstar_ng3"]["cycle_ms_p50"] <= 5.0
    if against is not None:
        out["other"] = str(against)
    if not math.isfinite(out["rorm"]["cycle_ms_p50"]):
        raise RuntimeError("no cycles")
    return out
