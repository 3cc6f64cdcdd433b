"""The live runtime: one Worker on one Zenoh session (the component side's only Zenoh user).

A method is a queryable at ``rc/<component>/<Interface>/<method>`` whose query payload is
the CDR request and whose attachment names its type; the reply carries the CDR response,
or a Zenoh error reply with a UTF-8 message when the servant raised. A stream is a
publisher at ``rc/<component>/<Interface>/<stream>``; a liveliness token per interface at
``rc/alive/<Interface>/<component>/<nodeId>``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import zenoh

from rclaser.interfaces import codec, keys
from rclaser.interfaces.idsl import Interface, Method

from .api import Arrival, C, Publisher, Runtime, Worker, _Handle
from .clock import Clock, RealClock
from .common_behavior import CommonBehaviorServant
from .conf import Config
from .foreign import ForeignKeys, ForeignPublisher, Withdrawable
from .proxies import Caller, ProxyUnavailable, Prx, RemoteError
from .session import zenoh_config

P = TypeVar("P", bound=Prx)


class ZenohPublisher(Publisher):
    """Encodes each message and puts it on a Zenoh publisher."""

    def __init__(self, rt: ZenohRuntime, interface: Interface, stream: str) -> None:
        super().__init__(rt, interface, stream)
        self._pub = rt.session.declare_publisher(self.key)
        self._clock = rt.clock
        self._stamp_id = rt.session.new_timestamp().get_id()

    def send(self, msg: object) -> None:
        """Encode and put, stamped with this host's wall clock now (the sample's Zenoh timestamp, from
        which receivers measure this host's clock offset: ``Arrival.sent_ns``)."""
        payload, attachment = codec.encode(msg)
        now = self._clock.now_ns()
        stamp = zenoh.Timestamp(zenoh.NTP64(now // 1_000_000_000, now % 1_000_000_000), self._stamp_id)
        self._pub.put(payload, attachment=attachment, timestamp=stamp)

    def undeclare(self) -> None:
        """Undeclare the Zenoh publisher."""
        self._pub.undeclare()


class ZenohForeignPublisher(ForeignPublisher):
    """Raw payloads on a foreign key."""

    def __init__(self, session: zenoh.Session, key: str, encoding: str) -> None:
        self._pub = session.declare_publisher(key, encoding=zenoh.Encoding(encoding) if encoding else None)

    def put(self, payload: bytes, *, attachment: bytes | None = None) -> None:
        """Send one sample."""
        self._pub.put(payload, attachment=attachment)

    def undeclare(self) -> None:
        """Undeclare the Zenoh publisher."""
        self._pub.undeclare()


class ZenohForeignKeys(ForeignKeys):
    """A ZenohRuntime's foreign keys: its own session when the robot has no namespace, else a second session
    without it (``Zenoh.Namespace`` off), closed after the runtime."""

    def __init__(self, rt: ZenohRuntime) -> None:
        self.rt = rt
        self.namespace = rt.cfg["Zenoh.Namespace"]
        self.session = rt.session if not self.namespace else zenoh.open(zenoh_config(rt.cfg, namespace=False))

    def publisher(self, key: str, *, encoding: str = "") -> ForeignPublisher:
        """A publisher on ``key``, withdrawn with the component's publishers."""
        pub = ZenohForeignPublisher(self.session, key, encoding)
        _Handle(self.rt._outbound, pub.undeclare, self.rt.log)
        return pub

    def subscribe(self, key: str, callback: Callable[[bytes, bytes | None, str], None], *, max_bytes: int,
                  counter: str = "") -> Withdrawable:
        """Samples of ``key`` to ``callback`` in the worker; larger than ``max_bytes``: dropped unread."""
        rt, name = self.rt, counter or key

        def on_sample(sample: zenoh.Sample) -> None:
            if len(sample.payload) > max_bytes:
                rt.drop(f"size/{name}", f"{len(sample.payload)} bytes from {sample.key_expr}, at most {max_bytes}")
                return
            rt.stats.count(f"received/{name}")
            att = sample.attachment.to_bytes() if sample.attachment is not None else None
            rt._enter(f"errors/{name}", callback, sample.payload.to_bytes(), att, str(sample.key_expr))

        return _Handle(rt._inbound, self.session.declare_subscriber(key, on_sample).undeclare, rt.log)

    def token(self, key: str) -> Withdrawable:
        """A liveliness token, withdrawn with the component's tokens."""
        return _Handle(self.rt._outbound, self.session.liveliness().declare_token(key).undeclare, self.rt.log)

    def session_id(self) -> str:
        """The carrying session's zid."""
        return str(self.session.info.zid())

    def close(self) -> None:
        """Close the second session, if one was opened."""
        if self.session is not self.rt.session:
            self.session.close()


class ZenohCaller(Caller):
    """Proxy calls as Zenoh queries (ProxyUnavailable after ``timeout_s``)."""

    def __init__(self, session: zenoh.Session, interface: Interface, component: str, *,
                 timeout_s: float = 1.0, sender: str = "") -> None:
        super().__init__(interface, keys.check_name(component), sender=sender)
        self.session, self.timeout_s = session, timeout_s

    def invoke(self, method: Method, request: object) -> object:
        """One query; the first reply decoded as the method's response."""
        payload, attachment = codec.encode(request, sender=self.sender)
        key = keys.member_key(self.component, self.interface.name, method.name)
        for reply in self.session.get(key, payload=payload, attachment=attachment, timeout=self.timeout_s):
            if reply.ok is None:
                text = reply.err.payload.to_bytes().decode(errors="replace")
                if text == "Timeout":  # Zenoh's own reply when the query timed out: nobody answered in time
                    break
                raise RemoteError(f"{self.component}.{self.interface.name}.{method.name}: {text}")
            sample = reply.ok
            att = sample.attachment.to_bytes() if sample.attachment is not None else None
            return codec.decode(sample.payload.to_bytes(), att, method.response)
        raise ProxyUnavailable(f"no component {self.component!r} answered {self.interface.name}.{method.name} "
                               f"on {key} within {self.timeout_s:g} s")


def remote(session: zenoh.Session, cls: type[P], component: str, *, timeout_s: float = 1.0, sender: str = "") -> P:
    """A typed proxy on a session of a tool (``remote(s, CommonBehaviorPrx, "laserrgbd").getState()``);
    ``sender``: the tool's name, as the servant sees its caller (``rc-teleop``: a base's commander)."""
    return cls(ZenohCaller(session, cls.INTERFACE, component, timeout_s=timeout_s, sender=sender))


class ZenohRuntime(Runtime):
    """Runs one Worker on one Zenoh session, in real time: ``run()`` until stopped."""

    def __init__(self, worker_cls: type[Worker], cfg: Config, session: zenoh.Session, *,
                 clock: Clock | None = None) -> None:
        self.session = session
        self._foreign: ZenohForeignKeys | None = None
        super().__init__(worker_cls, cfg, clock=clock or RealClock(), common_behavior=CommonBehaviorServant)

    def _serve(self, interface: Interface, servant: object, node_id: str) -> list[Callable[[], None]]:
        out = []
        for method in interface.methods:
            q = self.session.declare_queryable(keys.member_key(self.name, interface.name, method.name),
                                               self._query_handler(interface, method, getattr(servant, method.name)))
            out.append(q.undeclare)
        token = self.session.liveliness().declare_token(keys.alive_key(interface.name, self.name, node_id))
        return [*out, token.undeclare]

    def _query_handler(self, interface: Interface, method: Method,
                       handler: Callable[..., object]) -> Callable[[zenoh.Query], None]:
        counter = f"{interface.name}/{method.name}"

        def on_query(query: zenoh.Query) -> None:
            self.stats.count(f"received/{counter}")
            try:
                payload = query.payload.to_bytes() if query.payload is not None else b""
                attachment = query.attachment.to_bytes() if query.attachment is not None else None
                request = codec.decode(payload, attachment, method.request)
                caller = codec.envelope_sender(attachment)
            except codec.DecodeError as exc:
                self.stats.count(f"dropped/decode/{counter}")
                self.log.warning("dropped a %s request: %s", counter, exc)
                query.reply_err(str(exc).encode())
                return
            try:
                payload, attachment = codec.encode(self.call_servant(method, handler, request, caller=caller))
            except Exception as exc:  # the servant's failure goes back to the caller, not up
                self.stats.count(f"errors/{counter}")
                self.log.warning("%s failed: %s: %s", counter, type(exc).__name__, exc)
                query.reply_err(f"{type(exc).__name__}: {exc}".encode())
                return
            query.reply(query.key_expr, payload, attachment=attachment)
            self.stats.count(f"replied/{counter}")

        return on_query

    def _publisher(self, interface: Interface, stream: str) -> Publisher:
        return ZenohPublisher(self, interface, stream)

    def _caller(self, interface: Interface, component: str) -> Caller:
        return ZenohCaller(self.session, interface, component, timeout_s=self.cfg["ProxyTimeoutMs"] / 1000,
                           sender=self.name)

    def _subscribe(self, key: str, cls: type, counter: str, deliver: Callable[[object, Arrival, str], None],
                   max_bytes: Callable[[str], int | None], *, wanted: bool = False) -> Callable[[], None]:
        def on_sample(sample: zenoh.Sample) -> None:
            stamp = sample.timestamp
            arrival = Arrival(self.clock.monotonic(), self.clock.now_ns(),
                              stamp.get_time_as_ntp64().as_nanos() if stamp is not None else None)
            where = str(sample.key_expr)
            limit = max_bytes(where)
            if wanted and limit is None:
                self.stats.count(f"ignored/{counter}")
                return
            self.stats.count(f"received/{counter}")
            named = f"{keys.component_of(where)}/{counter}" if wanted else counter
            if limit is not None and len(sample.payload) > limit:
                self.drop(f"size/{named}", f"{len(sample.payload)} bytes from {where}, at most {limit} expected")
                return
            try:
                att = sample.attachment.to_bytes() if sample.attachment is not None else None
                msg = codec.decode(sample.payload.to_bytes(), att, cls)
            except codec.DecodeError as exc:
                self.drop(f"decode/{named}", f"{where}: {exc}")
                return
            deliver(msg, arrival, where)

        return self.session.declare_subscriber(key, on_sample).undeclare

    def capability(self, kind: type[C]) -> C | None:
        """Foreign keys (``foreign.ForeignKeys``): on this session, or (the robot in a namespace) on a second
        one without it, opened when first asked for."""
        if kind is ForeignKeys:
            if self._foreign is None:
                self._foreign = ZenohForeignKeys(self)
            return self._foreign  # type: ignore[return-value]
        return None

    def _watch(self, interface: Interface, component: str,
               on_token: Callable[[keys.Peer, bool], None]) -> Callable[[], None]:
        def on_sample(sample: zenoh.Sample) -> None:
            try:
                peer = keys.parse_alive_key(str(sample.key_expr))
            except ValueError as exc:
                self.drop("liveliness", exc)
                return
            on_token(peer, sample.kind == zenoh.SampleKind.PUT)

        pattern = keys.alive_pattern(interface.name, component)
        return self.session.liveliness().declare_subscriber(pattern, on_sample, history=True).undeclare

    def run(self) -> None:
        """Start, call compute() every Period ms (re-read each time: setPeriod) until stopped, then close."""
        try:
            self.start()
            self.log.info("running (period %s ms)", self.cfg["Period"])
            next_at = self.clock.monotonic()
            while not self.stop_event.is_set():
                period = self.cfg["Period"] / 1000
                if period <= 0:
                    self.stop_event.wait(0.5)
                    continue
                next_at = max(next_at + period, self.clock.monotonic() - period)
                self.compute_once()
                self.stop_event.wait(max(0.0, next_at - self.clock.monotonic()))
        finally:
            self.close()
            if self._foreign is not None:
                self._foreign.close()
