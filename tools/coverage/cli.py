"""rc-coverage: what a robot's cameras see around it, from its InnerModel -- the paper's sensor-layout compromise
(Fig. 3) measured: the horizontal angle covered (the floor, and the obstacle band MinHeight..MaxHeight, at 0.5, 1
and 2 m), the overlap between cameras, the blind sectors, and per azimuth the nearest distance beyond the
footprint's edge at which the floor and an obstacle of MinHeight are seen ("the threshold without information
about the robot"), counting the robot's own body (its collide planes) as an occluder.

    rc-coverage INNERMODEL [--conf LASERRGBD.conf] [--robot ID] [--json] [--out PNG]
                [--floor-within MM] [--person-within MM]

``--conf`` takes MinHeight, MaxHeight and LaserBaseID from a laserRGBD .conf; ``--out`` draws the layout from
above; ``--floor-within`` / ``--person-within`` exit 1 when the floor is not seen within that many mm beyond the
footprint's edge in some direction / when something of a person's height (1700 mm) is not seen at every range
from that many mm beyond it out to 2 m. Bad input exits 2 naming the file.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from innermodel import InnerModel, InnerModelError
from rclaser.components.laserrgbd import LaserRGBD
from rclaser.components.lib.coverage import Coverage, camera_views, coverage
from rclaser.components.lib.robot_body import robot_body
from rclaser.components.runtime.component_conf import config_of
from rclaser.components.runtime.conf import ConfigError, Entry, load_conf

PERSON_HEIGHT = 1700.0


def _mm(v: float) -> str:
    return "never" if not np.isfinite(v) else f"{v:.0f} mm"


def report(cov: Coverage, *, path: str, robot: str, body_text: str, cameras: int, min_height: float,
           max_height: float) -> list[str]:
    """The summary lines."""
    beyond_floor = cov.floor_from - cov.edge
    beyond_obstacle = cov.obstacle_from - cov.edge
    beyond_tall = cov.tall_gap - cov.edge
    deg = np.degrees(cov.azimuths)
    worst = int(np.argmax(np.where(np.isfinite(beyond_floor), beyond_floor, 1e12)))
    rings = sorted(cov.angle_floor)
    lines = [f"rc-coverage {path}: robot {robot!r}, {body_text}, {cameras} camera(s); obstacles "
             f"{min_height:g}-{max_height:g} mm",
             f"{'horizontal angle covered, deg':<32}" + "".join(f"{r / 1000:>7g} m" for r in rings),
             f"{'  the floor':<32}" + "".join(f"{cov.angle_floor[r]:>9.0f}" for r in rings),
             f"{f'  some height of {min_height:g}-{max_height:g} mm':<32}"
             + "".join(f"{cov.angle_band[r]:>9.0f}" for r in rings),
             f"{'  two cameras or more (overlap)':<32}" + "".join(f"{cov.overlap[r]:>9.0f}" for r in rings),
             "blind sectors at 1 m: " + (", ".join(f"{a:.0f}..{b:.0f} deg" for a, b in cov.blind_sectors)
                                         or "none"),
             f"the floor seen from, beyond the footprint's edge: at most {_mm(float(beyond_floor.max()))} "
             f"(azimuth {deg[worst]:.0f} deg), median {_mm(float(np.median(beyond_floor)))}",
             f"an obstacle {min_height:g} mm tall seen from, beyond the edge: at most "
             f"{_mm(float(beyond_obstacle.max()))}",
             f"something {PERSON_HEIGHT:g} mm tall seen at every range out to 2 m from, beyond the edge: at most "
             f"{_mm(max(float(beyond_tall.max()), 0.0))}",
             "per 45 deg sector (floor / obstacle seen from, mm beyond the edge):"]
    for start in range(-180, 180, 45):
        sel = (deg >= start) & (deg < start + 45)
        lines.append(f"  {start:>4d}..{start + 45:<4d} deg  {_mm(float(beyond_floor[sel].max())):>9} / "
                     f"{_mm(float(beyond_obstacle[sel].max())):>9}")
    return lines


def per_azimuth(cov: Coverage) -> dict:
    """Per degree: the footprint's edge and the nearest floor and obstacle seen (mm from the centre; None: never)."""
    def listed(a: np.ndarray) -> list:
        return [None if not np.isfinite(v) else round(float(v), 1) for v in a]

    return {"azimuth_deg": [round(float(v), 2) for v in np.degrees(cov.azimuths)], "edge_mm": listed(cov.edge),
            "floor_from_mm": listed(cov.floor_from), "obstacle_from_mm": listed(cov.obstacle_from)}


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog="rc-coverage", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("innermodel", help="the robot's InnerModel XML")
    parser.add_argument("--conf", help="a laserRGBD .conf: MinHeight, MaxHeight and LaserBaseID from it")
    parser.add_argument("--robot", help="the robot's node (default: the .conf's LaserBaseID, else 'robot')")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout instead of the summary")
    parser.add_argument("--out", help="write the top-down picture here (PNG)")
    parser.add_argument("--floor-within", type=float, metavar="MM",
                        help="exit 1 unless the floor is seen within MM beyond the footprint's edge everywhere")
    parser.add_argument("--person-within", type=float, metavar="MM",
                        help="exit 1 unless something 1700 mm tall is seen at every range from MM beyond the edge "
                             "out to 2 m, everywhere")
    args = parser.parse_args(argv)
    min_height, max_height, robot = 100.0, 1800.0, "robot"
    try:
        if args.conf:  # the model given here is the one measured, whatever the .conf names
            conf = load_conf(args.conf).merged([Entry("InnerModelPath", str(Path(args.innermodel).resolve()), None,
                                                      origin="rc-coverage INNERMODEL")], override=True)
            cfg = config_of(LaserRGBD, conf)
            min_height, max_height, robot = cfg["MinHeight"], cfg["MaxHeight"], cfg["LaserBaseID"]
        robot = args.robot or robot
        if not Path(args.innermodel).is_file():
            raise ConfigError(f"no such InnerModel file {args.innermodel}")
        im = InnerModel.load(args.innermodel)
        body = robot_body(im, robot)
    except (ConfigError, InnerModelError) as exc:
        print(f"rc-coverage: {exc}", file=sys.stderr)
        return 2
    views = camera_views(im, robot)
    if not views:
        print(f"rc-coverage: {args.innermodel} has no rgbd node", file=sys.stderr)
        return 2
    cov = coverage(views, body, min_height=min_height, max_height=max_height, tall_height=PERSON_HEIGHT)
    if args.json:
        print(json.dumps({"innermodel": args.innermodel, "robot": robot, "body": body.describe(),
                          "cameras": [v.node_id for v in views], "min_height_mm": min_height,
                          "max_height_mm": max_height, **cov.as_dict(), "per_azimuth": per_azimuth(cov)}))
    else:
        print("\n".join(report(cov, path=args.innermodel, robot=robot, body_text=body.describe(), cameras=len(views),
                               min_height=min_height, max_height=max_height)))
    if args.out:
        from .picture import draw

        img = draw(cov, views, body, title=f"{Path(args.innermodel).name}: {len(views)} camera(s), "
                                           f"{body.describe()}")
        if not cv2.imwrite(args.out, img):
            print(f"rc-coverage: cannot write {args.out}", file=sys.stderr)
            return 2
        print(f"rc-coverage: wrote {args.out} ({img.shape[1]} x {img.shape[0]} px)", file=sys.stderr)
    failed = []
    beyond_floor = float((cov.floor_from - cov.edge).max())
    beyond_tall = max(float((cov.tall_gap - cov.edge).max()), 0.0)
    if args.floor_within is not None and not beyond_floor <= args.floor_within:
        failed.append(f"the floor is seen only from {_mm(beyond_floor)} beyond the edge somewhere "
                      f"(--floor-within {args.floor_within:g})")
    if args.person_within is not None and not beyond_tall <= args.person_within:
        failed.append(f"a person is unseen up to {_mm(beyond_tall)} beyond the edge somewhere "
                      f"(--person-within {args.person_within:g})")
    for why in failed:
        print(f"rc-coverage: FAILS: {why}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
