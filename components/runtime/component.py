"""The generic component runtime (RoboComp's GenericWorker, written once, over Zenoh).

A component is a ``Worker`` subclass (the specific worker) run by a ``Runtime``, which
owns the Zenoh session, serves the worker's interfaces and CommonBehavior, declares a
liveliness token per interface, hands out publishers, subscriptions, proxies and
discovery watches, and calls ``compute()`` every ``Period`` ms. Every entry point into
the worker (compute, RPC handlers, stream callbacks, discovery callbacks) runs under one
re-entrant lock, so a worker needs no locking of its own.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections.abc import Callable
from typing import Any, ClassVar

import zenoh

from ...interfaces import codec, keys
from ...interfaces.idsl import COMMON_BEHAVIOR, Interface
from .clock import Clock, RealClock
from .conf import Config, Param
from .rpc import Proxy, serve_method
from .session import ZENOH_PARAMS
from .stats import Stats

RUNTIME_PARAMS: tuple[Param, ...] = (
    Param("Name", "str", "", "component name on the bus (key chunk); default: the component's own name"),
    Param("Period", "int", None, "compute() period, ms (0 = event-driven only)", min=0, editable=True),
    Param("ProxyTimeoutMs", "int", 1000, "how long a proxy call waits for an answer, ms", min=1, editable=True),
    *ZENOH_PARAMS,
)


class Worker:
    """The specific worker of a component: subclass it.

    Class attributes: NAME (default component name and console script), HELP (one line),
    PARAMS (its ``.conf`` keys), IMPLEMENTS ((Interface, adapter) pairs: the interfaces it
    serves and the RoboComp ``<adapter>.Endpoints`` key naming each), DEFAULT_PERIOD_MS.
    A servant method is named after the interface method: ``getLaserData(self)`` for an
    Empty request, ``setSpeedBase(self, request)`` otherwise.
    """

    NAME: ClassVar[str] = "component"
    HELP: ClassVar[str] = ""
    PARAMS: ClassVar[tuple[Param, ...]] = ()
    IMPLEMENTS: ClassVar[tuple[tuple[Interface, str], ...]] = ()
    DEFAULT_PERIOD_MS: ClassVar[int] = 100

    def __init__(self, rt: Runtime) -> None:
        self.rt = rt
        self.cfg = rt.cfg
        self.log = rt.log

    @classmethod
    def all_params(cls) -> tuple[Param, ...]:
        """The worker's keys, then the runtime's (with this worker's default Period)."""
        runtime = tuple(
            dataclasses.replace(p, default=cls.DEFAULT_PERIOD_MS) if p.key == "Period" else p
            for p in RUNTIME_PARAMS
        )
        return (*cls.PARAMS, *runtime)

    @classmethod
    def check(cls, cfg: Config) -> None:
        """Cross-key checks before the bus is touched; raise ``cfg.error(key, msg)``."""

    def node_id(self, interface: Interface) -> str:
        """InnerModel node id named in the liveliness token of ``interface`` ('' if none)."""
        return ""

    def start(self) -> None:
        """Called once the session is open and the interfaces are served."""

    def compute(self) -> None:
        """Called every Period ms."""

    def stop(self) -> None:
        """Called once before the session closes."""

    def on_parameters(self, changed: dict[str, Any]) -> None:
        """Editable parameters changed (setParameterList / reloadConfig); values already set."""

    def update_gauges(self) -> None:
        """Refresh gauges (``self.rt.stats.gauge``) before getState answers."""


class Runtime:
    """Runs one Worker on one Zenoh session."""

    def __init__(self, worker_cls: type[Worker], cfg: Config, session: zenoh.Session, *,
                 clock: Clock | None = None) -> None:
        self.cfg = cfg
        self.name = keys.check_name(cfg["Name"] or worker_cls.NAME)
        self.log = logging.getLogger(self.name)
        self.session = session
        self.clock: Clock = clock or RealClock()
        self.stats = Stats()
        self.lock = threading.RLock()
        self.stop_event = threading.Event()
        self.state = "Starting"
        self.started_at = self.clock.monotonic()
        self._declared: list[Any] = []  # queryables, subscribers, tokens: undeclared on close
        self.worker = worker_cls(self)

    # ------------------------------------------------------------------ serving
    def serve(self, interface: Interface, servant: object, *, node_id: str = "") -> None:
        """Serve every method of ``interface`` by ``servant``'s methods of the same names and
        declare its liveliness token ``rc/alive/<Interface>/<name>/<node_id>``."""
        for method in interface.methods:
            handler = getattr(servant, method.name, None)
            if handler is None:
                raise TypeError(f"{type(servant).__name__} does not implement {interface.name}.{method.name}")
            self._declared.append(serve_method(
                self.session, component=self.name, interface=interface, method=method, handler=handler,
                lock=self.lock, stats=self.stats, log=self.log))
        token_key = keys.alive_key(interface.name, self.name, node_id)
        self._declared.append(self.session.liveliness().declare_token(token_key))
        self.log.info("serving %s (token %s)", interface.name, token_key)

    def publisher(self, interface: Interface, stream: str) -> StreamPublisher:
        """A publisher of ``stream`` of ``interface`` under this component's name."""
        return StreamPublisher(self, interface, stream)

    # ------------------------------------------------------------------ requiring
    def proxy(self, interface: Interface, component: str) -> Proxy:
        """A proxy to ``component``'s ``interface`` (timeout: ProxyTimeoutMs)."""
        return Proxy(self.session, interface, component, timeout_s=self.cfg["ProxyTimeoutMs"] / 1000)

    def subscribe(self, component: str, interface: Interface, stream: str,
                  callback: Callable[..., None], *, with_arrival: bool = False) -> zenoh.Subscriber:
        """Call ``callback(message)`` (under the lock) for each message of ``component``'s
        stream -- ``callback(message, arrival_s)`` with ``with_arrival``, arrival_s being the
        monotonic time the sample arrived, before decoding and waiting for the lock.
        Payloads that do not decode are dropped, counted and logged."""
        cls = interface.stream(stream)
        key = keys.member_key(keys.check_name(component), interface.name, stream)
        counter = f"{component}/{interface.name}/{stream}"

        def on_sample(sample: zenoh.Sample) -> None:
            arrival = self.clock.monotonic()
            self.stats.count(f"received/{counter}")
            try:
                att = sample.attachment.to_bytes() if sample.attachment is not None else None
                msg = codec.decode(sample.payload.to_bytes(), att, cls)
            except codec.DecodeError as exc:
                self.drop(f"decode/{counter}", exc)
                return
            with self.lock:
                try:
                    callback(msg, arrival) if with_arrival else callback(msg)
                except Exception:
                    self.stats.count(f"errors/{counter}")
                    self.log.exception("callback for %s failed", counter)

        sub = self.session.declare_subscriber(key, on_sample)
        self._declared.append(sub)
        return sub

    def watch(self, interface: Interface, *, on_join: Callable[[keys.Peer], None],
              on_leave: Callable[[keys.Peer], None], component: str = "*") -> zenoh.Subscriber:
        """Dynamic discovery: ``on_join(peer)`` for every component implementing
        ``interface`` (those alive now, then each that appears), ``on_leave(peer)`` when its
        token goes (clean exit, crash, or link loss after the lease)."""

        def on_token(sample: zenoh.Sample) -> None:
            try:
                peer = keys.parse_alive_key(str(sample.key_expr))
            except ValueError as exc:
                self.drop("liveliness", exc)
                return
            joined = sample.kind == zenoh.SampleKind.PUT
            self.log.info("%s %s %s (node %s)", interface.name, peer.component,
                          "joined" if joined else "left", peer.node_id or "-")
            with self.lock:
                try:
                    (on_join if joined else on_leave)(peer)
                except Exception:
                    self.log.exception("discovery callback failed")

        pattern = keys.alive_pattern(interface.name, component)
        sub = self.session.liveliness().declare_subscriber(pattern, on_token, history=True)
        self._declared.append(sub)
        return sub

    def drop(self, reason: str, detail: object = "") -> None:
        """Count a dropped input under 'dropped/<reason>' and log it (first 5, then every 100th)."""
        name = f"dropped/{reason}"
        self.stats.count(name)
        n = self.stats.get(name)
        if n <= 5 or n % 100 == 0:
            self.log.warning("dropped (%s, %d so far): %s", reason, n, detail)

    # ------------------------------------------------------------------ running
    def request_stop(self) -> None:
        """Ask the loop to end (signal, killYourSelf)."""
        self.stop_event.set()

    def run(self) -> None:
        """Serve, start the worker, call compute() every Period ms until stopped, then close."""
        from .common_behavior import CommonBehaviorServant

        try:
            self.serve(COMMON_BEHAVIOR, CommonBehaviorServant(self))
            for interface, _adapter in self.worker.IMPLEMENTS:
                self.serve(interface, self.worker, node_id=self.worker.node_id(interface))
            with self.lock:
                self.worker.start()
            self.state = "Running"
            self.log.info("running (period %s ms)", self.cfg["Period"])
            next_at = self.clock.monotonic()
            while not self.stop_event.is_set():
                period = self.cfg["Period"] / 1000
                if period <= 0:
                    self.stop_event.wait(0.5)
                    continue
                next_at = max(next_at + period, self.clock.monotonic() - period)
                with self.lock:
                    try:
                        self.worker.compute()
                    except Exception:
                        self.stats.count("errors/compute")
                        self.log.exception("compute() failed")
                self.stop_event.wait(max(0.0, next_at - self.clock.monotonic()))
        finally:
            self.close()

    def close(self) -> None:
        """Stop the worker, withdraw tokens, undeclare everything (the session stays open)."""
        self.state = "Stopping"
        with self.lock:
            try:
                self.worker.stop()
            except Exception:
                self.log.exception("stop() failed")
        for entity in reversed(self._declared):
            try:
                entity.undeclare()
            except Exception as exc:  # already gone with a closing session
                self.log.debug("undeclare: %s", exc)
        self._declared.clear()
        self.log.info("stopped")


class StreamPublisher:
    """Publishes one stream; fills the header's seq (and stampNs when 0) of each message."""

    def __init__(self, rt: Runtime, interface: Interface, stream: str) -> None:
        self.rt = rt
        self.cls = interface.stream(stream)
        self.key = keys.member_key(rt.name, interface.name, stream)
        self.counter = f"published/{interface.name}/{stream}"
        self.seq = 0
        self._pub = rt.session.declare_publisher(self.key)
        rt._declared.append(self._pub)

    def put(self, msg: object) -> None:
        """Encode and publish ``msg`` (an instance of the stream's message class)."""
        if not isinstance(msg, self.cls):
            raise TypeError(f"{self.key} carries {self.cls.__name__}, not {type(msg).__name__}")
        header = getattr(msg, "header", None)
        if header is not None:
            self.seq += 1
            header.seq = self.seq
            if not header.stampNs:
                header.stampNs = self.rt.clock.now_ns()
        self.send(msg)
        self.rt.stats.count(self.counter)

    def send(self, msg: object) -> None:
        """Encode and put on the Zenoh publisher."""
        payload, attachment = codec.encode(msg)
        self._pub.put(payload, attachment=attachment)
