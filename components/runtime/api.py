"""The component contract (RoboComp's GenericWorker, written once): ``Worker`` is the specific
worker of a component, ``Runtime`` what runs it -- serving its interfaces and CommonBehavior,
liveliness tokens, publishers, subscriptions, typed proxies, discovery, counters, the clock.

No transport here: ``zenoh_runtime.ZenohRuntime`` (live) and ``local.LocalRuntime`` (one process,
simulated clock) implement it, and what they share is written here once. The contract as a component
writer sees it: components/runtime/README.md, "The contract".
"""

from __future__ import annotations

import abc
import contextvars
import dataclasses
import logging
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, TypeVar

from rclaser.interfaces import keys
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import COMMON_BEHAVIOR, Interface, Method

from .clock import Clock
from .conf import Config, Param
from .proxies import Caller, Prx
from .stats import Stats

RUNTIME_PARAMS: tuple[Param, ...] = (
    Param("Name", "str", "", "component name on the bus (key chunk); default: the component's own name"),
    Param("HostName", "str", "", "the host it runs on, as a deployment names it (rc-deploy up sets it); default: "
          "the machine's hostname"),
    Param("Period", "int", None, "compute() period, ms (0 = event-driven only)", min=0, max=3_600_000,
          editable=True),
    Param("ProxyTimeoutMs", "int", 1000, "how long a proxy call waits for an answer, ms", min=1, max=60_000,
          editable=True),
)

P = TypeVar("P", bound=Prx)
C = TypeVar("C")

_CALLER: contextvars.ContextVar[str] = contextvars.ContextVar("rclaser_caller", default="")


def current_caller() -> str:
    """Inside a servant's method: the name of the component (or tool) that called it, '' if unnamed. Not
    authentication (the secure profile's access control is): a base's arbitration of well-behaved
    commanders."""
    return _CALLER.get()

#: a drop reason is logged at most once per this many seconds (counted always)
DROP_LOG_EVERY_S = 10.0


def message_cap(cls: type, max_bytes: int | None, *, what: str) -> int | None:
    """The largest payload a subscriber of ``cls`` messages accepts, bytes (None: any the transport carries):
    ``max_bytes`` if given, else the message's own ``MAX_BYTES``; TypeError for a message sized by its sender
    (``SIZED_BY_SENDER``: depth and colour frames, point clouds) without ``max_bytes``, whose decoder would
    otherwise be handed whatever a sender puts on the bus."""
    if max_bytes is not None:
        return int(max_bytes)
    if getattr(cls, "SIZED_BY_SENDER", False):
        raise TypeError(f"{what} carries {cls.__name__}, sized by its sender: subscribe with max_bytes (for depth: "
                        "TDepth.max_message_bytes(width, height) of the camera's node)")
    return getattr(cls, "MAX_BYTES", None)


@dataclass(frozen=True)
class Arrival:
    """When a message arrived: ``monotonic_s`` and ``wall_ns`` on this host's clocks (taken before
    decoding and waiting for the lock), and ``sent_ns``, the sender's wall clock when it was sent
    (Zenoh's timestamp of the sample, ns since the Unix epoch; None where the transport has none).
    ``wall_ns - sent_ns`` is the transport's latency plus the sender's clock offset."""

    monotonic_s: float
    wall_ns: int
    sent_ns: int | None = None


class Subscription(Protocol):
    """Something declared on the bus that can be withdrawn (a subscription, a watch, a queryable, a token)."""

    def undeclare(self) -> None:
        """Withdraw it (idempotent)."""


class Worker:
    """The specific worker of a component: subclass it.

    Class attributes: NAME (default component name and console script), HELP (one line),
    PARAMS (its ``.conf`` keys), IMPLEMENTS ((Interface, adapter) pairs: the interfaces it
    serves and the RoboComp ``<adapter>.Endpoints`` key naming each), DEFAULT_PERIOD_MS.
    A servant method is named after the interface method: ``getLaserData(self)`` for an
    Empty request, ``setSpeedBase(self, request)`` otherwise; ``servant(interface)`` says
    which object serves an interface (the worker itself unless a shared servant does).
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

    def node_id(self) -> str:
        """InnerModel node id named in the liveliness tokens of its interfaces ('' if none)."""
        return ""

    def servant(self, interface: Interface) -> object:
        """The object serving ``interface`` (called after ``start()``): the worker itself by default."""
        return self

    def start(self) -> None:
        """Called once the session is open, before the interfaces are served."""

    def compute(self) -> None:
        """Called every Period ms."""

    def stop(self) -> None:
        """Called once before the worker's publishers, queryables and tokens are withdrawn."""

    def on_parameters(self, changed: dict[str, Any]) -> None:
        """Editable parameters changed (setParameterList / reloadConfig); values already set. Raise to refuse
        them (having changed nothing): the old values are put back and the caller gets the error."""

    def on_reload(self, changed: dict[str, Any]) -> None:
        """reloadConfig re-read the .conf (``changed``: its editable keys that changed, maybe none; values
        already set); a worker that loaded other files at start re-reads them here (laserrgbd: its
        InnerModel). Raise to refuse, as ``on_parameters``. Default: ``on_parameters`` when a key changed."""
        if changed:
            self.on_parameters(changed)

    def update_gauges(self) -> None:
        """Refresh gauges (``self.rt.stats.gauge``) before getState answers."""


class Publisher(abc.ABC):
    """Publishes one stream under the component's name; fills the header's seq (and stampNs when 0)."""

    def __init__(self, rt: Runtime, interface: Interface, stream: str) -> None:
        self.rt = rt
        self.cls = interface.stream(stream)
        self.key = keys.member_key(rt.name, interface.name, stream)
        self.counter = f"published/{interface.name}/{stream}"
        self.seq = 0

    def put(self, msg: object) -> None:
        """Publish ``msg`` (an instance of the stream's message class); nothing once the runtime stopped."""
        if not isinstance(msg, self.cls):
            raise TypeError(f"{self.key} carries {self.cls.__name__}, not {type(msg).__name__}")
        if self.rt.state == "Stopped":
            return
        header = getattr(msg, "header", None)
        if header is not None:
            self.seq += 1
            header.seq = self.seq
            if not header.stampNs:
                header.stampNs = self.rt.clock.now_ns()
        self.send(msg)
        self.rt.stats.count(self.counter)

    @abc.abstractmethod
    def send(self, msg: object) -> None:
        """Carry the message to the subscribers (encoded on the wire, or handed over in process)."""

    @abc.abstractmethod
    def undeclare(self) -> None:
        """Withdraw the publisher."""


class _Handle:
    """A declared entity in one of the runtime's registries; ``undeclare`` withdraws it once."""

    def __init__(self, registry: list[_Handle], undeclare: Callable[[], None], log: logging.Logger) -> None:
        self._registry, self._undeclare, self._log = registry, undeclare, log
        registry.append(self)

    def undeclare(self) -> None:
        if self in self._registry:
            self._registry.remove(self)
            try:
                self._undeclare()
            except Exception as exc:  # already gone with a closing session
                self._log.debug("undeclare: %s", exc)


class Served:
    """An interface being served (its queryables and liveliness token): ``withdraw()`` undeclares them."""

    def __init__(self, handles: list[_Handle], on_withdraw: Callable[[], None]) -> None:
        self._handles, self._on_withdraw = handles, on_withdraw

    @property
    def active(self) -> bool:
        """Still served."""
        return bool(self._handles)

    def withdraw(self) -> None:
        """Undeclare the queryables and the token (once)."""
        if not self._handles:
            return
        for h in self._handles:
            h.undeclare()
        self._handles = []
        self._on_withdraw()


class Runtime(abc.ABC):
    """Runs one Worker: the API a worker sees (``self.rt``), whatever the transport.

    What every transport shares is here -- the checks, the delivery of a message to the worker under
    the lock, the servant call, the counters, the order of a clean stop; a transport only moves bytes
    or objects. Every entry into the worker (compute, RPC handlers, stream callbacks, discovery
    callbacks) runs under one re-entrant lock, so a worker needs no locking of its own. Once the
    runtime is closing no callback enters the worker any more, and what the worker uses (its
    publishers, queryables, tokens) is undeclared only after its ``stop()``.
    """

    def __init__(self, worker_cls: type[Worker], cfg: Config, *, clock: Clock,
                 common_behavior: Callable[[Runtime], object]) -> None:
        """``common_behavior(runtime)``: the CommonBehavior servant ``start`` serves (``common_behavior.py``'s,
        given by each transport: the contract does not build it)."""
        self.cfg = cfg
        self.name = keys.check_name(cfg["Name"] or worker_cls.NAME)
        self.log = logging.getLogger(self.name)
        self.clock = clock
        self.stats = Stats()
        self.lock = threading.RLock()
        self.stop_event = threading.Event()
        self.state = "Starting"
        self.closing = False
        self.exit_status = 0  #: what the process exits with once stopped (request_stop)
        self.started_at = clock.monotonic()
        self._drop_logged: dict[str, float] = {}
        self._inbound: list[_Handle] = []  # subscriptions and watches: withdrawn first when closing
        self._outbound: list[_Handle] = []  # publishers, queryables, tokens: withdrawn after stop()
        self._common_behavior = common_behavior
        self.worker = worker_cls(self)

    # ------------------------------------------------------------------ what a worker calls
    def serve(self, interface: Interface, servant: object, *, node_id: str = "") -> Served:
        """Serve every method of ``interface`` by ``servant``'s methods of the same names and
        declare its liveliness token ``rc/alive/<Interface>/<name>/<node_id>``. The returned handle's
        ``withdraw()`` undeclares them (a driver whose device is gone: its consumers see the token leave);
        ``serve`` again when it is back."""
        for method in interface.methods:
            if getattr(servant, method.name, None) is None:
                raise TypeError(f"{type(servant).__name__} does not implement {interface.name}.{method.name}")
        handles = [_Handle(self._outbound, undeclare, self.log) for undeclare in self._serve(interface, servant,
                                                                                           node_id)]
        token = keys.alive_key(interface.name, self.name, node_id)
        self.log.info("serving %s (token %s)", interface.name, token)
        return Served(handles, lambda: self.log.info("withdrew %s (token %s)", interface.name, token))

    def publisher(self, interface: Interface, stream: str) -> Publisher:
        """A publisher of ``stream`` of ``interface`` under this component's name."""
        pub = self._publisher(interface, stream)
        _Handle(self._outbound, pub.undeclare, self.log)
        return pub

    def proxy(self, cls: type[P], component: str) -> P:
        """A typed proxy (``DifferentialRobotPrx``, ...) to ``component`` (timeout: ProxyTimeoutMs)."""
        return cls(self._caller(cls.INTERFACE, keys.check_name(component)))

    def subscribe(self, component: str, interface: Interface, stream: str, callback: Callable[[Any, Arrival], None],
                  *, max_bytes: int | None = None) -> Subscription:
        """Call ``callback(message, arrival)`` (under the lock) for each message of ``component``'s stream;
        ``arrival`` says when it arrived (this host's clocks, before decoding and waiting for the lock) and when
        it was sent. A payload larger than ``max_bytes`` (checked before decoding; default the message's own
        ``MAX_BYTES``, if it declares one) or that does not decode is dropped, counted and logged. A stream of
        images (a message whose size follows the sender's frames: ``SIZED_BY_SENDER``) needs ``max_bytes``.
        Returns the subscription (``undeclare()`` ends it)."""
        cls = interface.stream(stream)
        key = keys.member_key(keys.check_name(component), interface.name, stream)
        counter = f"{component}/{interface.name}/{stream}"
        limit = message_cap(cls, max_bytes, what=key)

        def deliver(msg: object, arrival: Arrival, _key: str) -> None:
            self._enter(f"errors/{counter}", callback, msg, arrival)

        undeclare = self._subscribe(key, cls, counter, deliver, (lambda _key: limit))
        return _Handle(self._inbound, undeclare, self.log)

    def subscribe_any(self, interface: Interface, stream: str, callback: Callable[[str, object, Arrival], None], *,
                      max_bytes: Callable[[str], int | None], components: Sequence[str] = ("*",)) -> Subscription:
        """One subscription to ``stream`` of every component (or of those ``components`` names: names or
        fnmatch globs): ``callback(component, message, arrival)`` under the lock. ``max_bytes(component)``,
        asked before decoding: the largest payload accepted from it, or None for a component not wanted
        now (its messages are dropped undecoded, counted as 'ignored/<Interface>/<stream>'). Discovery with
        one declaration per pattern, whatever joins and leaves; a pattern keeps other components' streams
        from being routed to this one at all (from another host: across the link)."""
        cls = interface.stream(stream)
        counter = f"{interface.name}/{stream}"

        def deliver(msg: object, arrival: Arrival, key: str) -> None:
            self._enter(f"errors/{counter}", callback, keys.component_of(key), msg, arrival)

        def limit(key: str) -> int | None:
            return max_bytes(keys.component_of(key))

        patterns = keys.chunk_patterns(components)
        undeclares = [self._subscribe(keys.member_key(p, interface.name, stream), cls, counter, deliver, limit,
                                      wanted=True) for p in patterns]
        return _Handle(self._inbound, lambda: [u() for u in undeclares], self.log)

    def watch(self, interface: Interface, *, on_join: Callable[[keys.Peer], None],
              on_leave: Callable[[keys.Peer], None], component: str = "*") -> Subscription:
        """Dynamic discovery: ``on_join(peer)`` for every component implementing ``interface``
        (those alive now, then each that appears), ``on_leave(peer)`` when its token goes
        (clean exit, crash, or link loss after the lease)."""

        def on_token(peer: keys.Peer, joined: bool) -> None:
            self.log.info("%s %s %s (node %s)", interface.name, peer.component, "joined" if joined else "left",
                          peer.node_id or "-")
            self._enter("errors/discovery", on_join if joined else on_leave, peer)

        undeclare = self._watch(interface, component, on_token)
        return _Handle(self._inbound, undeclare, self.log)

    def _enter(self, error_counter: str, callback: Callable[..., None], *args: object) -> None:
        """Run a callback in the worker: under the lock, not once the runtime is closing; a failure is
        counted under ``error_counter`` and logged with its traceback, never raised."""
        with self.lock:
            if self.closing:
                return
            try:
                callback(*args)
            except Exception:
                self.stats.count(error_counter)
                self.log.exception("callback failed (%s)", error_counter)

    def drop(self, reason: str, detail: object = "") -> None:
        """Count a dropped input under 'dropped/<reason>' and log it: the first of each reason at once, then
        at most one line per reason every DROP_LOG_EVERY_S seconds, with the count so far."""
        name = f"dropped/{reason}"
        self.stats.count(name)
        n = self.stats.get(name)
        now = self.clock.monotonic()
        last = self._drop_logged.get(reason)
        if last is None or now - last >= DROP_LOG_EVERY_S:
            self._drop_logged[reason] = now
            self.log.warning("dropped (%s, %d so far): %s", reason, n, detail)

    # ------------------------------------------------------------------ shared by the transports
    def call_servant(self, method: Method, handler: Callable[..., Any], request: object, *,
                     caller: str = "") -> object:
        """Run one RPC under the lock: ``handler()`` for an Empty request, ``handler(request)``
        otherwise, ``caller`` (the sender its request names) readable by the servant as
        ``current_caller()``; the response message (Empty for None). TypeError for a wrong return
        type, RuntimeError once the component is stopping; the servant's own errors pass through."""
        with self.lock:
            if self.closing:
                raise RuntimeError(f"{self.name} is stopping")
            token = _CALLER.set(caller)
            try:
                result = handler() if method.request is m.Empty else handler(request)
            finally:
                _CALLER.reset(token)
        if result is None:
            result = m.Empty()
        if not isinstance(result, method.response):
            raise TypeError(f"{method.name} returned {type(result).__name__}, not {method.response.__name__}")
        return result

    # ------------------------------------------------------------------ capabilities
    def capability(self, kind: type[C]) -> C | None:
        """What this runtime offers beyond the contract, asked for by the worker that needs it: an instance of
        ``kind`` (e.g. ``foreign.ForeignKeys``, keys of another middleware, which only a Zenoh session has),
        or None when this runtime has none (the worker then says it cannot run here)."""
        return None

    # ------------------------------------------------------------------ the transport
    @abc.abstractmethod
    def _serve(self, interface: Interface, servant: object, node_id: str) -> list[Callable[[], None]]:
        """Declare the methods' endpoints and the liveliness token; their undeclare functions."""

    @abc.abstractmethod
    def _publisher(self, interface: Interface, stream: str) -> Publisher:
        """The transport's publisher of a stream."""

    @abc.abstractmethod
    def _caller(self, interface: Interface, component: str) -> Caller:
        """The transport's carrier of proxy calls to ``component``'s ``interface``."""

    @abc.abstractmethod
    def _subscribe(self, key: str, cls: type, counter: str, deliver: Callable[[object, Arrival, str], None],
                   max_bytes: Callable[[str], int | None], *, wanted: bool = False) -> Callable[[], None]:
        """Deliver each message of ``key`` (a key or a pattern with ``*`` chunks; decoded as ``cls``; drops
        counted as 'decode/<counter>' or 'size/<counter>') to ``deliver(msg, arrival, its key)``, counting
        'received/<counter>'. ``max_bytes(its key)``: the largest payload accepted (None: any; with
        ``wanted``, None means not wanted: dropped undecoded as 'ignored/<counter>'). The undeclare function."""

    @abc.abstractmethod
    def _watch(self, interface: Interface, component: str,
               on_token: Callable[[keys.Peer, bool], None]) -> Callable[[], None]:
        """Call ``on_token(peer, joined)`` for the tokens of ``interface`` (those alive now first)."""

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Start the worker, then serve CommonBehavior and its interfaces (tokens appear when it is ready)."""
        with self.lock:
            self.worker.start()
        self.serve(COMMON_BEHAVIOR, self._common_behavior(self))
        node = self.worker.node_id()
        for interface, _adapter in self.worker.IMPLEMENTS:
            self.serve(interface, self.worker.servant(interface), node_id=node)
        self.state = "Running"

    def request_stop(self, *, exit_status: int = 0) -> None:
        """Ask the loop to end (signal, killYourSelf); ``exit_status`` (the process's, e.g. 2 for a device
        whose configuration cannot work) is kept when it is the larger."""
        self.exit_status = max(self.exit_status, exit_status)
        self.stop_event.set()

    def compute_once(self) -> None:
        """One compute() under the lock; a failure is counted and logged, never raised."""
        with self.lock:
            if self.closing:
                return
            try:
                self.worker.compute()
            except Exception:
                self.stats.count("errors/compute")
                self.log.exception("compute() failed")

    def close(self) -> None:
        """A clean stop, in this order: no callback enters the worker any more; its subscriptions
        and watches are withdrawn; ``worker.stop()``; then its publishers, queryables and tokens."""
        with self.lock:
            if self.state == "Stopped":
                return
            self.state, self.closing = "Stopping", True
        for handle in reversed(list(self._inbound)):
            handle.undeclare()
        with self.lock:
            try:
                self.worker.stop()
            except Exception:
                self.log.exception("stop() failed")
        for handle in reversed(list(self._outbound)):
            handle.undeclare()
        self.state = "Stopped"
        self.log.info("stopped")
