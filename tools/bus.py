"""What the command-line tools share on the bus: session options, discovery, typed proxies."""

from __future__ import annotations

import argparse

import zenoh

from rclaser.components.runtime.session import client_config, open_session
from rclaser.components.runtime.zenoh_runtime import remote
from rclaser.interfaces import keys

__all__ = ["add_session_args", "discover", "open_tool_session", "remote"]


def add_session_args(parser: argparse.ArgumentParser) -> None:
    """--connect/--listen/--no-scouting, shared by the tools."""
    parser.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to (repeatable)")
    parser.add_argument("--listen", action="append", default=[], help="Zenoh endpoint to listen on (repeatable)")
    parser.add_argument("--no-scouting", action="store_true", help="disable multicast scouting")


def open_tool_session(args: argparse.Namespace) -> zenoh.Session:
    """A peer session from the --connect/--listen/--no-scouting options; SessionError in one line."""
    return open_session(client_config(connect=args.connect, listen=args.listen, scouting=not args.no_scouting))


def discover(session: zenoh.Session, *, timeout_s: float = 1.0) -> list[keys.Peer]:
    """Every (interface, component, node) alive on the bus now."""
    peers = []
    for reply in session.liveliness().get(f"{keys.PREFIX}/{keys.ALIVE}/**", timeout=timeout_s):
        if reply.ok is not None:
            try:
                peers.append(keys.parse_alive_key(str(reply.ok.key_expr)))
            except ValueError:
                continue
    return sorted(set(peers), key=lambda p: (p.component, p.interface))
