"""rc-status: list the components on the bus and show each one's counters and gauges (CommonBehavior.getState)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence

from rclaser.components.runtime import CommonBehaviorPrx, ProxyUnavailable, RemoteError
from rclaser.components.runtime.session import SessionError
from rclaser.interfaces.codec import DecodeError

from ..bus import add_session_args, discover, open_tool_session, remote


def main(argv: Sequence[str] | None = None) -> int:
    """Print each component, its interfaces, its counters (count, rate) and its gauges (JSON with --json)."""
    parser = argparse.ArgumentParser(prog="rc-status", description=__doc__)
    add_session_args(parser)
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--wait", type=float, default=0.5, help="seconds to let discovery settle")
    args = parser.parse_args(argv)
    try:
        session = open_tool_session(args)
    except SessionError as exc:
        print(f"rc-status: {exc}", file=sys.stderr)
        return 2
    with session as s:
        time.sleep(args.wait)
        peers = discover(s)
        report: dict[str, dict] = {}
        for peer in peers:
            entry = report.setdefault(peer.component, {"interfaces": {}, "state": None})
            entry["interfaces"][peer.interface] = peer.node_id
        for name, entry in report.items():
            try:
                st = remote(s, CommonBehaviorPrx, name, timeout_s=1.0).getState()
                entry["state"] = st.state
                entry["uptime_s"] = round(float(st.uptimeS), 1)
                entry["counters"] = {n: {"count": c, "rate": round(r, 2)} for n, (c, r) in st.counters().items()}
                entry["gauges"] = {n: round(v, 3) for n, v in st.gauge_values().items()}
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
        for gauge, value in entry.get("gauges", {}).items():
            print(f"    {gauge:<50} {value:>12g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
