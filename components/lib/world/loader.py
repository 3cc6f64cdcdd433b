"""Simulator worlds from files: the YAML format, checked against its schema at load; the shipped
worlds; ``barn:N`` / ``barn:PATH#N`` for the BARN benchmark's worlds.

The YAML format (every key is checked; unknown keys are errors)::

    name: arena5x5                      # str (default: the file's stem)
    arena: {width: 5000, depth: 5000}   # mm, centred at (x, z) (default 0, 0); walls: true
    robot: {x: 0, z: -1500, alpha: 0}   # start pose, mm / rad
    shapes:                             # optional list
      - {type: box, x: 0, z: 1500, alpha: 0, width: 1400, depth: 200, height: 800, y: 0}
      - {type: cylinder, x: 1700, z: -300, radius: 100, height: 1500}
      - {type: table, x: -1500, z: -1200, alpha: 0.3, width: 1200, depth: 700,
         top_height: 740, top_thickness: 40, leg: 40}
      - {type: pit, x: 1500, z: 1500, alpha: 0, width: 800, depth: 600, pit_depth: 300}
      - {type: wall, points: [[-2000, 0], [0, 0], [0, 1000]], thickness: 100, height: 2000}
    people: {count: 2, speed: [500, 1200], region: [-2000, -2000, 2000, 2000],
             radius: 250, height: 1700, pause: [0, 3], seed: 0}       # optional
    goals: {count: 10, min_distance: 1500, region: [x0, z0, x1, z1], seed: 0}   # optional
    # or goals: [[x, z], [x, z], ...]

Errors are ``WorldError`` (a ``ValueError``) naming the file, the line and the key path, e.g.
``arena5x5.yaml:12: shapes[2].width: must be > 0, got -3``. At most MAX_PEOPLE people and MAX_GOALS goals.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from rclaser.components.runtime.conf import read_utf8

from .barn import barn_file, load_barn
from .model import Arena, GoalRules, People, Pose, World
from .shapes import Box, Cylinder, Pit, Point, Region, Shape, Table, Wall, WorldError

#: Folder of the shipped worlds (``load_world("arena5x5")``).
WORLDS_DIR = Path(__file__).resolve().parent / "worlds"
#: the most people and goals a world may ask for (each is placed or drawn when the world is checked or simulated)
MAX_PEOPLE = 200
MAX_GOALS = 1000
#: the largest magnitude of any number in a world (mm; 100 km): squared distances stay finite
MAX_NUMBER = 1e8


# ----------------------------------------------------------------------------- YAML schema


class _Reader:
    """Checks values of one file, raising WorldError naming the file, the key path and (given ``lines``, key path
    -> line) the line of the key or of the nearest one above it."""

    def __init__(self, path: str, lines: Mapping[str, int] | None = None) -> None:
        self.path = path
        self.lines = lines or {}

    def fail(self, key: str, message: str) -> WorldError:
        return WorldError(message, path=self.path, key=key, line=self.line_of(key))

    def line_of(self, key: str) -> int | None:
        """The line of ``key`` (``shapes[2].width``), or of the mapping or list holding it when it is missing."""
        while key:
            if key in self.lines:
                return self.lines[key]
            key = key[: max(key.rfind("."), key.rfind("["), 0)]
        return None

    def mapping(self, value: Any, key: str, *, required: Sequence[str], optional: Sequence[str]) -> dict[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(key, f"expected a mapping, got {_show(value)}")
        known = set(required) | set(optional)
        for k in value:
            if k not in known:
                raise self.fail(_join(key, str(k)), f"unknown key (known: {', '.join(sorted(known))})")
        for k in required:
            if k not in value:
                raise self.fail(_join(key, k), "missing required key")
        return dict(value)

    def number(self, value: Any, key: str, *, positive: bool = False, nonneg: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"expected a number, got {_show(value)}")
        try:
            number = float(value)
        except OverflowError:  # a whole number of more than 308 digits
            number = math.inf
        if not math.isfinite(number):
            raise self.fail(key, f"expected a finite number, got {_show(value)}")
        if abs(number) > MAX_NUMBER:
            raise self.fail(key, f"must be within +-{MAX_NUMBER:g}, got {value:g}")
        if positive and number <= 0:
            raise self.fail(key, f"must be > 0, got {value:g}")
        if nonneg and number < 0:
            raise self.fail(key, f"must be >= 0, got {value:g}")
        return number

    def integer(self, value: Any, key: str, *, minimum: int = 0, maximum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"expected a whole number, got {_show(value)}")
        if value < minimum:
            raise self.fail(key, f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise self.fail(key, f"must be <= {maximum}, got {_show(value)}")
        return int(value)

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f"expected true or false, got {_show(value)}")
        return value

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, got {_show(value)}")
        return value

    def numbers(self, value: Any, key: str, n: int, *, nonneg: bool = False) -> tuple[float, ...]:
        if not isinstance(value, list | tuple) or len(value) != n:
            raise self.fail(key, f"expected a list of {n} numbers, got {_show(value)}")
        return tuple(self.number(v, f"{key}[{i}]", nonneg=nonneg) for i, v in enumerate(value))

    def interval(self, value: Any, key: str) -> tuple[float, float]:
        lo, hi = self.numbers(value, key, 2, nonneg=True)
        if lo > hi:
            raise self.fail(key, f"min must be <= max, got [{lo:g}, {hi:g}]")
        return lo, hi

    def region(self, value: Any, key: str) -> Region:
        x0, z0, x1, z1 = self.numbers(value, key, 4)
        if x0 >= x1 or z0 >= z1:
            raise self.fail(key, f"expected [x0, z0, x1, z1] with x0 < x1 and z0 < z1, got {list(value)}")
        return x0, z0, x1, z1


def _join(key: str, sub: str) -> str:
    return f"{key}.{sub}" if key else sub


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


#: Per shape type: required keys, optional keys with defaults, keys that must be > 0 / >= 0.
_SHAPES: dict[str, tuple[type, tuple[str, ...], dict[str, float], set[str]]] = {
    "box": (Box, ("x", "z", "width", "depth", "height"), {"alpha": 0.0, "y": 0.0}, {"width", "depth", "height"}),
    "cylinder": (Cylinder, ("x", "z", "radius", "height"), {}, {"radius", "height"}),
    "table": (Table, ("x", "z", "width", "depth"),
              {"alpha": 0.0, "top_height": 740.0, "top_thickness": 40.0, "leg": 40.0},
              {"width", "depth", "top_height", "top_thickness", "leg"}),
    "pit": (Pit, ("x", "z", "width", "depth"), {"alpha": 0.0, "pit_depth": 300.0}, {"width", "depth", "pit_depth"}),
}


def _shape(rd: _Reader, raw: Any, key: str) -> Shape:
    if not isinstance(raw, Mapping):
        raise rd.fail(key, f"expected a mapping with a 'type', got {_show(raw)}")
    if "type" not in raw:
        raise rd.fail(_join(key, "type"), "missing required key (one of box, cylinder, table, pit, wall)")
    kind = raw["type"]
    if not isinstance(kind, str):
        raise rd.fail(_join(key, "type"), f"expected a shape type (box, cylinder, table, pit, wall), got {_show(kind)}")
    if kind == "wall":
        d = rd.mapping(raw, key, required=("type", "points"), optional=("thickness", "height"))
        pts = d["points"]
        if not isinstance(pts, list) or len(pts) < 2:
            raise rd.fail(_join(key, "points"), f"expected a list of at least 2 [x, z] points, got {_show(pts)}")
        points = tuple(rd.numbers(p, f"{key}.points[{i}]", 2) for i, p in enumerate(pts))
        return Wall(points=points,  # type: ignore[arg-type]
                    thickness=rd.number(d.get("thickness", 100.0), _join(key, "thickness"), positive=True),
                    height=rd.number(d.get("height", 2000.0), _join(key, "height"), positive=True))
    if kind not in _SHAPES:
        raise rd.fail(_join(key, "type"), f"unknown shape type {_show(kind)} (known: box, cylinder, table, pit, wall)")
    cls, required, defaults, positive = _SHAPES[kind]
    d = rd.mapping(raw, key, required=("type", *required), optional=tuple(defaults))
    values = {k: rd.number(d.get(k, defaults.get(k)), _join(key, k), positive=k in positive,
                           nonneg=k == "y") for k in (*required, *defaults)}
    if kind == "table":
        if values["top_thickness"] >= values["top_height"]:
            raise rd.fail(_join(key, "top_thickness"), f"must be < top_height {values['top_height']:g}, "
                                                         f"got {values['top_thickness']:g}")
        if 2 * values["leg"] > min(values["width"], values["depth"]):
            raise rd.fail(_join(key, "leg"), f"two legs must fit across the top, got {values['leg']:g}")
    return cls(**values)


def parse_world(data: Any, *, path: str = "<world>", lines: Mapping[str, int] | None = None) -> World:
    """Check a parsed YAML document against the schema and build the World; WorldError naming file and key (and
    its line, given ``lines``: key path -> line)."""
    rd = _Reader(path, lines)
    d = rd.mapping(data, "", required=("arena", "robot"), optional=("name", "shapes", "people", "goals"))
    name = rd.string(d["name"], "name") if "name" in d else Path(path).stem
    a = rd.mapping(d["arena"], "arena", required=("width", "depth"), optional=("walls", "x", "z"))
    arena = Arena(width=rd.number(a["width"], "arena.width", positive=True),
                  depth=rd.number(a["depth"], "arena.depth", positive=True),
                  walls=rd.boolean(a.get("walls", True), "arena.walls"),
                  x=rd.number(a.get("x", 0.0), "arena.x"), z=rd.number(a.get("z", 0.0), "arena.z"))
    r = rd.mapping(d["robot"], "robot", required=("x", "z"), optional=("alpha",))
    robot = Pose(x=rd.number(r["x"], "robot.x"), z=rd.number(r["z"], "robot.z"),
                 alpha=rd.number(r.get("alpha", 0.0), "robot.alpha"))
    raw_shapes = d.get("shapes") or []
    if not isinstance(raw_shapes, list):
        raise rd.fail("shapes", f"expected a list, got {_show(raw_shapes)}")
    shapes = tuple(_shape(rd, s, f"shapes[{i}]") for i, s in enumerate(raw_shapes))
    people = None
    if d.get("people") is not None:
        p = rd.mapping(d["people"], "people", required=("count",),
                       optional=("speed", "region", "radius", "height", "pause", "seed", "personal_distance",
                                 "careless"))
        count = rd.integer(p["count"], "people.count", maximum=MAX_PEOPLE)
        people = People(count=count,
                        speed=rd.interval(p.get("speed", [500.0, 1200.0]), "people.speed"),
                        region=rd.region(p["region"], "people.region") if "region" in p else None,
                        radius=rd.number(p.get("radius", 250.0), "people.radius", positive=True),
                        height=rd.number(p.get("height", 1700.0), "people.height", positive=True),
                        pause=rd.interval(p.get("pause", [0.0, 3.0]), "people.pause"),
                        seed=rd.integer(p.get("seed", 0), "people.seed"),
                        personal_distance=rd.number(p.get("personal_distance", 400.0), "people.personal_distance",
                                                    nonneg=True),
                        careless=rd.integer(p.get("careless", 0), "people.careless", maximum=count))
    goals: tuple[Point, ...] | GoalRules = ()
    raw_goals = d.get("goals")
    if isinstance(raw_goals, list):
        goals = tuple(rd.numbers(g, f"goals[{i}]", 2) for i, g in enumerate(raw_goals))  # type: ignore[misc]
    elif raw_goals is not None:
        g = rd.mapping(raw_goals, "goals", required=("count",), optional=("min_distance", "region", "seed"))
        goals = GoalRules(count=rd.integer(g["count"], "goals.count", minimum=1, maximum=MAX_GOALS),
                          min_distance=rd.number(g.get("min_distance", 0.0), "goals.min_distance", nonneg=True),
                          region=rd.region(g["region"], "goals.region") if "region" in g else None,
                          seed=rd.integer(g.get("seed", 0), "goals.seed"))
    return World(name=name, arena=arena, robot=robot, shapes=shapes, people=people, goals=goals, source=path)


def read_world_file(path: str | Path) -> World:
    """Read, parse and check one YAML world file; WorldError for a missing file or malformed YAML (with its line)."""
    where = str(path)
    try:
        text, line, problem = read_utf8(path)
    except OSError as exc:
        raise WorldError(f"cannot read the world file: {exc.strerror or exc}", path=where) from None
    if problem:
        raise WorldError(problem, path=where, line=line)
    loader = None
    try:
        loader = yaml.SafeLoader(text)  # yaml.safe_load, keeping the document's nodes for their lines
        node = loader.get_single_node()
        data = loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise WorldError(f"malformed YAML: {problem}", path=where,
                         line=mark.line + 1 if mark is not None else None) from None
    except RecursionError:  # PyYAML composes and constructs nested collections recursively
        raise WorldError("malformed YAML: nested too deeply", path=where) from None
    finally:
        if loader is not None:
            loader.dispose()
    return parse_world(data, path=where, lines=_key_lines(node))


def _key_lines(node: yaml.Node | None, key: str = "", out: dict[str, int] | None = None,
               seen: set[int] | None = None) -> dict[str, int]:
    """The line of every key path of a composed YAML document, spelled as ``_Reader`` spells them
    (``shapes[2].width``): a mapping entry's where its key is written, a list item's where it starts. A node met
    again through an alias is not walked again (``&a [*a]`` holds itself)."""
    out, seen = ({} if out is None else out), (set() if seen is None else seen)
    if id(node) in seen:
        return out
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        items = [(_join(key, str(k.value)), k, v) for k, v in node.value]
    elif isinstance(node, yaml.SequenceNode):
        items = [(f"{key}[{i}]", v, v) for i, v in enumerate(node.value)]
    else:
        return out
    for sub, where, value in items:
        if sub not in out:
            out[sub] = where.start_mark.line + 1
            _key_lines(value, sub, out, seen)
    return out


def shipped_worlds() -> list[str]:
    """Names of the worlds shipped in ``worlds/`` (``load_world(name)`` loads one)."""
    return sorted(p.stem for p in WORLDS_DIR.glob("*.yaml"))


def load_world(spec: str | Path) -> World:
    """Load a world: a path to a .yaml file, a shipped name (``arena5x5``), ``barn:N`` (N in 0..299, from
    ``barn_file()``) or ``barn:PATH#N``. WorldError naming the file and key/index on any problem."""
    text = str(spec)
    if text.startswith("barn:"):
        rest = text[len("barn:"):]
        if "#" in rest:
            barn_path, _, rest = rest.rpartition("#")
        else:
            barn_path = str(barn_file())
        try:
            index = int(rest)
        except ValueError:
            raise WorldError(f"expected barn:N or barn:PATH#N with a whole number N, got {text!r}",
                             path=str(barn_path)) from None
        return load_barn(index, path=barn_path)
    path = Path(text)
    if path.suffix not in (".yaml", ".yml") and not path.exists() and "/" not in text:
        shipped = WORLDS_DIR / f"{text}.yaml"
        if not shipped.exists():
            raise WorldError(f"no such shipped world (shipped: {', '.join(shipped_worlds())})", path=text)
        path = shipped
    return read_world_file(path)
