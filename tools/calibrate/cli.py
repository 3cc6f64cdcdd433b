"""rc-calibrate: calibrate the RGBD cameras of a laserrgbd robot in the browser, or automatically.

    rc-calibrate CONF [--frame ID=DEPTH.png[:INTRINSICS.json[#KEY]] ...] [--port 8081] [--host 127.0.0.1]
    rc-calibrate CONF --frame ... --auto [--save OUT.xml] [--json] [--reference ID]

CONF is laserrgbd's .conf. With --frame the panel works offline on those frames, without it live on the
bus, on http://HOST:PORT (127.0.0.1 by default: the panel can rewrite the robot's files); --auto runs the
automatic steps instead. Exit status 2 for bad input (named), 1 when no camera could be estimated, 0
otherwise. The manual: tools/README.md, "rc-calibrate".
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import math
import signal
import sys
import time
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

from innermodel import InnerModelError
from rclaser.components.laserrgbd import LaserRGBD, load_settings
from rclaser.components.lib.extras import require_or_exit
from rclaser.components.runtime.component_conf import config_of
from rclaser.components.runtime.conf import ConfigError
from rclaser.components.runtime.main import component_conf
from rclaser.tools.bus import add_session_args, open_tool_session

from .frames import CameraFrame, FrameError, load_frame, median_frame
from .session import CalibrationSession


def _footprint(text: str) -> tuple[float, float]:
    try:
        w, d = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected W,D in mm, got {text!r}") from None
    if not (w > 0 and d > 0):
        raise argparse.ArgumentTypeError(f"width and depth must be > 0, got {text!r}")
    return w, d


def load_session(conf: str, frame_args: Sequence[str], *, deployment: str | None = None) -> CalibrationSession:
    """The session of a .conf (with a deployment's shared settings) with its frames (median per camera);
    ConfigError / FrameError / InnerModelError."""
    cfg = config_of(LaserRGBD, component_conf(conf, deployment=deployment))
    session = CalibrationSession(cfg, load_settings(cfg))
    by_node: dict[str, list[CameraFrame]] = defaultdict(list)
    for arg in frame_args:
        f = load_frame(arg, im=session.im)
        by_node[f.node_id].append(f)
    session.frames = {node: median_frame(fs) for node, fs in by_node.items()}
    return session


def run_auto(session: CalibrationSession, *, reference: str | None = None) -> dict:
    """Level then align, each applied; the report (see the module docstring)."""
    before = {c: session.pose(c) for c in session.frames}
    level = session.auto_level()
    session.accept(level)
    align = session.auto_align(reference=reference)
    session.accept(align)
    cameras = []
    for cam in session.frames:
        steps = [p.as_dict() for p in level + align if p.camera == cam]
        missing = [f"{p.step}: {p.note}" for p in level + align if p.camera == cam and p.after is None]
        cameras.append({"camera": cam, "node": session.mounts[cam].node, "before": before[cam].as_dict(),
                        "after": session.pose(cam).as_dict(), "steps": steps, "not_estimated": missing})
    return {"base": session.base_id, "innermodel": str(session.im_path), "cameras": cameras}


def report_text(report: dict) -> str:
    """The --auto report for people."""
    lines = []
    for cam in report["cameras"]:
        b, a = cam["before"], cam["after"]
        lines.append(f"{cam['camera']} (node {cam['node']}):")
        for label, p in (("before", b), ("after ", a)):
            lines.append(f"  {label} tx {p['tx']:9.1f}  ty {p['ty']:9.1f}  tz {p['tz']:9.1f} mm   "
                         f"rx {p['rx']:+.5f}  ry {p['ry']:+.5f}  rz {p['rz']:+.5f} rad")
        for s in cam["steps"]:
            r = s["residual_mm"]
            fmt = lambda v: "  -  " if v is None else f"{v:.1f}"  # noqa: E731
            lines.append(f"  {s['step']:5s}: {r['what']} {fmt(r['before'])} -> {fmt(r['after'])} mm"
                         + (f"  ({s['note']})" if s["note"] else ""))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog="rc-calibrate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("conf", help="laserrgbd's .conf")
    parser.add_argument("--frame", action="append", default=[], help="ID=DEPTH.png[:INTRINSICS.json[#KEY]] "
                        "(repeatable; an ID several times: their median)")
    parser.add_argument("--auto", action="store_true", help="run the automatic steps on the frames, no page")
    parser.add_argument("--save", metavar="OUT.xml", help="with --auto: write the InnerModel with the new poses")
    parser.add_argument("--json", action="store_true", help="with --auto: print the report as one JSON object")
    parser.add_argument("--reference", help="the camera that keeps its yaw and position when aligning")
    parser.add_argument("--host", default="127.0.0.1", help="address the page is served on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8081, help="port of the page (default 8081)")
    parser.add_argument("--laserrgbd", default="laserrgbd", help="live: the running laserrgbd told to reload "
                        "after a save (default laserrgbd)")
    parser.add_argument("--footprint", type=_footprint, default=None, metavar="W,D",
                        help="the robot's footprint drawn, width (X) and depth (Z) mm (default: the InnerModel's "
                             "body, its collide planes)")
    parser.add_argument("--seconds", type=float, default=0.0, help="serve this long, then exit (0: until Ctrl-C)")
    parser.add_argument("--deployment", metavar="FILE", help="a deployment YAML whose shared settings apply to CONF "
                        "(as laserrgbd gets them: its InnerModelPath, ...)")
    add_session_args(parser)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s rc-calibrate %(levelname)s %(message)s",
                        stream=sys.stderr)
    if (args.save or args.json) and not args.auto:
        parser.error("--save and --json go with --auto")
    if args.auto and not args.frame:
        parser.error("--auto needs --frame (the frames to calibrate from)")
    if not args.auto:
        require_or_exit("rc-calibrate")  # the panel: viser, the calibration extra (--auto needs none)
    try:
        session = load_session(args.conf, args.frame, deployment=args.deployment)
        if args.reference and args.reference not in session.frames:
            raise FrameError(f"--reference {args.reference}: no frame of that camera")
    except (ConfigError, FrameError, InnerModelError) as exc:
        print(f"rc-calibrate: {exc}", file=sys.stderr)
        return 2
    if args.auto:
        report = run_auto(session, reference=args.reference)
        if args.save:
            report["saved"] = session.save(innermodel_out=Path(args.save))
        print(json.dumps(report) if args.json else report_text(report), flush=True)
        estimated = any(s["after"] is not None for c in report["cameras"] for s in c["steps"])
        return 0 if estimated else 1
    return serve(session, args)


def serve(session: CalibrationSession, args: argparse.Namespace) -> int:
    """The page, offline or live, until Ctrl-C or --seconds."""
    import viser

    from .panel import CalibrationPanel

    bus = live = None
    on_save = None
    if not session.frames:
        from .live import LiveCameras, reload_laserrgbd
        bus = open_tool_session(args)
        on_save = lambda: reload_laserrgbd(bus, args.laserrgbd)  # noqa: E731
    try:
        with contextlib.redirect_stdout(sys.stderr):  # viser's banner: stdout carries only the URL
            server = viser.ViserServer(host=args.host, port=args.port, verbose=False)
    except OSError as exc:
        print(f"rc-calibrate: cannot serve on {args.host}:{args.port}: {exc}", file=sys.stderr)
        return 2
    panel = CalibrationPanel(server, session, on_save=on_save, footprint=args.footprint)
    dirty: set[str] = set()
    if bus is not None:
        live = LiveCameras(bus, session, lock=panel.lock, on_frame=dirty.add, frozen=lambda: panel.frozen,
                           local_map_of=args.laserrgbd)
    drawn_map = None
    url = f"http://{args.host}:{server.get_port()}"
    print(f"rc-calibrate: open {url}", flush=True)
    logging.getLogger("rc-calibrate").info("%s, %d cameras (%s)", "live" if live else "offline",
                                           len(session.cameras), ", ".join(session.cameras))
    end = time.monotonic() + args.seconds if args.seconds > 0 else math.inf
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # a supervisor's stop: as Ctrl-C, exit 0
    try:
        while time.monotonic() < end:
            time.sleep(0.2)  # live frames: at most 5 redraws a second
            if dirty:
                for cam in list(dirty):
                    dirty.discard(cam)
                    panel.redraw_camera(cam)
                panel.redraw_scan()
            if live is not None and live.local_map is not drawn_map:
                drawn_map = live.local_map
                panel.floor.show_local_map(drawn_map)
    except KeyboardInterrupt:
        pass
    finally:
        if live is not None:
            live.close()
        with contextlib.redirect_stdout(sys.stderr):
            server.stop()
        if bus is not None:
            bus.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
