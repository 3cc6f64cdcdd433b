"""The CDR codec: every message round-trips; bad payloads raise a DecodeError naming the type."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rclaser.interfaces import codec
from rclaser.interfaces import messages as m
from rclaser.interfaces.fields import ARRAY_DTYPES

RNG = np.random.default_rng(7)


def random_message(cls: type):
    """An instance of ``cls`` with random values in every field (consistent sizes)."""
    values = {}
    for f in codec._fields(cls):
        if f.nested is not None:
            values[f.name] = random_message(f.nested)
        elif f.idl == "string[]":
            values[f.name] = [f"s{i}" for i in range(3)]
        elif f.idl.endswith("[]"):
            dtype = ARRAY_DTYPES[f.idl[:-2]]
            values[f.name] = (RNG.random(3) * 100).astype(dtype) if dtype.kind == "f" else \
                RNG.integers(0, 2 if dtype.kind == "b" else 200, 3).astype(dtype)
        elif f.idl == "string":
            values[f.name] = "node-é"
        elif f.idl == "bool":
            values[f.name] = True
        elif f.idl.startswith("float"):
            values[f.name] = 1.5
        else:
            values[f.name] = 42
    msg = cls(**values)
    # make size-checked messages consistent
    if cls is m.TDepth:
        msg = m.TDepth.from_array(RNG.integers(0, 9000, (4, 5), dtype=np.uint16), header=msg.header, cx=2.5)
    if cls is m.TImage:
        msg.width, msg.height, msg.depth, msg.compressed = 1, 1, 3, False
    if cls is m.TPoints:
        msg.points = RNG.random(6).astype(np.float32)
    if cls is m.TLocalMap:
        msg.width, msg.height = 3, 1  # the three random columns of each per-column array
    if cls is m.TRGBD:
        msg.image, msg.depth, msg.points = (random_message(m.TImage), random_message(m.TDepth),
                                           random_message(m.TPoints))
    return msg


def assert_same(a, b) -> None:
    assert type(a) is type(b)
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if dataclasses.is_dataclass(x):
            assert_same(x, y)
        elif isinstance(x, np.ndarray):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
        elif isinstance(x, float):
            assert y == pytest.approx(x, rel=1e-6)
        else:
            assert x == y, f.name


@pytest.mark.parametrize("cls", m.ALL_MESSAGES, ids=lambda c: c.WIRE_NAME)
def test_round_trip_every_message(cls):
    msg = random_message(cls)
    payload, attachment = codec.encode(msg)
    assert attachment == f"{cls.WIRE_NAME}@{cls.WIRE_VERSION}".encode()
    assert payload[:4] == b"\x00\x01\x00\x00"  # CDR little-endian encapsulation
    assert_same(msg, codec.decode(payload, attachment, cls))


def test_depth_round_trip_is_exact_and_frombuffer_view():
    depth = RNG.integers(0, 65535, (480, 640), dtype=np.uint16)
    msg = m.TDepth.from_array(depth, depth_factor=0.25, focalx=500, focaly=501, cx=319.5, cy=241.25)
    out = codec.decode(*codec.encode(msg), m.TDepth)
    np.testing.assert_array_equal(out.array(), depth)
    assert out.depthFactor == 0.25 and out.cx == 319.5 and out.cy == 241.25
    assert not out.array().flags.writeable  # a view of the payload, not a per-element copy


def test_float_depth_in_mm_is_converted_to_uint16():
    mm = np.array([[1000.4, np.nan], [-5.0, np.inf]], np.float32)
    msg = m.TDepth.from_array(mm, depth_factor=7.0)
    assert msg.depthFactor == 1.0
    np.testing.assert_array_equal(msg.array(), [[1000, 0], [0, 0]])


def test_scan_columns_and_tdata_view():
    scan = m.TLaserData.laser(angle=[-0.1, 0.1], dist=[100, 200], state=[m.BeamState.HIT, m.BeamState.UNKNOWN],
                              min_range=50.0)
    out = codec.decode(*codec.encode(scan), m.TLaserData)
    td = out.tdata()
    assert td["dist"].tolist() == [100, 200]
    assert td.dtype.names == ("angle", "dist")
    assert out.near.tolist() == [50, 200]  # a laser observes a hit from its minimum range; an unknown beam: nothing
    assert codec.envelope(m.TLaserData) == b"RoboCompLaser/TLaserData@4"


def test_wrong_type_is_refused_naming_both():
    payload, attachment = codec.encode(m.TBaseState())
    with pytest.raises(codec.DecodeError, match="TLaserData.*TBaseState") as err:
        codec.decode(payload, attachment, m.TLaserData)
    assert err.value.reason == "type"


def test_wrong_version_is_refused():
    payload, _ = codec.encode(m.TLaserData())
    with pytest.raises(codec.DecodeError, match="version 9") as err:
        codec.decode(payload, b"RoboCompLaser/TLaserData@9", m.TLaserData)
    assert err.value.reason == "version"


@pytest.mark.parametrize("attachment", [None, b"", b"\xff\xfe", b"RoboCompLaser/TLaserData"])
def test_missing_or_garbled_envelope(attachment):
    payload, _ = codec.encode(m.TLaserData())
    with pytest.raises(codec.DecodeError) as err:
        codec.decode(payload, attachment, m.TLaserData)
    assert err.value.reason == "envelope"


def test_truncated_and_padded_payloads_are_size_errors():
    depth = m.TDepth.from_array(np.ones((48, 64), np.uint16))
    payload, attachment = codec.encode(depth)
    for bad in (payload[:-1], payload[: len(payload) // 2], payload[:3], b"", payload + b"\0" * 8):
        with pytest.raises(codec.DecodeError, match="TDepth") as err:
            codec.decode(bad, attachment, m.TDepth)
        assert err.value.reason == "size"


def test_inconsistent_content_is_refused():
    depth = m.TDepth.from_array(np.ones((4, 4), np.uint16))
    depth.width = 5  # header says 5x4, buffer holds 4x4
    with pytest.raises(codec.DecodeError, match="TDepth: content") as err:
        codec.decode(*codec.encode(depth), m.TDepth)
    assert err.value.reason == "content"
    scan = m.TLaserData(angle=np.zeros(3, np.float32), dist=np.zeros(2, np.float32), state=np.zeros(3, np.uint8))
    with pytest.raises(codec.DecodeError, match="lengths differ"):
        codec.decode(*codec.encode(scan), m.TLaserData)


def test_random_garbage_never_crashes():
    _, attachment = codec.encode(m.TDepth())
    for n in range(300):
        junk = RNG.integers(0, 256, int(RNG.integers(0, 200)), dtype=np.uint8).tobytes()
        if n % 2:
            junk = b"\x00\x01\x00\x00" + junk
        try:
            codec.decode(junk, attachment, m.TDepth)
        except codec.DecodeError:
            pass


def test_unregistered_class_cannot_be_encoded():
    @dataclasses.dataclass
    class NotAMessage:
        x: int = 0

    with pytest.raises(TypeError, match="not a registered wire message"):
        codec.encode(NotAMessage())


def test_msg_definitions_are_derived_from_the_dataclasses():
    text = codec.msg_definition(m.TLaserData)
    assert text.splitlines() == ["robocompcommon/msg/THeader header", "float32[] angle", "float32[] dist",
                                 "uint8[] state", "float32[] near"]
