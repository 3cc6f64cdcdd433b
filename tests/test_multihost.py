"""Two hosts in network namespaces joined by a veth pair: a laptop whose link dies silently
is noticed within about a second (Zenoh.LeaseMs = 1000, the default).

Needs root and iproute2 (CI runs as root); skipped with a message otherwise. Shared memory
is disabled: it would cross namespaces through /dev/shm.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
import uuid

import pytest

from helpers import shared, wait_for

HOST_A, HOST_B = "10.231.0.1", "10.231.0.2"  # the test's own addresses, inside its namespaces


def sh(*args: str) -> None:
    subprocess.run(args, check=True, capture_output=True)


@pytest.fixture()
def two_hosts():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("multi-host test needs root and iproute2 (ip netns)")
    tag = uuid.uuid4().hex[:6]
    ns_a, ns_b, veth_a, veth_b = f"rcA{tag}", f"rcB{tag}", f"va{tag}", f"vb{tag}"
    try:
        sh("ip", "netns", "add", ns_a)
        sh("ip", "netns", "add", ns_b)
        sh("ip", "link", "add", veth_a, "type", "veth", "peer", "name", veth_b)
        sh("ip", "link", "set", veth_a, "netns", ns_a)
        sh("ip", "link", "set", veth_b, "netns", ns_b)
        for ns, dev, addr in ((ns_a, veth_a, HOST_A), (ns_b, veth_b, HOST_B)):
            sh("ip", "-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            sh("ip", "-n", ns, "link", "set", dev, "up")
            sh("ip", "-n", ns, "link", "set", "lo", "up")
    except subprocess.CalledProcessError as exc:
        for ns in (ns_a, ns_b):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        pytest.skip(f"cannot create network namespaces here: {exc.stderr.decode(errors='replace').strip()}")
    yield ns_a, ns_b, veth_a
    for ns in (ns_a, ns_b):
        subprocess.run(["ip", "netns", "pids", ns], capture_output=True)
        subprocess.run(["ip", "netns", "del", ns], capture_output=True)


WATCHER = r"""
import sys, time, zenoh
from rclaser.components.runtime.session import client_config
zc = client_config(connect=[sys.argv[1]], scouting=False, shared_memory=False, lease_ms=1000)
with zenoh.open(zc) as s:
    def on(sample):
        print(("join" if sample.kind == zenoh.SampleKind.PUT else "leave"), time.monotonic(), str(sample.key_expr),
              flush=True)
    s.liveliness().declare_subscriber("rc/alive/Laser/*/*", on, history=True)
    time.sleep(float(sys.argv[2]))
"""


def test_silent_link_loss_is_noticed_within_a_second(two_hosts, tmp_path):
    ns_a, ns_b, veth_a = two_hosts
    log = shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl")
    conf = tmp_path / "laser.conf"
    conf.write_text(f"Name = laserA\nLogPath = {log}\nPeriod = 100\nZenoh.Listen = tcp/{HOST_A}:7447\n"
                    "Zenoh.Scouting = false\nZenoh.SharedMemory = false\n")
    server = subprocess.Popen(["ip", "netns", "exec", ns_a, sys.executable, "-m", "rclaser.components.laser_replay",
                               str(conf)], stdout=subprocess.DEVNULL, stderr=open(tmp_path / "a.log", "wb"))
    watcher = subprocess.Popen(["ip", "netns", "exec", ns_b, sys.executable, "-c", WATCHER, f"tcp/{HOST_A}:7447",
                                "12"], stdout=subprocess.PIPE, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(watcher.stdout.readline, "")), daemon=True)
    reader.start()
    try:
        def read() -> list[str]:
            return lines

        assert wait_for(lambda: any(line.startswith("join") for line in read()), timeout=10), \
            (tmp_path / "a.log").read_text()
        time.sleep(0.5)
        cut = time.monotonic()
        sh("ip", "-n", ns_a, "link", "set", veth_a, "down")  # the laptop vanishes: no FIN, no RST
        assert wait_for(lambda: any(line.startswith("leave") for line in read()), timeout=5), lines
        left_at = float(next(line for line in lines if line.startswith("leave")).split()[1])
        assert left_at - cut < 1.2, f"noticed after {left_at - cut:.2f} s"
        assert server.poll() is None  # the server did not die: its link did
    finally:
        for p in (server, watcher):
            p.kill()
            p.wait(5)
