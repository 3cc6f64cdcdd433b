"""Zenoh sessions: the one place a Zenoh config is built (components, tools, routers, tests).

Defaults work out of the box on one machine and on one LAN: peer mode, multicast
scouting on, a 1 s lease so a dead laptop is noticed within a second. Tests and
multi-laptop deployments set explicit ``Zenoh.Listen`` / ``Zenoh.Connect`` endpoints.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import zenoh

from rclaser.interfaces import keys

from .conf import Config, ConfigError


class SessionError(RuntimeError):
    """A Zenoh session that cannot be opened; the message says what is in the way, in one line."""


#: a client waits for its router however long it takes to come up (a laptop booting after the other), and
#: reconnects within ~0.3 s of a cut link coming back (Zenoh's defaults: a client fails at once; retries
#: back off to 4 s)
CLIENT_RETRY: dict[str, Any] = {
    "connect/timeout_ms": -1,
    "connect/exit_on_failure": False,
    "connect/retry": {"period_init_ms": 200, "period_max_ms": 1000, "period_increase_factor": 2},
}


def build_config(settings: dict[str, Any], *, base: zenoh.Config | None = None,
                 where: str = "Zenoh") -> zenoh.Config:
    """A zenoh.Config from ``{json5 path: value}`` (``mode``, ``connect/endpoints``, ...) over ``base``;
    ConfigError naming the setting Zenoh rejects."""
    zc = base if base is not None else zenoh.Config()
    for key, value in settings.items():
        try:
            zc.insert_json5(key, json.dumps(value))
        except Exception as exc:
            shown = repr(value) if len(repr(value)) <= 120 else repr(value)[:117] + "..."
            raise ConfigError(f"Zenoh rejects {key}={shown}: {' '.join(str(exc).split())[:400]}", path=where) from None
    return zc


def zenoh_config(cfg: Config, *, namespace: bool = True) -> zenoh.Config:
    """The zenoh.Config of a component from its checked ``.conf`` (``Zenoh.*`` keys); ``namespace`` False: without
    its ``Zenoh.Namespace`` (the session of its foreign keys)."""
    path = cfg["Zenoh.Config"]
    base = None
    if path:
        if not Path(path).is_file():
            raise cfg.error("Zenoh.Config", f"no such file {path}")
        try:
            base = zenoh.Config.from_file(path)
        except Exception as exc:  # zenoh raises ZError on a bad JSON5 file
            raise cfg.error("Zenoh.Config", f"bad Zenoh config {path}: {exc}") from None
    settings: dict[str, Any] = {
        "mode": cfg["Zenoh.Mode"],
        "scouting/multicast/enabled": cfg["Zenoh.Scouting"],
        "transport/link/tx/lease": cfg["Zenoh.LeaseMs"],
        "transport/shared_memory/enabled": cfg["Zenoh.SharedMemory"],
        "transport/link/rx/max_message_size": cfg["Zenoh.MaxMessageBytes"],
        # publishers stamp each sample with their host's wall clock (zenoh_runtime.ZenohPublisher): no
        # session or router may re-stamp it (an HLC adopts a faster peer's clock and re-stamps samples
        # more than 500 ms ahead), so receivers measure each sender's clock offset from it
        "timestamping/enabled": False,
    }
    if cfg["Zenoh.Namespace"] and namespace:
        try:
            keys.check_name(cfg["Zenoh.Namespace"], what="robot name")
        except ValueError as exc:
            raise cfg.error("Zenoh.Namespace", str(exc)) from None
        settings["namespace"] = cfg["Zenoh.Namespace"]
    if cfg["Zenoh.Connect"]:
        settings["connect/endpoints"] = cfg["Zenoh.Connect"]
        if cfg["Zenoh.Mode"] == "client":
            settings.update(CLIENT_RETRY)
    if cfg["Zenoh.Listen"]:
        settings["listen/endpoints"] = cfg["Zenoh.Listen"]
    return build_config(settings, base=base, where=cfg.conf.path)


def client_config(*, connect: Sequence[str] = (), listen: Sequence[str] = (), scouting: bool = True,
                  mode: str = "peer", lease_ms: int | None = None, shared_memory: bool | None = None,
                  namespace: str = "", wait: bool = False) -> zenoh.Config:
    """The config of a tool's or a test's session (peer mode unless ``mode`` says otherwise); ``namespace``:
    the robot's name, prefixed by Zenoh to every key (as a component's ``Zenoh.Namespace``); ``wait``: a client
    (or a router's links) waits for the routers at ``connect`` and reconnects quickly (CLIENT_RETRY)."""
    settings: dict[str, Any] = {"mode": mode, "scouting/multicast/enabled": scouting,
                                "timestamping/enabled": False}  # as zenoh_config says
    if namespace:
        settings["namespace"] = keys.check_name(namespace, what="robot name")
    if connect:
        settings["connect/endpoints"] = list(connect)
        if mode in ("client", "router") and wait:
            settings.update(CLIENT_RETRY)
    if listen:
        settings["listen/endpoints"] = list(listen)
    if lease_ms is not None:
        settings["transport/link/tx/lease"] = lease_ms
    if shared_memory is not None:
        settings["transport/shared_memory/enabled"] = shared_memory
    return build_config(settings)


def router_config(listen: str, *, connect: Sequence[str] = ()) -> zenoh.Config:
    """A router listening on ``listen`` and linked to the routers at ``connect`` (a deployment host's; no
    multicast scouting)."""
    return client_config(mode="router", listen=[listen], connect=connect, scouting=False, wait=True)


def open_session(zc: zenoh.Config) -> zenoh.Session:
    """zenoh.open, with SessionError saying in one line what is in the way (a port in use, a bad endpoint)."""
    try:
        return zenoh.open(zc)
    except Exception as exc:  # zenoh.ZError, with Zenoh's multi-line text
        text = " ".join(str(exc).split())
        if "Address already in use" in text:
            bound = re.search(r"bound to (\S+?):? \[", text)
            raise SessionError(f"cannot listen on {bound.group(1) if bound else 'its endpoint'}: the address is "
                               "already in use (another robot or router running on this machine?)") from None
        raise SessionError(f"cannot open the Zenoh session: {text.split(' at /')[0]}") from None
