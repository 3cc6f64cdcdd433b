"""Shared test helpers: the shared data folder, free ports, component processes."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


def shared(*parts: str) -> Path:
    """A path under ../shared, or skip the test with a clear message if it is absent."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not found: {path} (the ../shared folder is absent)")
    return path


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def client_session(port: int) -> zenoh.Session:
    """A peer session connecting to 127.0.0.1:port (scouting off, 1 s lease): the test's client."""
    zc = zenoh.Config()
    zc.insert_json5("mode", '"peer"')
    zc.insert_json5("scouting/multicast/enabled", "false")
    zc.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{port}"]')
    zc.insert_json5("transport/link/tx/lease", "1000")
    return zenoh.open(zc)


def start_component(module: str, conf: Path, *, log: Path) -> subprocess.Popen:
    """Start ``python -m <module> <conf>`` with its stderr in ``log``."""
    fh = open(log, "wb")  # noqa: SIM115 - closed by the OS with the process
    return subprocess.Popen([sys.executable, "-m", module, str(conf)], stdout=fh, stderr=subprocess.STDOUT,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))


def wait_for(predicate, *, timeout: float = 10.0, step: float = 0.02):
    """Poll ``predicate()`` until it returns a truthy value or ``timeout`` s pass."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(step)
    return predicate()


def stop_processes(procs, *, timeout: float = 10.0) -> None:
    """SIGTERM every process still running, wait for each (up to ``timeout`` s), kill what is left."""
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
    for proc in procs:
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
