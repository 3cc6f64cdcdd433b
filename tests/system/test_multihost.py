"""Two hosts in network namespaces joined by a veth pair: a laptop whose link dies silently
is noticed within about a second (Zenoh.LeaseMs = 1000, the default); the paper's two-laptop split
(deploy/gualzru/sim.yaml) supervised on both, across the link.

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

from helpers import LOADED_S, shared, wait_for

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
    for ns in (ns_a, ns_b):  # whatever a failed test left running inside, then the namespace
        pids = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True).stdout.split()
        for pid in pids:
            subprocess.run(["kill", "-9", pid], capture_output=True)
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


@pytest.mark.slow
def test_silent_link_loss_is_noticed_within_a_second(two_hosts, tmp_path):
    ns_a, ns_b, veth_a = two_hosts
    log = shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl")
    conf = tmp_path / "laser.conf"
    conf.write_text(f"Name = laserA\nLogPath = {log}\nPeriod = 100\nZenoh.Listen = tcp/{HOST_A}:7447\n"
                    "Zenoh.Scouting = false\nZenoh.SharedMemory = false\n")
    server = subprocess.Popen(["ip", "netns", "exec", ns_a, sys.executable, "-m", "rclaser.components.laser_replay",
                               str(conf)], stdout=subprocess.DEVNULL, stderr=open(tmp_path / "a.log", "wb"))
    watcher = subprocess.Popen(["ip", "netns", "exec", ns_b, sys.executable, "-c", WATCHER, f"tcp/{HOST_A}:7447",
                                f"{2 * LOADED_S:g}"], stdout=subprocess.PIPE, text=True)  # killed when done
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(watcher.stdout.readline, "")), daemon=True)
    reader.start()
    try:
        def read() -> list[str]:
            return lines

        assert wait_for(lambda: any(line.startswith("join") for line in read()), timeout=LOADED_S), \
            (tmp_path / "a.log").read_text()
        time.sleep(0.5)
        cut = time.monotonic()
        sh("ip", "-n", ns_a, "link", "set", veth_a, "down")  # the laptop vanishes: no FIN, no RST
        # when it noticed is the watcher's own clock (the bound below), not how soon this wait returns
        assert wait_for(lambda: any(line.startswith("leave") for line in read()), timeout=LOADED_S), lines
        left_at = float(next(line for line in lines if line.startswith("leave")).split()[1])
        assert left_at - cut < 1.2, f"noticed after {left_at - cut:.2f} s"
        assert server.poll() is None  # the server did not die: its link did
    finally:
        for p in (server, watcher):
            p.kill()
            p.wait(5)


PROBER = r"""
import json, sys, time
from dataclasses import asdict
from rclaser.tools.deploy.cli import load
from rclaser.tools.deploy.netstatus import network_status
from rclaser.tools.deploy.secure import tool_session_config
import argparse, zenoh
args = argparse.Namespace(router=[a for a in sys.argv[2:] if "=" in a],
                          secure=sys.argv[sys.argv.index("--secure") + 1])
dep = load(args, sys.argv[1])
while True:
    try:
        session = zenoh.open(tool_session_config(dep, connect=[dep.host("laptop2").router]))
        break
    except zenoh.ZError:
        time.sleep(0.3)
for _ in sys.stdin:
    comps, clocks = network_status(session)
    print(json.dumps({"components": [asdict(c) for c in comps], "clocks": [asdict(h) for h in clocks]}), flush=True)
"""


def link_bytes(ns: str, dev: str) -> int:
    total = 0
    for what in ("tx_bytes", "rx_bytes"):
        total += int(subprocess.run(["ip", "netns", "exec", ns, "cat", f"/sys/class/net/{dev}/statistics/{what}"],
                                    capture_output=True, text=True, check=True).stdout)
    return total


@pytest.mark.slow
def test_the_two_laptop_split_across_a_link_supervised_cut_and_restored(two_hosts, tmp_path):
    """deploy/gualzru/sim.yaml on two namespaces, on its secure profile (TLS, logins, access control at both
    routers): discovery across the link, laptop1's scan fused on laptop2,
    a crashed fuser restarted by laptop1's supervisor, the link cut (laptop1's beams unknown on laptop2,
    never stale) and restored (fresh again, no process restarted), and the bytes crossing it."""
    import json
    import os
    import signal

    from helpers import REPO

    ns_a, ns_b, veth_a = two_hosts
    dep = str(REPO / "deploy" / "gualzru" / "sim.yaml")
    routers = ["--router", f"laptop1=tls/{HOST_A}:7447", "--router", f"laptop2=tls/{HOST_B}:7447",
               "--secure", str(tmp_path / "secure")]       # the secure profile, credentials of the test's own
    made = subprocess.run([sys.executable, "-m", "rclaser.tools.deploy.cli", "certs", dep, *routers],
                          capture_output=True, text=True, timeout=60)
    assert made.returncode == 0, made.stderr
    sups = {}
    for ns, host in ((ns_a, "laptop1"), (ns_b, "laptop2")):
        sups[host] = subprocess.Popen(["ip", "netns", "exec", ns, sys.executable, "-m", "rclaser.tools.deploy.cli",
                                       "up", dep, "--host", host, *routers, "--log-dir", str(tmp_path / host)],
                                      stdout=open(tmp_path / f"{host}.out", "wb"), stderr=subprocess.STDOUT)
    state_dir = os.path.join(os.environ["XDG_STATE_HOME"], "rclaser", "gualzru")

    # rc-deploy status's own code on one session in laptop2's namespace, asked line by line (an interpreter
    # start-up per look would cost more than the test's waits)
    prober = subprocess.Popen(["ip", "netns", "exec", ns_b, sys.executable, "-c", PROBER, dep, *routers],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def status() -> dict:
        prober.stdin.write("\n")
        prober.stdin.flush()
        line = prober.stdout.readline()
        return json.loads(line) if line else {"components": [], "error": "the prober died"}

    def up() -> bool:
        assert all(p.poll() is None for p in sups.values()), diag()   # a supervisor that exited: fail at once
        return True

    def fused(doc: dict) -> dict:
        return next((c for c in doc["components"] if c["name"] == "laserrgbd"), {})

    def pids(host: str) -> dict:
        return json.loads(open(os.path.join(state_dir, f"{host}.json")).read())["components"]

    def diag() -> str:
        return "\n".join(f"--- {p.name}\n{p.read_text()[-1500:]}" for p in sorted(tmp_path.rglob("*.log"))
                         if p.stat().st_size) + "".join((tmp_path / f"{h}.out").read_text() for h in sups)

    try:
        want = {"cam-front", "cam-left", "laserrgbd-1", "base", "cam-right", "laserrgbd", "navigator"}
        doc = wait_for(lambda: up() and (d := status()) and {c["name"] for c in d["components"]} >= want
                       and fused(d).get("gauges", {}).get("laser/robot/fresh") == 1.0 and d, timeout=2 * LOADED_S,
                       step=1)
        assert doc, diag()
        hosts = {c["name"]: c["host"] for c in doc["components"]}
        assert hosts["laserrgbd-1"] == "laptop1" and hosts["laserrgbd"] == "laptop2"
        assert {h["host"] for h in doc["clocks"]} == {"laptop1", "laptop2"}
        # only scans (and the base's state and ground truth laptop1's cameras follow) cross the link
        time.sleep(1)
        b0, t0 = link_bytes(ns_a, veth_a), time.monotonic()
        time.sleep(4)
        rate = (link_bytes(ns_a, veth_a) - b0) / (time.monotonic() - t0)
        now = status()
        scans = fused(now)["rates"].get("received/laserrgbd-1/Laser/pushLaserDataRemote", 0)
        print(json.dumps({"link_bytes_per_s": round(rate), "scans_per_s": scans}))
        assert scans > 5, diag()
        # the target with hierarchical fusion: <= 100 kB/s for 360-beam scans at 30 Hz (measured here ~77 kB/s
        # in all, the scans ~2.6 kB each; raw depth would be ~55 MB/s, full TLaserData ~190 kB/s)
        assert rate <= 100_000, f"{rate:.0f} B/s crossed the link"

        # laptop1's fuser crashes: its supervisor restarts it and laptop2 fuses its scans again
        before = pids("laptop1")
        os.kill(before["laserrgbd-1"], signal.SIGKILL)
        assert wait_for(lambda: pids("laptop1").get("laserrgbd-1") not in (None, before["laserrgbd-1"]),
                        timeout=LOADED_S)
        assert wait_for(lambda: fused(status()).get("gauges", {}).get("laser/robot/fresh") == 1.0, timeout=LOADED_S,
                        step=1), diag()

        # the link is cut: laptop1's scan goes stale on laptop2; its obstacles are no longer seen, but remembered
        # by laptop2's local map (what it saw free is invaded from the unknown: nothing stays free)
        kept = {h: pids(h) for h in sups}
        before_cut = fused(status())["gauges"]
        sh("ip", "-n", ns_a, "link", "set", veth_a, "down")

        def forgotten_but_remembered() -> bool:
            g = fused(status()).get("gauges", {})
            return (g.get("laser/robot/fresh") == 0.0 and g["scan/beams_hit"] < before_cut["scan/beams_hit"] - 20
                    and g["scan/beams_remembered"] > before_cut["scan/beams_remembered"] + 20)

        assert wait_for(forgotten_but_remembered, timeout=LOADED_S, step=0.5), (before_cut, fused(status()))
        sh("ip", "-n", ns_a, "link", "set", veth_a, "up")
        assert wait_for(lambda: fused(status()).get("gauges", {}).get("laser/robot/fresh") == 1.0, timeout=LOADED_S,
                        step=0.5), diag()
        assert {h: pids(h) for h in sups} == kept        # reconnected, nothing restarted
    finally:
        prober.kill()
        for p in sups.values():
            p.send_signal(signal.SIGTERM)
        for p in sups.values():
            try:
                p.wait(40)
            except subprocess.TimeoutExpired:
                p.kill()
