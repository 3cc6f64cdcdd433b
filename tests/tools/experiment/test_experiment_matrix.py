"""Short lockstep runs of the whole simulated robot (rc-experiment's ``run``), the matrix
{R-ORM, VFH*} × {three RGBD cameras through laserrgbd, one 180° 2D laser with UnknownSpace free} × {arena5x5 with
no people, arena5x5 with its two walkers}: each reaches most of its goals with no at-fault collision (the laser
rows: none with anything a laser 300 mm up can see; a table top above it is the paper's point, measured by
rc-experiment, not asserted here). Runs are deterministic (the same code gives the same figures), so a failure
here is a change in behaviour, not noise."""

from __future__ import annotations

import pytest
import yaml

from rclaser.components.lib.world.loader import WORLDS_DIR
from rclaser.tools.experiment.run import run

#: what a 2D laser 300 mm above the floor cannot see: hitting one of these is not the laser navigator's fault
ABOVE_OR_BELOW_A_LASER = {"table_top", "pit"}
GOALS, SEED = 3, 11


@pytest.fixture(scope="module")
def static_arena(tmp_path_factory) -> str:
    """arena5x5 without its people, as a world file."""
    world = yaml.safe_load((WORLDS_DIR / "arena5x5.yaml").read_text())
    world.pop("people")
    world["name"] = "arena5x5-static"
    path = tmp_path_factory.mktemp("worlds") / "arena5x5-static.yaml"
    path.write_text(yaml.safe_dump(world))
    return str(path)


@pytest.mark.slow
@pytest.mark.parametrize("people", [False, True], ids=["static", "people"])
@pytest.mark.parametrize("sensor", ["rgbd", "laser"])
@pytest.mark.parametrize("navigator", ["rorm", "vfhstar"])
def test_the_robot_reaches_most_goals_with_no_collision_at_fault(navigator, sensor, people, static_arena):
    out = run(world="arena5x5" if people else static_arena, navigator=navigator, sensor=sensor, goals=GOALS,
              seed=SEED, progress=False, unknown="free" if sensor == "laser" else None)
    summary = {k: out[k] for k in ("reached", "goals", "collisions", "collisions_by", "people_bumps", "failures")}
    assert out["goals"] == GOALS and out["reached"] >= GOALS - 1, summary
    if sensor == "rgbd":
        assert out["collisions"] == 0, summary
    else:
        seen = {k: v for k, v in out["collisions_by"].items() if k not in ABOVE_OR_BELOW_A_LASER}
        assert not seen, summary
    assert out["settings"]["unknown_space"] == ("free" if sensor == "laser" else "blocked"), out["settings"]
