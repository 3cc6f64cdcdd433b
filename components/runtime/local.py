"""The in-process runtime: the same Worker classes on a simulated clock, with no network
(``LocalBus``: streams, proxy calls and liveliness inside one process; ``LocalRuntime``: the
``Runtime`` API over it; ``SimClock``). A scheduler (the lockstep) calls ``compute_due`` in a fixed
order, so a run depends only on its inputs.
"""

from __future__ import annotations

import fnmatch
from collections import deque
from collections.abc import Callable
from typing import Any, TypeVar

from rclaser.interfaces import codec, keys
from rclaser.interfaces.idsl import Interface, Method

from .api import Arrival, Publisher, Runtime, Worker
from .clock import Clock
from .common_behavior import CommonBehaviorServant
from .conf import Config
from .proxies import Caller, ProxyUnavailable, Prx, RemoteError

P = TypeVar("P", bound=Prx)


class SimClock:
    """Simulated time: starts at ``epoch_ns`` (wall stamps) / 0 s (monotonic); advanced by the scheduler."""

    def __init__(self, *, epoch_ns: int = 1_700_000_000_000_000_000) -> None:
        self.epoch_ns = epoch_ns
        self.t_ns = 0

    def advance(self, dt_ns: int) -> None:
        """Move time forward by dt_ns (> 0)."""
        self.t_ns += dt_ns

    def now_ns(self) -> int:
        """Simulated wall-clock stamp, ns."""
        return self.epoch_ns + self.t_ns

    def monotonic(self) -> float:
        """Simulated seconds since the start."""
        return self.t_ns / 1e9


class LocalBus:
    """Streams, servants and liveliness tokens of the components of one process, standing in for Zenoh.

    Streams are delivered to their subscribers synchronously, in subscription order, as soon as they
    are published; proxy calls go straight to the servant (under its runtime's lock); liveliness tokens
    drive the same ``watch`` callbacks. With ``use_codec`` every message -- streams, proxy requests and
    replies -- passes through the wire codec (encode, then decode for each receiver: float32 fields
    rounded, ``validate()`` run), as it would live; without it (the default: faster) the published
    object itself is handed over (nothing crosses a process; a publisher never changes a message after
    publishing it). A message published during a delivery is delivered after it, so each key's messages
    arrive in order; unlike live, a component's callbacks run inside the publisher's call (there is one
    thread).
    """

    def __init__(self, *, use_codec: bool = False) -> None:
        self.use_codec = use_codec
        #: key -> callbacks(message, key); patterns (``*`` chunks) apart
        self.subscribers: dict[str, list[Callable[[Any, str], None]]] = {}
        self.patterns: dict[str, list[Callable[[Any, str], None]]] = {}
        self.servants: dict[tuple[str, str], tuple[Runtime, object]] = {}
        self.tokens: list[keys.Peer] = []
        self.watchers: list[tuple[str, str, Callable[[keys.Peer], None], Callable[[keys.Peer], None]]] = []
        self._queue: deque[tuple[str, object]] = deque()
        self._delivering = False

    def proxy(self, cls: type[P], component: str) -> P:
        """A typed proxy to ``component`` on this bus (for schedulers and tests)."""
        return cls(LocalCaller(self, cls.INTERFACE, component))

    def publish(self, key: str, msg: object) -> None:
        """Deliver ``msg`` to every subscriber of ``key`` now (with the codec each gets its own decoded
        copy). A message published while one is being delivered waits until that delivery ends, so
        every subscriber sees each key's messages in publication order (as over Zenoh)."""
        self._queue.append((key, msg))
        if self._delivering:
            return
        self._delivering = True
        try:
            while self._queue:
                self._deliver(*self._queue.popleft())
        finally:
            self._delivering = False
            self._queue.clear()

    def subscribe(self, pattern: str, callback: Callable[[Any, str], None]) -> Callable[[], None]:
        """Deliver the messages of a key, or of the keys a pattern with ``*`` chunks matches, to
        ``callback(message, key)``; the function that ends it."""
        pattern = pattern.replace("$*", "*")  # Zenoh's in-chunk wildcard, as fnmatch spells it
        subs = (self.patterns if "*" in pattern else self.subscribers).setdefault(pattern, [])
        subs.append(callback)
        return lambda: subs.remove(callback) if callback in subs else None

    def _deliver(self, key: str, msg: object) -> None:
        subs = list(self.subscribers.get(key, ()))
        for pattern, cbs in self.patterns.items():
            if fnmatch.fnmatchcase(key, pattern):
                subs += cbs
        if not subs:
            return
        if self.use_codec:
            payload, attachment = codec.encode(msg)
            for callback in subs:
                callback(codec.decode(payload, attachment, type(msg)), key)
        else:
            for callback in subs:
                callback(msg, key)

    def declare_token(self, peer: keys.Peer) -> None:
        """A component announces an interface; matching watchers are told."""
        self.tokens.append(peer)
        for iface, pattern, on_join, _ in list(self.watchers):
            if iface == peer.interface and fnmatch.fnmatchcase(peer.component, pattern):
                on_join(peer)

    def withdraw_token(self, peer: keys.Peer) -> None:
        """The component leaves; matching watchers are told."""
        if peer in self.tokens:
            self.tokens.remove(peer)
            for iface, pattern, _, on_leave in list(self.watchers):
                if iface == peer.interface and fnmatch.fnmatchcase(peer.component, pattern):
                    on_leave(peer)


class LocalCaller(Caller):
    """Proxy calls go straight to the servant's runtime on the bus (``ProxyUnavailable`` if none)."""

    def __init__(self, bus: LocalBus, interface: Interface, component: str, *, sender: str = "") -> None:
        super().__init__(interface, keys.check_name(component), sender=sender)
        self.bus = bus

    def invoke(self, method: Method, request: object) -> object:
        """Call the servant under its runtime's lock (through the codec with the bus's use_codec)."""
        served = self.bus.servants.get((self.component, self.interface.name))
        if served is None:
            raise ProxyUnavailable(f"{self.component} does not serve {self.interface.name}")
        rt, servant = served
        if self.bus.use_codec:  # as on the wire: float32 fields rounded, validate() run
            request = codec.decode(*codec.encode(request), method.request)
        try:
            result = rt.call_servant(method, getattr(servant, method.name), request, caller=self.sender)
        except Exception as exc:
            raise RemoteError(f"{self.component}.{method.name}: {type(exc).__name__}: {exc}") from exc
        if self.bus.use_codec:
            result = codec.decode(*codec.encode(result), method.response)
        return result


class LocalPublisher(Publisher):
    """Publishes one stream on the bus: delivered to its subscribers now."""

    def __init__(self, rt: LocalRuntime, interface: Interface, stream: str) -> None:
        super().__init__(rt, interface, stream)
        self.bus = rt.bus

    def send(self, msg: object) -> None:
        """Deliver to the bus's subscribers now."""
        self.bus.publish(self.key, msg)

    def undeclare(self) -> None:
        """Nothing is declared on a local bus for a publisher."""


class LocalRuntime(Runtime):
    """Runs one Worker on a ``LocalBus`` and a given clock; ``compute_due(now_ns)`` is called by a scheduler."""

    def __init__(self, worker_cls: type[Worker], cfg: Config, bus: LocalBus, *, clock: Clock) -> None:
        self.bus = bus
        self.next_due_ns: int | None = None
        super().__init__(worker_cls, cfg, clock=clock, common_behavior=CommonBehaviorServant)

    def _serve(self, interface: Interface, servant: object, node_id: str) -> list[Callable[[], None]]:
        key = (self.name, interface.name)
        self.bus.servants[key] = (self, servant)
        peer = keys.Peer(interface=interface.name, component=self.name, node_id=node_id)
        self.bus.declare_token(peer)
        return [lambda: self.bus.servants.pop(key, None), lambda: self.bus.withdraw_token(peer)]

    def _publisher(self, interface: Interface, stream: str) -> Publisher:
        return LocalPublisher(self, interface, stream)

    def _caller(self, interface: Interface, component: str) -> Caller:
        return LocalCaller(self.bus, interface, component, sender=self.name)

    def _subscribe(self, key: str, cls: type, counter: str, deliver: Callable[[object, Arrival, str], None],
                   max_bytes: Callable[[str], int | None], *, wanted: bool = False) -> Callable[[], None]:
        def on_message(msg: object, where: str) -> None:
            if wanted and max_bytes(where) is None:
                self.stats.count(f"ignored/{counter}")
                return
            self.stats.count(f"received/{counter}")
            now_ns = self.clock.now_ns()
            deliver(msg, Arrival(self.clock.monotonic(), now_ns, now_ns), where)  # one clock: sent as it arrives

        return self.bus.subscribe(key, on_message)

    def _watch(self, interface: Interface, component: str,
               on_token: Callable[[keys.Peer, bool], None]) -> Callable[[], None]:
        watcher = (interface.name, component, lambda peer: on_token(peer, True), lambda peer: on_token(peer, False))
        self.bus.watchers.append(watcher)
        for peer in list(self.bus.tokens):
            if peer.interface == interface.name and fnmatch.fnmatchcase(peer.component, component):
                on_token(peer, True)
        return lambda: self.bus.watchers.remove(watcher) if watcher in self.bus.watchers else None

    def start(self) -> None:
        """Start the worker and serve its interfaces; its first compute() is due at once."""
        super().start()
        self.next_due_ns = None

    def compute_due(self, now_ns: int) -> bool:
        """Call compute() if its period has come at simulated ``now_ns``; True if it ran."""
        period_ns = int(self.cfg["Period"]) * 1_000_000
        if period_ns <= 0 or self.state != "Running":
            return False
        if self.next_due_ns is None:
            self.next_due_ns = now_ns
        if now_ns < self.next_due_ns:
            return False
        self.next_due_ns += period_ns
        self.compute_once()
        return True
