"""rc-import-rgbd: a folder of depth PNGs into an MCAP recording that rc-play plays as one camera.

    rc-import-rgbd FOLDER OUT.mcap --id NODE_ID [--fps 30] [--intrinsics-key KEY] [--component NAME]
                   [--focal F] [--compression zstd|lz4|none]

FOLDER is laid out as ``../shared/data/rgbd/*`` (which files it reads: tools/README.md, "Recordings:
rc-record, rc-play, rc-import-rgbd"). Exit 2 with a message naming the file for bad input.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rclaser.components.lib.depthfiles import DepthFileError, read_color, read_depth_png, read_intrinsics
from rclaser.components.lib.extras import require_or_exit
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import CAMERA_RGBD_SIMPLE

COLOUR_SUFFIXES = (".png", ".jpg", ".jpeg", ".ppm")


def depth_files(folder: Path, *, key: str | None = None) -> list[Path]:
    """The depth PNGs of ``folder`` in name order (``depth/`` if it exists, else ``*depth*.png``); with
    ``key``, only those whose name starts with it."""
    sub = folder / "depth"
    files = sorted(sub.glob("*.png")) if sub.is_dir() else sorted(folder.glob("*depth*.png"))
    if key:
        files = [f for f in files if f.stem == key or f.stem.startswith(key + "_") or f.stem.startswith(key)]
    return files


def colour_for(depth: Path, folder: Path) -> Path | None:
    """The colour image paired with a depth file, or None."""
    if depth.parent.name == "depth":
        for name in ("color", "rgb"):
            for suffix in COLOUR_SUFFIXES:
                c = folder / name / (depth.stem + suffix)
                if c.is_file():
                    return c
        return None
    stem = depth.stem.split("_depth")[0] if "_depth" in depth.stem else None
    if stem:
        for tag in ("_rgb", "_color"):
            for suffix in COLOUR_SUFFIXES:
                c = folder / f"{stem}{tag}{suffix}"
                if c.is_file():
                    return c
    return None


def intrinsics_of(folder: Path, key: str | None, focal: float | None, size: tuple[int, int]) -> tuple[dict, float]:
    """(fx, fy, cx, cy) and mm per depth unit from FOLDER/intrinsics.json (its top or entry ``key``), or from
    ``focal``; DepthFileError naming what is missing."""
    path = folder / "intrinsics.json"
    entry: dict = {}
    if path.is_file():
        try:
            entry = read_intrinsics(f"{path}#{key}" if key else str(path))
        except DepthFileError as exc:
            if focal is None:
                hint = ("choose one with --intrinsics-key" if "one entry per frame" in str(exc)
                        else "or say what to assume with --focal F")
                raise DepthFileError("--intrinsics-key", f"{exc} ({hint})") from None
    if "fx" not in entry:
        if focal is None:
            raise DepthFileError("--focal", f"no intrinsics for these frames ({path}{'#' + key if key else ''} has "
                                 "no fx, fy, cx, cy): say what to assume with --focal F")
        w, h = size
        entry = {"fx": focal, "fy": focal, "cx": w / 2, "cy": h / 2, **{k: v for k, v in entry.items()
                                                                          if k == "depth_units_per_meter"}}
    units = float(entry.get("depth_units_per_meter") or 1000.0)
    if units <= 0:
        raise DepthFileError("intrinsics", f"{path}: depth_units_per_meter must be > 0")
    return entry, 1000.0 / units


def import_folder(folder: Path, out: Path, *, node_id: str, fps: float = 30.0, key: str | None = None,
                  component: str | None = None, focal: float | None = None, compression: str = "zstd") -> dict:
    """Write the recording; what was written (frames, colour frames, size, intrinsics)."""
    component = component or f"camera-{node_id}"
    keys.check_name(component)
    keys.check_name(node_id, what="node id")
    files = depth_files(folder, key=key)
    if not files:
        raise DepthFileError("FOLDER", f"no depth PNGs in {folder} (looked for depth/*.png, then *depth*.png"
                             f"{', starting with ' + key if key else ''})")
    first = read_depth_png(str(files[0]))
    h, w = first.shape
    k, factor = intrinsics_of(folder, key, focal, (w, h))
    if ("width" in k and k["width"] != w) or ("height" in k and k["height"] != h):
        raise DepthFileError("intrinsics", f"{files[0]} is {w}x{h}, the intrinsics are "
                             f"{k.get('width')}x{k.get('height')}")
    from rclaser.tools.recording.mcaplog import RecordingWriter  # mcap, the recording extra

    writer = RecordingWriter(out, compression=compression)
    writer.peers.add(keys.Peer(CAMERA_RGBD_SIMPLE.name, component, node_id))
    depth_key = keys.member_key(component, CAMERA_RGBD_SIMPLE.name, "pushDepth")
    image_key = keys.member_key(component, CAMERA_RGBD_SIMPLE.name, "pushImage")
    t0 = time.time_ns()
    period = 1e9 / fps
    colours = 0
    try:
        for i, path in enumerate(files):
            depth = first if i == 0 else read_depth_png(str(path))
            if depth.shape != (h, w):
                raise DepthFileError("FOLDER", f"{path} is {depth.shape[1]}x{depth.shape[0]}, {files[0]} is {w}x{h}")
            stamp = t0 + int(i * period)
            header = m.THeader(stampNs=stamp, seq=i, nodeId=node_id)
            cam = dict(focalx=float(k["fx"]), focaly=float(k["fy"]), cx=float(k["cx"]), cy=float(k["cy"]),
                       period=int(round(1000 / fps)), alivetime=stamp // 1_000_000)
            msg = m.TDepth.from_array(depth, depth_factor=factor, header=header, **cam)
            writer.write(depth_key, *codec.encode(msg), log_ns=stamp, sent_ns=stamp, node=node_id)
            colour = colour_for(path, folder)
            if colour is not None:
                bgr = read_color(str(colour))
                img = m.TImage(header=header, width=bgr.shape[1], height=bgr.shape[0], depth=3,
                               image=np.ascontiguousarray(bgr).reshape(-1), **cam)
                writer.write(image_key, *codec.encode(img), log_ns=stamp, sent_ns=stamp, node=node_id)
                colours += 1
    finally:
        writer.close()
    return {"frames": len(files), "colour": colours, "size": [w, h], "component": component, "node": node_id,
            "intrinsics": {n: float(k[n]) for n in ("fx", "fy", "cx", "cy")}, "mm_per_unit": factor}


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point (exit 2 with one line when the recording extra is missing)."""
    require_or_exit("rc-import-rgbd")
    from rclaser.tools.recording.mcaplog import COMPRESSION

    parser = argparse.ArgumentParser(prog="rc-import-rgbd", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--id", required=True, help="the InnerModel rgbd node the camera is")
    parser.add_argument("--fps", type=float, default=30.0, help="frames per second to stamp them at (default 30)")
    parser.add_argument("--intrinsics-key", help="the entry of intrinsics.json (and the frames named by it)")
    parser.add_argument("--component", help="the recorded component's name (default camera-ID)")
    parser.add_argument("--focal", type=float, help="without intrinsics: fx = fy = F px, principal point centred")
    parser.add_argument("--compression", choices=list(COMPRESSION), default="zstd")
    args = parser.parse_args(argv)
    if not args.fps > 0:
        parser.error("--fps must be > 0")
    try:
        done = import_folder(args.folder, args.out, node_id=args.id, fps=args.fps, key=args.intrinsics_key,
                             component=args.component, focal=args.focal, compression=args.compression)
    except (DepthFileError, ValueError, OSError) as exc:
        print(f"rc-import-rgbd: {exc}", file=sys.stderr)
        return 2
    k = done["intrinsics"]
    print(f"rc-import-rgbd: {done['frames']} frames {done['size'][0]}x{done['size'][1]} ({done['colour']} with colour) "
          f"as {done['component']} (node {done['node']}), fx {k['fx']:g} fy {k['fy']:g} cx {k['cx']:g} cy {k['cy']:g} "
          f"px, {done['mm_per_unit']:g} mm/unit -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
