"""rc-front-door: start the main job (``bash deploy/main``) several times in a row, as a new user would, and say
whether the robot reached its first goal each time.

    rc-front-door [--runs 10] [--budget 30] [--seconds 90] [--logs DIR] [--free-ports]

Each run is ``rc-deploy up deploy/sim/robot.yaml --console`` (what ``bash deploy/main`` runs), read line by line:
the time from the start to the mission's first goal (``mission: goal 0: (x, z)``), to its verdict
(``mission: goal 0 reached after T s``), and every change of the navigator's state that it logged (``navigator:
state EXECUTING -> BLOCKED at ...: what blocks it``). A run passes when the first goal is reached within
``--budget`` seconds of being given; it is stopped (SIGINT, as Ctrl-C) a few seconds after the verdict or at
``--seconds``. One line per run, then one JSON
object on stdout; exit status 0 when every run passed, 1 otherwise. The whole log of each run goes to ``--logs``.
With ``--free-ports`` the run is the same deployment on free loopback ports (its router, sim-viewer's page, the
calibration panel: a copy of the file with absolute paths, in a temporary folder), so that it may run beside a
main job or another test.
"""

from __future__ import annotations

import argparse
import json
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
ROBOT = REPO / "deploy" / "sim" / "robot.yaml"
GIVEN = re.compile(r"mission: goal 0: \(")
VERDICT = re.compile(r"mission: goal 0 (reached|FAILED \((?P<why>[^)]*)\)) after (?P<t>[0-9.]+) s")
NAV_STATE = re.compile(r"navigator: (?P<what>state .*)$")
#: after the verdict, the run goes on this long (the next goals), s
AFTER_S = 3.0


@dataclass
class Run:
    """One start of the main job: times from the start (s; None: did not happen), the verdict on the first goal, the
    navigator's state changes it logged, the exit status of rc-deploy."""

    index: int
    goal_given_s: float | None = None
    verdict_s: float | None = None
    reached: bool = False
    reason: str = ""
    goal_s: float | None = None  #: from given to reached, as the mission measured it
    nav_lines: list[str] = field(default_factory=list)
    exit_status: int | None = None
    passed: bool = False


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def on_free_ports(robot: Path, folder: Path) -> Path:
    """A copy of deployment ``robot`` in ``folder`` whose router, sim-viewer page and calibration panel listen on free
    loopback ports, every relative path made absolute (the copy lives elsewhere); its path."""
    here = robot.parent.resolve()
    spec = yaml.safe_load(robot.read_text())
    copy = folder / robot.name

    def absolute(value: str) -> str:
        return str((here / value).resolve()) if (here / value).exists() else value

    spec["router"] = f"tcp/127.0.0.1:{_free_port()}"
    for key, value in list(spec.get("settings", {}).items()):
        if isinstance(value, str) and key.endswith("Path"):
            spec["settings"][key] = absolute(value)
    for entry in spec["components"]:
        if "conf" in entry:
            entry["conf"] = absolute(entry["conf"])
        if entry.get("command") == "sim-viewer":
            entry.setdefault("set", {})["Port"] = _free_port()
        args = [str(a) for a in entry.get("args", [])]
        for i, arg in enumerate(args):
            if arg == "--port" and i + 1 < len(args):
                args[i + 1] = str(_free_port())
            elif arg == robot.name:
                args[i] = str(copy)
            elif not arg.startswith("-"):
                args[i] = absolute(arg)
        if "args" in entry:
            entry["args"] = args
    copy.write_text(yaml.safe_dump(spec, sort_keys=False))
    return copy


def one_run(index: int, *, seconds: float, budget: float, log: Path | None, robot: Path = ROBOT) -> Run:
    """Start the deployment ``robot`` (the main job's) once, follow its output until the first goal's verdict (and
    AFTER_S more) or ``seconds``, stop it as Ctrl-C does."""
    run = Run(index)
    cmd = ["rc-deploy", "up", str(robot), "--console"]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO,
                            start_new_session=True)
    lines: list[str] = []
    done = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            now = time.monotonic() - t0
            if run.goal_given_s is None and GIVEN.search(line):
                run.goal_given_s = now
            m = VERDICT.search(line)
            if m and run.verdict_s is None:
                run.verdict_s, run.reached = now, m.group(1) == "reached"
                run.reason, run.goal_s = m.group("why") or "", float(m.group("t"))
            n = NAV_STATE.search(line)
            if n:
                run.nav_lines.append(f"{now:6.1f} s {n.group('what').strip()}")
        done.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    deadline = t0 + seconds
    while time.monotonic() < deadline and proc.poll() is None:
        if run.verdict_s is not None and time.monotonic() - t0 > run.verdict_s + AFTER_S:
            break
        time.sleep(0.1)
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    done.wait(timeout=10)
    run.exit_status = proc.returncode
    run.passed = run.reached and run.goal_s is not None and run.goal_s <= budget
    if log is not None:
        log.write_text("".join(lines))
    return run


def _line(run: Run, budget: float) -> str:
    if run.goal_given_s is None:
        return f"run {run.index}: FAILED: no goal given (the mission never started?)"
    if run.verdict_s is None:
        return (f"run {run.index}: FAILED: goal 0 given at {run.goal_given_s:.1f} s, no verdict by the end"
                + (f"; the navigator said: {run.nav_lines[-1]}" if run.nav_lines else ""))
    verdict = "reached" if run.reached else f"FAILED ({run.reason})"
    ok = "ok" if run.passed else f"FAILED (budget {budget:.0f} s)"
    return (f"run {run.index}: {ok}: goal 0 given {run.goal_given_s:.1f} s after the start, {verdict} after "
            f"{run.goal_s:.1f} s" + (f"; {len(run.nav_lines)} navigator state change(s)" if run.nav_lines else ""))


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog="rc-front-door", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=10, help="starts in a row (default 10)")
    parser.add_argument("--budget", type=float, default=30.0,
                        help="the first goal must be reached within this many seconds of being given (default 30)")
    parser.add_argument("--seconds", type=float, default=90.0,
                        help="a run that has no verdict by then is stopped and fails (default 90)")
    parser.add_argument("--logs", type=Path, default=None, help="write each run's whole output to DIR/run-N.log")
    parser.add_argument("--free-ports", action="store_true", help="the router, the viewer and the calibration panel "
                        "on free loopback ports (beside a main job already running, or in a test)")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.budget <= 0 or args.seconds <= 0:
        parser.error("--runs, --budget and --seconds must be positive")
    if args.logs is not None:
        args.logs.mkdir(parents=True, exist_ok=True)
    runs = []
    for i in range(args.runs):
        log = args.logs / f"run-{i}.log" if args.logs is not None else None
        with tempfile.TemporaryDirectory(prefix="rc-front-door-") as folder:
            robot = on_free_ports(ROBOT, Path(folder)) if args.free_ports else ROBOT
            run = one_run(i, seconds=args.seconds, budget=args.budget, log=log, robot=robot)
        runs.append(run)
        print(_line(run, args.budget), file=sys.stderr, flush=True)
        for what in run.nav_lines:
            print(f"    navigator at {what}", file=sys.stderr)
    passed = sum(r.passed for r in runs)
    print(json.dumps({"runs": len(runs), "passed": passed, "budget_s": args.budget,
                      "first_goal_s": [r.goal_s for r in runs],
                      "goal_given_after_start_s": [None if r.goal_given_s is None else round(r.goal_given_s, 1)
                                                   for r in runs],
                      "details": [asdict(r) for r in runs]}))
    return 0 if passed == len(runs) else 1


if __name__ == "__main__":
    sys.exit(main())
