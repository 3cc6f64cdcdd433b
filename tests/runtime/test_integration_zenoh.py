"""Real processes over a real Zenoh session on loopback (explicit endpoints, scouting off).

A laser-replay component serves Laser in its own process; this test process is the client:
it calls getLaserData, receives the stream, watches liveliness, and kills the server.
"""

from __future__ import annotations

import signal
import time

import numpy as np
import pytest
import zenoh

from helpers import LOADED_S, client_session, free_port, shared, start_component, wait_for
from rclaser.components.runtime import ProxyUnavailable, RemoteError, Worker
from rclaser.components.runtime.component_conf import conf_params
from rclaser.components.runtime.conf import parse_conf_text, resolve
from rclaser.components.runtime.proxies import CommonBehaviorPrx, LaserPrx
from rclaser.components.runtime.zenoh_runtime import ZenohRuntime, remote
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import LASER

MODULE = "rclaser.components.laser_replay"




def write_conf(tmp_path, port: int, *, name: str = "laser1", period: int = 50) -> object:
    log = shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl")
    conf = tmp_path / f"{name}.conf"
    conf.write_text(
        f"laserComp.Endpoints = tcp -p 10003\nName = {name}\nLogPath = {log}\nLaserID = laser_sick\n"
        f"Period = {period}\nZenoh.Listen = tcp/127.0.0.1:{port}\nZenoh.Scouting = false\n")
    return conf


class LivelinessLog:
    """Records (time, kind, peer) of every liveliness event matching a pattern."""

    def __init__(self, session: zenoh.Session, pattern: str) -> None:
        self.events: list[tuple[float, str, keys.Peer]] = []
        self.sub = session.liveliness().declare_subscriber(pattern, self._on, history=True)

    def _on(self, sample: zenoh.Sample) -> None:
        kind = "join" if sample.kind == zenoh.SampleKind.PUT else "leave"
        self.events.append((time.monotonic(), kind, keys.parse_alive_key(str(sample.key_expr))))

    def first(self, kind: str):
        return next((e for e in self.events if e[1] == kind), None)


@pytest.fixture()
def server(tmp_path):
    port = free_port()
    proc = start_component(MODULE, write_conf(tmp_path, port), log=tmp_path / "server.log")
    session = client_session(port)
    yield proc, session, tmp_path / "server.log"
    session.close()
    if proc.poll() is None:
        proc.kill()
        proc.wait(5)


@pytest.mark.slow
def test_client_calls_methods_and_receives_the_stream(server):
    proc, session, log = server
    alive = LivelinessLog(session, keys.alive_pattern("Laser"))
    assert wait_for(lambda: alive.first("join"), timeout=LOADED_S), log.read_text()
    peer = alive.first("join")[2]
    assert peer == keys.Peer("Laser", "laser1", "laser_sick")  # the token names the sensor's node

    received: list[m.TLaserData] = []
    sub = session.declare_subscriber(
        keys.member_key("laser1", "Laser", "pushLaserData"),
        lambda s: received.append(codec.decode(s.payload.to_bytes(), s.attachment.to_bytes(), m.TLaserData)))
    assert wait_for(lambda: len(received) >= 3, timeout=LOADED_S)
    seqs = [r.header.seq for r in received]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert all(r.header.nodeId == "laser_sick" and r.header.stampNs > 0 for r in received)

    laser = remote(session, LaserPrx, "laser1", timeout_s=2.0)
    scan = laser.getLaserData()
    assert len(scan.dist) == 361 and scan.angle[0] == pytest.approx(-np.pi / 2, abs=1e-6)
    assert np.all(np.diff(scan.angle) > 0)
    conf = laser.getLaserConfData()
    assert conf.maxMeasures == 361 and conf.maxDegrees == 180 and conf.maxRange == 80000
    assert conf.angleIni == pytest.approx(-np.pi / 2, abs=1e-6)
    assert conf.angleRes == pytest.approx(np.pi / 360, rel=1e-4)
    both = laser.getLaserAndBStateData()
    assert len(both.laserData.dist) == 361 and both.bState.isMoving is False
    sub.undeclare()

    behavior = remote(session, CommonBehaviorPrx, "laser1", timeout_s=2.0)
    assert behavior.getPeriod().period == 50
    behavior.setPeriod(period=100)
    assert behavior.getPeriod().period == 100
    params = behavior.getParameterList().as_dict()
    assert params["LaserID"] == "laser_sick" and params["Period"] == "100"
    with pytest.raises(RemoteError, match="not editable"):
        behavior.setParameterList({"LaserID": "x"})

    # a truncated request is refused with a named error, and counted
    payload, attachment = codec.encode(m.Empty())
    replies = list(session.get(keys.member_key("laser1", "CommonBehavior", "setPeriod"),
                               payload=payload, attachment=b"RoboCompCommonBehavior/TPeriod@1", timeout=2.0))
    assert replies and replies[0].err is not None
    assert "TPeriod" in replies[0].err.payload.to_bytes().decode()
    counters = behavior.getState().counters()
    assert counters["dropped/decode/CommonBehavior/setPeriod"][0] == 1
    assert counters["published/Laser/pushLaserData"][0] >= 3
    assert behavior.getState().state == "Running"


@pytest.mark.slow
def test_liveliness_leave_within_1s_after_sigkill(server):
    proc, session, log = server
    alive = LivelinessLog(session, keys.alive_pattern("Laser"))
    assert wait_for(lambda: alive.first("join"), timeout=LOADED_S), log.read_text()
    killed_at = time.monotonic()
    proc.send_signal(signal.SIGKILL)
    assert wait_for(lambda: alive.first("leave"), timeout=LOADED_S), "no liveliness DELETE after SIGKILL"
    assert alive.first("leave")[0] - killed_at < 1.0  # when it came (its own stamp): the 1 s lease
    with pytest.raises(ProxyUnavailable, match="no component 'laser1' answered Laser.getLaserData"):
        remote(session, LaserPrx, "laser1", timeout_s=0.5).getLaserData()


@pytest.mark.slow
@pytest.mark.parametrize("how", ["SIGTERM", "SIGINT", "killYourSelf"])
def test_clean_shutdown_withdraws_tokens_and_exits_0(server, how):
    proc, session, log = server
    alive = LivelinessLog(session, keys.alive_pattern("CommonBehavior", "laser1"))
    assert wait_for(lambda: alive.first("join"), timeout=LOADED_S), log.read_text()
    if how == "killYourSelf":
        remote(session, CommonBehaviorPrx, "laser1", timeout_s=2.0).killYourSelf()
    else:
        proc.send_signal(getattr(signal, how))
    assert proc.wait(timeout=LOADED_S) == 0
    assert wait_for(lambda: alive.first("leave"), timeout=LOADED_S)
    text = log.read_text()
    assert "stopping" in text or "killYourSelf" in text
    assert "stopped" in text


class Listener(Worker):
    """A worker in this process that subscribes to laser1's scans."""

    NAME = "listener"

    def start(self) -> None:
        self.scans: list[m.TLaserData] = []
        self.rt.subscribe("laser1", LASER, "pushLaserData", lambda msg, _arrival: self.scans.append(msg))


@pytest.mark.slow
def test_truncated_and_foreign_messages_on_the_bus_are_dropped_and_counted(server):
    proc, session, log = server
    cfg = resolve(parse_conf_text("Period = 0\n", path="listener.conf"), conf_params(Listener))
    rt = ZenohRuntime(Listener, cfg, session)
    rt.worker.start()
    assert wait_for(lambda: len(rt.worker.scans) >= 2, timeout=LOADED_S), log.read_text()
    key = keys.member_key("laser1", "Laser", "pushLaserData")
    good, attachment = codec.encode(rt.worker.scans[0])
    block = zenoh.CongestionControl.BLOCK  # never dropped by the sender: the count is exact
    session.put(key, good[: len(good) // 2], attachment=attachment, congestion_control=block)  # truncated
    session.put(key, good, attachment=b"RoboCompGenericBase/TBaseState@1", congestion_control=block)  # wrong type
    session.put(key, good, congestion_control=block)  # no envelope
    assert wait_for(lambda: rt.stats.get("dropped/decode/laser1/Laser/pushLaserData") == 3, timeout=LOADED_S)
    n = len(rt.worker.scans)
    assert wait_for(lambda: len(rt.worker.scans) > n, timeout=LOADED_S)  # still receiving after the garbage
    rt.close()


@pytest.mark.slow
def test_discovery_watch_sees_join_and_leave(tmp_path):
    port = free_port()
    conf = write_conf(tmp_path, port, name="late")  # skips without ../shared: before any session is open
    session = client_session(port)  # connects; the server below listens on the port when it starts
    joined, left = [], []
    cfg = resolve(parse_conf_text("Period = 0\n", path="w.conf"), conf_params(Listener))
    rt = ZenohRuntime(Listener, cfg, session)
    rt.watch(LASER, on_join=joined.append, on_leave=left.append)
    proc = start_component(MODULE, conf, log=tmp_path / "late.log")
    try:
        assert wait_for(lambda: joined, timeout=LOADED_S), (tmp_path / "late.log").read_text()
        assert joined[0].component == "late" and joined[0].node_id == "laser_sick"
        proc.send_signal(signal.SIGKILL)
        assert wait_for(lambda: left, timeout=LOADED_S)
    finally:
        if proc.poll() is None:
            proc.kill()
        rt.close()
        session.close()
