"""rc-launch: start the components of a deployment file as processes, show their state, stop them.

    rc-launch deploy/local.yaml [--seconds N] [--router tcp/127.0.0.1:PORT]

The deployment file (``components/runtime/deployment.py`` documents it; the lockstep runner
reads the same file) names the components in start order with their ``.conf`` files, the
settings they share and an optional Zenoh router, which rc-launch runs and every component
connects to. Each component is started as ``COMMAND CONF --deployment FILE`` (plus ``--set``
for its own overrides), so a component started by hand that way behaves the same.

Ctrl-C (or SIGTERM, or --seconds) stops the components in reverse start order -- the
commanders before the base, so each can leave things safe -- each with SIGTERM, then SIGKILL
after 5 s. Exit status: 0 if every component stopped cleanly, 1 if one failed, 2 for a bad
file or a router that cannot listen (its address already in use: another robot running?).
"""

from __future__ import annotations

import argparse
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import zenoh

from rclaser.components.runtime import CommonBehaviorPrx, ProxyUnavailable, RemoteError
from rclaser.components.runtime.deployment import Deployment, DeploymentError, check_deployment, load_deployment
from rclaser.components.runtime.session import SessionError, client_config, open_session, router_config
from rclaser.interfaces.codec import DecodeError

from .bus import discover, remote

#: how long a component has to stop after SIGTERM before it is killed, s
STOP_TIMEOUT_S = 5.0


def command_path(name: str) -> str:
    """The console script ``name`` of this environment; DeploymentError if it is not installed."""
    exe = Path(sys.executable).parent / name
    if exe.exists():
        return str(exe)
    found = shutil.which(name)
    if not found:
        raise DeploymentError(f"no such command {name!r} (is the project installed in this environment?)")
    return found


def print_status(session: zenoh.Session) -> None:
    """One line per component: state and its busiest counters."""
    for name in sorted({p.component for p in discover(session)}):
        try:
            st = remote(session, CommonBehaviorPrx, name, timeout_s=1.0).getState()
        except (ProxyUnavailable, RemoteError, DecodeError) as exc:
            print(f"[status] {name}: unreachable ({exc})", flush=True)
            continue
        top = sorted(st.counters().items(), key=lambda kv: -kv[1][1])[:4]
        rates = ", ".join(f"{k} {c} ({r:.1f}/s)" for k, (c, r) in top)
        scan = ", ".join(f"{k.removeprefix('scan/')} {v:g}" for k, v in st.gauge_values().items()
                         if k.startswith("scan/"))
        print(f"[status] {name}: {st.state}, up {st.uptimeS:.0f} s; {rates}{'; ' + scan if scan else ''}", flush=True)


def stop_in_reverse(procs: list[tuple[str, subprocess.Popen]], *, timeout_s: float = STOP_TIMEOUT_S) -> bool:
    """SIGTERM each running process in reverse start order, waiting for each before the next;
    SIGKILL after ``timeout_s``. True if every one exited 0."""
    clean = True
    for command, proc in reversed(procs):
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            code = proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
            print(f"[launch] {command} did not stop in {timeout_s:g} s: killed", flush=True)
        clean &= code == 0
    return clean


def run_launch(dep: Deployment, *, seconds: float | None) -> int:
    """Start everything, wait for a stop, stop everything in reverse order; returns the exit status."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    zc = router_config(dep.router) if dep.router else client_config(scouting=False)
    try:
        session = open_session(zc)
    except SessionError as exc:
        hint = " -- stop it, or choose another port with --router tcp/127.0.0.1:PORT" if dep.router else ""
        print(f"rc-launch: {exc}{hint}", file=sys.stderr)
        return 2
    procs: list[tuple[str, subprocess.Popen]] = []
    failed = False
    with session:
        try:
            for entry in dep.components:
                sets = [f"--set={e.key}={e.value}" for e in entry.overrides]
                if dep.router:
                    sets.append(f"--set=Zenoh.Connect={dep.router}")
                # its own process group: a Ctrl-C in the terminal reaches rc-launch only, which then
                # stops the components one by one in reverse order
                proc = subprocess.Popen([command_path(entry.command), str(entry.conf), "--deployment", str(dep.path),
                                         *sets], process_group=0)
                procs.append((entry.command, proc))
                print(f"[launch] started {entry.command} {entry.conf} (pid {proc.pid})", flush=True)
            t0 = next_status = time.monotonic()
            while not stop.is_set():
                if seconds is not None and time.monotonic() - t0 >= seconds:
                    break
                for command, proc in procs:
                    if proc.poll() is not None and proc.returncode != 0 and not getattr(proc, "_reported", False):
                        print(f"[launch] {command} exited with status {proc.returncode}", flush=True)
                        proc._reported = True  # type: ignore[attr-defined]
                        failed = True
                if dep.status_every_s and time.monotonic() >= next_status + dep.status_every_s:
                    next_status = time.monotonic()
                    print_status(session)
                stop.wait(0.2)
        finally:
            print("[launch] stopping, in reverse start order", flush=True)
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, signal.SIG_IGN)  # a second Ctrl-C must not cut the orderly stop short
            failed |= not stop_in_reverse(procs)
    return 1 if failed else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog="rc-launch", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("deployment", help="the deployment YAML file")
    parser.add_argument("--seconds", type=float, default=None, help="stop after this many seconds")
    parser.add_argument("--router", default=None, help="run the router on this endpoint instead of the file's "
                        "(e.g. tcp/127.0.0.1:7448 when another robot holds 7447)")
    args = parser.parse_args(argv)
    try:
        dep = load_deployment(args.deployment)
        if args.router:
            dep = replace(dep, router=args.router)
        for entry in dep.components:
            command_path(entry.command)
        check_deployment(dep)
    except DeploymentError as exc:
        print(f"rc-launch: {exc}", file=sys.stderr)
        return 2
    return run_launch(dep, seconds=args.seconds)


if __name__ == "__main__":
    sys.exit(main())
