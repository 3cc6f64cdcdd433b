"""What the command-line tools share on the bus: session options, discovery, typed proxies."""

from __future__ import annotations

import argparse

import zenoh

from rclaser.components.runtime.session import SessionError, client_config, open_session
from rclaser.components.runtime.zenoh_runtime import remote
from rclaser.interfaces import keys

__all__ = ["add_session_args", "discover", "open_tool_session", "remote", "tool_config"]


def add_session_args(parser: argparse.ArgumentParser) -> None:
    """--connect/--listen/--no-scouting/--robot, shared by the tools."""
    parser.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to (repeatable)")
    parser.add_argument("--listen", action="append", default=[], help="Zenoh endpoint to listen on (repeatable)")
    parser.add_argument("--no-scouting", action="store_true", help="disable multicast scouting")
    parser.add_argument("--robot", default="", help="the robot's name: its deployment's Zenoh namespace "
                        "(robot: in the deployment file; default: none)")


def tool_config(args: argparse.Namespace) -> zenoh.Config:
    """The Zenoh config of the --connect/--listen/--no-scouting/--robot options; ValueError for a bad one."""
    return client_config(connect=args.connect, listen=args.listen, scouting=not args.no_scouting,
                         namespace=args.robot)


def open_tool_session(args: argparse.Namespace) -> zenoh.Session:
    """A peer session from the tool's session options; SessionError in one line."""
    try:
        zc = tool_config(args)
    except ValueError as exc:
        raise SessionError(str(exc)) from None
    return open_session(zc)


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
