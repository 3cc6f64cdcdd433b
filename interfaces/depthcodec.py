"""Lossless codecs of a depth image's bytes (``TDepth.codec``): what travels between hosts, where 55 MB/s
of raw depth (three 640x480 cameras at 30 Hz) would fill a link.

* ``rvl``: Run-length Variable-Length coding (A. D. Wilson, "Fast Lossless Depth Image Compression",
  ISS 2017; the depth codec of Microsoft's Azure Kinect SDK): runs of zeros and of non-zeros, and the
  non-zeros as zig-zagged differences from the previous value, each a variable-length series of 3-bit
  nibbles (the 4th bit: more follows), 8 nibbles per little-endian uint32 word. Compiled with numba.
* ``zstd`` (level 1) and ``lz4`` (frame format) of the raw little-endian bytes: the zstandard and lz4
  libraries.
* ``png``: OpenCV's 16-bit PNG (compression level 1).

Every decoder is given the image's size and refuses a payload that does not decode to exactly
width x height pixels (``DepthCodecError``), allocating nothing beyond that image whatever the payload
claims (a decompression bomb is refused, not expanded).
"""

from __future__ import annotations

import struct

import numba
import numpy as np

from .messages.camera_rgbd import MAX_DEPTH_SIDE

CODECS = ("", "rvl", "zstd", "lz4", "png")


class DepthCodecError(ValueError):
    """A payload that does not decode to the stated image."""


@numba.njit(cache=True, nogil=True, inline="always")
def _vle(out: np.ndarray, value: int, word: int, nibbles: int, words: int) -> tuple:  # pragma: no cover
    """Append ``value`` as 3-bit nibbles (bit 4: more follows); the new (word, nibbles, words)."""
    while True:
        nib = value & 7
        value >>= 3
        if value:
            nib |= 8
        word = ((word << 4) | nib) & 0xFFFFFFFF
        nibbles += 1
        if nibbles == 8:
            out[words] = word
            words += 1
            word = 0
            nibbles = 0
        if not value:
            return word, nibbles, words


@numba.njit(cache=True, nogil=True)
def _rvl_encode(pixels: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    n = pixels.shape[0]
    # at most 8 nibbles a pixel (two run lengths of 1 and a 17-bit zig-zag delta): one word a pixel
    out = np.empty(n + 16, np.uint32)
    words = 0
    word = 0
    nibbles = 0
    previous = 0
    i = 0
    while i < n:
        zeros = 0
        while i < n and pixels[i] == 0:
            zeros += 1
            i += 1
        j = i
        while j < n and pixels[j] != 0:
            j += 1
        word, nibbles, words = _vle(out, zeros, word, nibbles, words)
        word, nibbles, words = _vle(out, j - i, word, nibbles, words)
        while i < j:
            current = int(pixels[i])
            delta = current - previous
            word, nibbles, words = _vle(out, (delta << 1) ^ (delta >> 31), word, nibbles, words)
            previous = current
            i += 1
    if nibbles:
        out[words] = (word << (4 * (8 - nibbles))) & 0xFFFFFFFF
        words += 1
    return out[:words]


@numba.njit(cache=True, nogil=True, inline="always")
def _read_vle(words: np.ndarray, w: int, word: int, nibbles: int) -> tuple:  # pragma: no cover
    """The next value; (value, w, word, nibbles, ok) -- ok False when the words ran out."""
    value = 0
    shift = 0
    while True:
        if nibbles == 0:
            if w >= words.shape[0]:
                return 0, w, word, nibbles, False
            word = int(words[w])
            w += 1
            nibbles = 8
        nib = (word >> 28) & 15
        word = (word << 4) & 0xFFFFFFFF
        nibbles -= 1
        value |= (nib & 7) << shift
        shift += 3
        if not (nib & 8):
            return value, w, word, nibbles, True
        if shift > 60:
            return 0, w, word, nibbles, False


@numba.njit(cache=True, nogil=True)
def _rvl_decode(words: np.ndarray, n: int) -> tuple:  # pragma: no cover - compiled
    out = np.zeros(n, np.uint16)
    w = 0
    word = 0
    nibbles = 0
    previous = 0
    i = 0
    while i < n:
        zeros, w, word, nibbles, ok = _read_vle(words, w, word, nibbles)
        if not ok:
            return out, False
        nonzeros, w, word, nibbles, ok = _read_vle(words, w, word, nibbles)
        if not ok or i + zeros + nonzeros > n:
            return out, False
        i += zeros
        for _ in range(nonzeros):
            value, w, word, nibbles, ok = _read_vle(words, w, word, nibbles)
            if not ok:
                return out, False
            current = previous + ((value >> 1) ^ -(value & 1))
            if current < 0 or current > 65535:
                return out, False
            out[i] = current
            previous = current
            i += 1
    return out, True


def encode(depth: np.ndarray, codec: str) -> bytes:
    """The (H, W) uint16 image's bytes in ``codec`` ('' : raw little-endian)."""
    img = np.ascontiguousarray(depth, dtype="<u2")
    if codec == "":
        return img.tobytes()
    if codec == "rvl":
        return _rvl_encode(img.reshape(-1)).astype("<u4").tobytes()
    if codec == "zstd":
        import zstandard

        return zstandard.ZstdCompressor(level=1).compress(img.tobytes())
    if codec == "lz4":
        import lz4.frame

        return lz4.frame.compress(img.tobytes())
    if codec == "png":
        import cv2

        ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
        if not ok:
            raise DepthCodecError("PNG encoding failed")
        return buf.tobytes()
    raise ValueError(f"unknown depth codec {codec!r} (known: {', '.join(c or 'raw' for c in CODECS)})")


#: the PNG signature and the IHDR chunk that must follow it (13 bytes of data: width, height, bit depth, colour type,
#: compression, filter, interlace)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_IHDR = struct.Struct(">I4sIIBBBBB")


def png_header(data: memoryview) -> tuple[int, int, int, int]:
    """(width, height, bit depth, colour type) of a PNG payload, read from its IHDR chunk before anything is
    decoded; DepthCodecError when it is not a PNG."""
    if len(data) < len(PNG_SIGNATURE) + _PNG_IHDR.size or bytes(data[:8]) != PNG_SIGNATURE:
        raise DepthCodecError("the payload is not a PNG (no PNG signature and IHDR chunk)")
    length, kind, width, height, depth, colour, *_ = _PNG_IHDR.unpack_from(data, 8)
    if length != 13 or kind != b"IHDR":
        raise DepthCodecError("the PNG payload does not start with its IHDR chunk")
    return width, height, depth, colour


def decode(payload: bytes | memoryview | np.ndarray, codec: str, *, width: int, height: int) -> np.ndarray:
    """The (height, width) uint16 image of a payload; DepthCodecError unless it is exactly that.

    Nothing is allocated beyond the declared image (width x height x 2 bytes, sides at most MAX_DEPTH_SIDE)
    whatever the payload claims: lz4 and zstd are read at most one byte past it (a zstd frame that states a
    larger content size is refused before decoding), a PNG's own header must state this very size, and RVL
    decodes into the image itself."""
    if not (0 <= width <= MAX_DEPTH_SIDE and 0 <= height <= MAX_DEPTH_SIDE):
        raise DepthCodecError(f"{width}x{height}: sides are 0..{MAX_DEPTH_SIDE} px")
    n = width * height
    data = memoryview(np.asarray(payload, np.uint8)) if isinstance(payload, np.ndarray) else memoryview(payload)
    try:
        if codec == "":
            raw = bytes(data)
        elif codec == "rvl":
            if len(data) % 4:
                raise DepthCodecError(f"an RVL payload is whole 32-bit words, got {len(data)} bytes")
            img, ok = _rvl_decode(np.frombuffer(data, "<u4"), n)
            if not ok:
                raise DepthCodecError(f"the RVL payload does not decode to {width}x{height} pixels")
            return img.reshape(height, width)
        elif codec == "zstd":
            import zstandard

            stated = zstandard.frame_content_size(bytes(data[:18]))  # -1: not stated in the frame header
            if stated > 2 * n:
                raise DepthCodecError(f"the zstd frame states {stated} bytes, {width}x{height} needs {2 * n}")
            with zstandard.ZstdDecompressor().stream_reader(bytes(data)) as reader:
                raw = reader.read(2 * n + 1)
        elif codec == "lz4":
            import lz4.frame

            decompressor = lz4.frame.LZ4FrameDecompressor()
            raw = decompressor.decompress(bytes(data), max_length=2 * n + 1)
            if len(raw) == 2 * n and not decompressor.eof:
                raise DepthCodecError(f"the lz4 frame holds more than the {2 * n} bytes of {width}x{height}")
        elif codec == "png":
            import cv2

            w, h, depth, colour = png_header(data)
            if (w, h, depth, colour) != (width, height, 16, 0):
                raise DepthCodecError(f"the PNG payload is a {w}x{h} image of {depth} bits, colour type {colour}: "
                                      f"not {width}x{height} 16-bit grey")
            img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
            if img is None or img.dtype != np.uint16 or img.shape != (height, width):
                raise DepthCodecError(f"the PNG payload is not a {width}x{height} 16-bit image")
            return img
        else:
            raise DepthCodecError(f"unknown depth codec {codec!r}")
    except DepthCodecError:
        raise
    except Exception as exc:  # the libraries' own errors: a corrupt payload
        raise DepthCodecError(f"{codec} payload does not decode: {exc}") from None
    if len(raw) != 2 * n:
        raise DepthCodecError(f"{codec or 'raw'} payload is {len(raw)} bytes decoded, {width}x{height} needs {2 * n}")
    return np.frombuffer(raw, "<u2").reshape(height, width)
