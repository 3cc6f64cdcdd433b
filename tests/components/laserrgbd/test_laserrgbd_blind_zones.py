"""The cameras' blind zone, in lockstep: a simulated robot drives straight at 300 mm/s towards a 450 mm box and
towards a 150 mm step, and stops before it. Two robots: the shipped one (deploy/innermodel/sim_robot.xml: it sees
the floor from ~110 mm beyond its edge) and the paper's Gualzru layout (deploy/gualzru/sim_robot.xml: cameras 900 mm
up on the rim, tilted 0.15 rad, seeing the floor only from ~1.5 m out). At no moment may a beam claim free space
where the obstacle stands, and the obstacle stays reported (hit, or remembered by the local map, at its distance)
from the first sighting until the robot has stopped before it -- in Gualzru's blind zone, remembered."""

from __future__ import annotations

import bisect

import numpy as np
import pytest
import yaml

from helpers import REPO, sim_robot
from rclaser.components.runtime import DifferentialRobotPrx
from rclaser.interfaces import keys
from rclaser.interfaces import messages as m

FACE_Z = 3000.0  # the obstacle's near face, world z (the robot starts at z = 0 facing +z)
HALF_WIDTH = 400.0
STOP_GAP = 350.0  # the robot stops with its front (250 mm ahead of its centre) this far from the face


def world(height: float) -> dict:
    depth = 400.0
    return {"name": f"obstacle-{height:g}", "arena": {"width": 8000, "depth": 10000, "walls": False},
            "robot": {"x": 0, "z": 0, "alpha": 0},
            "shapes": [{"type": "box", "x": 0, "z": FACE_Z + depth / 2, "width": 2 * HALF_WIDTH, "depth": depth,
                        "height": height}]}


def face_range(angle: np.ndarray, robot_z: float) -> np.ndarray:
    """Per beam, the planar range (mm) from the robot's centre to the obstacle's face along it (inf: misses)."""
    gap = FACE_Z - robot_z
    c = np.cos(angle)
    with np.errstate(divide="ignore"):
        r = np.where(c > 1e-6, gap / c, np.inf)
    return np.where(np.abs(r * np.sin(angle)) <= HALF_WIDTH - 20.0, r, np.inf)  # clear of the corners


ROBOTS = {"shipped": REPO / "deploy" / "innermodel" / "sim_robot.xml",
          "gualzru": REPO / "deploy" / "gualzru" / "sim_robot.xml"}


def drive_at(height: float, tmp_path, *, robot: str) -> dict:
    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump(world(height)))
    ls = sim_robot(tmp_path, world=str(path), wander=False, innermodel=ROBOTS[robot])
    scans: list[m.TLaserData] = []
    truth_t: list[int] = []
    truth_z: list[float] = []
    ls.bus.subscribe(keys.member_key("laserrgbd", "Laser", "pushLaserData"), lambda msg, _key: scans.append(msg))

    def on_truth(t: m.TGroundTruth) -> None:
        truth_t.append(t.header.stampNs)
        truth_z.append(float(t.robotZ))

    ls.bus.subscribe(keys.member_key("simulator", "Simulator", "pushGroundTruth"), lambda msg, _key: on_truth(msg))
    ls.start()
    base = ls.bus.proxy(DifferentialRobotPrx, "simulator")
    stopped_at = None
    for _ in range(150):  # up to 15 s
        z = truth_z[-1] if truth_z else 0.0
        if stopped_at is None and z + 250.0 >= FACE_Z - STOP_GAP - 100.0:  # 100 mm: what the deceleration adds
            base.stopBase()
            stopped_at = len(scans)
        elif stopped_at is None:
            base.setSpeedBase(adv=300.0, rot=0.0)
        ls.run(0.1)
        if stopped_at is not None and len(scans) > stopped_at + 20:
            break
    ls.close()
    assert stopped_at is not None, "the robot never reached the obstacle"
    return {"scans": scans, "truth_t": truth_t, "truth_z": truth_z, "stopped_at": stopped_at}


def z_at(run: dict, stamp_ns: int) -> float:
    i = min(bisect.bisect_left(run["truth_t"], stamp_ns), len(run["truth_t"]) - 1)
    return run["truth_z"][i]


@pytest.mark.slow
@pytest.mark.parametrize("height", [450.0, 150.0], ids=["box-450", "step-150"])
@pytest.mark.parametrize("robot", list(ROBOTS))
def test_no_beam_claims_free_space_where_the_obstacle_stands(tmp_path, height, robot):
    run = drive_at(height, tmp_path, robot=robot)
    scans = run["scans"]
    assert len(scans) > 100
    blind_seen = seen = 0
    first_seen = None
    closest = np.inf
    for k, scan in enumerate(scans):
        angle, dist = np.asarray(scan.angle, np.float64), np.asarray(scan.dist, np.float64)
        state, near = np.asarray(scan.state), np.asarray(scan.near, np.float64)
        z = z_at(run, scan.header.stampNs)
        r = face_range(angle, z)
        on = np.isfinite(r) & (r <= 3900.0)  # beams that cross the face within MaxRange (4000 mm)
        free = (state == m.BeamState.FREE) & (near <= r + 30.0) & (dist >= r + 30.0)
        free_before_hit = (state == m.BeamState.HIT) & (near <= r + 30.0) & (dist > r + 60.0)
        bad = on & (free | free_before_hit)
        assert not bad.any(), (f"scan {k} (robot at z {z:.0f}, face {FACE_Z - z:.0f} mm ahead): beams "
                               f"{np.flatnonzero(bad).tolist()} claim free space through the obstacle: states "
                               f"{state[bad].tolist()}, near {near[bad].round().tolist()}, "
                               f"dist {dist[bad].round().tolist()}, face at {r[bad].round().tolist()}")
        ahead = int(np.argmin(np.abs(angle)))
        reported = state[ahead] in (m.BeamState.HIT, m.BeamState.REMEMBERED) and abs(dist[ahead] - r[ahead]) < 80.0
        if reported and first_seen is None:
            first_seen = k
        seen += bool(reported)
        blind_seen += bool(reported and near[ahead] > 1200.0 or state[ahead] == m.BeamState.REMEMBERED)
        closest = min(closest, FACE_Z - z)
        if first_seen is not None and k <= run["stopped_at"]:
            assert reported, (f"scan {k}: the obstacle {r[ahead]:.0f} mm ahead is not reported "
                              f"(state {int(state[ahead])}, dist {dist[ahead]:.0f}, near {near[ahead]:.0f})")
    assert first_seen is not None and first_seen < len(scans) // 2, "the obstacle was never seen from afar"
    assert closest < 250.0 + STOP_GAP + 150.0  # the robot did close in, into the blind zone (< ~1.5 m)
    if robot == "gualzru":  # it was reported while under every ray: remembered
        assert blind_seen > 10
