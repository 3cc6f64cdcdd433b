"""The base guard of every base driver: the latched emergency stop and one commander at a time."""

from __future__ import annotations

import pytest

from rclaser.components.lib.base_guard import BaseGuard, CommandRefused


def guard(tmp_path=None, **kw) -> tuple[BaseGuard, list[str]]:
    counted: list[str] = []
    g = BaseGuard(estop_file=None if tmp_path is None else tmp_path / "estop.json", count=counted.append, **kw)
    return g, counted


def test_a_higher_rank_takes_the_base_over_and_a_lower_one_is_refused_while_it_commands():
    g, counted = guard(hold_s=1.0)
    g.admit("navigator", now_s=0.0)
    g.admit("navigator", now_s=0.1)
    assert g.owner == "navigator"
    g.admit("rc-teleop", now_s=0.2)                       # teleop over the navigator
    assert g.owner == "rc-teleop" and counted.count("base/handover") == 2
    with pytest.raises(CommandRefused, match="commanded by rc-teleop"):
        g.admit("navigator", now_s=0.5)
    with pytest.raises(CommandRefused, match="commanded by rc-teleop"):
        g.admit("ros2-bridge", now_s=0.6)                 # same rank as the navigator: refused too
    assert not g.stop_from("navigator", now_s=0.7)        # its stop would fight the owner: ignored
    assert counted.count("base/refused_owner") == 2 and counted.count("base/ignored_stop") == 1
    g.admit("navigator", now_s=1.3)                       # teleop silent > 1 s: released
    assert g.owner == "navigator"


def test_same_rank_commanders_do_not_fight_and_stop_base_releases():
    g, _ = guard(hold_s=1.0)
    g.admit("navigator", now_s=0.0)
    with pytest.raises(CommandRefused):
        g.admit("ros2-bridge", now_s=0.5)
    assert g.stop_from("navigator", now_s=0.6) and g.owner == ""
    g.admit("ros2-bridge", now_s=0.7)
    assert g.owner == "ros2-bridge"


def test_commanders_outside_every_rank_are_refused():
    g, counted = guard(commanders=["rc-teleop", "navigator"])
    with pytest.raises(CommandRefused, match="not one of this base's Commanders"):
        g.admit("stranger", now_s=0.0)
    with pytest.raises(CommandRefused):
        g.admit("", now_s=0.0)
    assert counted == ["base/refused_commander", "base/refused_commander"]


def test_the_emergency_stop_refuses_everyone_is_latched_on_disk_and_a_release_resumes_nothing(tmp_path):
    g, counted = guard(tmp_path)
    g.admit("navigator", now_s=0.0)
    assert g.set_estop(True, reason="test", caller="rc-estop")
    assert not g.set_estop(True)                          # already engaged: no change
    for who in ("rc-teleop", "navigator", ""):
        with pytest.raises(CommandRefused, match="emergency stop engaged"):
            g.admit(who, now_s=0.1)
    assert (tmp_path / "estop.json").exists()
    again, _ = guard(tmp_path)                            # a restarted driver comes back engaged
    assert again.estop and again.estop_reason == "test"
    with pytest.raises(CommandRefused):
        again.admit("rc-teleop", now_s=0.0)
    assert again.set_estop(False, caller="rc-estop") and not (tmp_path / "estop.json").exists()
    assert again.owner == ""                              # nobody holds it: it waits for a fresh command
    again.admit("navigator", now_s=0.2)
    assert guard(tmp_path)[0].estop is False
    assert "estop/engaged" in counted and counted.count("base/refused_estop") == 3


def test_commander_ranks_are_checked():
    with pytest.raises(ValueError, match="Commanders"):
        BaseGuard(commanders=["rc-teleop|", "navigator"])
