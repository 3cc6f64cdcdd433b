"""The in-process runtime: the same Worker classes on a simulated clock, with no network.

A ``LocalBus`` stands in for Zenoh inside one process: streams are delivered to their
subscribers synchronously, in subscription order, as soon as they are published; proxy
calls go straight to the servant; liveliness tokens drive the same ``watch`` callbacks.
With ``use_codec`` every message -- streams, proxy requests and replies -- passes through the
wire codec (encode, then decode for each receiver: float32 fields rounded, ``validate()``
run), as it would live; without it (the default: faster) the published object itself is
handed over (nothing crosses a process; a publisher never changes a message after
publishing it). A message published during a delivery is delivered after it, so each key's
messages arrive in order; unlike live, a component's callbacks run inside the publisher's
call (there is one thread). ``LocalRuntime`` gives a worker the
``Runtime`` API over such a bus; a scheduler (the simulator's lockstep) calls
``compute_due`` in a fixed order, so a run depends only on its inputs.
"""

from __future__ import annotations

import fnmatch
import logging
import threading
from collections import deque
from collections.abc import Callable
from typing import Any

from ...interfaces import codec, keys
from ...interfaces import messages as m
from ...interfaces.idsl import Interface, Method
from .clock import Clock
from .component import Runtime, StreamPublisher, Worker
from .conf import Config
from .rpc import MethodsByName, ProxyUnavailable, RemoteError
from .stats import Stats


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
    """Streams, servants and liveliness tokens of the components of one process."""

    def __init__(self, *, use_codec: bool = False) -> None:
        self.use_codec = use_codec
        self.subscribers: dict[str, list[Callable[[Any], None]]] = {}
        self.servants: dict[tuple[str, str], object] = {}
        self.tokens: list[keys.Peer] = []
        self.watchers: list[tuple[str, str, Callable[[keys.Peer], None], Callable[[keys.Peer], None]]] = []
        self._queue: deque[tuple[str, object]] = deque()
        self._delivering = False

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

    def _deliver(self, key: str, msg: object) -> None:
        subs = self.subscribers.get(key)
        if not subs:
            return
        if self.use_codec:
            payload, attachment = codec.encode(msg)
            for callback in list(subs):
                callback(codec.decode(payload, attachment, type(msg)))
        else:
            for callback in list(subs):
                callback(msg)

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


class LocalProxy(MethodsByName):
    """A proxy whose calls go straight to the servant on the bus (``ProxyUnavailable`` if none)."""

    def __init__(self, bus: LocalBus, interface: Interface, component: str) -> None:
        self.bus, self.interface, self.component = bus, interface, keys.check_name(component)

    def invoke(self, method: Method, request: object) -> Any:
        """Call the servant directly (through the codec with the bus's use_codec)."""
        method_name = method.name
        servant = self.bus.servants.get((self.component, self.interface.name))
        if servant is None:
            raise ProxyUnavailable(f"{self.component} does not serve {self.interface.name}")
        if self.bus.use_codec:  # as on the wire: float32 fields rounded, validate() run
            request = codec.decode(*codec.encode(request), method.request)
        try:
            result = getattr(servant, method_name)() if method.request is m.Empty else \
                getattr(servant, method_name)(request)
            if result is None:
                result = m.Empty()
            if not isinstance(result, method.response):
                raise TypeError(f"returned {type(result).__name__}, not {method.response.__name__}")
        except Exception as exc:
            raise RemoteError(f"{self.component}.{method_name}: {type(exc).__name__}: {exc}") from exc
        if self.bus.use_codec:
            result = codec.decode(*codec.encode(result), method.response)
        return None if isinstance(result, m.Empty) else result


class LocalPublisher(StreamPublisher):
    """Publishes one stream on the bus; fills the header's seq (and stampNs when 0)."""

    def __init__(self, rt: LocalRuntime, interface: Interface, stream: str) -> None:
        self.rt = rt
        self.cls = interface.stream(stream)
        self.key = keys.member_key(rt.name, interface.name, stream)
        self.counter = f"published/{interface.name}/{stream}"
        self.seq = 0

    def send(self, msg: object) -> None:
        """Deliver to the bus's subscribers now."""
        self.rt.bus.publish(self.key, msg)


class LocalRuntime(Runtime):
    """Runs one Worker on a ``LocalBus`` and a given clock; ``compute_due(now_ns)`` is called by a scheduler."""

    def __init__(self, worker_cls: type[Worker], cfg: Config, bus: LocalBus, *, clock: Clock) -> None:
        self.cfg = cfg
        self.name = keys.check_name(cfg["Name"] or worker_cls.NAME)
        self.log = logging.getLogger(self.name)
        self.session = None
        self.bus = bus
        self.clock = clock
        self.stats = Stats()
        self.lock = threading.RLock()
        self.stop_event = threading.Event()
        self.state = "Starting"
        self.started_at = clock.monotonic()
        self._declared = []
        self._peers: list[keys.Peer] = []
        self._subscriptions: list[tuple[str, Callable[[Any], None]]] = []
        self._watchers: list[tuple] = []
        self.next_due_ns: int | None = None
        self.worker = worker_cls(self)

    def serve(self, interface: Interface, servant: object, *, node_id: str = "") -> None:
        """Register ``servant`` for ``interface`` and announce it on the bus."""
        for method in interface.methods:
            if getattr(servant, method.name, None) is None:
                raise TypeError(f"{type(servant).__name__} does not implement {interface.name}.{method.name}")
        self.bus.servants[(self.name, interface.name)] = servant
        peer = keys.Peer(interface=interface.name, component=self.name, node_id=node_id)
        self._peers.append(peer)
        self.bus.declare_token(peer)

    def publisher(self, interface: Interface, stream: str) -> LocalPublisher:  # type: ignore[override]
        """A publisher of ``stream`` of ``interface`` under this component's name."""
        return LocalPublisher(self, interface, stream)

    def proxy(self, interface: Interface, component: str) -> LocalProxy:  # type: ignore[override]
        """A proxy to ``component``'s ``interface`` on the bus."""
        return LocalProxy(self.bus, interface, component)

    def subscribe(self, component: str, interface: Interface, stream: str,  # type: ignore[override]
                  callback: Callable[..., None], *, with_arrival: bool = False) -> None:
        """Call ``callback(message)`` (or ``(message, arrival_s)``) for each message of the stream."""
        interface.stream(stream)
        key = keys.member_key(keys.check_name(component), interface.name, stream)
        counter = f"{component}/{interface.name}/{stream}"

        def deliver(msg: object) -> None:
            self.stats.count(f"received/{counter}")
            try:
                callback(msg, self.clock.monotonic()) if with_arrival else callback(msg)
            except Exception:
                self.stats.count(f"errors/{counter}")
                self.log.exception("callback for %s failed", counter)

        self.bus.subscribers.setdefault(key, []).append(deliver)
        self._subscriptions.append((key, deliver))

    def watch(self, interface: Interface, *, on_join: Callable[[keys.Peer], None],  # type: ignore[override]
              on_leave: Callable[[keys.Peer], None], component: str = "*") -> None:
        """``on_join`` for every component serving ``interface`` now and later, ``on_leave`` when it stops."""
        watcher = (interface.name, component, on_join, on_leave)
        self.bus.watchers.append(watcher)
        self._watchers.append(watcher)
        for peer in list(self.bus.tokens):
            if peer.interface == interface.name and fnmatch.fnmatchcase(peer.component, component):
                on_join(peer)

    def start(self) -> None:
        """Serve the worker's interfaces and start it (CommonBehavior is not served in process)."""
        for interface, _adapter in self.worker.IMPLEMENTS:
            self.serve(interface, self.worker, node_id=self.worker.node_id(interface))
        self.worker.start()
        self.state = "Running"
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
        try:
            self.worker.compute()
        except Exception:
            self.stats.count("errors/compute")
            self.log.exception("compute() failed")
        return True

    def run(self) -> None:  # pragma: no cover - a scheduler drives a local runtime
        raise RuntimeError("a LocalRuntime is stepped by a scheduler (compute_due), not run()")

    def close(self) -> None:
        """Stop the worker and withdraw its tokens (watchers see it leave)."""
        self.state = "Stopping"
        try:
            self.worker.stop()
        except Exception:
            self.log.exception("stop() failed")
        for key, deliver in self._subscriptions:  # as the Zenoh runtime undeclares its subscribers
            self.bus.subscribers[key].remove(deliver)
        for watcher in self._watchers:
            self.bus.watchers.remove(watcher)
        self._subscriptions.clear()
        self._watchers.clear()
        for peer in self._peers:
            self.bus.withdraw_token(peer)
        for (component, _iface) in [k for k in self.bus.servants if k[0] == self.name]:
            self.bus.servants.pop((component, _iface), None)
        self._peers.clear()
        self.log.info("stopped")
