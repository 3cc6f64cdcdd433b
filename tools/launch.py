"""rc-launch: start a set of components from a YAML launch file, show their state, stop them.

    rc-launch deploy/local.yaml [--seconds N]

The launch file (YAML; paths relative to it):

    router: tcp/127.0.0.1:7447     # optional: run a Zenoh router here (the confs connect to it)
    status_every_s: 10             # optional: print each component's counters this often (0 = never)
    components:
      - command: laser-replay      # a console script of this project
        conf: conf/laser-replay.conf

Ctrl-C (or SIGTERM, or --seconds) stops every component with SIGTERM, then SIGKILL after
5 s. Exit status: 0 if every component stopped cleanly, 1 if one failed, 2 for a bad file.
"""

from __future__ import annotations

import argparse
import json
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml
import zenoh

from ..components.runtime.rpc import Proxy, ProxyUnavailable, RemoteError
from ..interfaces.codec import DecodeError
from ..interfaces.idsl import COMMON_BEHAVIOR
from .status import discover


class LaunchError(ValueError):
    """A launch file that cannot be used (names the file and key)."""


@dataclass(frozen=True)
class Launch:
    """A checked launch file."""

    path: Path
    router: str
    status_every_s: float
    components: tuple[tuple[str, Path], ...]


def load_launch(path: str | Path) -> Launch:
    """Read and check a launch file; LaunchError naming file and key."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise LaunchError(f"{path}: cannot read: {exc}") from None
    if not isinstance(doc, dict):
        raise LaunchError(f"{path}: expected a mapping at the top")
    unknown = set(doc) - {"router", "status_every_s", "components"}
    if unknown:
        raise LaunchError(f"{path}: unknown key(s) {', '.join(sorted(unknown))}")
    comps = doc.get("components")
    if not isinstance(comps, list) or not comps:
        raise LaunchError(f"{path}: components: expected a non-empty list")
    out = []
    for i, item in enumerate(comps):
        where = f"{path}: components[{i}]"
        if not isinstance(item, dict) or set(item) - {"command", "conf"} or "command" not in item:
            raise LaunchError(f"{where}: expected {{command: NAME, conf: FILE}}")
        conf = (path.parent / str(item.get("conf", ""))).resolve()
        if not conf.is_file():
            raise LaunchError(f"{where}.conf: no such file {conf}")
        out.append((str(item["command"]), conf))
    every = doc.get("status_every_s", 10)
    if not isinstance(every, int | float) or every < 0:
        raise LaunchError(f"{path}: status_every_s: expected a number >= 0")
    return Launch(path, str(doc.get("router", "") or ""), float(every), tuple(out))


def _command(name: str) -> list[str]:
    exe = Path(sys.executable).parent / name
    if exe.exists():
        return [str(exe)]
    found = shutil.which(name)
    if not found:
        raise LaunchError(f"no such command {name!r} (is the project installed in this environment?)")
    return [found]


def print_status(session: zenoh.Session) -> None:
    """One line per component: state and its busiest counters."""
    for name in sorted({p.component for p in discover(session)}):
        try:
            st = Proxy(session, COMMON_BEHAVIOR, name, timeout_s=1.0).getState()
        except (ProxyUnavailable, RemoteError, DecodeError) as exc:
            print(f"[status] {name}: unreachable ({exc})", flush=True)
            continue
        top = sorted(st.counters().items(), key=lambda kv: -kv[1][1])[:4]
        rates = ", ".join(f"{k} {c} ({r:.1f}/s)" for k, (c, r) in top)
        scan = ", ".join(f"{k.removeprefix('scan/')} {v:g}" for k, v in st.gauge_values().items()
                         if k.startswith("scan/"))
        print(f"[status] {name}: {st.state}, up {st.uptimeS:.0f} s; {rates}{'; ' + scan if scan else ''}", flush=True)


def run_launch(launch: Launch, *, seconds: float | None) -> int:
    """Start everything, wait for a stop, stop everything; returns the exit status."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    zc = zenoh.Config()
    zc.insert_json5("scouting/multicast/enabled", "false")
    if launch.router:
        zc.insert_json5("mode", '"router"')
        zc.insert_json5("listen/endpoints", json.dumps([launch.router]))
    procs: list[tuple[str, subprocess.Popen]] = []
    with zenoh.open(zc) as session:
        for command, conf in launch.components:
            proc = subprocess.Popen([*_command(command), str(conf)])
            procs.append((command, proc))
            print(f"[launch] started {command} {conf} (pid {proc.pid})", flush=True)
        t0 = next_status = time.monotonic()
        failed = False
        while not stop.is_set():
            if seconds is not None and time.monotonic() - t0 >= seconds:
                break
            for command, proc in procs:
                if proc.poll() is not None and proc.returncode != 0 and not getattr(proc, "_reported", False):
                    print(f"[launch] {command} exited with status {proc.returncode}", flush=True)
                    proc._reported = True  # type: ignore[attr-defined]
                    failed = True
            if launch.status_every_s and time.monotonic() >= next_status + launch.status_every_s:
                next_status = time.monotonic()
                print_status(session)
            stop.wait(0.2)
        print("[launch] stopping", flush=True)
        for _, proc in procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for command, proc in procs:
            try:
                code = proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait()
                print(f"[launch] {command} did not stop in 5 s: killed", flush=True)
            failed |= code != 0
    return 1 if failed else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog="rc-launch", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("launch", help="the YAML launch file")
    parser.add_argument("--seconds", type=float, default=None, help="stop after this many seconds")
    args = parser.parse_args(argv)
    try:
        launch = load_launch(args.launch)
        for command, _ in launch.components:
            _command(command)
    except LaunchError as exc:
        print(f"rc-launch: {exc}", file=sys.stderr)
        return 2
    return run_launch(launch, seconds=args.seconds)


if __name__ == "__main__":
    sys.exit(main())
