"""Foxglove's own message schemas beside the CDR channels of a recording (``rc-record --foxglove``), so that
Foxglove shows the run without any plugin: the fused scan as ``foxglove.LaserScan``, depth as
``foxglove.RawImage`` and the base's odometry as ``foxglove.FrameTransform`` (protobuf, schemas from the
``foxglove-sdk`` package).

Frames converted to REP-103 (x forward, y left, z up, angles counter-clockwise), from RoboComp's (X right,
Y up, Z forward, angles clockwise from above): a base at (x, z, alpha) mm is at (z, -x) m with yaw -alpha;
the scan: ``scan_ranges``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from rclaser.interfaces import codec
from rclaser.interfaces import messages as m

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    try:
        import foxglove.messages as fm
    except ImportError:  # older foxglove-sdk
        import foxglove.schemas as fm


def _stamp(ns: int) -> fm.Timestamp:
    return fm.Timestamp(sec=int(ns // 1_000_000_000), nsec=int(ns % 1_000_000_000))


def scan_ranges(scan: m.TLaserData) -> tuple[float, float, np.ndarray]:
    """(start angle, end angle rad, ranges m in ascending REP-103 angle) of a scan. A beam at RoboComp angle a
    is at -a; beam states as the ROS 2 bridge (REP-117) writes them: a hit or remembered beam is its range;
    a free beam observed out to the scan's range (its longest beam) is +inf; a free beam observed only
    nearer, and an unknown beam, are NaN -- never drawn as an obstacle, never as free. What each beam promises
    is ``TLaserData.obstacle_range``'s and ``known_free``'s."""
    angle = np.asarray(scan.angle, np.float64)
    dist = np.asarray(scan.dist, np.float64) / 1000.0
    top = float(dist.max()) if len(dist) else 0.0
    obstacle = scan.obstacle_range() / 1000.0  # m, inf where the beam holds no obstacle (hit, remembered)
    _, hi = scan.known_free()                  # mm, -inf where nothing is known free
    out = np.full(len(dist), np.nan)
    has = np.isfinite(obstacle)
    out[has] = obstacle[has]
    free_to_max = ~has & (hi / 1000.0 >= top - 1e-3)  # no obstacle, known free out to the scan's range: free
    out[free_to_max] = np.inf
    order = np.argsort(-angle)  # REP-103 angle -a, ascending
    ros = -angle[order]
    return (float(ros[0]), float(ros[-1]), out[order]) if len(ros) else (0.0, 0.0, out)


def convert(key: str, payload: bytes, attachment: bytes | None, *, log_ns: int) -> list[tuple[str, object, bytes, int]]:
    """The Foxglove messages of one recorded sample: [(topic, schema, protobuf bytes, stamp ns)] (empty for
    the other types, or a payload that does not decode)."""
    try:
        name, _ = codec.parse_envelope(attachment)
    except codec.DecodeError:
        return []
    component = key.split("/")[1] if key.count("/") >= 3 else "?"
    try:
        if name == m.TLaserData.WIRE_NAME:
            scan = codec.decode(payload, attachment, m.TLaserData)
            start, end, ranges = scan_ranges(scan)
            stamp = scan.header.stampNs or log_ns
            msg = fm.LaserScan(timestamp=_stamp(stamp), frame_id=scan.header.nodeId or component,
                               start_angle=start, end_angle=end, ranges=ranges.tolist(), intensities=[])
            return [(f"/foxglove/{component}/scan", fm.LaserScan, msg.encode(), stamp)]
        if name == m.TDepth.WIRE_NAME:
            depth = codec.decode(payload, attachment, m.TDepth)
            img = depth.array()
            if depth.depthFactor != 1.0:
                img = np.clip(np.rint(img * float(depth.depthFactor)), 0, 65535).astype("<u2")
            stamp = depth.header.stampNs or log_ns
            msg = fm.RawImage(timestamp=_stamp(stamp), frame_id=depth.header.nodeId or component,
                              width=depth.width, height=depth.height, encoding="16UC1", step=depth.width * 2,
                              data=np.ascontiguousarray(img, "<u2").tobytes())
            return [(f"/foxglove/{component}/depth", fm.RawImage, msg.encode(), stamp)]
        if name == m.TBaseState.WIRE_NAME:
            base = codec.decode(payload, attachment, m.TBaseState)
            yaw = -float(base.correctedAlpha if base.correctedAlpha or base.correctedX else base.alpha)
            x, z = (base.correctedX, base.correctedZ) if (base.correctedX or base.correctedZ) else (base.x, base.z)
            stamp = base.header.stampNs or log_ns
            msg = fm.FrameTransform(timestamp=_stamp(stamp), parent_frame_id="odom",
                                    child_frame_id=base.header.nodeId or component,
                                    translation=fm.Vector3(x=float(z) / 1000, y=-float(x) / 1000, z=0.0),
                                    rotation=fm.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))
            return [(f"/foxglove/{component}/pose", fm.FrameTransform, msg.encode(), stamp)]
    except (codec.DecodeError, ValueError):
        return []
    return []
