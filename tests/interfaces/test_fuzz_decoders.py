"""Fuzzing every decoder: every wire message (``codec.decode``) and every depth codec (``depthcodec.decode``).

For every class in ``messages.ALL_MESSAGES``: random bytes (with its own attachment and with wrong ones) and
mutations of valid payloads (truncated, bytes flipped, bytes inserted or cut, every aligned 32-bit word --
every sequence count and string length -- overwritten with huge values, NaN and infinities in every float
field, wrong types and versions in the attachment) either decode to a message that passes ``validate()``
and whose accessors work (``TDepth.array()`` the (H, W) image or ``DepthCodecError``), or raise
``DecodeError``: never anything else. Each decode's Python allocations (``tracemalloc``) stay within a small
multiple of the payload (a lying count allocates nothing), plus the declared image for a depth frame. The depth
codecs' C allocations (lz4, zstd, zlib, numba), which tracemalloc does not see, are measured as the peak RSS
of a fresh process's forked children (``tests/fuzz_bombs.py``): bombs of 400 MB of zeros, a PNG whose IHDR
claims 65535 x 65535, 1 GB of PNG image data, RVL runs that lie.

The examples are the same on every run (hypothesis derandomized, no example database), in CI too.
``RCLASER_FUZZ_EXAMPLES=N`` runs N examples per property instead (by hand, for a longer hunt; ~0.5 ms an
example), e.g. ``RCLASER_FUZZ_EXAMPLES=5000 .venv/bin/python -m pytest -q tests/test_fuzz_decoders.py``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import random
import struct
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import fuzz_bombs
from rclaser.interfaces import codec, depthcodec
from rclaser.interfaces import messages as m
from rclaser.interfaces.fields import ARRAY_DTYPES

EXAMPLES = int(os.environ.get("RCLASER_FUZZ_EXAMPLES", "0"))
#: a decode's Python allocations may reach this multiple of its payload, plus ALLOC_SLACK bytes
ALLOC_FACTOR = 3
ALLOC_SLACK = 256 * 1024
#: a depth decode's peak RSS may grow by its image (width x height x 2) plus this, MiB
RSS_SLACK_MB = 4.0
#: and take at most this much CPU, s (a 4096 x 4096 frame: about 0.3 s)
CPU_LIMIT_S = 1.0
ID = {"ids": lambda c: c.WIRE_NAME}


def fuzz(default: int):  # noqa: ANN201 - a hypothesis settings decorator
    """The settings of one property: ``default`` examples (RCLASER_FUZZ_EXAMPLES overrides), derandomized, no
    database, no deadline (a slow example is a measured bound, not a flake)."""
    return settings(max_examples=EXAMPLES or default, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large], print_blob=False)


# ----------------------------------------------------------------------------- valid messages

INT_RANGES = {"uint8": (0, 255), "uint16": (0, 65535), "int32": (-2**31, 2**31 - 1), "uint32": (0, 2**32 - 1),
              "int64": (-2**63, 2**63 - 1), "uint64": (0, 2**64 - 1)}
FLOAT32 = st.floats(width=32, allow_nan=False, allow_infinity=False)
FLOAT64 = st.floats(allow_nan=False, allow_infinity=False)
TEXT = st.text(max_size=12)


def scalar(idl: str) -> st.SearchStrategy:
    """Any value of a primitive IDL type (finite floats)."""
    if idl == "string":
        return TEXT
    if idl == "bool":
        return st.booleans()
    if idl.startswith("float"):
        return FLOAT32 if idl == "float32" else FLOAT64
    return st.integers(*INT_RANGES[idl])


def column(idl: str, n: int) -> st.SearchStrategy:
    """A sequence field of ``n`` elements."""
    if idl == "string[]":
        return st.lists(TEXT, min_size=n, max_size=n)
    dtype = ARRAY_DTYPES[idl[:-2]]
    elements = scalar(idl[:-2]) if dtype.kind in "fu" else st.booleans()
    return hnp.arrays(dtype, n, elements=elements)


@st.composite
def depth_frames(draw: st.DrawFn, **fields: object) -> m.TDepth:
    """A valid TDepth: a small random image in a random codec, random camera fields."""
    h, w = draw(st.integers(1, 8)), draw(st.integers(1, 8))
    img = draw(hnp.arrays(np.uint16, (h, w), elements=st.integers(0, 65535)))
    return m.TDepth.from_array(img, depth_factor=draw(st.floats(0.01, 100)), codec=draw(st.sampled_from(
        depthcodec.CODECS)), focalx=draw(FLOAT32), cx=draw(FLOAT32), alivetime=draw(scalar("int64")), **fields)


@st.composite
def messages(draw: st.DrawFn, cls: type) -> object:
    """A valid message of ``cls`` with random values in every field: one length for every column (a point
    cloud three floats a point), consistent image sizes."""
    if cls is m.TDepth:
        return draw(depth_frames(header=draw(messages(m.THeader))))
    n = draw(st.integers(0, 5))
    values = {}
    for f in codec._fields(cls):
        if f.nested is not None:
            values[f.name] = draw(messages(f.nested))
        elif f.idl.endswith("[]"):
            values[f.name] = draw(column(f.idl, 3 * n if cls is m.TPoints else n))
        else:
            values[f.name] = draw(scalar(f.idl))
    if cls is m.TImage:
        w, h, d = draw(st.integers(0, 6)), draw(st.integers(0, 6)), draw(st.sampled_from((1, 3, 4)))
        values.update(width=w, height=h, depth=d, compressed=False, image=draw(hnp.arrays(np.uint8, w * h * d)))
    if cls is m.TLocalMap:  # the per-column arrays hold width x height columns; resolution > 0
        values.update(width=n, height=1 if n else 0, resolution=draw(st.floats(1.0, 500.0)))
    return cls(**values)


def sample(cls: type, n: int = 3) -> object:
    """One fixed valid message of ``cls``: every column ``n`` long (a point cloud 3n floats), every string
    non-empty, an image of n x n pixels (a payload with a count and a length everywhere one can be; with n = 0,
    sizes that multiply to nothing)."""
    values = {}
    for f in codec._fields(cls):
        if f.nested is not None:
            values[f.name] = sample(f.nested, n)
        elif f.idl == "string[]":
            values[f.name] = ["a", "bc", "def", "ghij"][:n]
        elif f.idl.endswith("[]"):
            values[f.name] = np.arange(3 * n if cls is m.TPoints else n).astype(ARRAY_DTYPES[f.idl[:-2]])
        elif f.idl == "string":
            values[f.name] = "node-é"
        else:
            values[f.name] = True if f.idl == "bool" else 1
    msg = cls(**values)
    if cls is m.TDepth:
        return m.TDepth.from_array(np.arange(n * n, dtype=np.uint16).reshape(n, n), codec="rvl", header=msg.header)
    if cls is m.TImage:
        msg.width, msg.height, msg.depth, msg.compressed = n, n, 3, False
        msg.image = np.arange(3 * n * n, dtype=np.uint8)
    if cls is m.TLocalMap:
        msg.width, msg.height = n, 1 if n else 0
    return msg


# ----------------------------------------------------------------------------- the property


def traced(run):  # noqa: ANN001, ANN201 - a test helper
    """(``run()``, the peak of the Python allocations it made, bytes): tracemalloc on for the call alone."""
    started = not tracemalloc.is_tracing()
    if started:
        tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
        result = run()
        return result, tracemalloc.get_traced_memory()[1] - before
    finally:
        if started:
            tracemalloc.stop()


@pytest.fixture(scope="module", autouse=True)
def warmed_up():
    """Every codec and message decoded once before anything is measured (numba loads its compiled decoders, the
    typestore is built: allocations of the first call only)."""
    for c in depthcodec.CODECS:
        msg = m.TDepth.from_array(np.arange(12, dtype=np.uint16).reshape(3, 4), codec=c)
        codec.decode(*codec.encode(msg), m.TDepth).array()
    for cls in m.ALL_MESSAGES:
        codec.decode(*codec.encode(sample(cls)), cls)


def use(msg: object) -> int:
    """Call what a receiver calls on a decoded message (each must work on a validated one); the bytes of the
    depth images it decoded."""
    decoded = 0
    for f in dataclasses.fields(msg):
        value = getattr(msg, f.name)
        if dataclasses.is_dataclass(value):
            decoded += use(value)
    if isinstance(msg, m.TDepth):
        decoded += 2 * msg.width * msg.height
        try:
            img = msg.array()
        except depthcodec.DepthCodecError:
            return decoded
        assert img.shape == (msg.height, msg.width) and img.dtype == np.uint16
    elif isinstance(msg, m.TImage) and not msg.compressed:
        assert msg.array().shape == (msg.height, msg.width, msg.depth)
    elif isinstance(msg, m.TPoints):
        assert msg.array().shape == (len(msg.points) // 3, 3)
    elif isinstance(msg, m.TLaserData):
        assert len(msg.tdata()) == len(msg.angle)
    elif isinstance(msg, m.TLaserDataCompact):
        msg.laser_data().validate()
    elif isinstance(msg, m.TComponentState):
        msg.counters(), msg.gauge_values()
    elif isinstance(msg, m.TParameterList):
        msg.as_dict()
    return decoded


def check(payload: bytes, attachment: bytes | None, cls: type) -> object:
    """Decode ``payload``: a message that validates and can be used, or DecodeError, never anything else; its
    Python allocations bounded by the payload (and the depth images it states). Returns the message or error."""

    def run() -> tuple[object, int]:
        try:
            msg = codec.decode(payload, attachment, cls)
        except codec.DecodeError as exc:
            return exc, 0
        assert type(msg) is cls
        if hasattr(msg, "validate"):
            msg.validate()
        assert codec.parse_envelope(attachment) == (cls.WIRE_NAME, cls.WIRE_VERSION), attachment
        return msg, use(msg)

    (result, decoded), peak = traced(run)
    limit = ALLOC_FACTOR * len(payload) + ALLOC_SLACK + decoded
    assert peak <= limit, f"decoding {len(payload)} bytes allocated {peak} bytes (limit {limit})"
    return result


def refused(result: object, reason: str | None = None) -> bool:
    """True if ``result`` is a DecodeError (of ``reason``, if given)."""
    return isinstance(result, codec.DecodeError) and (reason is None or result.reason == reason)


# ----------------------------------------------------------------------------- messages


def attachments(cls: type) -> st.SearchStrategy:
    """Right, wrong and garbled attachments for ``cls``."""
    right = codec.envelope(cls)
    others = [codec.envelope(c) for c in m.ALL_MESSAGES if c is not cls]
    return st.one_of(st.just(right), st.just(right + b" sender"), st.sampled_from(others), st.none(),
                     st.binary(max_size=48), st.binary(max_size=8).map(lambda tail: right + tail))


@pytest.mark.slow
@pytest.mark.parametrize("cls", m.ALL_MESSAGES, **ID)
def test_random_bytes(cls):
    @fuzz(20)
    @given(st.binary(max_size=300), st.booleans(), attachments(cls))
    def run(junk, cdr_header, attachment):
        check((b"\x00\x01\x00\x00" if cdr_header else b"") + junk, attachment, cls)

    run()


HUGE = (0xFFFFFFFF, 0x80000000, 0x7FFFFFFF, 0x10000000, 0x01000001)


HUGE = (0xFFFFFFFF, 0x80000000, 0x7FFFFFFF, 0x01000001)
#: mutations made of each drawn valid payload (cheap: the drawing is what costs)
MUTATIONS = 25


def mutated(payload: bytes, rng: random.Random, *, start: int = 4) -> bytes:
    """``payload`` truncated, with bytes flipped, bytes inserted or cut, a 32-bit word (aligned from ``start``,
    CDR's after its 4-byte header) overwritten with a huge value, or bytes appended."""
    n = len(payload)
    kind = rng.choice(("truncate", "flip", "insert", "cut", "append", "word", "word"))
    if kind == "truncate":
        return payload[: rng.randrange(n)]
    out = bytearray(payload)
    if kind == "flip":
        for _ in range(rng.randint(1, 6)):
            out[rng.randrange(n)] ^= rng.randint(1, 255)
    elif kind == "insert":
        at = rng.randint(0, n)
        out[at:at] = rng.randbytes(rng.randint(1, 16))
    elif kind == "cut":
        at = rng.randrange(n)
        del out[at: at + rng.randint(1, 16)]
    elif kind == "word" and n >= start + 4:
        at = start + 4 * rng.randint(0, (n - start - 4) // 4)
        out[at: at + 4] = struct.pack("<I", rng.choice((*HUGE, rng.getrandbits(32))))
    else:
        out += rng.randbytes(rng.randint(1, 16))
    return bytes(out)


@pytest.mark.slow
@pytest.mark.parametrize("cls", m.ALL_MESSAGES, **ID)
def test_mutated_payloads(cls):
    """Valid payloads (which decode) truncated, flipped, cut, grown, a word overwritten: refused or valid."""
    @fuzz(12)
    @given(messages(cls), st.randoms(use_true_random=False))
    def run(msg, rng):
        payload, attachment = codec.encode(msg)
        assert not refused(check(payload, attachment, cls))  # the generator makes valid messages
        for _ in range(MUTATIONS):
            bad = mutated(payload, rng)
            check(bad, attachment, cls)

    run()


def with_count_fields(cls: type) -> bool:
    """True if ``cls`` (or a message in it) has a string or a sequence: a count or a length on the wire."""
    return any(f.idl == "string" or f.idl.endswith("[]") or (f.nested is not None and with_count_fields(f.nested))
               for f in codec._fields(cls))


@pytest.mark.parametrize("n", [3, 0], ids=["columns-of-3", "empty"])
@pytest.mark.parametrize("cls", m.ALL_MESSAGES, **ID)
def test_every_count_and_length_lies_and_every_truncation(cls, n):
    """Every aligned 32-bit word of a payload -- so every sequence count, string length and size -- overwritten
    with each huge value, and the payload cut at every length: refused (or a valid message), allocating
    nothing."""
    payload, attachment = codec.encode(sample(cls, n))
    outcomes = []
    for at in range(4, len(payload) - 3, 4):
        for value in HUGE:
            outcomes.append(check(payload[:at] + struct.pack("<I", value) + payload[at + 4:], attachment, cls))
    if with_count_fields(cls):
        assert any(refused(r, "size") for r in outcomes), "no lying count was noticed: the test tests nothing"
    for n in range(len(payload)):
        assert refused(check(payload[:n], attachment, cls), "size"), n


def float_paths(cls: type, prefix: tuple = ()) -> list[tuple[tuple[str, ...], str]]:
    """(path of field names, idl) of every float field and float column of ``cls``, nested ones included."""
    out = []
    for f in codec._fields(cls):
        if f.nested is not None:
            out += float_paths(f.nested, (*prefix, f.name))
        elif f.idl.startswith("float"):
            out.append(((*prefix, f.name), f.idl))
    return out


def replaced(msg: object, path: tuple[str, ...], value: float) -> object:
    """A copy of ``msg`` with the float (or each element of the float column) at ``path`` set to ``value``."""
    head, *rest = path
    old = getattr(msg, head)
    if rest:
        new = replaced(old, tuple(rest), value)
    elif isinstance(old, np.ndarray):
        new = np.full(len(old), value, old.dtype)
    else:
        new = value
    return dataclasses.replace(msg, **{head: new})


@pytest.mark.parametrize("cls", [c for c in m.ALL_MESSAGES if float_paths(c)], **ID)
def test_nan_and_infinities_in_every_float_field(cls):
    """NaN, +inf and -inf in each float field (each element of a float column): a message that validates and
    can be used, or refused as content; never another error."""
    msg = sample(cls)
    if cls is m.TDepth:
        msg.focalx = 500.0  # not a float column: the codec's image stays valid
    for path, _ in float_paths(cls):
        for value in (math.nan, math.inf, -math.inf):
            bad = replaced(msg, path, value)
            if isinstance(bad, m.TDepth | m.TRGBD):
                bad.__dict__.pop("_decoded", None)
            result = check(*codec.encode(bad), cls)
            assert not isinstance(result, codec.DecodeError) or result.reason == "content", (path, result)


@pytest.mark.parametrize("cls", m.ALL_MESSAGES, **ID)
def test_wrong_types_and_versions_are_refused(cls):
    payload, right = codec.encode(sample(cls))
    name, version = cls.WIRE_NAME.encode(), cls.WIRE_VERSION
    for other in m.ALL_MESSAGES:
        if other is not cls:
            assert refused(check(payload, codec.envelope(other), cls), "type")
    for bad in (version - 1, version + 1, 0, 2**40):
        assert refused(check(payload, b"%s@%d" % (name, bad), cls), "version")
    for garbled in (b"", None, name, name + b"@", b"%s@+%d" % (name, version), b"%s@%d\n" % (name, version),
                    b"%s@-%d" % (name, version), b"%s@ %d" % (name, version), b"%s@0x%d" % (name, version),
                    b"%s@%d.0" % (name, version), b"%s@\xd9\xa3" % name, b"@%d" % version, b"\xff\xfe",
                    name.lower() + b"@%d" % version):
        assert refused(check(payload, garbled, cls)), garbled
    assert not refused(check(payload, right + b" navigator", cls))  # a sender's name after the type


# ----------------------------------------------------------------------------- depth frames


@fuzz(200)
@given(st.binary(max_size=600), st.sampled_from([c for c in depthcodec.CODECS if c]),
       st.integers(0, 40), st.integers(0, 40))
def test_random_depth_payloads(junk, name, width, height):
    """Random bytes in every codec, at any size: the (H, W) image or DepthCodecError."""
    decode_depth(junk, name, width, height)


def decode_depth(payload: bytes, name: str, width: int, height: int) -> np.ndarray | None:
    """The (H, W) image of ``payload`` or None for DepthCodecError, never another error, its Python allocations
    bounded by the image and the payload."""

    def run() -> np.ndarray | None:
        try:
            img = depthcodec.decode(payload, name, width=width, height=height)
        except depthcodec.DepthCodecError:
            return None
        assert img.shape == (height, width) and img.dtype == np.uint16
        return img

    img, peak = traced(run)
    assert peak <= ALLOC_SLACK + 2 * width * height + ALLOC_FACTOR * len(payload), (name, width, height, peak)
    return img


@pytest.mark.slow
@pytest.mark.parametrize("name", [c for c in depthcodec.CODECS if c])
def test_mutated_depth_payloads(name):
    """Valid payloads mutated (truncated, flipped, cut, words overwritten) and decoded at their own size and at
    others: the image or DepthCodecError."""

    @fuzz(40)
    @given(hnp.arrays(np.uint16, hnp.array_shapes(min_dims=2, max_dims=2, max_side=24),
                      elements=st.sampled_from((0, 0, 1, 700, 4000, 65535))), st.randoms(use_true_random=False))
    def run(img, rng):
        h, w = img.shape
        payload = depthcodec.encode(img, name)
        for width, height in ((w, h), (w + 1, h), (w, h - 1), (h, w)):
            for _ in range(MUTATIONS // 4):
                decode_depth(mutated(payload, rng, start=0), name, width, height)
        decode_depth(mutated(payload, rng, start=0), name, 4096, 4096)

    run()


@pytest.mark.slow
@pytest.mark.parametrize("name", [c for c in depthcodec.CODECS if c])
def test_every_codec_round_trips_random_images(name):
    @fuzz(30)
    @given(hnp.arrays(np.uint16, hnp.array_shapes(min_dims=2, max_dims=2, max_side=40),
                      elements=st.integers(0, 65535)))
    def run(img):
        h, w = img.shape
        np.testing.assert_array_equal(depthcodec.decode(depthcodec.encode(img, name), name, width=w, height=h), img)

    run()


def png_filtered(img: np.ndarray, kinds: list[int]) -> bytes:
    """A 16-bit grey PNG of ``img`` whose row r is filtered with PNG's filter ``kinds[r]`` (0 none, 1 sub, 2 up,
    3 average, 4 Paeth), written here: OpenCV picks its own filters."""
    h, w = img.shape
    raw = img.astype(">u2").view(np.uint8).reshape(h, 2 * w).astype(np.int64)
    rows, prev = [], np.zeros(2 * w, np.int64)
    for x, kind in zip(raw, kinds, strict=True):
        a, b, c = np.r_[0, 0, x[:-2]], prev, np.r_[0, 0, prev[:-2]]
        pa, pb, pc = np.abs(b - c), np.abs(a - c), np.abs(a + b - 2 * c)
        paeth = np.where((pa <= pb) & (pa <= pc), a, np.where(pb <= pc, b, c))
        p = (0, a, b, (a + b) // 2, paeth)[kind]
        rows.append(bytes([kind]) + ((x - p) % 256).astype(np.uint8).tobytes())
        prev = x
    return fuzz_bombs.png(w, h, rows=b"".join(rows))


@fuzz(60)
@given(hnp.arrays(np.uint16, hnp.array_shapes(min_dims=2, max_dims=2, max_side=12), elements=st.integers(0, 65535)),
       st.data())
def test_png_rows_of_every_filter_decode_as_opencv_decodes_them(img, data):
    """depthcodec's own PNG decoder (bounded: OpenCV's held two frames at once) against OpenCV's, on rows of every
    PNG filter type."""
    import cv2

    uniform = np.random.default_rng(data.draw(st.integers(0, 2**32))).integers(0, 65536, (16, 16), np.uint16)
    for image in (img, uniform):  # hypothesis' values (edges, repeats) and uniform ones (the filters' ties)
        h, w = image.shape
        payload = png_filtered(image, data.draw(st.lists(st.integers(0, 4), min_size=h, max_size=h)))
        np.testing.assert_array_equal(cv2.imdecode(np.frombuffer(payload, np.uint8), cv2.IMREAD_UNCHANGED), image)
        np.testing.assert_array_equal(decode_depth(payload, "png", w, h), image)


@pytest.mark.parametrize("name", depthcodec.CODECS)
def test_huge_declared_frames_are_refused_before_decoding(name):
    """A TDepth stating a side over 4096 px, or a 4096 x 4096 frame in a payload too small to hold it (by the
    format's largest expansion), is refused by validate(): codec.decode never decodes it. RVL has no such floor
    (an all-zero 4096 x 4096 frame is 8 bytes): it decodes into the stated image, bounded by it."""
    for w, h in ((4097, 1), (1, 4097), (2**31 - 1, 2**31 - 1), (-1, 4), (65536, 65536)):
        msg = m.TDepth(width=w, height=h, codec=name, compressed=bool(name), depth=np.zeros(64, np.uint8))
        assert refused(check(codec.encode(msg)[0], codec.envelope(m.TDepth), m.TDepth), "content")
    tiny = depthcodec.encode(np.zeros((4, 4), np.uint16), name)
    msg = m.TDepth(width=4096, height=4096, codec=name, compressed=bool(name), depth=np.frombuffer(tiny, np.uint8))
    result = check(codec.encode(msg)[0], codec.envelope(m.TDepth), m.TDepth)
    if name == "rvl":
        assert not refused(result)  # the 4x4 frame's two runs are no 4096x4096 frame: array() refuses it
        with pytest.raises(depthcodec.DepthCodecError):
            result.array()
    else:
        assert refused(result, "content"), name


@pytest.mark.slow
def test_bombs_and_lying_payloads_stay_within_the_stated_image():
    """Every bomb and lying payload, measured in a fresh process: the expected outcome, peak RSS growth at most
    the stated image (width x height x 2 bytes) plus RSS_SLACK_MB, CPU at most CPU_LIMIT_S; no crash."""
    script = Path(__file__).resolve().parents[1] / "support" / "fuzz_bombs.py"
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    reports = [json.loads(line) for line in run.stdout.splitlines()]
    assert len(reports) >= 25
    problems = []
    for r in reports:
        bound = r["width"] * r["height"] * 2 / 2**20 + RSS_SLACK_MB
        got = "ok" if r["outcome"] == "ok" else "refused" if r["outcome"].startswith("refused") else r["outcome"]
        if got != r["expect"]:
            problems.append(f"{r['name']}: expected {r['expect']}, got {r['outcome']}")
        if r["growth_mb"] > bound:
            problems.append(f"{r['name']}: peak RSS grew {r['growth_mb']:.1f} MB, bound {bound:.1f} MB")
        if r["cpu_s"] > CPU_LIMIT_S:
            problems.append(f"{r['name']}: took {r['cpu_s']:.2f} s of CPU, bound {CPU_LIMIT_S} s")
    assert not problems, "\n".join(problems)
