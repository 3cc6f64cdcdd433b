"""The Zenoh transport's ``.conf`` keys (``Zenoh.*``), declared once: part of the Zenoh runtime, with no Zenoh
import, because a ``.conf`` is checked before any session opens. ``session.zenoh_config`` builds a component's
session from them; in process (lockstep) the same ``.conf`` files are read and these keys left unused.
"""

from __future__ import annotations

from .conf import Param

ZENOH_PARAMS: tuple[Param, ...] = (
    Param("Zenoh.Mode", "str", "peer", "Zenoh session mode", choices=("peer", "client", "router")),
    Param("Zenoh.Connect", "list", [], "endpoints to connect to, e.g. tcp/192.168.1.10:7447"),
    Param("Zenoh.Listen", "list", [], "endpoints to listen on, e.g. tcp/0.0.0.0:7447 (Zenoh's default if empty)"),
    Param("Zenoh.Scouting", "bool", True, "multicast scouting: find peers on the LAN by themselves"),
    Param("Zenoh.LeaseMs", "int", 1000, "link lease, ms: a silent peer is declared dead after it", min=100),
    Param("Zenoh.SharedMemory", "bool", True, "shared-memory transport between processes of one host"),
    Param("Zenoh.MaxMessageBytes", "int", 16 * 1024 * 1024, "the largest message this session accepts, bytes "
          "(Zenoh drops larger ones before buffering them)", min=65536, max=1 << 30),
    Param("Zenoh.Namespace", "str", "", "the robot's name: a Zenoh namespace prefixed to every key of this session "
          "(two robots on one network stay apart; empty: none)"),
    Param("Zenoh.Config", "path", "", "a Zenoh JSON5 config file applied first (the keys above override it)"),
)
