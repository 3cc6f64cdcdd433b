"""RoboCompCameraRGBDSimple: colour images, depth images (raw or losslessly compressed: ``depthcodec``) and point
clouds, bounded in size before anything is decoded (``depthbounds``). ``depthcodec`` (numba's compiled decoders) is
imported by the methods that use it, when first called: a process that never handles a depth frame does not load
numba (the codec imports nothing of the messages)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..depthbounds import MAX_DEPTH_SIDE
from ..fields import (
    Bool,
    Float32,
    Float32Array,
    Int32,
    Int64,
    String,
    UInt8Array,
)
from .common import THeader
from .registry import f32 as _f32
from .registry import message
from .registry import u8 as _u8

#: a subscriber's cap on one depth message beyond its raw bytes (``TDepth.max_message_bytes``): the header and fields
MESSAGE_SLACK = 64 * 1024


@message("RoboCompCameraRGBDSimple")
@dataclass(kw_only=True)
class TCameraRequest:
    """getImage/getDepth/getPoints/getAll argument: the camera name ('' = the only one)."""

    camera: String = ""


@message("RoboCompCameraRGBDSimple")
@dataclass(kw_only=True)
class TImage:
    """A colour image. depth: bytes per pixel (3 = BGR8). image: H*W*depth bytes, row-major,
    or a JPEG when compressed. focalx/focaly/cx/cy: pixels. alivetime: ms since epoch.
    period: ms between frames."""

    SIZED_BY_SENDER = True  #: its size follows the sender's frames: a subscriber states its own cap (max_bytes)

    header: THeader = field(default_factory=THeader)
    compressed: Bool = False
    cameraID: Int32 = 0
    width: Int32 = 0
    height: Int32 = 0
    depth: Int32 = 3
    focalx: Float32 = 0.0
    focaly: Float32 = 0.0
    cx: Float32 = 0.0
    cy: Float32 = 0.0
    alivetime: Int64 = 0
    period: Int32 = 0
    image: UInt8Array = field(default_factory=_u8)

    def validate(self) -> None:
        """Raise ValueError if a size is negative or an uncompressed image's size is not width*height*depth."""
        if self.width < 0 or self.height < 0 or self.depth < 0:
            raise ValueError(f"negative size {self.width}x{self.height}x{self.depth}")
        if not self.compressed and len(self.image) != self.width * self.height * self.depth:
            raise ValueError(
                f"image has {len(self.image)} bytes, {self.width}x{self.height}x{self.depth} needs "
                f"{self.width * self.height * self.depth}"
            )

    def array(self) -> np.ndarray:
        """The uncompressed image as an (H, W, depth) uint8 view."""
        return np.asarray(self.image).reshape(self.height, self.width, self.depth)


@message("RoboCompCameraRGBDSimple", version=2)
@dataclass(kw_only=True)
class TDepth:
    """A z-depth image: uint16 little-endian, row-major, depthFactor mm per unit, 0 = no data.

    focalx/focaly: px; cx/cy: principal point, px (pixel centres at integers), of this image (a driver
    that decimates scales them). alivetime: ms since epoch; period: ms between frames. depth: the H*W*2
    raw bytes, or with ``codec`` ("rvl", "zstd", "lz4", "png": ``interfaces/depthcodec.py``; "" raw)
    those bytes compressed losslessly (``compressed`` is then true). The decoded size, width x height,
    is bounded (sides <= MAX_DEPTH_SIDE) before anything is decoded, and no decoder produces more than it.
    """

    SIZED_BY_SENDER = True  #: its size follows the sender's frames: a subscriber states its own cap (max_bytes)

    header: THeader = field(default_factory=THeader)
    compressed: Bool = False
    cameraID: Int32 = 0
    width: Int32 = 0
    height: Int32 = 0
    focalx: Float32 = 0.0
    focaly: Float32 = 0.0
    cx: Float32 = 0.0
    cy: Float32 = 0.0
    alivetime: Int64 = 0
    period: Int32 = 0
    depthFactor: Float32 = 1.0
    codec: String = ""
    depth: UInt8Array = field(default_factory=_u8)

    def validate(self) -> None:
        """Raise ValueError if the size is impossible, the codec unknown, the raw depth bytes do not match
        width*height*2 (a compressed payload: at most 4 bytes a pixel, and at least what its format needs to hold
        the frame: ``depthcodec.min_payload_bytes``), or the factor is bad."""
        from ..depthcodec import CODECS, min_payload_bytes

        if self.width < 0 or self.height < 0:
            raise ValueError(f"negative size {self.width}x{self.height}")
        if self.width > MAX_DEPTH_SIDE or self.height > MAX_DEPTH_SIDE:
            raise ValueError(f"{self.width}x{self.height}: a side is longer than {MAX_DEPTH_SIDE} px")
        if self.codec not in CODECS:
            raise ValueError(f"unknown depth codec {self.codec!r}")
        if bool(self.compressed) != bool(self.codec):
            raise ValueError(f"compressed is {bool(self.compressed)} but the codec is {self.codec or 'none'!r}")
        n = self.width * self.height
        if not self.codec and len(self.depth) != n * 2:
            raise ValueError(f"depth has {len(self.depth)} bytes, {self.width}x{self.height} uint16 needs {n * 2}")
        if self.codec and len(self.depth) > 4 * n + 1024:
            raise ValueError(f"a {self.codec} payload of {len(self.depth)} bytes for {self.width}x{self.height}")
        if self.codec and len(self.depth) < (least := min_payload_bytes(self.codec, width=self.width,
                                                                         height=self.height)):
            raise ValueError(f"a {self.codec} payload of {len(self.depth)} bytes cannot hold {self.width}x"
                             f"{self.height} (at least {least} bytes)")
        if not np.isfinite(self.depthFactor) or self.depthFactor <= 0:
            raise ValueError(f"depthFactor must be > 0, got {self.depthFactor}")

    def array(self) -> np.ndarray:
        """The depth image as an (H, W) uint16 array, in depth units (× depthFactor = mm): a view of the raw
        bytes, or decoded once from the codec (``depthcodec.DepthCodecError`` for a corrupt payload)."""
        if not self.codec:
            return np.frombuffer(np.asarray(self.depth), dtype="<u2").reshape(self.height, self.width)
        cached = self.__dict__.get("_decoded")
        if cached is None:
            from ..depthcodec import decode

            cached = decode(self.depth, self.codec, width=self.width, height=self.height)
            cached.setflags(write=False)
            self.__dict__["_decoded"] = cached
        return cached

    @staticmethod
    def max_message_bytes(width: int, height: int) -> int:
        """The largest payload a subscriber accepts for frames of ``width`` x ``height`` px (checked before
        decoding): the raw frame's bytes plus MESSAGE_SLACK (a compressed frame is smaller)."""
        return int(width) * int(height) * 2 + MESSAGE_SLACK

    @classmethod
    def from_array(cls, depth: np.ndarray, *, depth_factor: float = 1.0, **fields: object) -> TDepth:
        """Build a TDepth from an (H, W) image: uint16 in units of ``depth_factor`` mm, or
        float32/float64 in mm (converted to uint16 mm; non-finite, <= 0 or > 65535 -> 0)."""
        depth = np.asarray(depth)
        if depth.ndim != 2:
            raise ValueError(f"depth image must be 2-D, got shape {depth.shape}")
        if depth.dtype.kind == "f":
            mm = np.nan_to_num(depth, nan=0.0, posinf=0.0, neginf=0.0)
            mm = np.where((mm > 0) & (mm <= 65535), np.rint(mm), 0)
            depth, depth_factor = mm.astype("<u2"), 1.0
        elif depth.dtype != np.dtype("<u2"):
            depth = depth.astype("<u2")
        h, w = depth.shape
        codec = str(fields.pop("codec", ""))
        if codec:
            from ..depthcodec import encode

            data = np.frombuffer(encode(depth, codec), np.uint8)
            return cls(width=w, height=h, depthFactor=float(depth_factor), depth=data, codec=codec, compressed=True,
                       **fields)
        raw = np.ascontiguousarray(depth).reshape(-1).view(np.uint8)
        return cls(width=w, height=h, depthFactor=float(depth_factor), depth=raw, **fields)


@message("RoboCompCameraRGBDSimple")
@dataclass(kw_only=True)
class TPoints:
    """A point cloud in the camera frame: points (3N,) float32 mm as x0,y0,z0,x1,... —
    RoboComp's sequence<Point3D{x,y,z}> as one flat column."""

    SIZED_BY_SENDER = True  #: its size follows the sender's frames: a subscriber states its own cap (max_bytes)

    header: THeader = field(default_factory=THeader)
    cameraID: Int32 = 0
    alivetime: Int64 = 0
    period: Int32 = 0
    points: Float32Array = field(default_factory=_f32)

    def validate(self) -> None:
        """Raise ValueError unless the flat point column is a multiple of 3."""
        if len(self.points) % 3:
            raise ValueError(f"points has {len(self.points)} floats, not a multiple of 3")

    def array(self) -> np.ndarray:
        """The points as an (N, 3) float32 view."""
        return np.asarray(self.points).reshape(-1, 3)


@message("RoboCompCameraRGBDSimple")
@dataclass(kw_only=True)
class TRGBD:
    """getAll: image, depth and points of one instant."""

    SIZED_BY_SENDER = True  #: its size follows the sender's frames: a subscriber states its own cap (max_bytes)

    image: TImage = field(default_factory=TImage)
    depth: TDepth = field(default_factory=TDepth)
    points: TPoints = field(default_factory=TPoints)

    def validate(self) -> None:
        """Validate the three parts."""
        self.image.validate()
        self.depth.validate()
        self.points.validate()
