"""Lossless codecs of a depth image's bytes (``TDepth.codec``): what travels between hosts, where 55 MB/s
of raw depth (three 640x480 cameras at 30 Hz) would fill a link.

* ``rvl``: Run-length Variable-Length coding (A. D. Wilson, "Fast Lossless Depth Image Compression",
  ISS 2017; the depth codec of Microsoft's Azure Kinect SDK): runs of zeros and of non-zeros, and the
  non-zeros as zig-zagged differences from the previous value, each a variable-length series of 3-bit
  nibbles (the 4th bit: more follows), 8 nibbles per little-endian uint32 word. Compiled with numba.
* ``zstd`` (level 1) and ``lz4`` (frame format) of the raw little-endian bytes: the zstandard and lz4
  libraries.
* ``png``: 16-bit grey PNG, written by OpenCV (compression level 1), read here (zlib and PNG's five row
  filters, compiled with numba: OpenCV's decoder held two frames at once and inflated all the image data
  it was given).

Every decoder is given the image's size and refuses a payload that does not decode to exactly
width x height pixels (``DepthCodecError``), allocating nothing beyond that image whatever the payload
claims, and decoding nothing past it (a decompression bomb is refused, not expanded; measured by
``tests/fuzz_bombs.py``).
"""

from __future__ import annotations

import struct
import zlib

import numba
import numpy as np

from .depthbounds import MAX_DEPTH_SIDE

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
        # each run against what is left of the image on its own: runs of up to 2^63 - 1 overflow a sum
        if not ok or zeros > n - i or nonzeros > n - i - zeros:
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
_PNG_CHUNK = struct.Struct(">I4s")
#: the most a streaming decoder (lz4, zlib) hands over at once, bytes: copied into the image, then dropped
_PIECE = 1 << 20


def png_header(data: memoryview) -> tuple[int, int, int, int, int]:
    """(width, height, bit depth, colour type, interlace method) of a PNG payload, read from its IHDR chunk before
    anything is decoded; DepthCodecError when it is not a PNG (or states a compression or filter method PNG does
    not define)."""
    if len(data) < len(PNG_SIGNATURE) + _PNG_IHDR.size or bytes(data[:8]) != PNG_SIGNATURE:
        raise DepthCodecError("the payload is not a PNG (no PNG signature and IHDR chunk)")
    length, kind, width, height, depth, colour, compression, filtering, interlace = _PNG_IHDR.unpack_from(data, 8)
    if length != 13 or kind != b"IHDR":
        raise DepthCodecError("the PNG payload does not start with its IHDR chunk")
    if compression or filtering:
        raise DepthCodecError(f"the PNG payload states compression method {compression}, filter method {filtering}")
    return width, height, depth, colour, interlace


def min_payload_bytes(codec: str, *, width: int, height: int) -> int:
    """The fewest bytes a ``codec`` payload of a width x height frame can have, by each format's largest expansion:
    raw 2 bytes a pixel; lz4 decodes at most 255 bytes a byte, zstd at most 128 KiB a block of 4 bytes or more,
    deflate (PNG) at most 1032 bytes a byte after the PNG's 57 bytes of chunks; RVL one word (an all-zero frame of
    any size is two words). A payload smaller than that cannot be the frame."""
    raw = 2 * width * height
    if not raw:
        return 0
    if codec == "":
        return raw
    if codec == "rvl":
        return 4
    if codec == "zstd":
        return 4 * -(-raw // (128 * 1024))
    if codec == "lz4":
        return raw // 256
    if codec == "png":
        return 57 + height * (2 * width + 1) // 1032
    raise ValueError(f"unknown depth codec {codec!r}")


def _put(out: np.ndarray, filled: int, piece: bytes, what: str) -> int:
    """Copy ``piece`` into ``out`` from ``filled``; the new fill; DepthCodecError if it runs past ``out``."""
    end = filled + len(piece)
    if end > len(out):
        raise DepthCodecError(f"{what} holds more than the {len(out)} bytes of the image")
    out[filled:end] = np.frombuffer(piece, np.uint8)
    return end


def _zstd_into(data: memoryview, out: np.ndarray) -> None:
    """Decode a zstd frame into ``out`` exactly, read at most one byte past it; a frame stating a larger content
    size is refused before decoding (zstandard's one-shot decompress allocates what a frame states, whatever its
    max_output_size: 381 MB for a 12 kB payload)."""
    import zstandard

    stated = zstandard.frame_content_size(bytes(data[:18]))  # -1: not stated in the frame header
    if stated > len(out):
        raise DepthCodecError(f"the zstd frame states {stated} bytes, the image is {len(out)}")
    filled, view = 0, memoryview(out)
    with zstandard.ZstdDecompressor().stream_reader(data) as reader:
        while filled < len(out) and (got := reader.readinto(view[filled:])):
            filled += got
        if reader.read(1):
            raise DepthCodecError(f"the zstd frame holds more than the {len(out)} bytes of the image")
    if filled != len(out):
        raise DepthCodecError(f"the zstd frame holds {filled} bytes, the image {len(out)}")


def _lz4_into(data: memoryview, out: np.ndarray) -> None:
    """Decode an lz4 frame into ``out`` exactly, at most one byte past it, fed and drained in pieces of at most
    _PIECE bytes (its one-shot decompress held the output twice; the decompressor copies what it has not consumed
    yet on every call)."""
    import lz4.frame

    decompressor = lz4.frame.LZ4FrameDecompressor()
    filled = 0
    for start in range(0, len(data), _PIECE):
        pending = data[start:start + _PIECE]
        while not decompressor.eof:
            piece = decompressor.decompress(pending, max_length=min(_PIECE, len(out) + 1 - filled))
            pending = b""
            if not piece:  # no more output without more input
                break
            filled = _put(out, filled, piece, "the lz4 frame")
        if decompressor.eof:
            break
    if filled != len(out) or not decompressor.eof:
        raise DepthCodecError(f"the lz4 frame holds {filled} bytes{'' if decompressor.eof else ', cut short'}, "
                              f"the image {len(out)}")


def _png_image_data(data: memoryview) -> list[memoryview]:
    """The data of a PNG payload's IDAT chunks in order, up to its IEND chunk. DepthCodecError for a chunk that
    runs past the payload, a critical chunk with a wrong CRC, or one other than IHDR, IDAT and IEND (a grey image
    has no palette); ancillary chunks (text, ICC profiles, ...: a lower-case first letter) are skipped unread."""
    parts, pos = [], len(PNG_SIGNATURE)
    while True:
        if pos + 12 > len(data):
            raise DepthCodecError("the PNG payload ends before its IEND chunk")
        length, kind = _PNG_CHUNK.unpack_from(data, pos)
        end = pos + 12 + length
        if end > len(data):
            raise DepthCodecError(f"the PNG payload's {kind!r} chunk runs past its end")
        if not kind[0] & 0x20:  # a critical chunk
            if zlib.crc32(data[pos + 4:end - 4]) != int.from_bytes(data[end - 4:end], "big"):
                raise DepthCodecError(f"the PNG payload's {kind!r} chunk has a wrong CRC")
            if kind == b"IEND":
                return parts
            if kind == b"IDAT":
                parts.append(data[pos + 8:end - 4])
            elif kind != b"IHDR" or pos != len(PNG_SIGNATURE):
                raise DepthCodecError(f"the PNG payload has a {kind!r} chunk (16-bit grey has none)")
        pos = end


def _inflate_into(parts: list[memoryview], out: np.ndarray) -> None:
    """Inflate the zlib stream split across ``parts`` into ``out`` exactly, at most one byte past it (so a small
    stream of gigabytes costs no time), fed and drained in pieces of at most _PIECE bytes (zlib copies the input it
    has not consumed yet on every call)."""
    inflater = zlib.decompressobj()
    filled = 0
    pieces = [part[k:k + _PIECE] for part in parts for k in range(0, len(part), _PIECE)]
    for pending in (*pieces, b""):  # the empty last piece: what zlib still holds
        while not inflater.eof:
            piece = inflater.decompress(pending, min(_PIECE, len(out) + 1 - filled))
            if not piece:
                break
            filled = _put(out, filled, piece, "the PNG image data")
            pending = inflater.unconsumed_tail
    if filled != len(out) or not inflater.eof:
        raise DepthCodecError(f"the PNG image data holds {filled} bytes{'' if inflater.eof else ', cut short'}, "
                              f"the rows {len(out)}")


@numba.njit(cache=True, nogil=True)
def _png_unfilter(buf: np.ndarray, height: int, row: int) -> bool:  # pragma: no cover - compiled
    """Undo each row's PNG filter in place (2 bytes a pixel) and pack the rows, without their filter bytes, at the
    start of ``buf`` as little-endian uint16; False for an unknown filter type. Row r's bytes are read from
    r * (row + 1) + 1 and written to r * row, never past what is still to be read."""
    zero = np.zeros(row, np.uint8)
    for r in range(height):
        kind = buf[r * (row + 1)]
        x = buf[r * (row + 1) + 1: (r + 1) * (row + 1)]  # this row as filtered
        out = buf[r * row: (r + 1) * row]  # where it goes, unfiltered (overlapping x only before what is read)
        up = buf[(r - 1) * row: r * row] if r else zero  # the row above, unfiltered
        if kind == 0:
            for k in range(row):
                out[k] = x[k]
        elif kind == 1:
            for k in range(row):
                out[k] = x[k] + (out[k - 2] if k >= 2 else 0)
        elif kind == 2:
            for k in range(row):
                out[k] = x[k] + up[k]
        elif kind == 3:
            for k in range(row):
                out[k] = x[k] + ((np.int32(out[k - 2] if k >= 2 else 0) + np.int32(up[k])) >> 1)
        elif kind == 4:  # Paeth: whichever of a, b, c is nearest a + b - c
            for k in range(row):
                a = np.int32(out[k - 2]) if k >= 2 else np.int32(0)
                b = np.int32(up[k])
                c = np.int32(up[k - 2]) if k >= 2 else np.int32(0)
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                out[k] = x[k] + (a if pa <= pb and pa <= pc else (b if pb <= pc else c))
        else:
            return False
    for i in range(0, height * row, 2):  # PNG's samples are big-endian
        buf[i], buf[i + 1] = buf[i + 1], buf[i]
    return True


def _png_decode(data: memoryview, width: int, height: int) -> np.ndarray:
    """A 16-bit grey, non-interlaced PNG of exactly width x height, decoded into the image's own buffer: its image
    data inflated at most one byte past the rows (a filter byte and 2 bytes a pixel each), then each row unfiltered
    in place. OpenCV's decoder held two frames at once and inflated all the image data it was given."""
    w, h, depth, colour, interlace = png_header(data)
    if (w, h, depth, colour, interlace) != (width, height, 16, 0, 0):
        raise DepthCodecError(f"the PNG payload is a {w}x{h} image of {depth} bits, colour type {colour}, interlace "
                              f"{interlace}: not {width}x{height} 16-bit grey, not interlaced")
    buf = np.empty(height * (2 * width + 1), np.uint8)
    _inflate_into(_png_image_data(data), buf)
    if not _png_unfilter(buf, height, 2 * width):
        raise DepthCodecError("the PNG payload has a row of an unknown filter type")
    return buf[: 2 * width * height].view("<u2").reshape(height, width)


def decode(payload: bytes | memoryview | np.ndarray, codec: str, *, width: int, height: int) -> np.ndarray:
    """The (height, width) uint16 image of a payload; DepthCodecError unless it is exactly that.

    Nothing is allocated beyond the declared image (width x height x 2 bytes, sides at most MAX_DEPTH_SIDE)
    whatever the payload claims, and nothing is decoded past it: a payload smaller than the format can hold the
    frame in is refused first (``min_payload_bytes``), lz4, zstd and a PNG's image data are decoded into the image
    at most one byte past it (a zstd frame that states a larger content size is refused before decoding), a PNG's
    own header must state this very size, and RVL decodes into the image itself."""
    if not (0 <= width <= MAX_DEPTH_SIDE and 0 <= height <= MAX_DEPTH_SIDE):
        raise DepthCodecError(f"{width}x{height}: sides are 0..{MAX_DEPTH_SIDE} px")
    if codec not in CODECS:
        raise DepthCodecError(f"unknown depth codec {codec!r}")
    n = width * height
    data = memoryview(np.asarray(payload, np.uint8)) if isinstance(payload, np.ndarray) else memoryview(payload)
    if codec and len(data) < min_payload_bytes(codec, width=width, height=height):
        raise DepthCodecError(f"a {codec} payload of {len(data)} bytes cannot hold {width}x{height} (at least "
                              f"{min_payload_bytes(codec, width=width, height=height)} bytes)")
    try:
        if codec == "rvl":
            if len(data) % 4:
                raise DepthCodecError(f"an RVL payload is whole 32-bit words, got {len(data)} bytes")
            img, ok = _rvl_decode(np.frombuffer(data, "<u4"), n)
            if not ok:
                raise DepthCodecError(f"the RVL payload does not decode to {width}x{height} pixels")
            return img.reshape(height, width)
        if codec == "png":
            return _png_decode(data, width, height)
        if codec == "":
            if len(data) != 2 * n:
                raise DepthCodecError(f"raw payload is {len(data)} bytes, {width}x{height} needs {2 * n}")
            return np.frombuffer(bytes(data), "<u2").reshape(height, width)
        out = np.empty(2 * n, np.uint8)
        (_zstd_into if codec == "zstd" else _lz4_into)(data, out)
        return out.view("<u2").reshape(height, width)
    except DepthCodecError:
        raise
    except Exception as exc:  # the libraries' own errors: a corrupt payload
        raise DepthCodecError(f"{codec} payload does not decode: {exc}") from None
