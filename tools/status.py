"""rc-status: list the components on the bus and show each one's counters (CommonBehavior.getState)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence

import zenoh

from ..components.runtime.rpc import Proxy, ProxyUnavailable, RemoteError
from ..interfaces import keys
from ..interfaces.codec import DecodeError
from ..interfaces.idsl import COMMON_BEHAVIOR


def session_config(*, connect: Sequence[str], listen: Sequence[str], scouting: bool) -> zenoh.Config:
    """A client-side Zenoh config for tools (peer mode)."""
    zc = zenoh.Config()
    zc.insert_json5("mode", '"peer"')
    zc.insert_json5("scouting/multicast/enabled", json.dumps(scouting))
    if connect:
        zc.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if listen:
        zc.insert_json5("listen/endpoints", json.dumps(list(listen)))
    return zc


def add_session_args(parser: argparse.ArgumentParser) -> None:
    """--connect/--listen/--no-scouting, shared by the tools."""
    parser.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to (repeatable)")
    parser.add_argument("--listen", action="append", default=[], help="Zenoh endpoint to listen on (repeatable)")
    parser.add_argument("--no-scouting", action="store_true", help="disable multicast scouting")


def discover(session: zenoh.Session) -> list[keys.Peer]:
    """Every (interface, component, node) alive on the bus now."""
    peers = []
    for reply in session.liveliness().get(f"{keys.PREFIX}/{keys.ALIVE}/**", timeout=1.0):
        if reply.ok is not None:
            try:
                peers.append(keys.parse_alive_key(str(reply.ok.key_expr)))
            except ValueError:
                continue
    return sorted(set(peers), key=lambda p: (p.component, p.interface))


def main(argv: Sequence[str] | None = None) -> int:
    """Print each component, its interfaces and its counters (JSON with --json)."""
    parser = argparse.ArgumentParser(prog="rc-status", description=__doc__)
    add_session_args(parser)
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--wait", type=float, default=0.5, help="seconds to let discovery settle")
    args = parser.parse_args(argv)
    with zenoh.open(session_config(connect=args.connect, listen=args.listen, scouting=not args.no_scouting)) as s:
        time.sleep(args.wait)
        peers = discover(s)
        report: dict[str, dict] = {}
        for peer in peers:
            entry = report.setdefault(peer.component, {"interfaces": {}, "state": None})
            entry["interfaces"][peer.interface] = peer.node_id
        for name, entry in report.items():
            try:
                st = Proxy(s, COMMON_BEHAVIOR, name, timeout_s=1.0).getState()
                entry["state"] = st.state
                entry["uptime_s"] = round(float(st.uptimeS), 1)
                entry["counters"] = {n: {"count": c, "rate": round(r, 2)} for n, (c, r) in st.counters().items()}
            except (ProxyUnavailable, RemoteError, DecodeError) as exc:
                entry["state"] = f"unreachable: {exc}"
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    if not report:
        print("no components found", file=sys.stderr)
        return 1
    for name, entry in report.items():
        ifaces = ", ".join(f"{i}{'@' + n if n else ''}" for i, n in sorted(entry["interfaces"].items()))
        print(f"{name}: {entry['state']}  [{ifaces}]  up {entry.get('uptime_s', '?')} s")
        for counter, v in entry.get("counters", {}).items():
            print(f"    {counter:<50} {v['count']:>8}  {v['rate']:>7.2f}/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
