"""rc-launch: bad launch files exit 2; a launch starts components, shows them, stops them cleanly."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import free_port, shared


def run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rclaser.tools.launch", *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize("text, message", [
    ("components: []\n", "expected a non-empty list"),
    ("components:\n  - command: laser-replay\n    conf: nope.conf\n", "components[0].conf: no such file"),
    ("routr: x\ncomponents: []\n", "unknown key(s) routr"),
    ("components: [\n", "cannot read"),
    ("components:\n  - command: no-such-cmd\n    conf: a.conf\n", "no such command 'no-such-cmd'"),
])
def test_bad_launch_files_exit_2(tmp_path, text, message):
    (tmp_path / "a.conf").write_text("")
    f = tmp_path / "l.yaml"
    f.write_text(text)
    out = run(str(f))
    assert out.returncode == 2 and message in out.stderr


def test_launch_starts_shows_and_stops(tmp_path):
    log = shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl")
    port = free_port()
    (tmp_path / "laser.conf").write_text(
        f"Name = laserA\nLogPath = {log}\nPeriod = 100\nZenoh.Connect = tcp/127.0.0.1:{port}\n"
        "Zenoh.Scouting = false\n")
    (tmp_path / "l.yaml").write_text(
        f"router: tcp/127.0.0.1:{port}\nstatus_every_s: 1.5\ncomponents:\n"
        "  - command: laser-replay\n    conf: laser.conf\n")
    out = run(str(tmp_path / "l.yaml"), "--seconds", "5")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "[status] laserA: Running" in out.stdout
    assert "published/Laser/pushLaserData" in out.stdout
    assert "laserA: stopped" in out.stderr
