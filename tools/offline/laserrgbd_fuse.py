"""laserrgbd-fuse: fuse depth images offline with a laserRGBD .conf, exactly as laserrgbd does.

    laserrgbd-fuse CONF --frame ID=DEPTH.png[:INTRINSICS.json[#KEY]] [--frame ...] [--repeat N] [--json]

Prints a summary of the beams; with ``--json`` one object on stdout (angle, dist, state, near per beam).
Bad input exits 2 with a message naming the frame, and prints nothing on stdout. The arguments, the
defaults without intrinsics and the JSON: components/laserrgbd/README.md, "Offline: laserrgbd-fuse".
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rclaser.components.laserrgbd import CameraProjector, LaserRGBD, combine, load_settings
from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.depthfiles import DepthFileError, read_depth_png, read_intrinsics
from rclaser.components.runtime.component_conf import load_config
from rclaser.components.runtime.conf import ConfigError
from rclaser.interfaces.messages import BeamState


class FrameError(ValueError):
    """A --frame that cannot be used."""


@dataclass
class Frame:
    """A depth image of one camera node: raw uint16 (H, W), mm per unit and intrinsics."""

    node_id: str
    depth: np.ndarray
    depth_factor: float
    camera: PinholeCamera


def _split(arg: str) -> tuple[str, str, str | None]:
    node, sep, rest = arg.partition("=")
    if not sep or not node or not rest:
        raise FrameError(f"--frame {arg!r}: expected ID=DEPTH.png[:INTRINSICS.json]")
    path, intr = rest, None
    head, colon, tail = rest.rpartition(":")
    if colon and (tail.endswith(".json") or ".json#" in tail):
        path, intr = head, tail
    return node, path, intr


def load_frame(arg: str, *, im) -> Frame:  # noqa: ANN001 - InnerModel
    """Read and check one --frame argument against the InnerModel; FrameError naming it."""
    node_id, path, intr = _split(arg)
    where = f"--frame {arg}"
    if node_id not in im or im.node(node_id).type != "rgbd":
        rgbd = ", ".join(n.id for n in im.nodes_of_type("rgbd")) or "none"
        raise FrameError(f"{where}: {node_id!r} is not an rgbd node of the InnerModel (rgbd nodes: {rgbd})")
    node = im.node(node_id)
    if not Path(path).is_file():
        raise FrameError(f"{where}: no such file {path}")
    try:
        depth = read_depth_png(path)
        k = read_intrinsics(intr) if intr else None
    except DepthFileError as exc:
        raise FrameError(f"{where}: {exc}") from None
    h, w = depth.shape
    if (w, h) != (int(node.width), int(node.height)):
        raise FrameError(f"{where}: {w}x{h} image, node {node_id} is {int(node.width)}x{int(node.height)}")
    if k is not None:
        if ("width" in k and k["width"] != w) or ("height" in k and k["height"] != h):
            raise FrameError(f"{where}: {w}x{h} image, the intrinsics are {k.get('width')}x{k.get('height')}")
        units = float(k.get("depth_units_per_meter", 1000))
        cam = PinholeCamera(width=w, height=h, fx=float(k["fx"]), fy=float(k["fy"]), cx=float(k["cx"]),
                            cy=float(k["cy"]))
    else:
        units = 1000.0
        cam = PinholeCamera.from_focal(width=w, height=h, focal=node.focal)
    if units <= 0:
        raise FrameError(f"{where}: depth_units_per_meter must be > 0")
    return Frame(node_id, depth, 1000.0 / units, cam)


def summary(angles: np.ndarray, dist: np.ndarray, state: np.ndarray, near: np.ndarray, *, min_range: float) -> str:
    """A few lines for people: beams per state, the nearest hit, the free extent, the blind zones."""
    counts = ", ".join(f"{int((state == s).sum())} {s.name.lower()}" for s in BeamState)
    lines = [f"{len(state)} beams: {counts}"]
    hit = np.flatnonzero(state == BeamState.HIT)
    if len(hit):
        i = hit[np.argmin(dist[hit])]
        lines.append(f"nearest obstacle {dist[i]:.0f} mm at {np.degrees(angles[i]):+.1f} deg "
                     "(0 ahead, + towards +X)")
    free = state == BeamState.FREE
    if free.any():
        lines.append(f"free beams observed from {np.median(near[free]):.0f} to {np.median(dist[free]):.0f} mm "
                     "(medians)")
    seen = free | (state == BeamState.HIT)
    blind = seen & (near > min_range + 1.0)
    if blind.any():
        lines.append(f"{int(blind.sum())} beams not observed nearer than their near limit (a blind zone: "
                     f"median {np.median(near[blind]):.0f} mm)")
    lines.append("(--json prints every beam)")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog="laserrgbd-fuse", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("conf", help="a laserRGBD .conf")
    parser.add_argument("--frame", action="append", default=[], required=True,
                        help="ID=DEPTH.png[:INTRINSICS.json[#KEY]] (repeatable)")
    parser.add_argument("--repeat", type=int, default=1, help="fuse the same frames N times (timing)")
    parser.add_argument("--json", action="store_true",
                        help="print the scan as one JSON object (default: a summary of the beams)")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        print("laserrgbd-fuse: --repeat must be >= 1", file=sys.stderr)
        return 2
    try:
        settings = load_settings(load_config(LaserRGBD, args.conf))
        frames = [load_frame(f, im=settings.innermodel) for f in args.frame]
    except (ConfigError, FrameError) as exc:
        print(f"laserrgbd-fuse: {exc}", file=sys.stderr)
        return 2
    spec = settings.spec
    projectors = [CameraProjector(spec=spec, camera=f.camera, decimation=settings.decimation,
                                  base_from_camera=settings.innermodel.transformation_matrix(settings.base_id,
                                                                                             f.node_id))
                  for f in frames]
    t0 = time.perf_counter()
    for _ in range(args.repeat):
        dist, state, near = combine([p.project(f.depth, depth_factor=f.depth_factor)
                               for p, f in zip(projectors, frames, strict=True)], spec=spec)
    elapsed = time.perf_counter() - t0
    names = {int(s): s.name.lower() for s in BeamState}
    angles = spec.angles()
    if args.json:
        sys.stdout.write(json.dumps({"angle": angles.astype(float).tolist(), "dist": dist.astype(float).tolist(),
                                     "state": [names[int(s)] for s in state],
                                     "near": near.astype(float).tolist()}) + "\n")
    else:
        print(summary(angles, dist, state, near, min_range=spec.min_range))
    print(f"laserrgbd-fuse: {len(frames)} frame(s), {spec.laser_size} beams, "
          f"{(elapsed / args.repeat) * 1e3:.2f} ms per fusion", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
