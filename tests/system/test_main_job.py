"""The front door: ``bash deploy/main``'s robot (deploy/sim/robot.yaml, every component a real process on a real
router, on free ports so that a main job may run beside it) started once by ``rc-front-door``, as a new user starts
it: the mission's first goal is reached within 30 s
of being given, and the navigator logged its changes of state. Ten starts in a row: ``rc-front-door --runs 10``
(README, outside the test suite)."""

import json
import subprocess
import sys

import pytest

from helpers import REPO


@pytest.mark.slow
def test_the_main_job_reaches_its_first_goal(tmp_path):
    out = subprocess.run([sys.executable, "-m", "rclaser.tools.deploy.front_door", "--runs", "1", "--seconds", "180",
                          "--free-ports", "--logs", str(tmp_path)],
                         capture_output=True, text=True, timeout=300, cwd=REPO)
    log = (tmp_path / "run-0.log").read_text() if (tmp_path / "run-0.log").exists() else ""
    assert out.returncode == 0, out.stderr[-2000:] + log[-6000:]
    result = json.loads(out.stdout)
    assert result["passed"] == 1 and result["first_goal_s"][0] <= 30.0, result
    assert "navigator: state IDLE -> EXECUTING" in log, "the navigator logged no change of state"
    assert "Traceback" not in log, log[-6000:]
