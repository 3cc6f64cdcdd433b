"""CDR codec of the wire messages, with a type-and-version envelope.

The payload is plain CDR (little-endian, XCDR1 encapsulation header ``00 01 00 00``, as
DDS and ROS 2 write it), produced by ``rosbags``' generated serialisers from a ROS ``.msg``
definition that is derived here from each dataclass in ``messages.py``. Primitive arrays
are moved with ``numpy.frombuffer`` (decoded arrays are read-only views of the payload).

CDR carries no type id, so the Zenoh attachment carries ``<Module>/<Type>@<version>``
in ASCII, e.g. ``RoboCompLaser/TLaserData@1``.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from collections.abc import Callable

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from .fields import ARRAY_DTYPES
from .messages import REGISTRY


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected type.

    reason: 'envelope' (no/garbled attachment), 'type' (another message type),
    'version' (another version), 'size' (truncated or trailing bytes), 'content'
    (fields inconsistent, e.g. a depth buffer that does not match width*height).
    """

    def __init__(self, type_name: str, reason: str, detail: str) -> None:
        super().__init__(f"cannot decode {type_name}: {reason}: {detail}")
        self.type_name = type_name
        self.reason = reason


def ros_name(cls: type) -> str:
    """The rosbags type name of a message class: ``<module>/msg/<Type>`` (ROS wants the
    package part lower-case; it never travels, CDR carries no names)."""
    module, name = cls.WIRE_NAME.split("/")
    return f"{module.lower()}/msg/{name}"


def envelope(cls: type, *, sender: str = "") -> bytes:
    """The attachment naming a message class and version (``Module/Type@N``), and for a request the name of
    its sender after a space (``Module/Type@N navigator``: a base arbitrates its commanders by it)."""
    text = f"{cls.WIRE_NAME}@{cls.WIRE_VERSION}"
    return (f"{text} {sender}" if sender else text).encode("ascii")


def envelope_sender(attachment: bytes | None) -> str:
    """The sender an attachment names ('' if none)."""
    if not attachment:
        return ""
    _, _, sender = bytes(attachment).partition(b" ")
    return sender.decode("ascii", errors="replace")


@dataclasses.dataclass(frozen=True)
class _Field:
    name: str
    idl: str  # 'float32', 'float32[]', 'string[]' or 'msg'
    nested: type | None


@functools.cache
def _fields(cls: type) -> tuple[_Field, ...]:
    hints = typing.get_type_hints(cls, include_extras=True)
    out = []
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if typing.get_origin(hint) is typing.Annotated:
            out.append(_Field(f.name, hint.__metadata__[0], None))
        elif hasattr(hint, "WIRE_NAME"):
            out.append(_Field(f.name, "msg", hint))
        else:
            raise TypeError(f"{cls.__name__}.{f.name}: field type {hint!r} has no wire type")
    return tuple(out)


def msg_definition(cls: type) -> str:
    """The ROS ``.msg`` text of a message class (one ``type name`` line per field)."""
    lines = []
    for f in _fields(cls):
        lines.append(f"{ros_name(f.nested) if f.nested else f.idl} {f.name}")
    return "\n".join(lines) + "\n"


@functools.cache
def _typestore():  # noqa: ANN202 - rosbags Typestore
    store = get_typestore(Stores.EMPTY)
    types = {}
    for cls in REGISTRY.values():
        types.update(get_types_from_msg(msg_definition(cls), ros_name(cls)))
    store.register(types)
    return store


def _to_ros(msg: object) -> object:
    cls = type(msg)
    ros_cls = _typestore().types[ros_name(cls)]
    values = {}
    for f in _fields(cls):
        v = getattr(msg, f.name)
        if f.nested is not None:
            if not isinstance(v, f.nested):
                raise TypeError(f"{cls.__name__}.{f.name} must be {f.nested.__name__}, got {type(v).__name__}")
            v = _to_ros(v)
        elif f.idl == "string[]":
            v = [str(s) for s in v]
        elif f.idl.endswith("[]"):
            v = np.ascontiguousarray(v, dtype=ARRAY_DTYPES[f.idl[:-2]]).reshape(-1)
        elif f.idl == "string":
            v = str(v)
        elif f.idl == "bool":
            v = bool(v)
        elif f.idl.startswith("float"):
            v = float(v)
        else:
            v = int(v)
        values[f.name] = v
    return ros_cls(**values)


def _from_ros(cls: type, ros: object) -> object:
    values = {}
    for f in _fields(cls):
        v = getattr(ros, f.name)
        values[f.name] = _from_ros(f.nested, v) if f.nested is not None else v
    return cls(**values)


def encode(msg: object, *, sender: str = "") -> tuple[bytes, bytes]:
    """Encode a message dataclass: returns (CDR payload, attachment naming its type and ``sender``)."""
    cls = type(msg)
    if getattr(cls, "WIRE_NAME", None) not in REGISTRY:
        raise TypeError(f"{cls.__name__} is not a registered wire message")
    return bytes(_typestore().serialize_cdr(_to_ros(msg), ros_name(cls))), envelope(cls, sender=sender)


def parse_envelope(attachment: bytes | None) -> tuple[str, int]:
    """Split an attachment into (wire name, version); raise DecodeError if garbled."""
    if not attachment:
        raise DecodeError("?", "envelope", "the payload has no type attachment")
    name, _, version = bytes(attachment).partition(b" ")[0].rpartition(b"@")
    if not (name.isascii() and version.isdigit()):  # bytes.isdigit: ASCII digits only (int() takes '+3', ' 3\n')
        raise DecodeError("?", "envelope", f"garbled type attachment {bytes(attachment)[:60]!r}")
    return name.decode("ascii"), int(version)


def decode(payload: bytes | memoryview, attachment: bytes | None, expected: type) -> object:
    """Decode a CDR payload as message class ``expected``; raise DecodeError naming the type."""
    name, version = parse_envelope(attachment)
    if name != expected.WIRE_NAME:
        raise DecodeError(expected.WIRE_NAME, "type", f"payload is a {name}")
    if version != expected.WIRE_VERSION:
        raise DecodeError(
            expected.WIRE_NAME, "version", f"payload is version {version}, this build reads {expected.WIRE_VERSION}"
        )
    try:
        # a memoryview: rosbags slices off the 4-byte header, which would copy bytes
        ros = _typestore().deserialize_cdr(memoryview(payload), ros_name(expected))
    except Exception as exc:  # rosbags raises SerdeError, struct.error or ValueError
        raise DecodeError(expected.WIRE_NAME, "size", f"{len(payload)} bytes do not parse: {exc}") from None
    msg = _from_ros(expected, ros)
    validate: Callable[[], None] | None = getattr(msg, "validate", None)
    if validate is not None:
        try:
            validate()
        except ValueError as exc:
            raise DecodeError(expected.WIRE_NAME, "content", str(exc)) from None
    return msg
