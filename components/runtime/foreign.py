"""Foreign keys: a capability of the Zenoh runtime (``rt.capability(ForeignKeys)``), not of the contract.

A bridge to another middleware that speaks Zenoh itself (ROS 2's rmw_zenoh) puts raw payloads on keys outside
this project's scheme (``0/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_...``), on a session without the robot's
namespace (a namespace would hide the keys from that middleware). Only a runtime on a Zenoh session has them; in
process (lockstep) ``capability`` answers None and the bridge says it cannot run there.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Protocol


class Withdrawable(Protocol):
    """Something declared that can be withdrawn (``undeclare()``, idempotent)."""

    def undeclare(self) -> None:
        """Withdraw it."""


class ForeignPublisher(abc.ABC):
    """Puts raw payloads on one foreign key."""

    @abc.abstractmethod
    def put(self, payload: bytes, *, attachment: bytes | None = None) -> None:
        """Send one sample."""

    @abc.abstractmethod
    def undeclare(self) -> None:
        """Withdraw the publisher."""


class ForeignKeys(abc.ABC):
    """Keys of another middleware, on a session without the robot's namespace. What is declared through it is
    withdrawn with the component (its subscriptions first, its publishers and tokens after ``stop()``), and every
    callback runs in the worker under its lock, as the contract's own do."""

    #: the robot's namespace on the project's own keys ('' : none), which the foreign keys do not carry
    namespace: str = ""

    @abc.abstractmethod
    def publisher(self, key: str, *, encoding: str = "") -> ForeignPublisher:
        """A publisher of raw payloads on ``key``."""

    @abc.abstractmethod
    def subscribe(self, key: str, callback: Callable[[bytes, bytes | None, str], None], *, max_bytes: int,
                  counter: str = "") -> Withdrawable:
        """``callback(payload, attachment, key)`` under the lock for each sample of ``key`` (a key or pattern); a
        payload larger than ``max_bytes`` is dropped (counted, logged) unread. ``counter`` names it in the counters
        (default: the key)."""

    @abc.abstractmethod
    def token(self, key: str) -> Withdrawable:
        """A liveliness token on ``key``, withdrawn when the component stops."""

    @abc.abstractmethod
    def session_id(self) -> str:
        """The id of the session that carries the foreign keys (Zenoh's zid, lowercase hex)."""
