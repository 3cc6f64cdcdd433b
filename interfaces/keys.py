"""The key-expression scheme, the one place that spells a Zenoh key.

- ``rc/<component>/<Interface>/<method>``: queryable serving an RPC method.
- ``rc/<component>/<Interface>/<stream>``: publisher of a stream.
- ``rc/alive/<Interface>/<component>/<nodeId>``: liveliness token, one per interface a
  component implements; ``nodeId`` is the InnerModel node of the sensor, ``-`` if none.

Component names are one key chunk: letters, digits, ``_ . -``; ``alive`` is reserved.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

PREFIX = "rc"
ALIVE = "alive"
NO_NODE = "-"
_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")


def check_name(name: str, *, what: str = "component name") -> str:
    """Return ``name`` if it is a valid key chunk, else raise ValueError."""
    if not _NAME.match(name) or name == ALIVE:
        raise ValueError(f"invalid {what} {name!r}: use letters, digits, '_', '.', '-' (not 'alive')")
    return name


def member_key(component: str, interface: str, member: str) -> str:
    """Key of a method queryable or a stream publisher."""
    return f"{PREFIX}/{component}/{interface}/{member}"


def chunk_patterns(globs: Sequence[str]) -> list[str]:
    """fnmatch globs of component names as key-chunk patterns (``camera-*`` -> ``camera-$*``; a glob with
    ``?`` or ``[`` widens to ``*``), deduplicated; ``*`` alone if any pattern is ``*``."""
    out: list[str] = []
    for g in globs:
        p = "*" if ("?" in g or "[" in g or g in ("", "*", "auto")) else g.replace("*", "$*")
        if p == "*":
            return ["*"]
        if p not in out:
            out.append(p)
    return out


def component_of(key: str) -> str:
    """The component chunk of a member key ``rc/<component>/<Interface>/<member>``."""
    return str(key).split("/")[1]


def alive_key(interface: str, component: str, node_id: str = "") -> str:
    """Key of the liveliness token of ``component`` implementing ``interface``."""
    return f"{PREFIX}/{ALIVE}/{interface}/{component}/{node_id or NO_NODE}"


def alive_pattern(interface: str, component: str = "*") -> str:
    """Liveliness pattern matching every component (or one) implementing ``interface``."""
    return f"{PREFIX}/{ALIVE}/{interface}/{component}/*"


@dataclass(frozen=True)
class Peer:
    """A discovered component implementing an interface; node_id '' if it named none."""

    interface: str
    component: str
    node_id: str


def parse_alive_key(key: str) -> Peer:
    """Parse a liveliness key into a Peer; ValueError if it is not one."""
    parts = str(key).split("/")
    if len(parts) != 5 or parts[0] != PREFIX or parts[1] != ALIVE:
        raise ValueError(f"not a liveliness key: {key!r}")
    node = parts[4]
    return Peer(parts[2], parts[3], "" if node == NO_NODE else node)
