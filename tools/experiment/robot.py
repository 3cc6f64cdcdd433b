"""rc-experiment's robot: ``deploy/sim/robot.yaml`` (or the wander's) assembled in lockstep with an experiment's
settings, and what ran, read back from the run's resolved configuration.

The simulator with odometry noise on, its cameras at 160 x 160 px and 10 Hz without noise or colour images (or
laser-sim's 180-degree laser, or the rgbd nodes of another robot's InnerModel), laserrgbd, the navigator and the
mission; mm, rad, ms as the ``.conf`` files have them.
"""

from __future__ import annotations

from pathlib import Path

from innermodel import InnerModel
from rclaser.components.camerargbd_sim import CameraRGBDSim
from rclaser.components.laser_sim import LaserSim
from rclaser.components.lib.world import World
from rclaser.components.runtime.conf import load_conf
from rclaser.components.runtime.lockstep import Lockstep

REPO = Path(__file__).resolve().parents[2]
DEPLOYMENT = REPO / "deploy" / "sim" / "robot.yaml"
WANDER = REPO / "deploy" / "wander.yaml"
NAV_CONF = REPO / "deploy" / "conf" / "sim-navigator.conf"
LASER_INNERMODEL = REPO / "deploy" / "innermodel" / "robot3cams.xml"
DEFAULT_ROBOT = REPO / "deploy" / "innermodel" / "sim_robot.xml"


def build(*, world: str, navigator: str, sensor: str, seed: int, folder: Path, goals: int, nav_conf: str | None,
          width: int = 160, height: int = 160, rate: float = 10.0, robot: str | None = None,
          unknown: str | None = None, overrides: dict[str, dict] | None = None) -> Lockstep:
    """The lockstep robot of an experiment. ``robot``: an InnerModel instead of the shipped robot's (its rgbd nodes
    are the cameras, each its own camerargbd-sim); ``unknown``: the navigator's UnknownSpace; ``overrides``: more keys
    per component (name or glob), over everything else (BARN's rules)."""
    period = max(1, int(round(1000 / rate)))
    comps: dict[str, dict] = {
        "simulator": {"Seed": seed, "PicturePath": "", "OdometryNoise": 0.01, "OdometryRotNoise": 0.01,
                      "GoalTimeout": 1e6},
        "camera-*": {"Period": period, "Noise": False, "PublishImage": False},
        "mission": {"Seed": seed, "Goals": goals},
    }
    if navigator in ("rorm", "vfhstar"):
        extra = {k: e.value for k, e in load_conf(nav_conf).entries.items()} if nav_conf else {}
        comps["navigator"] = {**extra, "Algorithm": navigator}
        if unknown:
            comps["navigator"]["UnknownSpace"] = unknown
        # goals where the robot fits with the navigator's own SafetyDistance to spare (--conf's, else the file's)
        safety = extra.get("SafetyDistance") or load_conf(NAV_CONF).entries["SafetyDistance"].value
        comps["mission"]["GoalClearance"] = float(safety)
    for name, values in (overrides or {}).items():
        comps[name] = {**comps.get(name, {}), **values}
    exclude: list[str] = []
    settings: dict[str, object] = {"World": world}
    deployment = WANDER if navigator == "wander" else DEPLOYMENT
    if robot and sensor == "rgbd":
        settings["InnerModelPath"] = str(Path(robot).resolve())
        exclude = ["camera-*"]  # the robot's own cameras instead, below
    if sensor == "laser":
        exclude = ["camera-*"]
        settings["InnerModelPath"] = str(LASER_INNERMODEL)
        comps["laserrgbd"] = {"RGBDProxies": "", "LaserProxy1": "laser-sim", "LaserID1": "laser", "MinRange": 100}
    ls = Lockstep.from_deployment(deployment, folder=folder, settings=settings,
                                  camera_size=(width, height) if sensor == "rgbd" else None, components=comps,
                                  exclude=exclude)
    if robot and sensor == "rgbd":
        add_cameras(ls, robot, world=world, size=(width, height), period=period, seed=seed)
    if sensor == "laser":
        ls.add(LaserSim, {"World": world, "InnerModelPath": str(LASER_INNERMODEL), "LaserID": "laser",
                          "Period": 100}, name="laser-sim", after="simulator")  # before the fuser
    return ls


def add_cameras(ls: Lockstep, robot: str, *, world: str, size: tuple[int, int], period: int, seed: int) -> None:
    """One camerargbd-sim per rgbd node of InnerModel ``robot``, rendered at ``size`` every ``period`` ms, stepped
    after the simulator (laserrgbd finds them by discovery: its RGBDProxies is camera-*)."""
    resized = ls.resized_innermodel(robot, size)
    after = "simulator"
    for k, node in enumerate(InnerModel.load(resized).nodes_of_type("rgbd")):
        name = f"camera-{node.id}"
        ls.add(CameraRGBDSim, {"Name": name, "World": world, "CameraID": node.id, "InnerModelPath": resized,
                               "Seed": seed + k + 1,
                               "Period": period, "Noise": False, "PublishImage": False}, name=name, after=after)
        after = name


def resolved_settings(ls: Lockstep, *, world: World, sensor: str, nav_conf: str | None,
                      robot: str | None = None) -> dict[str, object]:
    """What ran, read from the run's resolved configuration (each component's ``.conf`` as merged for it) and
    its world: the cameras (how many, their rendered size and rate), the goals' rules, the odometry's noise and
    localisation, the navigator's algorithm and SafetyDistance, the people."""
    names = [rt.name for rt in ls.runtimes]
    cams = [ls.runtime(n) for n in names if n.startswith("camera-")] if sensor == "rgbd" else []
    sizes, rates = set(), set()
    for rt in cams:
        node = InnerModel.load(rt.cfg["InnerModelPath"]).node(rt.cfg["CameraID"])
        sizes.add(f"{int(node.width)}x{int(node.height)}")
        rates.add(round(1000.0 / rt.cfg["Period"], 2))
    mission = ls.runtime("mission").cfg if "mission" in names else None
    sim = ls.runtime("simulator").cfg
    nav = ls.runtime("navigator").cfg if "navigator" in names else None
    people = world.people
    out: dict[str, object] = {
        "cameras": len(cams), "camera_size": "/".join(sorted(sizes)) or None,
        "camera_hz": rates.pop() if len(rates) == 1 else sorted(rates) or None,
        "robot": (robot or str(DEFAULT_ROBOT.relative_to(REPO))) if sensor == "rgbd"
        else str(LASER_INNERMODEL.relative_to(REPO)),
        "odometry_noise": sim["OdometryNoise"], "odometry_rot_noise": sim["OdometryRotNoise"],
        "people": people.count if people else 0, "careless_people": people.careless if people else 0,
        "personal_distance_mm": people.personal_distance if people else None,
    }
    if mission is not None:
        out.update(goal_tolerance_mm=mission["GoalTolerance"], timeout_s=mission["Timeout"],
                   goal_clearance_mm=mission["GoalClearance"], localised_every_s=mission["LocaliseEvery"] / 1000.0)
    if nav is not None:
        out.update(algorithm=nav["Algorithm"], safety_distance_mm=nav["SafetyDistance"],
                   unknown_space=nav["UnknownSpace"],
                   nav_conf=nav_conf or "deploy/conf/sim-navigator.conf")
    return out
