"""Depth decompression bombs and lying payloads, each decoded in a forked child of one fresh process, printing
what each did as JSON lines: the outcome, the growth of the child's peak RSS (``ru_maxrss``: C allocations by
lz4, zstd, zlib and numba count, which ``tracemalloc`` does not see) and its CPU time.

Run by ``tests/test_fuzz_decoders.py``; by hand: ``.venv/bin/python tests/fuzz_bombs.py``. Every codec is decoded
once before forking and once in each child before its baseline is taken (a forked child faults in the code
pages it runs, ~15 MB for OpenCV, which are not the decoder's allocations).
"""

from __future__ import annotations

import functools
import gc
import json
import os
import resource
import struct
import sys
import zlib
from collections.abc import Iterator

import lz4.frame
import numpy as np
import zstandard

from rclaser.interfaces import codec, depthcodec
from rclaser.interfaces import messages as m

MB = 1 << 20
#: the bombs' decompressed size, bytes
BOMB = 400_000_000


def zeros(total: int, *, chunk: int = MB) -> Iterator[bytes]:
    """``total`` zero bytes in chunks (never held at once)."""
    block = bytes(chunk)
    while total > 0:
        yield block[: min(chunk, total)]
        total -= chunk


@functools.cache
def lz4_zeros(total: int) -> bytes:
    """An lz4 frame of ``total`` zero bytes (the frame states no content size)."""
    c = lz4.frame.LZ4FrameCompressor()
    return c.begin() + b"".join(c.compress(b) for b in zeros(total)) + c.flush()


@functools.cache
def zstd_zeros(total: int, *, stated: bool) -> bytes:
    """A zstd frame of ``total`` zero bytes, stating its content size or not."""
    cctx = zstandard.ZstdCompressor(level=1, write_content_size=stated)
    co = cctx.compressobj(size=total) if stated else cctx.compressobj()
    return b"".join(co.compress(b) for b in zeros(total)) + co.flush()


def zlib_zeros(total: int) -> bytes:
    """A zlib stream of about ``total`` zero bytes, made fast: one fully flushed 1 MiB piece repeated (its adler32
    is wrong, which a decoder only sees at the very end)."""
    co = zlib.compressobj(9)
    head = co.compress(bytes(MB)) + co.flush(zlib.Z_FULL_FLUSH)
    piece = co.compress(bytes(MB)) + co.flush(zlib.Z_FULL_FLUSH)
    return head + piece * (total // MB - 1) + co.flush()


def chunk(kind: bytes, data: bytes) -> bytes:
    """A PNG chunk (length, type, data, CRC)."""
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png(width: int, height: int, *, extra: bytes = b"", idat: bytes | None = None, rows: bytes | None = None) -> bytes:
    """A 16-bit grey PNG whose IHDR states width x height: ``idat`` as its image data, or ``rows`` (zero rows by
    default) compressed, with the ``extra`` chunks before it."""
    if idat is None:
        idat = zlib.compress(bytes((1 + 2 * width) * height) if rows is None else rows, 1)
    ihdr = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    return depthcodec.PNG_SIGNATURE + chunk(b"IHDR", ihdr) + extra + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def vle(value: int) -> list[int]:
    """RVL's 3-bit nibbles of ``value`` (bit 4: more follows)."""
    out = []
    while True:
        nib, value = value & 7, value >> 3
        out.append(nib | 8 if value else nib)
        if not value:
            return out


def rvl_words(*values: int) -> bytes:
    """An RVL payload holding these values, packed 8 nibbles a little-endian word."""
    nibs = [n for v in values for n in vle(v)]
    nibs += [0] * (-len(nibs) % 8)
    return np.array([int("".join(f"{n:x}" for n in nibs[k:k + 8]), 16) for k in range(0, len(nibs), 8)],
                    "<u4").tobytes()


def cases() -> list[tuple[str, str, bytes, int, int, str]]:
    """(name, codec, payload, width, height, expected outcome: 'ok' or 'refused')."""
    lz4_bomb = lz4_zeros(BOMB)
    zstd_unstated = zstd_zeros(BOMB, stated=False)
    zstd_stated = zstd_zeros(BOMB, stated=True)
    skippable = struct.pack("<II", 0x184D2A50, 4) + bytes(4)
    text_bomb = zlib_zeros(100 * MB)
    top = (1 << 63) - 1  # the largest run an RVL value can state: two of them overflow a 64-bit sum
    rng = np.random.default_rng(0)
    vga = rng.integers(0, 9000, (480, 640), dtype=np.uint16)
    out = [(f"{c} 640x480 real-sized", c, depthcodec.encode(vga, c), 640, 480, "ok") for c in depthcodec.CODECS]
    noise = rng.integers(0, 256, 4096 * 8193, dtype=np.uint8)
    noise[::8193] = 0  # each row's filter byte: none
    full = noise.reshape(4096, 8193)[:, 1:].copy().view(">u2").astype(np.uint16)  # the same image, for the others
    out += [(f"{c} 4096x4096 incompressible", c, depthcodec.encode(full, c), 4096, 4096, "ok") for c in ("lz4", "zstd")]
    out += [("png 4096x4096 incompressible (stored)", "png", png(4096, 4096, idat=zlib.compress(noise.tobytes(), 0)),
             4096, 4096, "ok"),
            ("rvl 1024x1024 incompressible", "rvl", depthcodec.encode(full[:1024, :1024], "rvl"), 1024, 1024, "ok")]
    out += [
        ("lz4 400 MB of zeros as 640x480", "lz4", lz4_bomb, 640, 480, "refused"),
        ("lz4 400 MB of zeros as 4096x4096", "lz4", lz4_bomb, 4096, 4096, "refused"),
        ("zstd 400 MB stated as 640x480", "zstd", zstd_stated, 640, 480, "refused"),
        ("zstd 400 MB stated as 4096x4096", "zstd", zstd_stated, 4096, 4096, "refused"),
        ("zstd 400 MB unstated as 4096x4096", "zstd", zstd_unstated, 4096, 4096, "refused"),
        ("zstd skippable frame, then 400 MB stated", "zstd", skippable + zstd_stated, 640, 480, "refused"),
        ("png IHDR 65535x65535 as 4096x4096", "png", png(65535, 65535, idat=text_bomb), 4096, 4096, "refused"),
        ("png IHDR 4096x4096 of zeros", "png", png(4096, 4096), 4096, 4096, "ok"),
        ("png 1 GB of image data as 640x480", "png", png(640, 480, idat=zlib_zeros(1000 * MB)), 640, 480, "refused"),
        ("png iCCP chunk of 100 MB", "png", png(640, 480, extra=chunk(b"iCCP", b"p\0\0" + text_bomb)), 640, 480,
         "ok"),
        ("png zTXt chunk of 100 MB", "png", png(640, 480, extra=chunk(b"zTXt", b"k\0\0" + text_bomb)), 640, 480,
         "ok"),
        ("rvl 4096x4096 of zeros (8 bytes)", "rvl", depthcodec.encode(np.zeros((4096, 4096), np.uint16), "rvl"),
         4096, 4096, "ok"),
        ("rvl a zero run one past the image", "rvl", rvl_words(640 * 480 + 1, 0), 640, 480, "refused"),
        ("rvl runs whose sum overflows", "rvl", rvl_words(top, 1, 2), 640, 480, "refused"),
        # wraps back to pixel 0 after writing two pixels outside the image, then fills it: accepted before
        ("rvl runs that wrap around the image", "rvl", rvl_words(top, 2, 2, 2, top, 16, *[2] * 16), 4, 4,
         "refused"),
    ]
    return out


def message_cases() -> list[tuple[str, str, bytes, int, int, str]]:
    """Whole TDepth messages (codec.decode, then array()): (name, codec, CDR payload, width, height, expected)."""
    out = []
    for name, codec_name, payload, w, h, expect in [
        ("lz4 400 MB of zeros as 4096x4096", "lz4", lz4_zeros(BOMB), 4096, 4096, "refused"),
        ("zstd 400 MB unstated as 4096x4096", "zstd", zstd_zeros(BOMB, stated=False), 4096, 4096, "refused"),
        ("png 4096x4096 of zeros", "png", png(4096, 4096), 4096, 4096, "ok"),
    ]:
        msg = m.TDepth(width=w, height=h, codec=codec_name, compressed=True, depth=np.frombuffer(payload, np.uint8))
        out.append((f"message {name}", codec_name, codec.encode(msg)[0], w, h, expect))
    return out


def peak_kb() -> int:
    """This process's peak RSS so far, KiB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def cpu_s() -> float:
    """This process's CPU time so far, s."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def warm_up(codecs: tuple[str, ...] = depthcodec.CODECS) -> None:
    """Decode a small frame with each codec, as a message too (numba's compiled decoders, the libraries' first
    allocations, the code pages a forked child faults in)."""
    small = np.arange(12, dtype=np.uint16).reshape(3, 4)
    for c in codecs:
        depthcodec.decode(depthcodec.encode(small, c), c, width=4, height=3)
        codec.decode(*codec.encode(m.TDepth.from_array(small, codec=c)), m.TDepth).array()


def in_child(run: object, codec_name: str) -> dict:
    """Run ``run()`` in a forked child: its outcome, peak RSS growth (MiB) and CPU time (s); a child that dies
    (a signal, e.g. SIGSEGV) is reported as such."""
    read_fd, write_fd = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: measure and report through the pipe, never return
        os.close(read_fd)
        try:
            warm_up((codec_name,))
            gc.collect()
            rss0, cpu0 = peak_kb(), cpu_s()
            try:
                outcome = run()
            except depthcodec.DepthCodecError as exc:
                outcome = f"refused: {exc}"
            except codec.DecodeError as exc:
                outcome = f"refused: {exc}"
            except BaseException as exc:  # noqa: BLE001 - reported, the test fails on it
                outcome = f"raised {type(exc).__name__}: {exc}"
            report = {"outcome": outcome[:200], "growth_mb": (peak_kb() - rss0) / 1024, "cpu_s": cpu_s() - cpu0}
            os.write(write_fd, json.dumps(report).encode())
        finally:
            os._exit(0)
    os.close(write_fd)
    data = b""
    while block := os.read(read_fd, 65536):
        data += block
    os.close(read_fd)
    _, status = os.waitpid(pid, 0)
    if not data:
        return {"outcome": f"died (wait status {status})", "growth_mb": -1.0, "cpu_s": -1.0}
    return json.loads(data)


def main() -> None:
    """Print one JSON line per case: name, width, height, expected, outcome, growth_mb, cpu_s."""
    warm_up()
    todo = []
    for name, codec_name, payload, w, h, expect in cases():
        todo.append((name, codec_name, w, h, expect, lambda p=payload, c=codec_name, w=w, h=h: _decoded(
            depthcodec.decode(p, c, width=w, height=h), w, h)))
    for name, codec_name, payload, w, h, expect in message_cases():
        todo.append((name, codec_name, w, h, expect, lambda p=payload, w=w, h=h: _decoded(
            codec.decode(p, codec.envelope(m.TDepth), m.TDepth).array(), w, h)))
    for name, codec_name, w, h, expect, run in todo:
        report = in_child(run, codec_name)
        print(json.dumps({"name": name, "width": w, "height": h, "expect": expect, **report}), flush=True)


def _decoded(img: np.ndarray, width: int, height: int) -> str:
    if img.shape != (height, width) or img.dtype != np.uint16:
        return f"wrong image {img.shape} {img.dtype}"
    return "ok"


if __name__ == "__main__":
    sys.exit(main())
