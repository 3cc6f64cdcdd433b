"""rmw_zenoh's wire format: what a ROS 2 node on ``rmw_zenoh_cpp`` puts on Zenoh (data keys, liveliness
tokens, QoS chunks, attachments), so this project's samples appear in ``ros2 topic list`` and reach ROS
subscribers. Pure: no Zenoh here; the CDR payloads are convert.py's.

Followed: ROS 2 Jazzy's rmw_zenoh_cpp >= 0.2.4 (the 33-byte attachment of #605, released 2025-04-22 as
0.2.4-1 in jazzy/distribution.yaml), read from ros2/rmw_zenoh at these commits:
liveliness_utils.cpp 3411fdec149f, rmw_publisher_data.cpp 3e19ec730c52, attachment_helpers.cpp 534747dca92a,
qos.cpp 1322545421bb, docs/design.md 2feea92b2e42. (rmw_zenoh <= 0.2.3 labelled the attachment's fields
instead: its subscribers cannot read these samples.)
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass

ADMIN_SPACE = "@ros2_lv"
#: rmw_zenoh's default history depth (a depth equal to it is left out of the QoS chunk)
DEFAULT_DEPTH = 42
_ATTACHMENT = struct.Struct("<qqB")


def mangle(name: str) -> str:
    """A name as one key chunk: '/' -> '%' (the root '/' and '' are '%'; ``/robot1/scan`` -> ``%robot1%scan``)."""
    return name.replace("/", "%") or "%"


def dds_type(ros_type: str) -> str:
    """``sensor_msgs/msg/LaserScan`` -> ``sensor_msgs::msg::dds_::LaserScan_``."""
    pkg, kind, name = ros_type.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def qualified(topic: str, namespace: str = "/") -> str:
    """A topic's fully qualified name: absolute as given, else under ``namespace`` (``scan`` in ``/robot1`` ->
    ``/robot1/scan``)."""
    if topic.startswith("/"):
        return topic
    return f"{namespace.rstrip('/')}/{topic}"


def topic_key(*, domain: int, topic: str, ros_type: str, type_hash: str) -> str:
    """The data key of a fully qualified ``topic``:
    ``<domain>/<topic without its leading and trailing '/'>/<pkg>::msg::dds_::<Type>_/<RIHS01 hash>``
    (``0/robot1/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_64c1...``); the '/' inside a topic stay."""
    return f"{domain}/{topic.strip('/')}/{dds_type(ros_type)}/{type_hash}"


@dataclass(frozen=True, kw_only=True)
class QoS:
    """A publisher's or subscription's QoS (reliable or best_effort; volatile or transient_local; KEEP_LAST)."""

    reliability: str = "reliable"
    durability: str = "volatile"
    depth: int = 10

    def __post_init__(self) -> None:
        if self.reliability not in ("reliable", "best_effort") or \
                self.durability not in ("volatile", "transient_local"):
            raise ValueError(f"QoS: reliable|best_effort and volatile|transient_local, got {self}")
        if self.depth < 1:
            raise ValueError(f"QoS depth must be >= 1, got {self.depth}")

    def chunk(self) -> str:
        """rmw_zenoh's QoS chunk,
        ``reliability:durability:history,depth:deadline_s,ns:lifespan_s,ns:liveliness,lease_s,ns``, a field
        empty where it is rmw_zenoh's default (RELIABLE=1, VOLATILE=2, KEEP_LAST=1 with depth 42, infinite
        durations, AUTOMATIC): RELIABLE / VOLATILE / KEEP_LAST 10 is ``::,10:,:,:,,``, best effort depth 5
        ``2::,5:,:,:,,``, transient local depth 1 ``:1:,1:,:,:,,``."""
        rel = "" if self.reliability == "reliable" else "2"
        dur = "" if self.durability == "volatile" else "1"
        depth = "" if self.depth == DEFAULT_DEPTH else str(self.depth)
        return f"{rel}:{dur}:,{depth}:,:,:,,"


def node_token(*, domain: int, zid: str, node_id: int, namespace: str, node: str, enclave: str = "/") -> str:
    """The liveliness token of a node (the ROS graph), ``@ros2_lv/<domain>/<zid>/<nid>/<nid>/NN/<enclave>/<ns>/<node>``:
    names mangled (``mangle``: the root namespace and enclave are ``%``), ids decimal, unique per session;
    zid Zenoh's own lowercase hex."""
    return f"{ADMIN_SPACE}/{domain}/{zid}/{node_id}/{node_id}/NN/{mangle(enclave)}/{mangle(namespace)}/{mangle(node)}"


def endpoint_token(*, kind: str, domain: int, zid: str, node_id: int, entity_id: int, namespace: str, node: str,
                   topic: str, ros_type: str, type_hash: str, qos: QoS, enclave: str = "/") -> str:
    """The liveliness token of a publisher (``kind`` MP) or subscription (MS) on a fully qualified ``topic``:
    ``.../<nid>/<eid>/MP/<enclave>/<ns>/<node>/<topic>/<type>/<hash>/<qos>``, as ``node_token``'s."""
    if kind not in ("MP", "MS"):
        raise ValueError(f"kind: MP or MS, got {kind!r}")
    return (f"{ADMIN_SPACE}/{domain}/{zid}/{node_id}/{entity_id}/{kind}/{mangle(enclave)}/{mangle(namespace)}/"
            f"{mangle(node)}/{mangle(topic)}/{dds_type(ros_type)}/{type_hash}/{qos.chunk()}")


def gid(token: str) -> bytes:
    """A publisher's 16-byte GID, from its token. rmw_zenoh's is an XXH3-128 of the token; this a BLAKE2b-128
    of it (any 16 bytes unique per publisher serve: subscribers compare GIDs, never recompute them)."""
    return hashlib.blake2b(token.encode(), digest_size=16).digest()


def attachment(*, seq: int, source_ns: int, publisher_gid: bytes) -> bytes:
    """A sample's 33-byte attachment: sequence number (int64, from 1), source timestamp (int64 ns since the
    epoch, the time of sending), then the publisher's GID (16 bytes) with its length (one byte, 16),
    little-endian (zenoh-ext's serializer)."""
    if len(publisher_gid) != 16:
        raise ValueError(f"a GID is 16 bytes, got {len(publisher_gid)}")
    return _ATTACHMENT.pack(seq, source_ns, 16) + publisher_gid


def parse_attachment(data: bytes | None) -> tuple[int, int, bytes]:
    """(sequence number, source timestamp ns, GID) of an attachment; ValueError if it is not one."""
    if data is None or len(data) != _ATTACHMENT.size + 16:
        raise ValueError(f"an rmw_zenoh attachment is 33 bytes, got {None if data is None else len(data)}")
    seq, ts, n = _ATTACHMENT.unpack_from(data)
    if n != 16:
        raise ValueError(f"GID length {n}, expected 16")
    return seq, ts, bytes(data[_ATTACHMENT.size:])
