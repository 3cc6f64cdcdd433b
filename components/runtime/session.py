"""Zenoh session settings from the ``.conf`` (``Zenoh.*`` keys, shared by every component).

Defaults work out of the box on one machine and on one LAN: peer mode, multicast
scouting on, a 1 s lease so a dead laptop is noticed within a second. Tests and
multi-laptop deployments set explicit ``Zenoh.Listen`` / ``Zenoh.Connect`` endpoints.
"""

from __future__ import annotations

import json
from pathlib import Path

import zenoh

from .conf import Config, ConfigError, Param

ZENOH_PARAMS: tuple[Param, ...] = (
    Param("Zenoh.Mode", "str", "peer", "Zenoh session mode", choices=("peer", "client", "router")),
    Param("Zenoh.Connect", "list", [], "endpoints to connect to, e.g. tcp/192.168.1.10:7447"),
    Param("Zenoh.Listen", "list", [], "endpoints to listen on, e.g. tcp/0.0.0.0:7447 (Zenoh's default if empty)"),
    Param("Zenoh.Scouting", "bool", True, "multicast scouting: find peers on the LAN by themselves"),
    Param("Zenoh.LeaseMs", "int", 1000, "link lease, ms: a silent peer is declared dead after it", min=100),
    Param("Zenoh.SharedMemory", "bool", True, "shared-memory transport between processes of one host"),
    Param("Zenoh.Config", "path", "", "a Zenoh JSON5 config file applied first (the keys above override it)"),
)


def zenoh_config(cfg: Config) -> zenoh.Config:
    """Build the zenoh.Config of a component from its checked ``.conf``."""
    path = cfg["Zenoh.Config"]
    if path:
        if not Path(path).is_file():
            raise cfg.error("Zenoh.Config", f"no such file {path}")
        try:
            zc = zenoh.Config.from_file(path)
        except Exception as exc:  # zenoh raises ZError on a bad JSON5 file
            raise cfg.error("Zenoh.Config", f"bad Zenoh config {path}: {exc}") from None
    else:
        zc = zenoh.Config()
    settings = {
        "mode": cfg["Zenoh.Mode"],
        "scouting/multicast/enabled": cfg["Zenoh.Scouting"],
        "transport/link/tx/lease": cfg["Zenoh.LeaseMs"],
        "transport/shared_memory/enabled": cfg["Zenoh.SharedMemory"],
    }
    if cfg["Zenoh.Connect"]:
        settings["connect/endpoints"] = cfg["Zenoh.Connect"]
    if cfg["Zenoh.Listen"]:
        settings["listen/endpoints"] = cfg["Zenoh.Listen"]
    for key, value in settings.items():
        try:
            zc.insert_json5(key, json.dumps(value))
        except Exception as exc:
            raise ConfigError(f"Zenoh rejects {key}={value!r}: {exc}", path=cfg.conf.path) from None
    return zc
