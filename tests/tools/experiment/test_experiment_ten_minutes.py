"""Ten simulated minutes of arena5x5 (its two walkers, the shipped robot, R-ORM), goal after goal as
``rc-experiment arena5x5 --hours 0.1667`` gives them: at least 80 % reached and no collision at fault. The long
runs (2 and 8 hours, the figures in components/navigator/README.md) are documented commands, not tests."""

from __future__ import annotations

import pytest

from rclaser.tools.experiment.run import run


@pytest.mark.slow
def test_ten_simulated_minutes_of_arena5x5_reach_most_goals_with_no_collision_at_fault():
    out = run(world="arena5x5", hours=10 / 60, seed=0, progress=False)
    summary = {k: out[k] for k in ("reached", "goals", "collisions", "collisions_by", "people_bumps", "failures",
                                   "distance_m")}
    assert out["sim_seconds"] >= 600.0 and out["goals"] >= 10, summary  # it kept driving, goal after goal
    assert out["reached"] >= 0.8 * out["goals"], summary
    assert out["collisions"] == 0, summary
