"""Recordings of the bus in MCAP (https://mcap.dev), the log format Foxglove and ROS 2 read: written by
``RecordingWriter`` (the layout of channels, schemas and times is there), read back by ``read_messages``,
which recovers what a killed recorder left up to its last complete chunk.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from rclaser.interfaces import keys
from rclaser.interfaces.codec import DecodeError, parse_envelope
from rclaser.interfaces.idl import idl_text, type_name
from rclaser.interfaces.messages import REGISTRY, THeader

COMPRESSION = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
PROFILE = "rclaser"


def header_stamp(cls: type, payload: bytes | memoryview) -> int | None:
    """The capture stamp (ns) of a CDR payload whose first field is a THeader: its first 8 bytes after the
    4-byte encapsulation header (CDR aligns an int64 at 0); None for other types or a short payload."""
    fields = getattr(cls, "__dataclass_fields__", {})
    first = next(iter(fields.values()), None)
    if first is None or first.name != "header" or len(payload) < 12:
        return None
    if first.type not in (THeader, "THeader"):
        return None
    return int.from_bytes(bytes(payload[4:12]), "little", signed=True)


@dataclass(frozen=True)
class ChannelInfo:
    """What a recorded channel is: its key's parts, the sensor node and the wire type."""

    key: str
    component: str
    interface: str
    member: str
    node: str
    wire: str  # e.g. "RoboCompLaser/TLaserData@3"

    @property
    def message_class(self) -> type | None:
        """The message class this build has for the wire type (None: unknown or another version)."""
        name, _, version = self.wire.rpartition("@")
        cls = REGISTRY.get(name)
        return cls if cls is not None and str(cls.WIRE_VERSION) == version else None

    def metadata(self) -> dict[str, str]:
        """The MCAP channel metadata."""
        return {"component": self.component, "interface": self.interface, "member": self.member,
                "node": self.node, "wire_type": self.wire}

    @classmethod
    def of_channel(cls, channel: Channel) -> ChannelInfo:
        """From an MCAP channel written by ``RecordingWriter``."""
        md = channel.metadata
        parts = channel.topic.split("/")
        return cls(channel.topic, md.get("component", parts[1] if len(parts) > 1 else ""),
                   md.get("interface", parts[2] if len(parts) > 2 else ""),
                   md.get("member", parts[3] if len(parts) > 3 else ""), md.get("node", ""), md.get("wire_type", ""))


class RecordingWriter:
    """Writes messages of the bus to an MCAP file: one channel per (Zenoh key, message type), CDR payloads
    as they travelled, OMG IDL schemas, log and publish times in ns since the Unix epoch, and a metadata
    record ``rclaser.peers`` of the liveliness tokens seen (so a player can stand in for the components).
    The layout field by field: tools/README.md, "Recordings" (The format).
    """

    def __init__(self, path: str | Path, *, compression: str = "zstd", chunk_size: int = 4 * 1024 * 1024) -> None:
        if compression not in COMPRESSION:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSION)}, got {compression!r}")
        self.path = Path(path)
        self._file: BinaryIO = open(self.path, "wb")  # noqa: SIM115 - closed by close()
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=COMPRESSION[compression])
        self._writer.start(profile=PROFILE, library="rclaser rc-record")
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self.counts: dict[str, int] = {}
        self.bytes = 0
        self.peers: set[keys.Peer] = set()
        self.closed = False

    def _schema(self, cls: type) -> int:
        name = type_name(cls)
        sid = self._schemas.get(name)
        if sid is None:
            sid = self._schemas[name] = self._writer.register_schema(name, "omgidl", idl_text(cls).encode())
        return sid

    def channel_of(self, key: str, attachment: bytes | None, *, node: str = "") -> tuple[int, type] | None:
        """The channel id of (key, the attachment's type) and the type, registered on first use; None for a
        sample that is not one of this project's messages (no or an unknown envelope)."""
        try:
            name, version = parse_envelope(attachment)
        except DecodeError:
            return None
        cls = REGISTRY.get(name)
        if cls is None or cls.WIRE_VERSION != version:
            return None
        wire = f"{name}@{version}"
        cid = self._channels.get((key, wire))
        if cid is None:
            parts = key.split("/")
            info = ChannelInfo(key, parts[1], parts[2] if len(parts) > 2 else "", parts[3] if len(parts) > 3 else "",
                               node, wire)
            cid = self._channels[(key, wire)] = self._writer.register_channel(
                key, "cdr", self._schema(cls), metadata=info.metadata())
        return cid, cls

    def write(self, key: str, payload: bytes, attachment: bytes | None, *, log_ns: int, sent_ns: int | None,
              node: str = "") -> bool:
        """One sample; False (not written) when it is not one of this project's messages."""
        got = self.channel_of(key, attachment, node=node)
        if got is None:
            return False
        cid, cls = got
        stamp = header_stamp(cls, payload)
        publish = stamp if stamp else (sent_ns or log_ns)
        self._writer.add_message(cid, log_time=log_ns, data=payload, publish_time=publish,
                                 sequence=self.counts.get(key, 0))
        self.counts[key] = self.counts.get(key, 0) + 1
        self.bytes += len(payload)
        return True

    def write_foxglove(self, topic: str, schema_cls: type, data: bytes, *, log_ns: int, publish_ns: int) -> None:
        """One message in one of Foxglove's protobuf schemas (``foxglove_out``) on ``topic``."""
        cid = self._channels.get((topic, "foxglove"))
        if cid is None:
            sc = schema_cls.get_schema()
            sid = self._schemas.get(sc.name)
            if sid is None:
                sid = self._schemas[sc.name] = self._writer.register_schema(sc.name, sc.encoding, bytes(sc.data))
            cid = self._channels[(topic, "foxglove")] = self._writer.register_channel(topic, "protobuf", sid)
        self._writer.add_message(cid, log_time=log_ns, data=data, publish_time=publish_ns,
                                 sequence=self.counts.get(topic, 0))
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def close(self) -> None:
        """Write the peers seen, the summary and the footer: a complete, indexed file."""
        if self.closed:
            return
        self.closed = True
        peers = sorted((p.interface, p.component, p.node_id) for p in self.peers)
        self._writer.add_metadata("rclaser.peers", {"peers": json.dumps(peers)})
        self._writer.finish()
        self._file.close()


@dataclass
class Recording:
    """What ``read_messages`` found besides the messages: channels by id, the peers, how the file ended."""

    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    peers: list[tuple[str, str, str]] = field(default_factory=list)
    complete: bool = True
    problem: str = ""


def read_messages(path: str | Path, *, recording: Recording | None = None) -> Iterator[tuple[ChannelInfo, Message]]:
    """Every message of a recording in file order, with its channel. A file cut short (a killed recorder)
    yields the messages of its complete chunks (the last chunk, still in memory when it died, is lost),
    then stops; ``recording.complete`` is then False and ``recording.problem`` says where it ended."""
    rec = recording if recording is not None else Recording()
    schemas: dict[int, Schema] = {}
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    rec.channels[record.id] = ChannelInfo.of_channel(record)
                elif isinstance(record, Message):
                    info = rec.channels.get(record.channel_id)
                    if info is not None:
                        yield info, record
                elif isinstance(record, Metadata) and record.name == "rclaser.peers":
                    rec.peers = [tuple(p) for p in json.loads(record.metadata.get("peers", "[]"))]
                elif isinstance(record, Footer):
                    return
        except (McapError, EOFError, ValueError, OSError) as exc:
            rec.complete, rec.problem = False, f"{type(exc).__name__}: {exc}"
            return
    rec.complete, rec.problem = False, "the file ends without a footer (the recorder did not close it)"


def summary(path: str | Path) -> dict:
    """Channels (key, type, node, message count) and the time span of a complete recording, from its index."""
    with open(path, "rb") as f:
        s = make_reader(f).get_summary()
    if s is None or s.statistics is None:
        raise McapError(f"{path}: no summary (not closed?)")
    counts = s.statistics.channel_message_counts
    return {"messages": s.statistics.message_count,
            "start_ns": s.statistics.message_start_time, "end_ns": s.statistics.message_end_time,
            "channels": [{"key": c.topic, "type": c.metadata.get("wire_type", ""), "node": c.metadata.get("node", ""),
                          "messages": counts.get(cid, 0)} for cid, c in sorted(s.channels.items())]}
