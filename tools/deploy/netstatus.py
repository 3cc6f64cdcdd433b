"""``rc-deploy status``: every live component on the robot's network -- its interfaces, host, process,
uptime, message rates and drops, the emergency stop of each base -- and each host's clock offset.

The offsets come from CommonBehavior.getState: its answer carries the answering host's wall clock
(``wallNs``), taken between this tool's send and receive times, so ``wallNs - (t_send + t_recv) / 2`` is
that host's offset from this one, within ± half the round trip; the fastest of a few calls per host is
kept. Hosts more than ``CLOCK_WARN_MS`` apart are warned about: motion compensation compares stamps
taken on different hosts (the README shows chrony between the laptops).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import zenoh

from rclaser.components.runtime import CommonBehaviorPrx, ProxyUnavailable, RemoteError
from rclaser.interfaces.codec import DecodeError

from ..bus import discover, remote

#: hosts whose clocks differ by more than this are warned about, ms
CLOCK_WARN_MS = 5.0
#: getState calls per host for its clock offset (the fastest is kept)
CLOCK_SAMPLES = 5


@dataclass
class ComponentStatus:
    """One live component, as ``rc-deploy status --json`` prints it."""

    name: str
    interfaces: dict[str, str]
    state: str = "unreachable"
    host: str = ""
    pid: int = 0
    uptime_s: float = 0.0
    rates: dict[str, float] = field(default_factory=dict)
    drops: dict[str, int] = field(default_factory=dict)
    gauges: dict[str, float] = field(default_factory=dict)
    error: str = ""


@dataclass
class HostClock:
    """A host's clock offset from this tool's host, ms (positive: ahead), within ± ``uncertainty_ms``."""

    host: str
    offset_ms: float
    uncertainty_ms: float


def _state(session: zenoh.Session, name: str) -> tuple[object, int, int]:
    t0 = time.time_ns()
    st = remote(session, CommonBehaviorPrx, name, timeout_s=1.0).getState()
    return st, t0, time.time_ns()


def network_status(session: zenoh.Session) -> tuple[list[ComponentStatus], list[HostClock]]:
    """The components alive on ``session``'s bus (in its namespace) and each host's clock offset."""
    out: dict[str, ComponentStatus] = {}
    for peer in discover(session):
        out.setdefault(peer.component, ComponentStatus(peer.component, {})).interfaces[peer.interface] = \
            peer.node_id or "-"
    best: dict[str, tuple[int, float]] = {}   # host -> (round trip ns, offset ns)
    probe: dict[str, str] = {}                 # host -> one of its components
    for name, comp in sorted(out.items()):
        try:
            st, t0, t1 = _state(session, name)
        except (ProxyUnavailable, RemoteError, DecodeError) as exc:
            comp.error = str(exc)
            continue
        comp.state, comp.host, comp.pid, comp.uptime_s = st.state, st.host, int(st.pid), round(float(st.uptimeS), 1)
        for key, (count, rate) in st.counters().items():
            if key.startswith("dropped") or "/dropped" in key or key.startswith("base/refused"):
                comp.drops[key] = count
            elif key.startswith(("published/", "received/")):
                comp.rates[key] = round(rate, 2)
        comp.gauges = {k: round(v, 3) for k, v in st.gauge_values().items()}
        probe.setdefault(comp.host, name)
        rtt, off = t1 - t0, st.wallNs - (t0 + t1) / 2
        if comp.host not in best or rtt < best[comp.host][0]:
            best[comp.host] = (rtt, off)
    for host, name in probe.items():
        for _ in range(CLOCK_SAMPLES - 1):
            try:
                st, t0, t1 = _state(session, name)
            except (ProxyUnavailable, RemoteError, DecodeError):
                break
            if t1 - t0 < best[host][0]:
                best[host] = (t1 - t0, st.wallNs - (t0 + t1) / 2)
    clocks = [HostClock(h, round(off / 1e6, 3), round(rtt / 2e6, 3)) for h, (rtt, off) in sorted(best.items())]
    return sorted(out.values(), key=lambda c: (c.host, c.name)), clocks


def clock_warnings(clocks: list[HostClock], *, limit_ms: float = CLOCK_WARN_MS) -> list[str]:
    """A sentence per pair of hosts whose clocks differ by more than ``limit_ms`` beyond the uncertainty."""
    out = []
    for i, a in enumerate(clocks):
        for b in clocks[i + 1:]:
            diff = abs(a.offset_ms - b.offset_ms)
            if diff - a.uncertainty_ms - b.uncertainty_ms > limit_ms:
                out.append(f"the clocks of {a.host} and {b.host} differ by {diff:.1f} ms (> {limit_ms:g} ms): "
                           "motion compensation compares their stamps; set up chrony (deploy/README.md)")
    return out


def render(components: list[ComponentStatus], clocks: list[HostClock], *, robot: str = "") -> str:
    """The human-readable table."""
    lines = [f"robot {robot or '(no namespace)'}: {len(components)} component(s) on "
             f"{len({c.host for c in components if c.host})} host(s)"]
    for c in components:
        if c.error:
            lines.append(f"  {c.name:<16} unreachable ({c.error}); interfaces {', '.join(c.interfaces)}")
            continue
        top = sorted(c.rates.items(), key=lambda kv: -kv[1])[:3]
        rates = ", ".join(f"{k.split('/', 1)[1]} {r:.1f}/s" for k, r in top) or "-"
        drops = sum(c.drops.values())
        estop = c.gauges.get("base/emergency_stop")
        extra = "" if estop is None else f"; E-STOP {'ENGAGED' if estop else 'released'}"
        lines.append(f"  {c.name:<16} {c.state:<8} {c.host:<10} pid {c.pid:<7} up {c.uptime_s:>7.0f} s  "
                     f"drops {drops:<5} {rates}{extra}")
        lines.append(f"  {'':<16} interfaces: {', '.join(f'{i} ({n})' for i, n in sorted(c.interfaces.items()))}")
    for h in clocks:
        lines.append(f"  clock of {h.host}: {h.offset_ms:+.2f} ms from this host (± {h.uncertainty_ms:.2f})")
    lines += [f"WARNING: {w}" for w in clock_warnings(clocks)]
    return "\n".join(lines)
