"""The path over the local map (``planner.py``) on hand-built maps with a known answer, and BARN's rules on a crafted
BARN file: an open corridor is crossed by the lockstep robot and scored as BARN scores it, a walled-off goal times
out."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rclaser.components.lib.robot import LocalMapSnapshot
from rclaser.components.navigator.planner import PlanParams, costmap, plan
from rclaser.interfaces.messages.localmap import FREE, OCCUPIED, UNKNOWN

RES = 50.0
SIDE = 160


def snapshot(state: np.ndarray) -> LocalMapSnapshot:
    return LocalMapSnapshot(t_s=0.0, pose=(0.0, 0.0, 0.0), origin=(-SIDE * RES / 2, -SIDE * RES / 2), resolution=RES,
                            state=state, free_for_ms=np.full(state.shape, 65535, np.uint16))


def box(state: np.ndarray, x0: float, x1: float, z0: float, z1: float, value: int = OCCUPIED) -> None:
    o = SIDE * RES / 2
    state[int((z0 + o) // RES):int((z1 + o) // RES) + 1, int((x0 + o) // RES):int((x1 + o) // RES) + 1] = value


def test_a_u_of_boxes_between_the_robot_and_its_goal_is_gone_around():
    """The reactive trap: a U open towards the robot, the goal behind its bottom. The path leaves the U and keeps
    the safety distance from every box."""
    st = np.full((SIDE, SIDE), FREE, np.uint8)
    box(st, -1000, 1000, 1000, 1100)  # the bottom of the U, across the way
    box(st, -1100, -1000, -200, 1100)  # its arms, towards the robot
    box(st, 1000, 1100, -200, 1100)
    p = plan(snapshot(st), start=(0.0, 0.0), target=(0.0, 2500.0))
    assert p is not None and p.to_target
    assert float(np.max(np.abs(p.path[:, 0]))) > 1100  # out past an arm
    # every point of the path at least the half width + SafetyDistance from the boxes (their cells' edges)
    occ = np.argwhere(st == OCCUPIED)
    centres = np.stack([(occ[:, 1] + 0.5) * RES - SIDE * RES / 2, (occ[:, 0] + 0.5) * RES - SIDE * RES / 2], 1)
    gaps = np.min(np.hypot(p.path[:, None, 0] - centres[None, :, 0], p.path[:, None, 1] - centres[None, :, 1]), 1)
    assert float(gaps[5:].min()) >= 250 + 100 - RES  # (cell centres: within half a cell of the box's edge)
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p.path, axis=0).T))])
    k = int(np.argmin(np.hypot(p.path[:, 0] - p.carrot[0], p.path[:, 1] - p.carrot[1])))
    assert abs(along[k] - PlanParams().lookahead) <= 2 * RES


def test_a_passage_narrower_than_the_safety_rule_allows_is_not_planned_through():
    st = np.full((SIDE, SIDE), FREE, np.uint8)
    box(st, -4000, -330, 1000, 1100)  # a wall across the map with a 660 mm gap: < 500 + 2 x 100 + a cell each side
    box(st, 330, 3999, 1000, 1100)
    p = plan(snapshot(st), start=(0.0, 0.0), target=(0.0, 2500.0))
    assert p is not None and not p.to_target  # walled off for this robot: it goes as near as it can
    wide = np.full((SIDE, SIDE), FREE, np.uint8)
    box(wide, -4000, -450, 1000, 1100)
    box(wide, 450, 3999, 1000, 1100)
    q = plan(snapshot(wide), start=(0.0, 0.0), target=(0.0, 2500.0))
    assert q is not None and q.to_target and float(np.max(np.abs(q.path[:, 0]))) < 200  # straight through


def test_unknown_space_is_crossed_at_a_cost_and_a_target_outside_the_map_is_approached():
    st = np.full((SIDE, SIDE), FREE, np.uint8)
    box(st, -400, 400, 800, 1600, UNKNOWN)  # an unseen patch straight ahead
    c = costmap(snapshot(st), PlanParams())
    o = SIDE * RES / 2
    assert c[int((1200 + o) // RES), int(o // RES)] > c[int((200 + o) // RES), int(o // RES)]
    p = plan(snapshot(st), start=(0.0, 0.0), target=(0.0, 20000.0))  # 20 m: far outside the 8 m map
    assert p is not None and not p.to_target
    assert p.path[-1][1] > 3500  # to the map's far edge, towards the target
    assert plan(snapshot(st), start=(9000.0, 0.0), target=(0.0, 1000.0)) is None  # a start outside the map


def test_a_robot_in_a_tight_spot_plans_its_way_out():
    """Obstacles 150 mm from the sides (inside the safety distance): lethal elsewhere, not near the start."""
    st = np.full((SIDE, SIDE), FREE, np.uint8)
    box(st, -450, -400, -600, 600)
    box(st, 400, 450, -600, 600)
    p = plan(snapshot(st), start=(0.0, 0.0), target=(0.0, 2500.0))
    assert p is not None and p.to_target


# ---------------------------------------------------------------------------------------------- BARN's rules
def barn_file(tmp_path, worlds: dict[str, list]) -> str:
    """A BARN worlds file in the shared file's format: the real start and goal, crafted obstacles."""
    data = {"source": "crafted for a test", "units": "metres", "obstacle": {"shape": "cylinder", "radius": 0.075,
                                                                             "height": 1.0},
            "start": [-2.25, 3.0, 1.57], "goal": [-2.25, 13.0], "rules": "BARN's",
            "worlds": worlds, "reference_path_length_m": {k: 10.0 for k in worlds}}
    path = tmp_path / "barn_crafted.json"
    path.write_text(json.dumps(data))
    return str(path)


def corridor() -> list[list[float]]:
    """BARN's corridor walls (x = -4.425 and -0.075 m, y 0..9.6 m) and its back row, nothing inside."""
    ys = np.arange(0.075, 9.6, 0.15)
    xs = np.arange(-4.425, 0.0, 0.15)
    return [[-4.425, float(y)] for y in ys] + [[-0.075, float(y)] for y in ys] + [[float(x), 0.075] for x in xs]


def test_barn_score_is_barns_formula():
    from rclaser.tools.experiment.barn import barn_score

    assert barn_score(success=True, time_s=10.0, t_opt_s=5.0) == pytest.approx(0.5)  # at 2 t_opt: 1/2
    assert barn_score(success=True, time_s=4.0, t_opt_s=5.0) == pytest.approx(0.5)  # faster is clipped to 2 t_opt
    assert barn_score(success=True, time_s=100.0, t_opt_s=5.0) == pytest.approx(1 / 8)  # slower: to 8 t_opt
    assert barn_score(success=False, time_s=10.0, t_opt_s=5.0) == 0.0


@pytest.mark.slow
def test_an_open_barn_corridor_is_crossed_and_a_walled_off_goal_times_out(tmp_path):
    from rclaser.tools.experiment.barn import run_barn

    walled = corridor() + [[float(x), 9.525] for x in np.arange(-4.425, 0.0, 0.15)]  # closed at the far end too
    path = barn_file(tmp_path, {"0": corridor(), "1": walled})
    ok = run_barn(f"barn:{path}#0")
    assert ok["success"] and not ok["collision"] and not ok["timeout"], ok["goal_results"]
    assert ok["t_opt_s"] == pytest.approx(5.0)
    expected = 5.0 / min(max(ok["time_s"], 10.0), 40.0)
    assert ok["barn_score"] == pytest.approx(expected, abs=1e-3)
    assert ok["settings"]["robot"].endswith("jackal.xml") and ok["collisions"] == 0
    assert 9.0 <= ok["distance_m"] <= 14.0  # 10 m to within 1 m of the goal, give or take
    shut = run_barn(f"barn:{path}#1")
    assert not shut["success"] and shut["timeout"] and not shut["collision"]
    assert shut["time_s"] == pytest.approx(100.0, abs=1.0) and shut["barn_score"] == 0.0
    assert math.isfinite(shut["wall_seconds"])
