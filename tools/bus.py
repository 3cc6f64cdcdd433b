"""What the command-line tools share on the bus: session options, discovery, typed proxies."""

from __future__ import annotations

import argparse
from pathlib import Path

import zenoh

from rclaser.components.runtime.session import SessionError, build_config, client_config, open_session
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
    parser.add_argument("--secure", metavar="DIR", default="", help="the secure profile's folder (rc-deploy certs): "
                        "log in over TLS to the router(s) --connect names (tls/HOST:PORT)")
    parser.add_argument("--user", default="operator", help="with --secure: who to log in as (default operator)")


def tool_config(args: argparse.Namespace) -> zenoh.Config:
    """The Zenoh config of the session options (a client of the --connect routers with --secure); ValueError
    for a bad one."""
    if not getattr(args, "secure", ""):
        return client_config(connect=args.connect, listen=args.listen, scouting=not args.no_scouting,
                             namespace=args.robot)
    from rclaser.components.runtime.deployment import DeploymentError

    from .deploy.secure import login_settings

    if not args.connect:
        raise ValueError("--secure: name the robot's router with --connect tls/HOST:PORT")
    zc = client_config(mode="client", connect=args.connect, scouting=False, namespace=args.robot)
    try:
        return build_config(login_settings(Path(args.secure), args.user), base=zc, where=args.secure)
    except DeploymentError as exc:
        raise ValueError(str(exc)) from None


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
