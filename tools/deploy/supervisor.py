"""The supervisor of one host of a deployment (``rc-deploy up FILE --host NAME``; ``rc-launch FILE``): the
host's Zenoh router, its components started by dependency and restarted with back-off, a log file each,
a reverse-order stop (``Supervisor``). What an operator sees of it: deploy/README.md, "rc-deploy".
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import zenoh

from rclaser.components.runtime import CommonBehaviorPrx, ProxyUnavailable, RemoteError
from rclaser.components.runtime.conf import ConfigError
from rclaser.components.runtime.deployment import ComponentEntry, Deployment, DeploymentError
from rclaser.components.runtime.session import SessionError, client_config, open_session
from rclaser.interfaces.codec import DecodeError

from ..bus import discover, remote
from .secure import component_zenoh_file, router_session_config, tool_session_config

#: how long a component has to stop after SIGTERM before it is killed, s
STOP_TIMEOUT_S = 5.0
#: restart back-off: first delay, cap, and the time up after which it is reset, s
BACKOFF_S, BACKOFF_MAX_S, BACKOFF_RESET_S = 1.0, 30.0, 30.0


def state_dir(dep: Deployment) -> Path:
    """Where a deployment's logs and state files go: ``$XDG_STATE_HOME/rclaser/<file stem>`` (default
    ``~/.local/state/rclaser/<file stem>``)."""
    base = Path(os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state")
    return base / "rclaser" / (dep.robot or dep.path.stem)


def command_path(name: str) -> str:
    """The console script ``name`` of this environment; DeploymentError if it is not installed."""
    exe = Path(sys.executable).parent / name
    if exe.exists():
        return str(exe)
    found = shutil.which(name)
    if not found:
        raise DeploymentError(f"no such command {name!r} (is the project installed in this environment?)")
    return found


def component_argv(dep: Deployment, entry: ComponentEntry, *, host: str = "") -> list[str]:
    """The command line a supervisor runs a component (or tool) of ``dep`` with, on ``host``:
    ``COMMAND CONF --deployment FILE [--set KEY=VALUE ...]`` (a tool: ``COMMAND ARGS`` and the bus options,
    run in the file's folder; with the secure profile logged in as the operator, a component as its host)."""
    router = dep.router_of(entry)
    if entry.is_tool:
        bus = ["--connect", router, "--no-scouting"] if router else []
        if dep.secure is not None:
            bus += ["--secure", str(dep.secure), "--user", "operator"]
        return [command_path(entry.command), *entry.args, *bus, *(["--robot", dep.robot] if dep.robot else [])]
    sets = [f"--set={e.key}={e.value}" for e in entry.overrides]
    login = component_zenoh_file(dep, host=host or entry.host, folder=state_dir(dep))
    if login is not None:
        sets.append(f"--set=Zenoh.Config={login}")
    if router:
        sets.append(f"--set=Zenoh.Connect={router}")
    if host:
        sets.append(f"--set=HostName={host}")
    return [command_path(entry.command), str(entry.conf), "--deployment", str(dep.path), *sets]


@dataclass
class Child:
    """One supervised component."""

    entry: ComponentEntry
    name: str
    argv: list[str]
    log_path: Path | None
    proc: subprocess.Popen | None = None
    log: IO | None = None
    restarts: int = 0
    crashes: int = 0
    not_before: float = 0.0
    backoff_s: float = BACKOFF_S
    started_at: float = 0.0
    done: bool = False          # exited and not to be restarted
    waiting_said: bool = False
    exits: list[int] = field(default_factory=list)


def print_status(session: zenoh.Session, say: Callable[[str], None]) -> None:
    """One line per component on the bus: state and its busiest counters."""
    for name in sorted({p.component for p in discover(session)}):
        try:
            st = remote(session, CommonBehaviorPrx, name, timeout_s=1.0).getState()
        except (ProxyUnavailable, RemoteError, DecodeError) as exc:
            say(f"[status] {name}: unreachable ({exc})")
            continue
        top = sorted(st.counters().items(), key=lambda kv: -kv[1][1])[:4]
        rates = ", ".join(f"{k} {c} ({r:.1f}/s)" for k, (c, r) in top)
        scan = ", ".join(f"{k.removeprefix('scan/')} {v:g}" for k, v in st.gauge_values().items()
                         if k.startswith("scan/"))
        say(f"[status] {name}: {st.state}, up {st.uptimeS:.0f} s on {st.host}; {rates}{'; ' + scan if scan else ''}")


class Supervisor:
    """Runs one host's components: the host's Zenoh router (the deployment's ``router``, or
    ``hosts.NAME.router`` linked to the routers of ``hosts.NAME.links``), each component started once those
    it ``requires`` are alive on the bus, as ``COMMAND CONF --deployment FILE --set HostName=NAME ...`` in its
    own process group, restarted per its ``restart`` policy with back-off, stopped in reverse start order
    (the timings and the logs: deploy/README.md, "rc-deploy"). A state file (``<state dir>/<host>.json``:
    the supervisor's and the components' process ids) lets ``rc-deploy down`` find them.
    """

    def __init__(self, dep: Deployment, names: list[str], *, host: str = "", console: bool = False,
                 log_dir: Path | None = None, prefix: str = "[deploy]", with_optional: tuple[str, ...] = ()) -> None:
        self.dep, self.host, self.console, self.prefix = dep, host, console, prefix
        self.stop = threading.Event()
        self.dir = state_dir(dep)
        self.log_dir = log_dir or self.dir / (host or "local")
        by_entry = dict(zip(dep.components, names, strict=True))
        self.children = [Child(e, by_entry[e], self._argv(e), None if console else self.log_dir / f"{by_entry[e]}.log")
                         for e in dep.on_host(host or None) if not e.optional or by_entry[e] in with_optional]
        self.started: list[Child] = []   # in start order (stopped in reverse)
        self.failed = False

    def say(self, text: str) -> None:
        print(f"{self.prefix} {text}", flush=True)

    def _argv(self, entry: ComponentEntry) -> list[str]:
        return component_argv(self.dep, entry, host=self.host)

    # ------------------------------------------------------------------ processes
    def _start(self, child: Child, now: float) -> None:
        if child.log_path is not None:
            child.log_path.parent.mkdir(parents=True, exist_ok=True)
            if child.log is None:
                child.log = open(child.log_path, "ab", buffering=0)  # noqa: SIM115 - kept open while it runs
            child.log.write(f"---- {time.strftime('%Y-%m-%d %H:%M:%S')} {self.prefix} start "
                            f"{' '.join(child.argv)}\n".encode())
        out = child.log if child.log is not None else None
        # its own process group: a Ctrl-C in the terminal reaches the supervisor only, which then
        # stops the components one by one in reverse order
        child.proc = subprocess.Popen(child.argv, process_group=0, stdout=out, stderr=out,
                                      cwd=self.dep.path.parent if child.entry.is_tool else None)
        child.started_at = now
        if child not in self.started:
            self.started.append(child)
        where = f", log {child.log_path}" if child.log_path else ""
        again = f" (restart {child.restarts})" if child.restarts else ""
        what = " ".join(child.entry.args) if child.entry.is_tool else child.entry.conf
        self.say(f"started {child.name}: {child.entry.command} {what} (pid {child.proc.pid}){again}{where}")
        self._write_state()

    def _reap(self, child: Child, now: float) -> None:
        code = child.proc.returncode
        child.exits.append(code)
        child.proc = None
        restart = child.entry.restart == "always" or (child.entry.restart == "on-failure" and code != 0)
        if code != 0:
            child.crashes += 1
            self.failed = True
        if not restart:
            child.done = True
            policy = "" if code == 0 else f" (restart: {child.entry.restart})"
            self.say(f"{child.name} exited with status {code}{policy}")
            return
        if now - child.started_at >= BACKOFF_RESET_S:
            child.backoff_s = BACKOFF_S
        child.not_before = now + child.backoff_s
        child.restarts += 1
        self.say(f"{child.name} exited with status {code}: restart {child.restarts} in {child.backoff_s:g} s")
        child.backoff_s = min(child.backoff_s * 2, BACKOFF_MAX_S)
        child.waiting_said = False

    def _write_state(self) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        doc = {"pid": os.getpid(), "deployment": str(self.dep.path), "host": self.host,
               "components": {c.name: c.proc.pid for c in self.started if c.proc is not None}}
        tmp = self.state_file.with_suffix(".tmp")
        tmp.write_text(json.dumps(doc))
        tmp.replace(self.state_file)

    @property
    def state_file(self) -> Path:
        return self.dir / f"{self.host or 'local'}.json"

    def stop_all(self) -> None:
        """SIGTERM each running component in reverse start order, waiting for each before the next;
        SIGKILL after STOP_TIMEOUT_S."""
        for child in reversed(self.started):
            proc = child.proc
            if proc is None:
                continue
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
            try:
                code = proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait()
                self.say(f"{child.name} did not stop in {STOP_TIMEOUT_S:g} s: killed")
            if code != 0:
                self.failed = True
            child.proc = None
        for child in self.children:
            if child.log is not None:
                child.log.close()

    # ------------------------------------------------------------------ the loop
    def run(self, *, seconds: float | None = None) -> int:
        """Run until stopped; returns the exit status (0 clean, 1 a component failed, 2 no router)."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: self.stop.set())
        host = self.dep.host(self.host) if self.dep.hosts else None
        router = host.router if host else self.dep.router
        try:
            if router:
                links = [self.dep.host(h).router for h in host.links] if host else []
                router_session = open_session(router_session_config(self.dep, listen=router, connect=links,
                                                                    host=self.host))
                bus = open_session(tool_session_config(self.dep, connect=[router], user=self.host or "local"))
            else:
                router_session = None
                bus = open_session(client_config(scouting=True, namespace=self.dep.robot))
        except (SessionError, DeploymentError, ConfigError) as exc:
            hint = " -- stop it, or choose another port with --router tcp/127.0.0.1:PORT" \
                if router and "already in use" in str(exc) else ""
            print(f"rc-deploy: {exc}{hint}", file=sys.stderr)
            return 2
        if not self.console:
            self.say(f"logs in {self.log_dir}")
        try:
            self._loop(bus, seconds)
        finally:
            self.say("stopping, in reverse start order")
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, signal.SIG_IGN)  # a second Ctrl-C must not cut the orderly stop short
            self.stop_all()
            self.state_file.unlink(missing_ok=True)
            bus.close()
            if router_session is not None:
                router_session.close()
            summary = ", ".join(f"{c.name} {c.restarts}" for c in self.children if c.restarts)
            if summary:
                self.say(f"restarts: {summary}")
        return 1 if self.failed else 0

    def _loop(self, bus: zenoh.Session, seconds: float | None) -> None:
        t0 = next_status = next_look = time.monotonic()
        alive: set[str] = set()
        while not self.stop.is_set():
            now = time.monotonic()
            if seconds is not None and now - t0 >= seconds:
                return
            for child in self.children:
                if child.proc is not None and child.proc.poll() is not None:
                    self._reap(child, now)
                    self._write_state()
            pending = [c for c in self.children if c.proc is None and not c.done and now >= c.not_before]
            if pending and (now >= next_look or not any(c.entry.requires for c in pending)):
                if any(c.entry.requires for c in pending):
                    alive = {p.component for p in discover(bus, timeout_s=0.5)}
                    next_look = time.monotonic() + 0.5
                for child in pending:
                    missing = [r for r in child.entry.requires if r not in alive]
                    if missing:
                        if not child.waiting_said:
                            self.say(f"{child.name} waits for {', '.join(missing)}")
                            child.waiting_said = True
                        continue
                    self._start(child, time.monotonic())
            if self.dep.status_every_s and now >= next_status + self.dep.status_every_s:
                next_status = now
                print_status(bus, self.say)
            self.stop.wait(0.2)
