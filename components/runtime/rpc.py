"""RPC over Zenoh: serving an interface's methods as queryables, and proxies that call them.

A call is a Zenoh query on ``rc/<component>/<Interface>/<method>`` whose payload is the
CDR request and whose attachment names its type; the reply carries the CDR response,
or a Zenoh error reply with a UTF-8 message when the servant raised.
"""

from __future__ import annotations

import abc
import logging
import threading
from collections.abc import Callable
from typing import Any

import zenoh

from ...interfaces import codec, keys
from ...interfaces import messages as m
from ...interfaces.idsl import Interface, Method
from .stats import Stats


class RemoteError(RuntimeError):
    """The servant of a remote method raised; the message is its error text."""


class ProxyUnavailable(RuntimeError):
    """Nobody answered a proxy call within its timeout (component absent, dead or busy)."""


def serve_method(
    session: zenoh.Session,
    *,
    component: str,
    interface: Interface,
    method: Method,
    handler: Callable[..., Any],
    lock: threading.RLock,
    stats: Stats,
    log: logging.Logger,
) -> zenoh.Queryable:
    """Declare the queryable of one method. ``handler()`` is called for an Empty request,
    ``handler(request)`` otherwise, under ``lock``; it returns the response message (or
    None for an Empty response)."""
    key = keys.member_key(component, interface.name, method.name)
    counter = f"{interface.name}/{method.name}"

    def on_query(query: zenoh.Query) -> None:
        stats.count(f"received/{counter}")
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            attachment = query.attachment.to_bytes() if query.attachment is not None else None
            request = codec.decode(payload, attachment, method.request)
        except codec.DecodeError as exc:
            stats.count(f"dropped/decode/{counter}")
            log.warning("dropped a %s request: %s", counter, exc)
            query.reply_err(str(exc).encode())
            return
        try:
            with lock:
                result = handler() if method.request is m.Empty else handler(request)
            if result is None:
                result = m.Empty()
            if not isinstance(result, method.response):
                raise TypeError(f"{counter} returned {type(result).__name__}, not {method.response.__name__}")
            payload, attachment = codec.encode(result)
        except Exception as exc:  # the servant's failure goes back to the caller, not up
            stats.count(f"errors/{counter}")
            log.warning("%s failed: %s: %s", counter, type(exc).__name__, exc)
            query.reply_err(f"{type(exc).__name__}: {exc}".encode())
            return
        query.reply(query.key_expr, payload, attachment=attachment)
        stats.count(f"replied/{counter}")

    return session.declare_queryable(key, on_query)


class MethodsByName(abc.ABC):
    """A proxy's front: ``proxy.getLaserData(...)`` for ``proxy.call("getLaserData", ...)``; ``call``
    builds and checks the request, a subclass's ``invoke`` carries it (over Zenoh, or in process)."""

    interface: Interface

    def call(self, method_name: str, request: object | None = None, **fields: Any) -> Any:
        """Call a method by name with a request message or its fields; returns the response (None for Empty)."""
        method = self.interface.method(method_name)
        if request is None:
            request = method.request(**fields)
        elif fields:
            raise TypeError("pass a request message or keywords, not both")
        if not isinstance(request, method.request):
            raise TypeError(f"{method_name} takes {method.request.__name__}, got {type(request).__name__}")
        return self.invoke(method, request)

    @abc.abstractmethod
    def invoke(self, method: Method, request: object) -> Any:
        """Carry a checked request to the servant; the response message (None for Empty)."""

    def __getattr__(self, name: str) -> Callable[..., Any]:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            self.interface.method(name)
        except KeyError as exc:
            raise AttributeError(str(exc)) from None
        return lambda request=None, **fields: self.call(name, request, **fields)


class Proxy(MethodsByName):
    """A proxy to a component implementing ``interface``: ``proxy.getLaserData()``.

    Arguments of a method: one request message, or its fields as keywords
    (``base.setSpeedBase(adv=200, rot=0.1)``). Raises ProxyUnavailable when nobody
    answers within ``timeout_s``, RemoteError when the servant failed, DecodeError on a
    malformed reply.
    """

    def __init__(self, session: zenoh.Session, interface: Interface, component: str, *,
                 timeout_s: float = 1.0) -> None:
        self.session, self.interface, self.component = session, interface, keys.check_name(component)
        self.timeout_s = timeout_s

    def invoke(self, method: Method, request: object) -> Any:
        """A Zenoh query to the servant's queryable (ProxyUnavailable after timeout_s)."""
        method_name = method.name
        payload, attachment = codec.encode(request)
        key = keys.member_key(self.component, self.interface.name, method.name)
        replies = self.session.get(key, payload=payload, attachment=attachment, timeout=self.timeout_s)
        for reply in replies:
            if reply.ok is None:
                raise RemoteError(f"{self.component}.{self.interface.name}.{method_name}: "
                                  f"{reply.err.payload.to_bytes().decode(errors='replace')}")
            sample = reply.ok
            att = sample.attachment.to_bytes() if sample.attachment is not None else None
            response = codec.decode(sample.payload.to_bytes(), att, method.response)
            return None if method.response is m.Empty else response
        raise ProxyUnavailable(
            f"no component {self.component!r} answered {self.interface.name}.{method_name} on {key} "
            f"within {self.timeout_s:g} s"
        )
